//! Zero heap allocations over 100 000 core tension solves (every family, every method,
//! with and without force scaling, feasible and infeasible cases).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_core::CableRobot;
use cdpr_core::planar::{Exit, PlanarRobot, SOPHIA4_EXITS};
use cdpr_core::shao::{ShaoExo, ShaoParams};
use cdpr_core::solve::{self, Bounds, Objective, Scaling};
use cdpr_core::wrist::{Wrist, WristParams};
use nalgebra::{SMatrix, SVector};

mod common;

use common::alloc::{Counting, counted};
use std::cell::Cell;

#[global_allocator]
static GLOBAL: Counting = Counting;

fn go<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
    b: &Bounds<M>,
    o: Objective,
    sc: Scaling,
) -> bool {
    match sc {
        Scaling::Off => solve::solve(w, f, b, o).is_ok(),
        Scaling::Largest => solve::solve_scaled(w, f, b, o).is_ok(),
    }
}

#[test]
fn the_counter_sees_allocations() {
    let (v, n) = counted(|| vec![1u8; 100]);
    assert_eq!(v.len(), 100);
    assert!(n >= 1);
}

#[test]
fn zero_allocations_over_100k_core_solves() {
    let s4 = PlanarRobot::new(SOPHIA4_EXITS, 1.0, 0.5).unwrap();
    let s3 = PlanarRobot::new(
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
        0.5,
    )
    .unwrap();
    let deg = std::f64::consts::PI / 180.0;
    let shao = ShaoExo::new(ShaoParams::config_i()).unwrap();
    let wrist = Wrist::new(WristParams {
        ra: 0.030_705_59,
        rb: 0.040,
        h: 0.120,
        hb: 0.019,
        load_mass: 0.5,
        load_com: 0.05,
        gravity_dir: [0.0, 0.0, -1.0],
    })
    .unwrap();

    // Inputs are prepared before counting (the test's own Vecs allocate).
    let mut p4: Vec<(SMatrix<f64, 2, 4>, SVector<f64, 2>)> = Vec::new();
    let mut p3: Vec<(SMatrix<f64, 2, 3>, SVector<f64, 2>)> = Vec::new();
    let mut psh: Vec<(SMatrix<f64, 3, 4>, SVector<f64, 3>)> = Vec::new();
    let mut pw: Vec<(SMatrix<f64, 2, 3>, SVector<f64, 2>)> = Vec::new();
    for i in 0..50 {
        let t = i as f64 / 50.0;
        let q = SVector::<f64, 2>::new(-0.5 + t, -0.35 + 0.7 * ((7.0 * t) % 1.0));
        let extra = SVector::<f64, 2>::new(40.0 * (t - 0.5), 30.0 * ((3.0 * t) % 1.0 - 0.5));
        if let Ok(k) = s4.kinematics(&q) {
            p4.push((k.structure, s4.holding_wrench(&q).unwrap() + extra));
        }
        if let Ok(k) = s3.kinematics(&q) {
            p3.push((k.structure, s3.holding_wrench(&q).unwrap() + extra));
        }
        let qs = SVector::<f64, 3>::new(
            (-60.0 + 120.0 * t) * deg,
            (-60.0 + 120.0 * ((5.0 * t) % 1.0)) * deg,
            0.0,
        );
        if let Ok(k) = shao.kinematics(&qs) {
            psh.push((
                k.structure,
                shao.holding_wrench(&qs).unwrap() + extra.push(0.0) * 0.02,
            ));
        }
        let qw = SVector::<f64, 2>::new(
            (-80.0 + 160.0 * t) * deg,
            (-80.0 + 160.0 * ((3.0 * t) % 1.0)) * deg,
        );
        if let Ok(k) = wrist.kinematics(&qw) {
            pw.push((
                k.structure,
                wrist.holding_wrench(&qw).unwrap() + extra * 0.02,
            ));
        }
    }
    let b4 = [
        Bounds::<4>::uniform(1.0, 30.0).unwrap(),
        Bounds::lower(1.0).unwrap(),
    ];
    let b3 = [
        Bounds::<3>::uniform(1.0, 30.0).unwrap(),
        Bounds::lower(1.0).unwrap(),
    ];
    let bsh = [
        Bounds::<4>::uniform(0.1, 3.0).unwrap(),
        Bounds::lower(0.1).unwrap(),
    ];
    let bw = [
        Bounds::<3>::uniform(2.0, 60.0).unwrap(),
        Bounds::lower(2.0).unwrap(),
    ];
    let f_min3 = SVector::<f64, 3>::repeat(1.0);
    let objectives = [Objective::MinNorm, Objective::MinSum];
    let scalings = [Scaling::Off, Scaling::Largest];

    let ((solves, ok), allocations) = counted(|| {
        let solves = Cell::new(0u64);
        let ok = Cell::new(0u64);
        let tally = |r: bool| {
            solves.set(solves.get() + 1);
            ok.set(ok.get() + u64::from(r));
        };
        let mut round = 0usize;
        while solves.get() < 100_000 {
            let o = objectives[round % 2];
            let sc = scalings[(round / 2) % 2];
            let bi = (round / 4) % 2;
            for (w, f) in &p4 {
                tally(go(w, f, &b4[bi], o, sc));
            }
            for (w, f) in &p3 {
                tally(go(w, f, &b3[bi], o, sc));
                tally(solve::sophia3_explicit(w, f, &f_min3).is_ok());
            }
            for (w, f) in &psh {
                tally(go(w, f, &bsh[bi], o, sc));
            }
            for (w, f) in &pw {
                tally(go(w, f, &bw[bi], o, sc));
            }
            // The convenience entry point (kinematics + holding wrench + solve).
            let q = SVector::<f64, 2>::new(0.01 * (round % 10) as f64, 0.0);
            tally(
                solve::solve_robot(&s4, &q, None, &b4[bi], o, sc).is_ok()
                    && solve::solve_robot(&s3, &q, None, &b3[bi], o, sc).is_ok(),
            );
            round += 1;
        }
        (solves.get(), ok.get())
    });
    println!("{solves} solves, {ok} feasible, {allocations} allocations");
    assert!(solves >= 100_000);
    assert!(
        ok > solves / 4 && ok < solves,
        "a mix of feasible and infeasible cases"
    );
    assert_eq!(allocations, 0, "core solvers allocated");
}
