//! Tension solvers: the allocation-free core (`cdpr_core::solve`) against the Clarabel
//! reference (`cdpr_tension::reference`), on the same inputs.
//!
//! For each device (Sophia-4 2×4, Sophia-3 2×3, Shao config I 3×4, wrist 2×3) a fixed set
//! of poses spread over the workspace is prepared (W and w computed up front, so only the
//! solve is timed); every iteration solves the next pose of the set. Groups:
//! `<device>/core_min_norm`, `core_min_sum`, `clarabel_qp`, `clarabel_lp` (full wrench,
//! feasible poses); `<device>/core_scaled`, `clarabel_scaled` (the `max s` LP, then the
//! QP at s) and `clarabel_max_scale` (the LP alone), on poses whose wrench exceeds f_max
//! (force scaling); `sophia3/core_eq3` (the explicit formula).
//!
//! The general families (`benches/common/general_cases.rs`): a spatial point mass on 4 and 6
//! cables (3 × 4, 3 × 6) and a spatial rigid body on 7, 8 and 12 cables (6 × 7, 6 × 8,
//! 6 × 12), the same groups, plus `general_min_norm` / `general_min_sum` (the general active-set solver
//! itself, where the dispatch takes a specialisation: 3 × 4, 6 × 7, 6 × 8).
//!
//! `cargo bench --bench solvers` measures; `cargo test --benches` runs each once.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

#[path = "common/general_cases.rs"]
mod general_cases;

use std::hint::black_box;

use cdpr_core::CableRobot;
use cdpr_core::planar::{Exit, PlanarRobot, SOPHIA4_EXITS};
use cdpr_core::shao::{ShaoExo, ShaoParams};
use cdpr_core::solve::{self, Bounds, Objective};
use cdpr_core::wrist::{Wrist, WristParams};
use cdpr_tension::reference::{Outcome, Problem, ReferenceSolver};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{SMatrix, SVector};

type Case<const N: usize, const M: usize> = (SMatrix<f64, N, M>, SVector<f64, N>);

/// Keeps the poses whose full wrench is feasible (`full`) or needs scaling (`!full`).
fn select<const N: usize, const M: usize>(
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

fn bench_family<const N: usize, const M: usize>(
    c: &mut Criterion,
    name: &str,
    cases: &[Case<N, M>],
    scaled: &[Case<N, M>],
    b: &Bounds<M>,
) {
    let mut g = c.benchmark_group(name);
    let upper = b.has_upper();
    for (label, obj) in [
        ("core_min_norm", Objective::MinNorm),
        ("core_min_sum", Objective::MinSum),
    ] {
        let mut i = 0;
        g.bench_function(label, |bn| {
            bn.iter(|| {
                i = (i + 1) % cases.len();
                let (w, f) = &cases[i];
                solve::solve(black_box(w), black_box(f), black_box(b), obj)
            })
        });
    }
    for (label, problem) in [
        ("clarabel_qp", Problem::MinNorm),
        ("clarabel_lp", Problem::MinSum),
    ] {
        let mut r = ReferenceSolver::new(N, M, problem, upper).unwrap();
        let mut i = 0;
        g.bench_function(label, |bn| {
            bn.iter(|| {
                i = (i + 1) % cases.len();
                let (w, f) = &cases[i];
                r.solve_static(black_box(w), black_box(f), black_box(b))
                    .unwrap()
            })
        });
    }
    let mut i = 0;
    g.bench_function("core_scaled", |bn| {
        bn.iter(|| {
            i = (i + 1) % scaled.len();
            let (w, f) = &scaled[i];
            solve::solve_scaled(black_box(w), black_box(f), black_box(b), Objective::MinNorm)
        })
    });
    // The reference path of `cdpr solve --method qp --scale` (cdpr_tension::dispatch): the
    // `max s` LP, then the QP of eq 2 at s·w. That is what the core's `solve_scaled`
    // returns too (s and the minimum-norm tensions there).
    let mut lp = ReferenceSolver::new(N, M, Problem::MaxScale, upper).unwrap();
    let mut qp = ReferenceSolver::new(N, M, Problem::MinNorm, upper).unwrap();
    let mut i = 0;
    g.bench_function("clarabel_scaled", |bn| {
        bn.iter(|| {
            i = (i + 1) % scaled.len();
            let (w, f) = &scaled[i];
            let s = match lp
                .solve_static(black_box(w), black_box(f), black_box(b))
                .unwrap()
            {
                Outcome::Solved(r) => r.scale.clamp(0.0, 1.0),
                Outcome::Infeasible => 0.0,
            };
            qp.solve_static(black_box(w), &(f * s), black_box(b))
                .unwrap()
        })
    });
    // The LP alone, for comparison.
    let mut r = ReferenceSolver::new(N, M, Problem::MaxScale, upper).unwrap();
    let mut i = 0;
    g.bench_function("clarabel_max_scale", |bn| {
        bn.iter(|| {
            i = (i + 1) % scaled.len();
            let (w, f) = &scaled[i];
            r.solve_static(black_box(w), black_box(f), black_box(b))
                .unwrap()
        })
    });
    g.finish();
}

/// A grid of planar poses, with the holding wrench plus a position-dependent force.
fn planar_cases<const M: usize>(r: &PlanarRobot<M>, force: f64) -> Vec<Case<2, M>> {
    let mut v = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            let q = SVector::<f64, 2>::new(-0.35 + 0.1 * i as f64, -0.25 + 0.07 * j as f64);
            let Ok(k) = r.kinematics(&q) else { continue };
            let extra = SVector::<f64, 2>::new(-force * q.x * 4.0, -force * q.y * 4.0);
            v.push((k.structure, r.holding_wrench(&q).unwrap() + extra));
        }
    }
    v
}

