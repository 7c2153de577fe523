//! The timed cases of the general families, shared by `benches/solvers.rs` and
//! `examples/solver_counts.rs` (the instruction counts): a spatial point mass on 4
//! (tetrahedron) and 6 (octahedron) anchors, and a spatial rigid body on 7, 8 and 12 cables
//! in a 2 m cube frame with the upper cables twisted to the next platform corner (which
//! closes the wrench set over the central workspace). Each shape gives feasible cases (the
//! holding wrench plus a moderate extra) and force-scaling cases (an extra beyond f_max).

use cdpr_core::CableRobot;
use cdpr_core::point_mass::PointMass;
use cdpr_core::pose::Convention;
use cdpr_core::pulley::Anchor;
use cdpr_core::solve::{self, Bounds, Objective};
use cdpr_core::spatial_body::SpatialBody;
use nalgebra::{SMatrix, SVector, Vector3};

/// One timed problem: W and the wrench.
pub type Case<const N: usize, const M: usize> = (SMatrix<f64, N, M>, SVector<f64, N>);

/// Feasible cases, force-scaling cases (0 < s < 1) and the bounds of one shape.
pub struct Shape<const N: usize, const M: usize> {
    /// Full wrench feasible.
    pub cases: Vec<Case<N, M>>,
    /// Full wrench beyond reach, some s in (0, 1) feasible.
    pub scaled: Vec<Case<N, M>>,
    /// The bounds.
    pub bounds: Bounds<M>,
}

/// Keeps the cases whose full wrench is feasible (`full`) or needs scaling (`!full`).
fn keep<const N: usize, const M: usize>(
    all: Vec<Case<N, M>>,
    b: &Bounds<M>,
    full: bool,
) -> Vec<Case<N, M>> {
    let v: Vec<_> = all
        .into_iter()
        .filter(|(w, f)| {
            let ok = solve::solve(w, f, b, Objective::MinNorm).is_ok();
            let scaled = solve::solve_scaled(w, f, b, Objective::MinNorm)
                .is_ok_and(|s| s.scale < 1.0 && s.scale > 0.0);
            if full { ok } else { scaled }
        })
        .collect();
    assert!(v.len() >= 8, "too few benchmark poses ({})", v.len());
    v
}

/// A frame corner of the cube `[−h, h]³` (bit 0: x, bit 1: y, bit 2: z).
fn corner(i: usize, h: f64) -> Vector3<f64> {
    Vector3::new(
        if i & 1 == 0 { -h } else { h },
        if i & 2 == 0 { -h } else { h },
        if i & 4 == 0 { -h } else { h },
    )
}

/// 64 poses of a spatial point mass with the holding wrench plus `force` N toward the
/// centre per metre.
fn point_cases<const M: usize>(r: &PointMass<M>, force: f64) -> Vec<Case<3, M>> {
    let mut v = Vec::new();
    for i in 0..64 {
        let q = SVector::<f64, 3>::new(
            -0.3 + 0.2 * (i % 4) as f64,
            -0.3 + 0.2 * ((i / 4) % 4) as f64,
            -0.3 + 0.2 * (i / 16) as f64,
        );
        let Ok(k) = r.kinematics(&q) else { continue };
        v.push((k.structure, r.holding_wrench(&q).unwrap() - q * force));
    }
    v
}

/// 64 poses of a spatial rigid body (translations ±0.15 m, tilts ±0.1 rad) with the holding
/// wrench plus `force` N and `force / 10` N·m.
fn body_cases<const M: usize>(r: &SpatialBody<M>, force: f64) -> Vec<Case<6, M>> {
    let mut v = Vec::new();
    for i in 0..64 {
        let s = |k: usize| -1.0 + 2.0 * ((i >> k) & 1) as f64;
        let q = SVector::<f64, 6>::new(
            0.15 * s(0),
            0.15 * s(1),
            0.15 * s(2),
            0.1 * s(3),
            0.1 * s(4),
            0.1 * s(5),
        );
        let Ok(k) = r.kinematics(&q) else { continue };
        let extra = SVector::<f64, 6>::new(
            force * s(1),
            -force * s(0),
            force * s(2),
            0.1 * force * s(4),
            0.1 * force * s(3),
            0.1 * force * s(5),
        );
        v.push((k.structure, r.holding_wrench(&q).unwrap() + extra));
    }
    v
}

