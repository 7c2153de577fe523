//! Reproductions of Rosati et al. (Sophia-4, Sophia-3), figs 3 and 4: the isotropic force
//! i_F with f_min = 5 N, f_max = 87 N, computed exactly from the facets of the available-force
//! polygon, and the share of the workspace above 60 N (Sophia-4) and 50 N (Sophia-3).
//!
//! The paper gives no pulley coordinates; the device files' layouts (devices/sophia*.toml)
//! are the project's reconstruction, so the shares are those of that geometry (see
//! docs/REPRODUCTIONS.md). Resolution: 41 × 41 nodes over the device files' workspace
//! rectangle, trapezoid-weighted.
//!
//! The shares are pinned as this geometry gives them (a regression guard), and checked
//! against an oracle that shares no code with the library: i_F by brute force over the
//! tension box's corners (`tests/common/oracles.rs`) at every node, on the oracle's own
//! grid and weights.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::oracles;

use std::path::Path;

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_core::solve::{Bounds, Objective, solve_scaled};
use cdpr_device::device::{Device, Model};
use cdpr_device::sampling::ShaoReading;
use cdpr_tension::indices::isotropic_force;

fn device(name: &str) -> Device {
    Device::load(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("devices")
            .join(name),
    )
    .unwrap()
}

/// Area share of the workspace with i_F > threshold, and the i_F values.
fn share(d: &Device, threshold: f64) -> (f64, Vec<f64>) {
    let g = d.workspace.samples(41, ShaoReading::default());
    let mut inside = 0.0;
    let mut vals = Vec::new();
    for s in &g.samples {
        let q = SVector::<f64, 2>::from_iterator(s.pose.iter().copied());
        let v = match &d.model {
            Model::Planar3(r) => isotropic_force(r, &q, d.tension.f_min, d.tension.f_max),
            Model::Planar4(r) => isotropic_force(r, &q, d.tension.f_min, d.tension.f_max),
            _ => unreachable!(),
        }
        .unwrap();
        if v > threshold {
            inside += s.weight;
        }
        vals.push(v);
    }
    (inside / g.total_weight(), vals)
}

#[test]
fn fig_3_sophia4_share_above_60_n() {
    let d = device("sophia4.toml");
    assert_eq!((d.tension.f_min, d.tension.f_max), (5.0, 87.0));
    let (s60, v) = share(&d, 60.0);
    let (s50, _) = share(&d, 50.0);
    let max = v.iter().copied().fold(0.0, f64::max);
    println!(
        "Sophia-4: i_F > 60 N on {:.1} %, > 50 N on {:.1} %, max {max:.2} N",
        100.0 * s60,
        100.0 * s50
    );
    // What this geometry gives (the paper: "greater than 60 N inside most of the
    // workspace"): 46 % above 60 N, 66 % above 50 N. Asserted as computed, ±1 %.
    assert!((s60 - 0.462).abs() < 0.01, "{s60}");
    assert!((s50 - 0.658).abs() < 0.01, "{s50}");
}

#[test]
fn fig_4_sophia3_share_above_50_n_with_tracking_block() {
    let d = device("sophia3.toml");
    let (s50, v) = share(&d, 50.0);
    let max = v.iter().copied().fold(0.0, f64::max);
    println!(
        "Sophia-3: i_F > 50 N on {:.1} %, max {max:.2} N",
        100.0 * s50
    );
    // "A static force greater than 50 N is obtained inside most of the workspace": 57 %.
    assert!(s50 > 0.5);
    assert!((s50 - 0.572).abs() < 0.01, "{s50}");
    // "The boundary effect caused by cables alignment is totally eliminated near the linear
    // guide": along the lower edge, within the block's travel, i_F stays well above zero.
    let Model::Planar3(r) = &d.model else {
        unreachable!()
    };
    for x in [-0.15, 0.0, 0.15] {
        let q = SVector::<f64, 2>::new(x, -0.2);
        assert!(isotropic_force(r, &q, 5.0, 87.0).unwrap() > 20.0);
    }
}

