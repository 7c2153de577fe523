//! Property tests of the general families (spatial point mass, planar and spatial rigid
//! bodies), with and without pulleys, over random valid designs and poses:
//! * W agrees with central finite differences of the cable lengths (virtual work:
//!   ∂L/∂q = −Wᵀ E), the wrapped pulley lengths included;
//! * the gravity wrench agrees with finite differences of the potential energy
//!   (`−∂V/∂q = Eᵀ g`);
//! * the rate maps of both orientation conventions agree with finite differences of the
//!   rotation, the rotations are orthonormal, and `angles` inverts `rotation`;
//! * the pulley's tangent point and wrapped length equal a numerical minimisation of the
//!   wrapped path, and radius → 0 gives the point anchor;
//! * invalid designs and poses are errors naming the parameter, never panics.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_core::CableRobot;
use cdpr_core::ModelError;
use cdpr_core::error::DesignError;
use cdpr_core::nalgebra::{Matrix3, SVector, Vector2, Vector3};
use cdpr_core::planar_body::PlanarBody;
use cdpr_core::point_mass::PointMass;
use cdpr_core::pose::Convention;
use cdpr_core::pulley::{Anchor, Pulley};
use cdpr_core::spatial_body::SpatialBody;
use proptest::prelude::*;

mod common;

const STEP: f64 = 1e-6;

fn assert_virtual_work<const N: usize, const M: usize, R: CableRobot<N, M>>(
    r: &R,
    q: &SVector<f64, N>,
) -> Result<(), TestCaseError> {
    let analytic = r.length_jacobian(q).unwrap();
    let numeric = common::fd_lengths(r, q, STEP);
    let err = (analytic - numeric).abs().max();
    prop_assert!(
        err < 1e-6 * (1.0 + numeric.abs().max()),
        "∂L/∂q mismatch {err:e}\nanalytic {analytic}\nnumeric {numeric}"
    );
    let k = r.kinematics(q).unwrap();
    for (d, (b, p)) in k
        .directions
        .iter()
        .zip(k.base_points.iter().zip(k.platform_points.iter()))
    {
        prop_assert!((d.norm() - 1.0).abs() < 1e-12);
        // The direction points from the attachment to the exit.
        prop_assert!((d - (b - p).normalize()).norm() < 1e-9);
    }
    Ok(())
}

/// `−∂V/∂q = Eᵀ g` for the potential `V(q)` of gravity.
fn assert_gravity<const N: usize, const M: usize, R: CableRobot<N, M>>(
    r: &R,
    q: &SVector<f64, N>,
    potential: impl Fn(&SVector<f64, N>) -> f64,
) -> Result<(), TestCaseError> {
    let g = r.gravity_wrench(q).unwrap();
    let e = r.rate_map(q).unwrap();
    let analytic = e.transpose() * g;
    for k in 0..N {
        let (mut qp, mut qm) = (*q, *q);
        qp[k] += STEP;
        qm[k] -= STEP;
        let numeric = -(potential(&qp) - potential(&qm)) / (2.0 * STEP);
        prop_assert!(
            (numeric - analytic[k]).abs() < 1e-5 * (1.0 + analytic.amax()),
            "coordinate {k}: fd {numeric} vs analytic {}",
            analytic[k]
        );
    }
    Ok(())
}

fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    ) * 0.5
}

fn convention() -> impl Strategy<Value = Convention> {
    prop_oneof![Just(Convention::FixedXyz), Just(Convention::EulerXyz)]
}

/// An optional pulley: none a third of the time, else radius 1–8 cm with a random axis.
fn pulley(cable: usize, use_it: bool, radius: f64, axis: [f64; 3]) -> Option<Pulley> {
    let a = Vector3::from(axis);
    (use_it && a.norm() > 0.2).then(|| Pulley::new(cable, radius, a).unwrap())
}

