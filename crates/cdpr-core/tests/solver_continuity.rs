//! The Sophia-4 minimum-norm tensions are continuous along any path: walking the end
//! effector along lines across the workspace, the tension change between consecutive poses
//! is bounded by a constant times the step, and refining the step ten times shrinks the
//! largest jump ten times (a discontinuity, as in the nearest-pair decomposition the Sophia
//! paper rejects, would not shrink).
//!
//! With force scaling the *exerted force* `s·w` stays Lipschitz as well. The tensions stay
//! Lipschitz wherever the full wrench is reachable (s = 1); where it is not, the largest
//! feasible s is attained at a single point of the kernel polygon, and at isolated poses
//! where the binding pair of bounds switches that point can jump (the LP `max s` has a
//! whole edge of optima there). This is inherent to the *largest* s (the exerted force
//! does not jump); the test shows it happens only with s < 1 and reports how often.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_core::CableRobot;
use cdpr_core::planar::{SOPHIA4_EXITS, Sophia4};
use cdpr_core::solve::{self, Active, Bounds, Objective};
use nalgebra::{SVector, Vector2};

/// Tensions (and the exerted force) change by at most this much per metre of end-effector
/// travel (N/m) along the test paths; the largest slope observed is printed.
const LIPSCHITZ: f64 = 250.0;
/// An upper bound that the wrench exceeds near the upper corners (scaled there).
const FMAX_CORNERS: f64 = 16.0;
/// An upper bound low enough that the wrench is scaled on large parts of the paths. Here
/// only the exerted force is required to be Lipschitz: just before scaling sets in the
/// kernel polygon shrinks to a point and the tensions, though continuous, get steep (the
/// printed slopes show it), and under scaling they may jump (see above).
const FMAX_LOW: f64 = 10.0;

fn robot() -> Sophia4 {
    Sophia4::new(SOPHIA4_EXITS, 1.0, 30f64.to_radians()).unwrap()
}

/// A smooth assistive field: a spring toward the centre plus a swirl, on top of gravity.
fn wrench(r: &Sophia4, p: &Vector2<f64>) -> SVector<f64, 2> {
    let g = r.holding_wrench(p).unwrap();
    let k = 40.0;
    g + Vector2::new(-k * p.x - 15.0 * p.y, -k * p.y + 15.0 * p.x)
}

/// Tensions, exerted force, scale and active set at one pose.
type Step = (SVector<f64, 4>, SVector<f64, 2>, f64, [Active; 4]);

#[derive(Default)]
struct Walk {
    /// Largest tension jump / step over steps with s = 1 at both ends (N/m).
    slope_full: f64,
    /// Largest tension jump over steps with s = 1 at both ends (N).
    jump_full: f64,
    /// Largest exerted-force jump / step (N/m), every step.
    slope_force: f64,
    /// Largest exerted-force jump (N).
    jump_force: f64,
    /// Steps with s < 1 at an end whose tension jump exceeds LIPSCHITZ × step.
    scaled_jumps: usize,
    /// Steps with s < 1 at an end.
    scaled_steps: usize,
    active_changes: usize,
    min_scale: f64,
    max_tension: f64,
}

fn walk(r: &Sophia4, b: &Bounds<4>, a: Vector2<f64>, z: Vector2<f64>, steps: usize) -> Walk {
    let step = (z - a).norm() / steps as f64;
    let mut out = Walk {
        min_scale: 1.0,
        ..Walk::default()
    };
    let mut prev: Option<Step> = None;
    for i in 0..=steps {
        let p = a + (z - a) * (i as f64 / steps as f64);
        let k = r.kinematics(&p).unwrap();
        let s = solve::solve_scaled(&k.structure, &wrench(r, &p), b, Objective::MinNorm)
            .unwrap_or_else(|e| panic!("no tensions at {p:?}: {e}"));
        let exerted = k.structure * s.tensions;
        out.min_scale = out.min_scale.min(s.scale);
        out.max_tension = out.max_tension.max(s.tensions.max());
        if let Some((f, e, sc, act)) = prev {
            let jump = (s.tensions - f).amax();
            let fjump = (exerted - e).amax();
            out.jump_force = out.jump_force.max(fjump);
            out.slope_force = out.slope_force.max(fjump / step);
            if sc == 1.0 && s.scale == 1.0 {
                out.jump_full = out.jump_full.max(jump);
                out.slope_full = out.slope_full.max(jump / step);
            } else {
                out.scaled_steps += 1;
                if jump > LIPSCHITZ * step {
                    out.scaled_jumps += 1;
                }
            }
            if act != s.active {
                out.active_changes += 1;
            }
        }
        prev = Some((s.tensions, exerted, s.scale, s.active));
    }
    out
}