/// The twisted cube: 8 frame corners, the upper cables crossed to the next platform corner
/// (the first `skip` corners left out; up to four more anchors at the top edges' middles).
fn twisted_cube<const M: usize>(skip: usize) -> SpatialBody<M> {
    const TWIST: [usize; 8] = [0, 1, 2, 3, 5, 6, 7, 4];
    let tops = [
        Vector3::new(0.0, -1.0, 1.0),
        Vector3::new(0.0, 1.0, 1.0),
        Vector3::new(-1.0, 0.0, 1.0),
        Vector3::new(1.0, 0.0, 1.0),
    ];
    let anchors = std::array::from_fn(|i| {
        let j = i + skip;
        Anchor::point(if j < 8 { corner(j, 1.0) } else { tops[j - 8] })
    });
    let attach = std::array::from_fn(|i| {
        let j = i + skip;
        if j < 8 {
            corner(TWIST[j], 0.15)
        } else {
            Vector3::new(0.0, 0.0, 0.15)
        }
    });
    SpatialBody::new(
        anchors,
        attach,
        5.0,
        Vector3::new(0.0, 0.0, -0.02),
        Vector3::new(0.0, 0.0, -9.81),
        Convention::FixedXyz,
    )
    .unwrap()
}

const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// 3 × 4: a point mass between the corners of a regular tetrahedron, bounds 2–150 N.
pub fn point3x4() -> Shape<3, 4> {
    let tetra = [
        Vector3::new(1.0, 1.0, 1.0),
        Vector3::new(-1.0, -1.0, 1.0),
        Vector3::new(1.0, -1.0, -1.0),
        Vector3::new(-1.0, 1.0, -1.0),
    ];
    let r = PointMass::new(tetra.map(Anchor::point), 2.0, G).unwrap();
    let bounds = Bounds::uniform(2.0, 150.0).unwrap();
    Shape {
        cases: keep(point_cases(&r, 20.0), &bounds, true),
        scaled: keep(point_cases(&r, 600.0), &bounds, false),
        bounds,
    }
}

/// 3 × 6: a point mass between the vertices of an octahedron, bounds 2–150 N.
pub fn point3x6() -> Shape<3, 6> {
    let octa: [Anchor<f64>; 6] = std::array::from_fn(|i| {
        let mut p = Vector3::zeros();
        p[i % 3] = if i < 3 { -1.0 } else { 1.0 };
        Anchor::point(p)
    });
    let r = PointMass::new(octa, 2.0, G).unwrap();
    let bounds = Bounds::uniform(2.0, 150.0).unwrap();
    Shape {
        cases: keep(point_cases(&r, 20.0), &bounds, true),
        scaled: keep(point_cases(&r, 1000.0), &bounds, false),
        bounds,
    }
}

/// 6 × 7: the twisted cube without its first lower cable, bounds 5–400 N.
pub fn body6x7() -> Shape<6, 7> {
    let r = twisted_cube::<7>(1);
    let bounds = Bounds::uniform(5.0, 400.0).unwrap();
    Shape {
        cases: keep(body_cases(&r, 5.0), &bounds, true),
        scaled: keep(body_cases(&r, 300.0), &bounds, false),
        bounds,
    }
}

/// 6 × 8: the twisted cube, bounds 5–300 N.
pub fn body6x8() -> Shape<6, 8> {
    let r = twisted_cube::<8>(0);
    let bounds = Bounds::uniform(5.0, 300.0).unwrap();
    Shape {
        cases: keep(body_cases(&r, 20.0), &bounds, true),
        scaled: keep(body_cases(&r, 400.0), &bounds, false),
        bounds,
    }
}

/// 6 × 12: the twisted cube with four more cables from the top edges, bounds 5–300 N.
pub fn body6x12() -> Shape<6, 12> {
    let r = twisted_cube::<12>(0);
    let bounds = Bounds::uniform(5.0, 300.0).unwrap();
    Shape {
        cases: keep(body_cases(&r, 20.0), &bounds, true),
        scaled: keep(body_cases(&r, 600.0), &bounds, false),
        bounds,
    }
}