prop_compose! {
    /// Anchors on the corners of a 2 × 2 × 2 m box (perturbed), cables to a point near the
    /// centre; pulleys at random on some anchors, their axes pointing inward-ish.
    fn point_mass()(d in prop::array::uniform8(prop::array::uniform3(-0.1..0.1f64)),
                    pul in prop::array::uniform8((any::<bool>(), 0.01..0.08f64, prop::array::uniform3(-1.0..1.0f64))),
                    mass in 0.0..10.0f64, q in prop::array::uniform3(-0.4..0.4f64))
        -> (PointMass<8>, SVector<f64, 3>) {
        let anchors = std::array::from_fn(|i| {
            let c = Vector3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            let p = c + Vector3::from(d[i]);
            // Axis roughly along the cable's arrival from outside the box.
            let (u, rad, ax) = pul[i];
            let axis = [ax[0] - c.x, ax[1] - c.y, ax[2] - c.z];
            match pulley(i, u, rad, axis) {
                Some(pl) => Anchor::with_pulley(p, pl),
                None => Anchor::point(p),
            }
        });
        (PointMass::new(anchors, mass, Vector3::new(0.0, 0.0, -9.81)).unwrap(), SVector::<f64, 3>::from(q))
    }
}

prop_compose! {
    /// A 4-cable planar body: frame corners 1 m apart, a 0.2 m platform, crossed or not.
    fn planar_body()(d in prop::array::uniform4(prop::array::uniform2(-0.1..0.1f64)),
                     b in prop::array::uniform4(prop::array::uniform2(-0.03..0.03f64)),
                     pul in prop::array::uniform4((any::<bool>(), 0.01..0.05f64, -1.0..1.0f64)),
                     mass in 0.0..5.0f64, com in prop::array::uniform2(-0.05..0.05f64),
                     g in prop::array::uniform2(-9.81..9.81f64),
                     q in (-0.2..0.2f64, -0.2..0.2f64, -0.6..0.6f64))
        -> (PlanarBody<4>, SVector<f64, 3>) {
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
        let anchors = std::array::from_fn(|i| {
            let (x, y) = corners[i];
            let p = Vector3::new(x + d[i][0], y + d[i][1], 0.0);
            let (u, rad, turn) = pul[i];
            // In-plane axis pointing toward the frame's centre, turned by up to ±1 rad.
            let ang = (-y).atan2(-x) + turn;
            match pulley(i, u, rad, [ang.cos(), ang.sin(), 0.0]) {
                Some(pl) => Anchor::with_pulley(p, pl),
                None => Anchor::point(p),
            }
        });
        let attach = std::array::from_fn(|i| {
            let (x, y) = corners[i];
            Vector2::new(0.1 * x + b[i][0], 0.1 * y + b[i][1])
        });
        (PlanarBody::new(anchors, attach, mass, Vector2::from(com), Vector2::from(g)).unwrap(),
         SVector::<f64, 3>::new(q.0, q.1, q.2))
    }
}

prop_compose! {
    /// An 8-cable spatial body in a 2 × 2 × 2 m frame (IPAnema-like layout, perturbed).
    fn spatial_body()(d in prop::array::uniform8(prop::array::uniform3(-0.1..0.1f64)),
                      b in prop::array::uniform8(prop::array::uniform3(-0.03..0.03f64)),
                      pul in prop::array::uniform8((any::<bool>(), 0.01..0.06f64, prop::array::uniform3(-1.0..1.0f64))),
                      mass in 0.0..10.0f64, com in prop::array::uniform3(-0.05..0.05f64),
                      conv in convention(),
                      t in prop::array::uniform3(-0.3..0.3f64), a in prop::array::uniform3(-0.5..0.5f64))
        -> (SpatialBody<8>, SVector<f64, 6>) {
        let anchors = std::array::from_fn(|i| {
            let c = Vector3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            let (u, rad, ax) = pul[i];
            let axis = [ax[0] - c.x, ax[1] - c.y, ax[2] - c.z];
            let p = c + Vector3::from(d[i]);
            match pulley(i, u, rad, axis) {
                Some(pl) => Anchor::with_pulley(p, pl),
                None => Anchor::point(p),
            }
        });
        let attach = std::array::from_fn(|i| {
            let c = Vector3::new(
                if i & 1 == 0 { -0.1 } else { 0.1 },
                if i & 2 == 0 { -0.1 } else { 0.1 },
                if i & 4 == 0 { -0.1 } else { 0.1 },
            );
            c + Vector3::from(b[i])
        });
        let r = SpatialBody::new(anchors, attach, mass, Vector3::from(com), Vector3::new(0.0, 0.0, -9.81), conv).unwrap();
        (r, SVector::<f64, 6>::new(t[0], t[1], t[2], a[0], a[1], a[2]))
    }
}