#[test]
fn min_norm_tensions_are_lipschitz_along_lines() {
    let r = robot();
    let lines = [
        // Horizontal, vertical and diagonal lines across the trapezoid, kept 2 cm inside.
        ((-0.15, -0.25), (0.15, -0.25)),
        ((-0.25, 0.0), (0.25, 0.0)),
        ((-0.38, 0.25), (0.38, 0.25)),
        ((0.0, -0.27), (0.0, 0.27)),
        ((-0.15, -0.25), (0.38, 0.25)),
        ((0.15, -0.25), (-0.38, 0.25)),
        ((-0.3, 0.1), (0.12, -0.2)),
    ];
    let mut total_changes = 0;
    let mut total_scaled_jumps = 0;
    let mut total_scaled_steps = 0;
    for fmax in [f64::INFINITY, FMAX_CORNERS, FMAX_LOW] {
        let bounds = Bounds::<4>::uniform(1.0, fmax).unwrap();
        for ((ax, ay), (zx, zy)) in lines {
            let (a, z) = (Vector2::new(ax, ay), Vector2::new(zx, zy));
            let coarse = walk(&r, &bounds, a, z, 400);
            let fine = walk(&r, &bounds, a, z, 4000);
            println!(
                "f_max {fmax:>4}, ({ax:+.2},{ay:+.2}) → ({zx:+.2},{zy:+.2}): max f {:5.2} N, min s {:.3}; \
                 s = 1: slope {:5.1} / {:5.1} N/m, max jump {:.2e} → {:.2e} N; \
                 force slope {:5.1} N/m, jump {:.2e} → {:.2e} N; \
                 {} active-set changes; s < 1 jumps {}/{}",
                fine.max_tension,
                fine.min_scale,
                coarse.slope_full,
                fine.slope_full,
                coarse.jump_full,
                fine.jump_full,
                fine.slope_force,
                coarse.jump_force,
                fine.jump_force,
                fine.active_changes,
                fine.scaled_jumps,
                fine.scaled_steps,
            );
            for w in [&coarse, &fine] {
                assert!(w.slope_force <= LIPSCHITZ, "exerted force slope");
                if fmax != FMAX_LOW {
                    assert!(w.slope_full <= LIPSCHITZ, "tension slope at s = 1");
                }
            }
            // Ten times smaller steps ⇒ (about) ten times smaller largest jump.
            if fmax != FMAX_LOW {
                assert!(
                    fine.jump_full <= 0.2 * coarse.jump_full + 1e-12,
                    "largest tension jump does not shrink with the step: {} vs {}",
                    fine.jump_full,
                    coarse.jump_full
                );
            }
            assert!(
                fine.jump_force <= 0.2 * coarse.jump_force + 1e-12,
                "largest force jump does not shrink with the step"
            );
            if fmax.is_infinite() {
                assert_eq!(fine.scaled_steps, 0);
            }
            total_changes += fine.active_changes;
            total_scaled_jumps += fine.scaled_jumps;
            total_scaled_steps += fine.scaled_steps;
        }
    }
    println!(
        "tension jumps at s < 1 (binding bounds switching): {total_scaled_jumps} of {total_scaled_steps} scaled steps"
    );
    // The paths do cross changes of the active cable set (where the nearest-pair method
    // would jump) and do reach force scaling.
    assert!(
        total_changes >= 10,
        "only {total_changes} active-set changes"
    );
    assert!(total_scaled_steps > 1000);
    // Tension jumps under scaling are isolated events, not the rule.
    assert!(total_scaled_jumps * 100 <= total_scaled_steps);
}