/// The facet formula against direction sampling with the force-scaling solver: the smallest
/// reachable force over 3600 directions is never below i_F, and is within 0.2 % of it.
#[test]
fn isotropic_force_is_exact_against_sampled_directions() {
    for name in ["sophia4.toml", "sophia3.toml"] {
        let d = device(name);
        for (x, y) in [(0.0, 0.0), (0.1, -0.1), (-0.15, 0.12)] {
            let q = SVector::<f64, 2>::new(x, y);
            let (exact, sampled) = match &d.model {
                Model::Planar3(r) => (isotropic_force(r, &q, 5.0, 87.0).unwrap(), sampled(r, &q)),
                Model::Planar4(r) => (isotropic_force(r, &q, 5.0, 87.0).unwrap(), sampled(r, &q)),
                _ => unreachable!(),
            };
            assert!(
                sampled >= exact - 1e-6,
                "{name} ({x}, {y}): {sampled} < {exact}"
            );
            assert!(
                sampled <= exact * 1.002 + 1e-9,
                "{name} ({x}, {y}): {sampled} vs {exact}"
            );
        }
    }
}

fn sampled<R: CableRobot<2, M>, const M: usize>(r: &R, q: &SVector<f64, 2>) -> f64 {
    let k = r.kinematics(q).unwrap();
    let bounds = Bounds::<M>::uniform(5.0, 87.0).unwrap();
    let big = 1000.0;
    (0..3600)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 3600.0;
            let w = SVector::<f64, 2>::new(a.cos(), a.sin()) * big;
            solve_scaled(&k.structure, &w, &bounds, Objective::MinNorm)
                .unwrap()
                .scale
                * big
        })
        .fold(f64::INFINITY, f64::min)
}

/// i_F at every node of the 41 × 41 grid (1681 poses per device) against the brute-force
/// oracle, and the shares of figs 3 and 4 recomputed from the oracle's values.
#[test]
fn isotropic_force_and_shares_agree_with_a_brute_force_oracle() {
    for (name, thresholds) in [
        ("sophia4.toml", &[60.0, 50.0][..]),
        ("sophia3.toml", &[50.0][..]),
    ] {
        let d = device(name);
        let (f_min, f_max) = (d.tension.f_min, d.tension.f_max);
        let robot = oracles::planar_of(&d);
        let (bx, by) = oracles::box_of(&d);
        let grid = oracles::trapezoid_grid(bx, by, 41);
        let mut oracle = Vec::with_capacity(grid.len());
        let mut worst = 0.0f64;
        for (p, _) in &grid {
            let o = oracles::isotropic_force(&robot, *p, f_min, f_max);
            let q = SVector::<f64, 2>::new(p[0], p[1]);
            let v = match &d.model {
                Model::Planar3(r) => isotropic_force(r, &q, f_min, f_max),
                Model::Planar4(r) => isotropic_force(r, &q, f_min, f_max),
                _ => unreachable!(),
            }
            .unwrap();
            assert!(
                (v - o).abs() <= 1e-9 * (1.0 + o),
                "{name} at ({}, {}): i_F {v} N, oracle {o} N",
                p[0],
                p[1]
            );
            worst = worst.max((v - o).abs());
            oracle.push(o);
        }
        for &t in thresholds {
            let (lib, _) = share(&d, t);
            let (o, ties) = oracles::share_above(&oracle, &grid, t, true, 1e-6);
            println!(
                "{name}: i_F > {t} N on {:.2} % (oracle {:.2} %); largest |i_F − oracle| {worst:.1e} N over {} nodes",
                100.0 * lib,
                100.0 * o,
                grid.len()
            );
            assert!(
                (lib - o).abs() <= ties + 1e-12,
                "{name}: share above {t} N {lib} vs oracle {o}"
            );
        }
    }
}
