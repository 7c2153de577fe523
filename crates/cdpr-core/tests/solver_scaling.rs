//! Force scaling, after figs 6–8 of the Sophia paper: the end effector moves up a straight
//! line into a stiff virtual wall (3 N/mm). Without scaling, clamping the saturated cable at
//! f_max bends the exerted force (an unwanted x component appears); with scaling the whole
//! tension vector is scaled, so the exerted force keeps the requested direction, f_min
//! holds, and no single cable is clamped.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_core::CableRobot;
use cdpr_core::planar::{SOPHIA4_EXITS, Sophia4};
use cdpr_core::solve::{self, Bounds, Objective};
use nalgebra::{SVector, Vector2};

const F_MIN: f64 = 1.0;
const F_MAX: f64 = 30.0;

fn robot() -> Sophia4 {
    Sophia4::new(SOPHIA4_EXITS, 1.0, 0.0).unwrap()
}

/// Elastic wall at y = 0.15 m, k = 3 N/mm, pushing back along −y; slightly off-axis path.
fn wall(p: &Vector2<f64>) -> SVector<f64, 2> {
    let k = 3000.0;
    let pen = (p.y - 0.15).max(0.0);
    Vector2::new(0.0, -k * pen)
}

fn angle(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    (a.x * b.y - a.y * b.x).atan2(a.dot(b)).abs()
}

#[test]
fn scaling_keeps_the_force_direction_into_a_virtual_wall() {
    let r = robot();
    let with_max = Bounds::<4>::uniform(F_MIN, F_MAX).unwrap();
    let lower = Bounds::<4>::lower(F_MIN).unwrap();
    let mut saturated = 0;
    let mut worst_clamped = 0.0_f64;
    let mut last_s = 1.0;
    for i in 0..=200 {
        let p = Vector2::new(0.03, 0.10 + 0.15 * i as f64 / 200.0);
        let k = r.kinematics(&p).unwrap();
        let f = wall(&p);
        let s = solve::solve_scaled(&k.structure, &f, &with_max, Objective::MinNorm).unwrap();
        let exerted = k.structure * s.tensions;
        // Bounds hold, f_min included.
        assert!(s.tensions.iter().all(|t| (F_MIN..=F_MAX).contains(t)));
        // The exerted force is exactly s·F.
        assert!((exerted - f * s.scale).norm() <= 1e-9 * (1.0 + f.norm()));
        if f.norm() > 0.0 && s.scale > 0.0 {
            assert!(angle(&exerted, &f) < 1e-9, "direction changed");
        }
        // Going deeper into the wall only asks for more force: s never grows back.
        assert!(s.scale <= last_s + 1e-12);
        last_s = s.scale;
        if s.scale < 1.0 {
            saturated += 1;
            // Some cable sits at f_max, which is what limits s.
            assert!(!s.at_upper().is_empty());
            // And the full wrench is indeed out of reach.
            assert!(solve::solve(&k.structure, &f, &with_max, Objective::MinNorm).is_err());
        }
        // The paper's "no scaling" behaviour: min-norm without upper bound, then clamp the
        // saturated cables at f_max.
        let free = solve::solve(&k.structure, &f, &lower, Objective::MinNorm).unwrap();
        let clamped = free.tensions.map(|t| t.min(F_MAX));
        let bent = k.structure * clamped;
        if f.norm() > 0.0 {
            worst_clamped = worst_clamped.max(angle(&bent, &f));
        }
    }
    println!(
        "{saturated} of 201 poses scaled; clamping instead bends the force by up to {:.1}°",
        worst_clamped.to_degrees()
    );
    assert!(saturated > 20, "the path must reach saturation");
    assert!(last_s < 0.5);
    assert!(
        worst_clamped.to_degrees() > 1.0,
        "clamping should bend the force"
    );
}

#[test]
fn scale_is_the_largest_feasible_multiple() {
    let r = robot();
    let b = Bounds::<4>::uniform(F_MIN, F_MAX).unwrap();
    for (x, y, fx, fy) in [
        (0.0, 0.0, 0.0, -200.0),
        (0.1, 0.1, 150.0, 80.0),
        (-0.2, 0.2, -90.0, 300.0),
        (0.05, -0.2, 40.0, -400.0),
    ] {
        let p = Vector2::new(x, y);
        let k = r.kinematics(&p).unwrap();
        let f = Vector2::new(fx, fy);
        for o in [Objective::MinNorm, Objective::MinSum] {
            let s = solve::solve_scaled(&k.structure, &f, &b, o).unwrap();
            assert!(s.scale < 1.0);
            assert!(solve::solve(&k.structure, &(f * (s.scale * 0.999_999)), &b, o).is_ok());
            assert!(solve::solve(&k.structure, &(f * (s.scale * 1.000_001)), &b, o).is_err());
        }
    }
}
