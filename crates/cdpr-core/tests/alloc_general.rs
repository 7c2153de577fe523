//! Zero heap allocations in the general families' kinematics, the forward kinematics and the
//! general tension solver (every objective, with and without force scaling and a base load,
//! feasible and infeasible cases), over 30 000 calls.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_core::CableRobot;
use cdpr_core::fk::{FkSettings, forward_kinematics};
use cdpr_core::nalgebra::{SVector, Vector2, Vector3};
use cdpr_core::planar_body::PlanarBody;
use cdpr_core::point_mass::PointMass;
use cdpr_core::pose::Convention;
use cdpr_core::pulley::{Anchor, Pulley};
use cdpr_core::solve::{self, Bounds, Objective, general};
use cdpr_core::spatial_body::SpatialBody;

mod common;

use common::alloc::{Counting, counted};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_counter_sees_allocations() {
    let (v, n) = counted(|| vec![1u8; 100]);
    assert_eq!(v.len(), 100);
    assert!(n >= 1);
}

fn corner(i: usize, h: f64) -> Vector3<f64> {
    Vector3::new(
        if i & 1 == 0 { -h } else { h },
        if i & 2 == 0 { -h } else { h },
        if i & 4 == 0 { -h } else { h },
    )
}

#[test]
fn zero_allocations_in_models_fk_and_general_solver() {
    const TWIST: [usize; 8] = [0, 1, 2, 3, 5, 6, 7, 4];
    let g = Vector3::new(0.0, 0.0, -9.81);
    let anchors12: [Anchor<f64>; 12] = std::array::from_fn(|i| {
        let p = if i < 8 {
            corner(i, 1.0)
        } else {
            [
                Vector3::new(0.0, -1.0, 1.0),
                Vector3::new(0.0, 1.0, 1.0),
                Vector3::new(-1.0, 0.0, 1.0),
                Vector3::new(1.0, 0.0, 1.0),
            ][i - 8]
        };
        if i % 3 == 0 {
            Anchor::with_pulley(p, Pulley::new(i, 0.03, -p).unwrap())
        } else {
            Anchor::point(p)
        }
    });
    let attach12: [Vector3<f64>; 12] = std::array::from_fn(|i| {
        if i < 8 {
            corner(TWIST[i], 0.15)
        } else {
            Vector3::new(0.0, 0.0, 0.15)
        }
    });
    let body12 = SpatialBody::new(
        anchors12,
        attach12,
        5.0,
        Vector3::zeros(),
        g,
        Convention::EulerXyz,
    )
    .unwrap();
    let anchors8: [Anchor<f64>; 8] = std::array::from_fn(|i| anchors12[i]);
    let attach8: [Vector3<f64>; 8] = std::array::from_fn(|i| attach12[i]);
    let body8 = SpatialBody::new(
        anchors8,
        attach8,
        5.0,
        Vector3::zeros(),
        g,
        Convention::FixedXyz,
    )
    .unwrap();
    let anchors6: [Anchor<f64>; 6] = std::array::from_fn(|i| {
        let mut p = Vector3::zeros();
        p[i % 3] = if i < 3 { -1.0 } else { 1.0 };
        Anchor::point(p)
    });
    let mass6 = PointMass::new(anchors6, 2.0, g).unwrap();
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let planar: PlanarBody<4> = PlanarBody::new(
        std::array::from_fn(|i| Anchor::point(Vector3::new(corners[i].0, corners[i].1, 0.0))),
        std::array::from_fn(|i| {
            let (x, y) = corners[(i + 1) % 4];
            Vector2::new(0.1 * x, 0.1 * y)
        }),
        1.0,
        Vector2::zeros(),
        Vector2::new(0.0, -9.81),
    )
    .unwrap();
    let b12 = Bounds::<12>::uniform(5.0, 300.0).unwrap();
    let b8 = Bounds::<8>::uniform(5.0, 120.0).unwrap();
    let b6 = Bounds::<6>::lower(2.0).unwrap();
    let settings = FkSettings::default();
    let (ok, n) = counted(|| {
        let mut ok = 0u64;
        for k in 0..1000 {
            let t = k as f64 / 1000.0;
            // Some poses inside, some outside the wrench-feasible workspace.
            let q6 = SVector::<f64, 6>::new(
                0.6 * t - 0.3,
                0.2 * (7.0 * t).sin(),
                0.3 * (3.0 * t).cos(),
                0.4 * (5.0 * t).sin(),
                0.2 * t,
                -0.3 * t,
            );
            let k12 = body12.kinematics(&q6).unwrap();
            let w12 = body12.holding_wrench(&q6).unwrap();
            let extra = SVector::<f64, 6>::new(200.0 * t, -50.0, 30.0, 5.0 * t, 0.0, -2.0);
            for o in [Objective::MinNorm, Objective::MinSum] {
                ok += u64::from(solve::solve(&k12.structure, &(w12 + extra), &b12, o).is_ok());
                ok +=
                    u64::from(solve::solve_scaled(&k12.structure, &(w12 + extra), &b12, o).is_ok());
                ok += u64::from(
                    solve::solve_scaled_on(&k12.structure, &w12, &extra, &b12, o).is_ok(),
                );
            }
            let k8 = body8.kinematics(&q6).unwrap();
            let w8 = body8.holding_wrench(&q6).unwrap();
            for o in [Objective::MinNorm, Objective::MinSum] {
                ok += u64::from(general::solve(&k8.structure, &(w8 + extra), &b8, o).is_ok());
                ok +=
                    u64::from(general::solve_scaled_on(&k8.structure, &w8, &extra, &b8, o).is_ok());
            }
            let start = q6 + SVector::<f64, 6>::repeat(0.01);
            ok += u64::from(
                forward_kinematics(&body8, &k8.lengths, &start, &settings)
                    .is_ok_and(|f| f.converged),
            );
            let q3 = SVector::<f64, 3>::new(0.5 * t - 0.25, 0.1, 0.3 * t - 0.1);
            let k6 = mass6.kinematics(&q3).unwrap();
            let w6 = mass6.holding_wrench(&q3).unwrap();
            ok += u64::from(solve::solve(&k6.structure, &w6, &b6, Objective::MinSum).is_ok());
            ok += u64::from(
                solve::solve_scaled(&k6.structure, &(w6 * 3.0), &b6, Objective::MinNorm).is_ok(),
            );
            let kp = planar.kinematics(&q3).unwrap();
            ok += u64::from(
                forward_kinematics(&planar, &kp.lengths, &(q3 * 1.05), &settings)
                    .is_ok_and(|f| f.converged),
            );
        }
        ok
    });
    println!("{ok} successful calls, {n} allocations");
    assert_eq!(n, 0, "allocations in the general code");
    assert!(ok > 5000, "{ok}");
}
