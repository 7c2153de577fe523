//! Property tests of the device models over random valid parameters and poses:
//! * W agrees with finite differences of the cable lengths (virtual work: ∂L/∂q = −Wᵀ E);
//! * the analytic rate map E agrees with finite differences of the rotation (ω̂ = Ṙ Rᵀ);
//! * rotation matrices are orthonormal;
//! * Shao's eq 2 equals the product R(X',β)·R(Y',α)·R(x,−β).
//!
//! The strategies reach the hard regions: planar poses within a millimetre of an exit (a
//! short, near-singular cable) and on the edges of the exits' polygon (two cables almost
//! anti-parallel), the Sophia-3 block at and near the ends of its travel, the shoulder's
//! cuff distance h sampled (a model that ignored h would fail the length and gravity
//! checks), wrist poses at the ±70° boundary. The finite-difference step shrinks with the
//! shortest cable so that its truncation error stays below the tolerance.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{Matrix3, SVector, Vector3};
use cdpr_core::planar::{Exit, PlanarRobot, SOPHIA4_EXITS};
use cdpr_core::shao::{ShaoExo, ShaoParams, base_rotation, ee_rotation, ee_rotation_eq2};
use cdpr_core::wrist::{Wrist, WristParams};
use proptest::prelude::*;

const STEP: f64 = 1e-6;

/// The finite-difference step at `q`: [`STEP`], or 1e-4 of the shortest cable when that is
/// shorter than 1 cm (the central difference of `|q − b|` errs by about `h²/L²`).
fn step_at<const N: usize, const M: usize, R: CableRobot<N, M>>(r: &R, q: &SVector<f64, N>) -> f64 {
    let shortest = r.kinematics(q).unwrap().lengths.min();
    STEP.min(1e-4 * shortest)
}

fn assert_virtual_work<const N: usize, const M: usize, R: CableRobot<N, M>>(
    r: &R,
    q: &SVector<f64, N>,
    tol: f64,
) -> Result<(), TestCaseError> {
    let analytic = r.length_jacobian(q).unwrap();
    let numeric = common::fd_lengths(r, q, step_at(r, q));
    let err = (analytic - numeric).abs().max();
    prop_assert!(
        err < tol * (1.0 + numeric.abs().max()),
        "∂L/∂q mismatch {err:e}\nanalytic {analytic}\nnumeric {numeric}"
    );
    // W itself must be finite and its columns consistent with the unit directions.
    let k = r.kinematics(q).unwrap();
    for d in &k.directions {
        prop_assert!((d.norm() - 1.0).abs() < 1e-12);
    }
    Ok(())
}

fn assert_orthonormal(r: &Matrix3<f64>) -> Result<(), TestCaseError> {
    let e = (r.transpose() * r - Matrix3::identity()).abs().max();
    prop_assert!(e < 1e-12, "RᵀR − I = {e:e}");
    prop_assert!((r.determinant() - 1.0).abs() < 1e-12);
    Ok(())
}

fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    ) * 0.5
}

fn angle() -> impl Strategy<Value = f64> {
    -std::f64::consts::PI..std::f64::consts::PI
}

/// A pose for exits `e` (cable attachment at the pose itself) from raw draws: `kind` 0
/// anywhere over the frame (inside and outside the exits' polygon), 1 within 0.5 mm to
/// 7 cm of exit `which`, 2 within 0.1 mm to 3 cm of the edge from exit `which` to the next
/// (on either side: the boundary of the polygon, where two cables become anti-parallel).
fn planar_pose(e: &[(f64, f64)], kind: usize, which: usize, u: f64, v: f64) -> SVector<f64, 2> {
    let (a, b) = (e[which % e.len()], e[(which + 1) % e.len()]);
    match kind {
        0 => SVector::<f64, 2>::new(-0.6 + 1.2 * u, -0.45 + 0.9 * v),
        1 => {
            let d = 5e-4 * (0.07f64 / 5e-4).powf(u);
            let t = std::f64::consts::TAU * v;
            SVector::<f64, 2>::new(a.0 + d * t.cos(), a.1 + d * t.sin())
        }
        _ => {
            let s = 0.05 + 0.9 * u;
            let (ex, ey) = (b.0 - a.0, b.1 - a.1);
            let len = (ex * ex + ey * ey).sqrt();
            let side = if v < 0.5 { 1.0 } else { -1.0 };
            let d = side * 1e-4 * (0.03f64 / 1e-4).powf(2.0 * (v - 0.5).abs());
            SVector::<f64, 2>::new(a.0 + s * ex - d * ey / len, a.1 + s * ey + d * ex / len)
        }
    }
}