/// The wrapped length of the cable from `anchor` over the pulley to `b`, found
/// numerically: the exit angle θ is the first one (from the contact point at the anchor,
/// θ = 0) at which `b` is no longer inside the tangent line at `C(θ)`, i.e. where
/// `(B − C(θ))·(C(θ) − M)` turns non-negative (a scan, then bisection); the length is
/// `r θ + |B − C(θ)|`. Returns the length and the exit point.
fn wrapped_numerically(
    anchor: Vector3<f64>,
    radius: f64,
    axis: Vector3<f64>,
    b: Vector3<f64>,
) -> (f64, Vector3<f64>) {
    let axis = axis.normalize();
    let v = b - anchor;
    let perp = v - axis * v.dot(&axis);
    let u = perp.normalize();
    let centre = anchor + u * radius;
    let point = |th: f64| centre + (axis * th.sin() - u * th.cos()) * radius;
    let side = |th: f64| (b - point(th)).dot(&(point(th) - centre));
    let two_pi = 2.0 * std::f64::consts::PI;
    let n = 100_000;
    let mut lo = 0.0;
    let mut hi = two_pi;
    for i in 1..=n {
        let th = two_pi * i as f64 / n as f64;
        if side(th) >= 0.0 {
            lo = two_pi * (i - 1) as f64 / n as f64;
            hi = th;
            break;
        }
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if side(mid) >= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let th = 0.5 * (lo + hi);
    (radius * th + (b - point(th)).norm(), point(th))
}

proptest! {
    #![proptest_config(common::seed::config(2000))]

    #[test]
    fn point_mass_structure_matches_length_gradient((r, q) in point_mass()) {
        assert_virtual_work(&r, &q)?;
    }

    #[test]
    fn point_mass_gravity_is_the_potential_gradient((r, q) in point_mass()) {
        let (m, g) = (r.mass(), r.gravity());
        assert_gravity(&r, &q, |q| -m * g.dot(&Vector3::new(q[0], q[1], q[2])))?;
    }

    #[test]
    fn planar_body_structure_matches_length_gradient((r, q) in planar_body()) {
        assert_virtual_work(&r, &q)?;
    }

    #[test]
    fn planar_body_gravity_is_the_potential_gradient((r, q) in planar_body()) {
        let (m, g, c) = (r.mass(), r.gravity(), r.com());
        assert_gravity(&r, &q, |q| {
            let p = Vector2::new(q[0], q[1]) + cdpr_core::planar_body::rotation(q[2]) * c;
            -m * g.dot(&p)
        })?;
    }

    #[test]
    fn spatial_body_structure_matches_length_gradient((r, q) in spatial_body()) {
        assert_virtual_work(&r, &q)?;
    }

    #[test]
    fn spatial_body_gravity_is_the_potential_gradient((r, q) in spatial_body()) {
        let (m, g, c) = (r.mass(), r.gravity(), r.com());
        assert_gravity(&r, &q, |q| {
            let p = Vector3::new(q[0], q[1], q[2]) + r.rotation(q) * c;
            -m * g.dot(&p)
        })?;
    }

    #[test]
    fn rate_maps_match_rotation_derivatives(conv in convention(), a in prop::array::uniform3(-3.0..3.0f64)) {
        let a = Vector3::from(a);
        prop_assume!(a.y.cos().abs() > 0.05);
        let e = conv.rate_map(&a);
        let rot = conv.rotation(&a);
        let o = (rot.transpose() * rot - Matrix3::identity()).abs().max();
        prop_assert!(o < 1e-12 && (rot.determinant() - 1.0).abs() < 1e-12);
        for k in 0..3 {
            let (mut ap, mut am) = (a, a);
            ap[k] += STEP;
            am[k] -= STEP;
            let dr = (conv.rotation(&ap) - conv.rotation(&am)) / (2.0 * STEP);
            let w = vee(&(dr * rot.transpose()));
            prop_assert!((w - e.column(k)).norm() < 1e-7, "column {k}: fd {w} vs {}", e.column(k));
        }
        // angles() inverts rotation() (same matrix; the same angles away from the lock).
        let back = conv.angles(&rot);
        prop_assert!((conv.rotation(&back) - rot).abs().max() < 1e-12);
        if a.y.abs() < std::f64::consts::FRAC_PI_2 && a.x.abs() < std::f64::consts::PI && a.z.abs() < std::f64::consts::PI {
            prop_assert!((back - a).norm() < 1e-9, "{back} vs {a}");
        }
        // Converting between the conventions keeps the orientation.
        let other = match conv { Convention::FixedXyz => Convention::EulerXyz, Convention::EulerXyz => Convention::FixedXyz };
        let b = conv.convert(&a, other);
        prop_assert!((other.rotation(&b) - rot).abs().max() < 1e-12);
    }

    #[test]
    fn pulley_exit_is_the_shortest_wrapped_path(radius in 0.01..0.2f64, axis in prop::array::uniform3(-1.0..1.0f64),
                                                 b in prop::array::uniform3(-2.0..2.0f64)) {
        let axis = Vector3::from(axis);
        prop_assume!(axis.norm() > 0.2);
        let anchor = Vector3::new(0.1, -0.2, 0.3);
        let b = Vector3::from(b);
        let p = Pulley::new(0, radius, axis).unwrap();
        let v = b - anchor;
        let rho = (v - p.axis() * v.dot(&p.axis())).norm();
        // Away from the swivel axis and outside the pulley.
        prop_assume!(rho > 2.0 * radius && v.norm() > 3.0 * radius);
        let e = Anchor::with_pulley(anchor, p).exit(0, &b).unwrap();
        let (len, point) = wrapped_numerically(anchor, radius, axis, b);
        prop_assert!((e.length - len).abs() < 1e-9, "length {} vs numeric {len}", e.length);
        prop_assert!((e.point - point).norm() < 1e-5, "exit {} vs numeric {point}", e.point);
        // On the circle, in the pulley plane, and tangent: (C − M) ⟂ (B − C).
        let u = (v - p.axis() * v.dot(&p.axis())) / rho;
        let centre = anchor + u * radius;
        prop_assert!(((e.point - centre).norm() - radius).abs() < 1e-12);
        prop_assert!((e.point - anchor).dot(&p.axis().cross(&u)).abs() < 1e-12);
        prop_assert!((e.point - centre).dot(&(b - e.point)).abs() < 1e-10);
        prop_assert!((e.direction - (e.point - b).normalize()).norm() < 1e-12);
        prop_assert!(e.wrap >= 0.0 && e.wrap < 2.0 * std::f64::consts::PI);
    }

    #[test]
    fn a_vanishing_pulley_is_the_point_anchor(axis in prop::array::uniform3(-1.0..1.0f64), b in prop::array::uniform3(-2.0..2.0f64)) {
        let axis = Vector3::from(axis);
        prop_assume!(axis.norm() > 0.2);
        let anchor = Vector3::new(0.1, -0.2, 0.3);
        let b = Vector3::from(b);
        prop_assume!((b - anchor).norm() > 0.1);
        let point = Anchor::point(anchor).exit(0, &b).unwrap();
        let zero = Anchor::with_pulley(anchor, Pulley::new(0, 0.0, axis).unwrap()).exit(0, &b).unwrap();
        prop_assert_eq!(zero, point);
        let mut last = f64::INFINITY;
        for r in [1e-3, 1e-5, 1e-7, 1e-9] {
            let small = Anchor::with_pulley(anchor, Pulley::new(0, r, axis).unwrap()).exit(0, &b);
            // The attachment may sit on the swivel axis only if the cable is along it.
            let Ok(small) = small else { continue };
            let err = (small.length - point.length).abs() + (small.point - point.point).norm()
                + (small.direction - point.direction).norm();
            prop_assert!(err <= 20.0 * r.max(1e-12), "r = {r}: error {err:e}");
            prop_assert!(err <= last + 1e-15);
            last = err;
        }
    }

    #[test]
    fn non_finite_poses_are_errors((r, _q) in spatial_body(), bad in prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]), idx in 0usize..6) {
        let mut q = SVector::<f64, 6>::zeros();
        q[idx] = bad;
        prop_assert_eq!(r.kinematics(&q), Err(ModelError::NonFinitePose { index: idx }));
        prop_assert!(r.gravity_wrench(&q).is_err());
    }
}