fn sophia4(c: &mut Criterion) {
    let r = PlanarRobot::new(SOPHIA4_EXITS, 1.0, 30f64.to_radians()).unwrap();
    let b = Bounds::<4>::uniform(1.0, 40.0).unwrap();
    let cases = select(planar_cases(&r, 10.0), &b, true);
    let scaled = select(planar_cases(&r, 80.0), &b, false);
    bench_family(c, "sophia4", &cases, &scaled, &b);
}

fn sophia3(c: &mut Criterion) {
    let r = PlanarRobot::new(
        [
            Exit::Fixed { x: -0.45, y: 0.25 },
            Exit::Fixed { x: 0.45, y: 0.25 },
            Exit::Slider {
                y: -0.25,
                x_min: -0.2,
                x_max: 0.2,
            },
        ],
        1.0,
        30f64.to_radians(),
    )
    .unwrap();
    let b = Bounds::<3>::uniform(1.0, 40.0).unwrap();
    let cases = select(planar_cases(&r, 10.0), &b, true);
    let scaled = select(planar_cases(&r, 80.0), &b, false);
    bench_family(c, "sophia3", &cases, &scaled, &b);
    let f_min = b.min;
    let mut i = 0;
    c.bench_function("sophia3/core_eq3", |bn| {
        bn.iter(|| {
            i = (i + 1) % cases.len();
            let (w, f) = &cases[i];
            solve::sophia3_explicit(black_box(w), black_box(f), black_box(&f_min))
        })
    });
}

fn shao(c: &mut Criterion) {
    let deg = std::f64::consts::PI / 180.0;
    let exo = ShaoExo::new(ShaoParams::config_i()).unwrap();
    let mk = |torque: f64| {
        let mut v = Vec::new();
        for i in 0..8 {
            for j in 0..8 {
                let q = SVector::<f64, 3>::new(
                    (-50.0 + 100.0 * i as f64 / 7.0) * deg,
                    (-50.0 + 100.0 * j as f64 / 7.0) * deg,
                    0.0,
                );
                let Ok(k) = exo.kinematics(&q) else { continue };
                let g = exo.holding_wrench(&q).unwrap();
                v.push((k.structure, g * torque));
            }
        }
        v
    };
    let b = Bounds::<4>::uniform(0.1, 8.0).unwrap();
    let cases = select(mk(1.0), &b, true);
    let scaled = select(mk(12.0), &b, false);
    bench_family(c, "shao", &cases, &scaled, &b);
}

fn wrist(c: &mut Criterion) {
    let deg = std::f64::consts::PI / 180.0;
    let wr = Wrist::new(WristParams {
        ra: 0.030_705_59,
        rb: 0.040,
        h: 0.120,
        hb: 0.019,
        load_mass: 0.5,
        load_com: 0.08,
        gravity_dir: [0.0, 0.3, -1.0],
    })
    .unwrap();
    let mk = |gain: f64| {
        let mut v = Vec::new();
        for i in 0..8 {
            for j in 0..8 {
                let q = SVector::<f64, 2>::new(
                    (-70.0 + 140.0 * i as f64 / 7.0) * deg,
                    (-70.0 + 140.0 * j as f64 / 7.0) * deg,
                );
                let Ok(k) = wr.kinematics(&q) else { continue };
                let g = wr.holding_wrench(&q).unwrap();
                // Holding plus a centring spring (N·m/rad).
                v.push((k.structure, g - q * gain));
            }
        }
        v
    };
    let b = Bounds::<3>::uniform(2.0, 150.0).unwrap();
    let cases = select(mk(0.5), &b, true);
    let scaled = select(mk(8.0), &b, false);
    bench_family(c, "wrist", &cases, &scaled, &b);
}

/// The general active-set solver itself on the feasible cases (for the shapes whose dispatch
/// takes a specialisation).
fn bench_general<const N: usize, const M: usize>(
    c: &mut Criterion,
    name: &str,
    cases: &[Case<N, M>],
    b: &Bounds<M>,
) {
    let mut g = c.benchmark_group(name);
    for (label, obj) in [
        ("general_min_norm", Objective::MinNorm),
        ("general_min_sum", Objective::MinSum),
    ] {
        let mut i = 0;
        g.bench_function(label, |bn| {
            bn.iter(|| {
                i = (i + 1) % cases.len();
                let (w, f) = &cases[i];
                solve::general::solve(black_box(w), black_box(f), black_box(b), obj)
            })
        });
    }
    g.finish();
}

fn general_shapes(c: &mut Criterion) {
    let s = general_cases::point3x4();
    bench_family(c, "point3x4", &s.cases, &s.scaled, &s.bounds);
    bench_general(c, "point3x4", &s.cases, &s.bounds);
    let s = general_cases::point3x6();
    bench_family(c, "point3x6", &s.cases, &s.scaled, &s.bounds);
    let s = general_cases::body6x7();
    bench_family(c, "body6x7", &s.cases, &s.scaled, &s.bounds);
    bench_general(c, "body6x7", &s.cases, &s.bounds);
    let s = general_cases::body6x8();
    bench_family(c, "body6x8", &s.cases, &s.scaled, &s.bounds);
    bench_general(c, "body6x8", &s.cases, &s.bounds);
    let s = general_cases::body6x12();
    bench_family(c, "body6x12", &s.cases, &s.scaled, &s.bounds);
}

criterion_group!(benches, sophia4, sophia3, shao, wrist, general_shapes);
criterion_main!(benches);