prop_compose! {
    /// A Sophia-4-like trapezoid with every corner perturbed, and a pose anywhere, near an
    /// exit or near an edge of the trapezoid.
    fn planar4()(dx in prop::array::uniform4(-0.08..0.08f64), dy in prop::array::uniform4(-0.08..0.08f64),
                 mass in 0.1..5.0f64, tilt in 0.0..std::f64::consts::FRAC_PI_3,
                 kind in 0usize..3, which in 0usize..4, u in 0.0..1.0f64, v in 0.0..1.0f64)
        -> (PlanarRobot<4>, SVector<f64, 2>) {
        let base = [(-0.2, -0.3), (0.2, -0.3), (0.45, 0.3), (-0.45, 0.3)];
        let e: Vec<(f64, f64)> = (0..4).map(|i| (base[i].0 + dx[i], base[i].1 + dy[i])).collect();
        let exits = std::array::from_fn(|i| Exit::Fixed { x: e[i].0, y: e[i].1 });
        (PlanarRobot::new(exits, mass, tilt).unwrap(), planar_pose(&e, kind, which, u, v))
    }
}

prop_compose! {
    /// A Sophia-3-like layout: two upper exits and a guide. The pose may put the block at
    /// either end of its travel or in between, come within a millimetre of an exit (the
    /// block included) or of an edge, or sit just inside or outside an end of the travel.
    fn planar3()(ux in 0.3..0.6f64, uy in 0.2..0.4f64, gy in -0.4..-0.2f64, travel in 0.05..0.3f64,
                 mass in 0.1..5.0f64, tilt in 0.0..std::f64::consts::FRAC_PI_3,
                 kind in 0usize..4, which in 0usize..3, u in 0.0..1.0f64, v in 0.0..1.0f64)
        -> (PlanarRobot<3>, SVector<f64, 2>) {
        let exits = [
            Exit::Fixed { x: -ux, y: uy },
            Exit::Fixed { x: ux, y: uy },
            Exit::Slider { y: gy, x_min: -travel, x_max: travel },
        ];
        let q = if kind < 3 {
            // The block's exit where it stands for a hand at its travel's end.
            let end = if which == 2 && v < 0.5 { -travel } else { travel };
            let e = [(-ux, uy), (ux, uy), (end * (0.2 + 0.8 * u), gy)];
            planar_pose(&e, kind, which, u, v)
        } else {
            // Across an end of the travel (but not within the finite-difference step of
            // the kink there), up to 5 cm above the guide.
            let end = if which == 0 { -travel } else { travel };
            let off = (if v < 0.5 { 1.0 } else { -1.0 }) * 1e-4 * (0.05f64 / 1e-4).powf(u);
            SVector::<f64, 2>::new(end + off, gy + 1e-3 + 0.05 * v)
        };
        (PlanarRobot::new(exits, mass, tilt).unwrap(), q)
    }
}

prop_compose! {
    fn shao()(rr in 0.5..1.0f64, r in 0.3..0.5f64, h in 0.2..2.0f64, e in prop::array::uniform4(0.0..std::f64::consts::PI),
              theta in angle(), phi in angle(), load in 0.0..10.0f64,
              alpha in -1.6..1.6f64, beta in angle(), gamma in -0.5..0.5f64)
        -> (ShaoExo, SVector<f64, 3>) {
        let p = ShaoParams { base_radius: rr, cuff_radius: r, cuff_distance: h,
            e1: e[0], e2: e[1], e3: e[2], e4: e[3], theta, phi, load };
        (ShaoExo::new(p).unwrap(), SVector::<f64, 3>::new(alpha, beta, gamma))
    }
}

