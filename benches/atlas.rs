//! The full configuration-I workspace atlas of Shao et al. (fig 8 at 1° resolution):
//! e1 ∈ [0°, 120°] × e4 ∈ [0°, 180°] in 1° steps (121 × 181 = 21 901 designs), 41 × 41
//! cap samples per design (1681 poses), one min-sum tension solve per pose: 36.8 million
//! solves, in parallel over the designs with rayon. In the same run, the Clarabel LP path
//! (`min Σ f`, the reference of `cdpr_tension::reference`) on a sub-grid, reported as a ratio of
//! the time per solve. Then a criterion group (small sample size) for one design on each path.
//!
//! `cargo bench --bench atlas` runs everything; under `cargo test --all-targets` (no
//! `--bench` argument) it runs a tiny version as a smoke test.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::time::Instant;

use cdpr_core::shao::ShaoParams;
use cdpr_device::sampling::{ShaoReading, shao_grid};
use cdpr_tension::atlas::{self, Axis, RunOptions};
use cdpr_tension::indices::{Backend, LafiSign, ShaoEvaluator};
use criterion::Criterion;

fn config_i(e1: f64, e4: f64) -> ShaoParams {
    let d = f64::to_radians;
    ShaoParams {
        base_radius: 0.5,
        cuff_radius: 0.3,
        cuff_distance: 1.0,
        e1: d(e1),
        e2: 0.0,
        e3: d(e4),
        e4: d(e4),
        theta: d(30.0),
        phi: d(30.0),
        load: 1.0,
    }
}

fn main() {
    let full = std::env::args().any(|a| a == "--bench");
    let (n, step) = if full { (41, 1.0) } else { (5, 30.0) };
    let d = 120f64.to_radians();
    let grid = shao_grid(d, d, n, n, ShaoReading::Cap);
    let ev = ShaoEvaluator::new(&grid, LafiSign::Compressive);

    let x = Axis::stepped("e1 (°)", 0.0, 120.0, step);
    let y = Axis::stepped("e4 (°)", 0.0, 180.0, step);
    let designs = x.values.len() * y.values.len();
    let solves = designs * grid.len();
    let t0 = Instant::now();
    let a = atlas::run(
        "coverage",
        x,
        y,
        |e1, e4| ev.stats(&config_i(e1, e4)).unwrap().coverage,
        RunOptions::default(),
    );
    let kernel_s = t0.elapsed().as_secs_f64();
    let full_cov = a
        .values
        .iter()
        .flatten()
        .filter(|v| **v >= 1.0 - 1e-9)
        .count();
    let kernel_ns = kernel_s * 1e9 / solves as f64;
    println!(
        "kernel-line atlas: {designs} designs × {} samples = {solves} solves in {kernel_s:.2} s \
         ({kernel_ns:.0} ns/solve, {:.2} M solves/s, {} threads); {full_cov} designs with full coverage",
        grid.len(),
        solves as f64 / kernel_s / 1e6,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );

    // Clarabel LP on a sub-grid (every 12° in e1, every 20° in e4: 11 × 10 designs).
    let (sx, sy) = if full { (12.0, 20.0) } else { (60.0, 90.0) };
    let x = Axis::stepped("e1 (°)", 0.0, 120.0, sx);
    let y = Axis::stepped("e4 (°)", 0.0, 180.0, sy);
    let sub_designs = x.values.len() * y.values.len();
    let sub_solves = sub_designs * grid.len();
    let t0 = Instant::now();
    let b = atlas::run(
        "coverage",
        x.clone(),
        y.clone(),
        |e1, e4| {
            ev.stats_with(&config_i(e1, e4), Backend::Clarabel)
                .unwrap()
                .coverage
        },
        RunOptions::default(),
    );
    let clarabel_s = t0.elapsed().as_secs_f64();
    let k = atlas::run(
        "coverage",
        x,
        y,
        |e1, e4| ev.stats(&config_i(e1, e4)).unwrap().coverage,
        RunOptions::default(),
    );
    let max_diff = b
        .values
        .iter()
        .zip(k.values.iter())
        .map(|(p, q)| (p.unwrap() - q.unwrap()).abs())
        .fold(0.0, f64::max);
    let clarabel_ns = clarabel_s * 1e9 / sub_solves as f64;
    println!(
        "clarabel-LP sub-grid: {sub_designs} designs × {} samples = {sub_solves} solves in {clarabel_s:.2} s \
         ({clarabel_ns:.0} ns/solve); clarabel / kernel time per solve = {:.1}; \
         largest coverage difference between the two paths on the sub-grid: {max_diff:.4}",
        grid.len(),
        clarabel_ns / kernel_ns
    );

    // Criterion: one design, both paths.
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(std::time::Duration::from_millis(300))
        .measurement_time(std::time::Duration::from_secs(if full { 3 } else { 1 }))
        .configure_from_args();
    let p = config_i(100.0, 90.0);
    let mut g = c.benchmark_group(format!("shao-design-{}-samples", grid.len()));
    g.bench_function("kernel-line", |bch| {
        bch.iter(|| ev.stats(black_box(&p)).unwrap())
    });
    g.bench_function("clarabel-lp", |bch| {
        bch.iter(|| ev.stats_with(black_box(&p), Backend::Clarabel).unwrap())
    });
    g.finish();
    c.final_summary();
}