#[test]
fn the_pulley_changes_the_length_by_centimetres() {
    // A 5 cm pulley at a top corner, the cable arriving vertically and leaving horizontally
    // to a platform at the anchor's height: the wrapped length exceeds the point anchor's
    // by about r (π/2 − 1) and the exit moves by about r √2 (why pulleys matter).
    let r = 0.05;
    let anchor: Vector3<f64> = Vector3::new(1.0, 1.0, 1.0);
    let axis = Vector3::new(0.0, 0.0, -1.0);
    let b = Vector3::new(-0.4, -0.4, 1.0);
    let point = Anchor::point(anchor).exit(0, &b).unwrap();
    let wrapped = Anchor::with_pulley(anchor, Pulley::new(0, r, axis).unwrap())
        .exit(0, &b)
        .unwrap();
    let diff = wrapped.length - point.length;
    let shift = (wrapped.point - point.point).norm();
    println!(
        "point anchor {:.4} m, with the 5 cm pulley {:.4} m: {:.1} mm longer, exit {:.1} mm away",
        point.length,
        wrapped.length,
        diff * 1e3,
        shift * 1e3
    );
    assert!(diff > 0.01 && shift > 0.05, "{diff} {shift}");
    // The closed form for this geometry: β = π/2 + asin(r/(D − r)), L = rβ + √((D − r)² − r²).
    let d = (b - anchor).norm() - r;
    let beta = std::f64::consts::FRAC_PI_2 + (r / d).asin();
    assert!((wrapped.length - (r * beta + (d * d - r * r).sqrt())).abs() < 1e-12);
}