/// A wrist angle within ±70°, a quarter of them within 1 mrad of the boundary.
fn wrist_angle() -> impl Strategy<Value = f64> {
    let b = 70f64.to_radians();
    prop_oneof![
        3 => -b..b,
        1 => (0.0..1e-3f64, any::<bool>()).prop_map(move |(d, neg)| if neg { d - b } else { b - d }),
    ]
}

/// The structure matrix against the geometry, computed here: column i is the unit vector
/// from the hand to exit i (a slider's block at the hand's x within its travel), and the
/// lengths are the distances.
fn assert_planar_geometry<const M: usize>(
    r: &PlanarRobot<M>,
    q: &SVector<f64, 2>,
) -> Result<(), TestCaseError> {
    let k = r.kinematics(q).unwrap();
    for (i, e) in r.exits().iter().enumerate() {
        let b = match *e {
            Exit::Fixed { x, y } => (x, y),
            Exit::Slider { y, x_min, x_max } => (q.x.max(x_min).min(x_max), y),
        };
        let (dx, dy) = (b.0 - q.x, b.1 - q.y);
        let l = dx.hypot(dy);
        prop_assert!(
            (k.lengths[i] - l).abs() <= 1e-15 * (1.0 + l),
            "cable {i}: length {} vs {l}",
            k.lengths[i]
        );
        let col = k.structure.column(i);
        let err = (col[0] - dx / l).abs().max((col[1] - dy / l).abs());
        prop_assert!(
            err <= 1e-12,
            "cable {i} ({l:e} m): column {col} vs ({}, {})",
            dx / l,
            dy / l
        );
    }
    Ok(())
}

prop_compose! {
    /// Sanjuan's Table 1 box of design variables, poses within ±70°.
    fn wrist()(ra in 0.022..0.042f64, rb in 0.019..0.040f64, h in 0.050..0.120f64, hb in 0.013..0.022f64,
               mass in 0.0..1.0f64, com in 0.0..0.15f64, g in prop::array::uniform3(-1.0..1.0f64),
               tx in wrist_angle(), ty in wrist_angle())
        -> (Wrist, SVector<f64, 2>) {
        let g = if g.iter().map(|v| v * v).sum::<f64>() > 1e-3 { g } else { [0.0, -1.0, 0.0] };
        let p = WristParams { ra, rb, h, hb, load_mass: mass, load_com: com, gravity_dir: g };
        (Wrist::new(p).unwrap(), SVector::<f64, 2>::new(tx, ty))
    }
}

proptest! {
    #![proptest_config(common::seed::config(2000))]

    #[test]
    fn planar4_structure_matches_length_gradient((r, q) in planar4()) {
        assert_virtual_work(&r, &q, 1e-6)?;
        assert_planar_geometry(&r, &q)?;
        let k = r.kinematics(&q).unwrap();
        prop_assert!(k.lengths.iter().all(|l| l.is_finite() && *l > 0.0));
    }

    #[test]
    fn planar3_structure_matches_length_gradient((r, q) in planar3()) {
        // The block's length is not differentiable in x at the ends of its travel: the
        // central difference must not straddle them.
        let Exit::Slider { x_min, x_max, .. } = r.exits()[2] else { unreachable!() };
        let h = step_at(&r, &q);
        prop_assume!((q.x - x_min).abs() > 10.0 * h && (q.x - x_max).abs() > 10.0 * h);
        assert_virtual_work(&r, &q, 1e-6)?;
        assert_planar_geometry(&r, &q)?;
        let k = r.kinematics(&q).unwrap();
        // The moving exit tracks x within its travel and stops at its ends.
        prop_assert_eq!(k.base_points[2].x, q.x.clamp(x_min, x_max));
    }

    #[test]
    fn shao_structure_matches_length_gradient((r, q) in shao()) {
        assert_virtual_work(&r, &q, 1e-6)?;
    }

    #[test]
    fn shao_rate_map_matches_rotation_derivative((r, q) in shao()) {
        let rot = |q: &SVector<f64, 3>| r.base_rotation() * ee_rotation(q[0], q[1], q[2]);
        let e = r.rate_map(&q).unwrap();
        for k in 0..3 {
            let mut qp = q;
            let mut qm = q;
            qp[k] += STEP;
            qm[k] -= STEP;
            let dr = (rot(&qp) - rot(&qm)) / (2.0 * STEP);
            let w = vee(&(dr * rot(&q).transpose()));
            prop_assert!((w - e.column(k)).norm() < 1e-7, "column {k}: fd {w} vs {}", e.column(k));
        }
    }

    #[test]
    fn shao_rotations_are_orthonormal_and_eq2_is_the_product(a in angle(), b in angle(), g in angle(), t in angle(), p in angle()) {
        assert_orthonormal(&base_rotation(t, p))?;
        assert_orthonormal(&ee_rotation(a, b, g))?;
        let product = cdpr_core::math::rot_x(b) * cdpr_core::math::rot_y(a) * cdpr_core::math::rot_x(-b);
        prop_assert!((ee_rotation_eq2(a, b) - product).abs().max() < 1e-14);
        prop_assert!((ee_rotation(a, b, 0.0) - product).abs().max() < 1e-14);
        // Eq 1 as printed in the paper.
        let (ct, st, cp, sp) = (t.cos(), t.sin(), p.cos(), p.sin());
        let eq1 = Matrix3::new(cp * ct, -sp, cp * st, sp * ct, cp, sp * st, -st, 0.0, ct);
        prop_assert!((base_rotation(t, p) - eq1).abs().max() < 1e-14);
    }

    #[test]
    fn shao_gravity_is_cuff_centre_cross_g((r, q) in shao()) {
        let p = *r.params();
        let t = r.cuff_centre(&q).unwrap();
        prop_assert!((t.norm() - p.cuff_distance).abs() < 1e-12, "cuff centre {} m from the joint, h = {}", t.norm(), p.cuff_distance);
        // The arm axis is the rotated x axis (eq 5): t = h · ᴳR_B ᴮR_P x̂.
        let axis = r.base_rotation() * ee_rotation(q[0], q[1], q[2]) * Vector3::x();
        prop_assert!((t - axis * p.cuff_distance).norm() < 1e-12 * p.cuff_distance);
        let g = r.gravity_wrench(&q).unwrap();
        prop_assert!((g - t.cross(&Vector3::new(0.0, 0.0, -p.load))).norm() < 1e-12 * (1.0 + p.load));
        // |G| = load · h · sin(angle of the arm from the vertical).
        let sin = axis.cross(&Vector3::z()).norm();
        prop_assert!((g.norm() - p.load * p.cuff_distance * sin).abs() < 1e-12 * (1.0 + p.load));
    }

    #[test]
    fn shao_points_sit_on_the_cuffs_at_distance_h((r, q) in shao()) {
        // Every exit lies on the shoulder cuff (radius R, in the base's y'z' plane through the
        // joint) and every attachment on the arm cuff (radius r, in the plane through ᴳt
        // normal to the arm): |ᴳP_i|² = h² + r². A model that dropped or fixed h fails here.
        let p = *r.params();
        let k = r.kinematics(&q).unwrap();
        let t = r.cuff_centre(&q).unwrap();
        let axis = t / p.cuff_distance;
        let base_x = r.base_rotation() * Vector3::x();
        for i in 0..4 {
            let (b, a) = (k.base_points[i], k.platform_points[i]);
            prop_assert!((b.norm() - p.base_radius).abs() < 1e-12 && b.dot(&base_x).abs() < 1e-12, "exit {i}: {b}");
            prop_assert!(((a - t).norm() - p.cuff_radius).abs() < 1e-12, "attachment {i} off the arm cuff");
            prop_assert!((a - t).dot(&axis).abs() < 1e-12, "attachment {i} off the cuff's plane");
            let hr = (p.cuff_distance.powi(2) + p.cuff_radius.powi(2)).sqrt();
            prop_assert!((a.norm() - hr).abs() < 1e-12, "attachment {i} at {} m from the joint, not √(h² + r²) = {hr}", a.norm());
            prop_assert!((k.lengths[i] - (b - a).norm()).abs() < 1e-12);
        }
    }

    #[test]
    fn wrist_structure_matches_length_gradient((r, q) in wrist()) {
        assert_virtual_work(&r, &q, 1e-6)?;
        assert_orthonormal(&Wrist::rotation(q[0], q[1]))?;
    }

    #[test]
    fn wrist_lengths_match_eq7((r, q) in wrist()) {
        let p = *r.params();
        let k = r.kinematics(&q).unwrap();
        let (tx, ty) = (q[0], q[1]);
        for i in 0..3 {
            let a = cdpr_core::wrist::anchor_angle(i);
            let dx = p.ra * a.cos() - p.rb * a.cos() * ty.cos() - p.hb * tx.cos() * ty.sin() - p.rb * a.sin() * tx.sin() * ty.sin();
            let dy = p.ra * a.sin() + p.hb * tx.sin() - p.rb * a.sin() * tx.cos();
            let dz = p.rb * a.cos() * ty.sin() - p.h - p.hb * tx.cos() * ty.cos() - p.rb * a.sin() * ty.cos() * tx.sin();
            let l = (dx * dx + dy * dy + dz * dz).sqrt();
            prop_assert!((k.lengths[i] - l).abs() < 1e-14, "cable {i}: {} vs eq 7 {l}", k.lengths[i]);
        }
    }

    #[test]
    fn wrist_levers_satisfy_eq19((r, q) in wrist()) {
        // ‖ᵒB_i − B_o‖ = √(Rb² + hb²) (eq 19), and unit torques are at most 1 N·m per N·m of lever.
        let p = *r.params();
        let k = r.kinematics(&q).unwrap();
        for b in &k.platform_points {
            let lever = b - Vector3::new(0.0, 0.0, p.h);
            prop_assert!((lever.norm() - (p.rb * p.rb + p.hb * p.hb).sqrt()).abs() < 1e-14);
        }
        for t in r.unit_torques(&q).unwrap() {
            prop_assert!(t.norm() <= 1.0 + 1e-12);
        }
    }

    #[test]
    fn kinematics_rejects_non_finite_poses((r, _q) in planar4(), bad in prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]), idx in 0usize..2) {
        let mut q = SVector::<f64, 2>::zeros();
        q[idx] = bad;
        prop_assert_eq!(r.kinematics(&q), Err(cdpr_core::ModelError::NonFinitePose { index: idx }));
    }
}