#[test]
fn invalid_designs_are_errors_naming_the_parameter() {
    let corners: [Vector3<f64>; 8] = std::array::from_fn(|i| {
        Vector3::new(
            if i & 1 == 0 { -1.0 } else { 1.0 },
            if i & 2 == 0 { -1.0 } else { 1.0 },
            if i & 4 == 0 { -1.0 } else { 1.0 },
        )
    });
    let anchors = corners.map(Anchor::point);
    let attach = corners.map(|c| c * 0.1);
    let g = Vector3::new(0.0, 0.0, -9.81);
    let ok = SpatialBody::new(
        anchors,
        attach,
        2.0,
        Vector3::zeros(),
        g,
        Convention::FixedXyz,
    );
    assert!(ok.is_ok());
    let mut bad = anchors;
    bad[3].point.y = f64::NAN;
    assert!(matches!(
        SpatialBody::new(bad, attach, 2.0, Vector3::zeros(), g, Convention::FixedXyz),
        Err(DesignError::Parameter {
            cable: Some(3),
            name: "anchor",
            ..
        })
    ));
    let mut bad_b = attach;
    bad_b[5].x = 1e3;
    assert!(matches!(
        SpatialBody::new(
            anchors,
            bad_b,
            2.0,
            Vector3::zeros(),
            g,
            Convention::FixedXyz
        ),
        Err(DesignError::Parameter {
            cable: Some(5),
            name: "attachment",
            ..
        })
    ));
    assert!(matches!(
        SpatialBody::new(
            anchors,
            attach,
            -1.0,
            Vector3::zeros(),
            g,
            Convention::FixedXyz
        ),
        Err(DesignError::Parameter {
            cable: None,
            name: "mass",
            ..
        })
    ));
    // All attachments on one line: W has rank ≤ 5 everywhere.
    let line = std::array::from_fn(|i| Vector3::new(0.01 * i as f64, 0.0, 0.0));
    assert!(matches!(
        SpatialBody::new(
            anchors,
            line,
            2.0,
            Vector3::zeros(),
            g,
            Convention::FixedXyz
        ),
        Err(DesignError::Degenerate { .. })
    ));
    // Six cables are too few for a redundant spatial body.
    let six: [Anchor<f64>; 6] = std::array::from_fn(|i| anchors[i]);
    let six_b: [Vector3<f64>; 6] = std::array::from_fn(|i| attach[i]);
    assert!(matches!(
        SpatialBody::new(six, six_b, 2.0, Vector3::zeros(), g, Convention::FixedXyz),
        Err(DesignError::Degenerate { .. })
    ));
    // Collinear point-mass anchors.
    let collinear: [Anchor<f64>; 4] =
        std::array::from_fn(|i| Anchor::point(Vector3::new(i as f64, 2.0 * i as f64, 0.0)));
    assert!(matches!(
        PointMass::new(collinear, 1.0, g),
        Err(DesignError::Degenerate { .. })
    ));
    // A planar body's anchors must lie in the plane, its pulley axes too.
    let mut planar: [Anchor<f64>; 4] = std::array::from_fn(|i| {
        let c = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)][i];
        Anchor::point(Vector3::new(c.0, c.1, 0.0))
    });
    let pb: [Vector2<f64>; 4] = std::array::from_fn(|i| {
        let c = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)][i];
        Vector2::new(0.1 * c.0, 0.1 * c.1)
    });
    let g2 = Vector2::new(0.0, -9.81);
    assert!(PlanarBody::new(planar, pb, 1.0, Vector2::zeros(), g2).is_ok());
    planar[2].pulley = Some(Pulley::new(2, 0.03, Vector3::new(0.0, 0.5, 0.5)).unwrap());
    assert!(matches!(
        PlanarBody::new(planar, pb, 1.0, Vector2::zeros(), g2),
        Err(DesignError::Parameter {
            cable: Some(2),
            name: "pulley.axis.z",
            ..
        })
    ));
    // Pulley parameters.
    assert!(matches!(
        Pulley::new(1, -0.01, Vector3::z()),
        Err(DesignError::Parameter {
            cable: Some(1),
            name: "pulley.radius",
            ..
        })
    ));
    assert!(matches!(
        Pulley::new(1, 0.01, Vector3::zeros()),
        Err(DesignError::Degenerate { .. })
    ));
    // Every error prints its cable and parameter.
    let e = Pulley::new(1, 11.0, Vector3::z()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "cable 2: parameter `pulley.radius` = 11 is outside the allowed range [0, 10] (SI units)"
    );
}

#[test]
fn an_attachment_on_the_swivel_axis_is_an_error_not_a_panic() {
    let p = Pulley::new(0, 0.05, Vector3::new(0.0, 0.0, -1.0)).unwrap();
    let a = Anchor::with_pulley(Vector3::new(0.0, 0.0, 1.0), p);
    let on_axis = a.exit(0, &Vector3::new(0.0, 0.0, 0.0)).unwrap_err();
    assert!(matches!(on_axis, ModelError::Degenerate { .. }));
    assert_eq!(
        on_axis.to_string(),
        "degenerate geometry: at this pose the attachment of cable 1 is on its pulley's swivel axis or inside the pulley"
    );
    // Inside the pulley's circle.
    assert_eq!(a.exit(0, &Vector3::new(0.05, 0.0, 1.0)), Err(on_axis));
}

#[test]
fn the_error_types_stay_small() {
    // ModelError travels inside SolveError, in every solver's Result.
    assert_eq!(std::mem::size_of::<ModelError>(), 48);
    assert_eq!(std::mem::size_of::<cdpr_core::solve::SolveError>(), 48);
    assert!(std::mem::size_of::<DesignError>() <= 64);
}