#[test]
fn zero_length_cable_is_an_error_not_a_panic() {
    let exits = SOPHIA4_EXITS;
    let r = PlanarRobot::new(exits, 1.0, 0.0).unwrap();
    let err = r
        .kinematics(&SVector::<f64, 2>::new(0.2, -0.3))
        .unwrap_err();
    assert_eq!(err, cdpr_core::ModelError::ZeroLengthCable { cable: 1 });
}

#[test]
fn invalid_parameters_are_errors() {
    use cdpr_core::ModelError;
    let collinear = [
        Exit::Fixed { x: 0.0, y: 0.0 },
        Exit::Fixed { x: 1.0, y: 0.0 },
        Exit::Fixed { x: 2.0, y: 0.0 },
    ];
    assert!(matches!(
        PlanarRobot::new(collinear, 1.0, 0.0),
        Err(ModelError::Degenerate { .. })
    ));
    let ok = [
        Exit::Fixed { x: 0.0, y: 0.0 },
        Exit::Fixed { x: 1.0, y: 0.0 },
        Exit::Fixed { x: 0.5, y: 1.0 },
    ];
    assert!(matches!(
        PlanarRobot::new(ok, 1.0, 1.2),
        Err(ModelError::Parameter { name: "tilt", .. })
    ));
    assert!(matches!(
        PlanarRobot::new(ok, f64::NAN, 0.0),
        Err(ModelError::Parameter { name: "mass", .. })
    ));
    let mut p = ShaoParams {
        base_radius: 1.0,
        cuff_radius: 0.3,
        cuff_distance: 1.0,
        e1: 1.0,
        e2: 0.0,
        e3: 1.5,
        e4: 1.5,
        theta: 0.5,
        phi: 0.5,
        load: 1.0,
    };
    p.e1 = 4.0;
    assert!(matches!(
        ShaoExo::new(p),
        Err(ModelError::Parameter { name: "e1", .. })
    ));
    let w = WristParams {
        ra: 0.03,
        rb: 0.04,
        h: 0.12,
        hb: 0.019,
        load_mass: 0.4,
        load_com: 0.08,
        gravity_dir: [0.0, 0.0, 0.0],
    };
    assert!(matches!(Wrist::new(w), Err(ModelError::Degenerate { .. })));
}
