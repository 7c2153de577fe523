//! Reproductions of Shao, Tang, Yi (2014): optimal configurations I and II (MFI), the
//! workspace atlases of figs 8 and 9, the force trends of figs 10–13 and the LAFI
//! distributions of figs 14 and 15. See docs/REPRODUCTIONS.md for the readings used and
//! what each alternative gives.
//!
//! Resolutions (chosen so that the debug-build CI stays fast while every assertion keeps
//! its meaning): MFI on the 41 × 41 cap sampling (41 radii × 41 azimuths, 1681 poses);
//! atlases on 10° design steps with 21 × 21 samples per design.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use cdpr_core::shao::ShaoParams;
use cdpr_device::sampling::{SampleGrid, ShaoReading, shao_grid};
use cdpr_tension::indices::{LafiSign, ShaoEvaluator};

/// Shao's normalised design (h = 1, base turned 30°/30°, unit load) with radii and angles.
fn params(r: f64, big: f64, e: [f64; 4]) -> ShaoParams {
    let d = f64::to_radians;
    ShaoParams {
        base_radius: big,
        cuff_radius: r,
        e1: d(e[0]),
        e2: d(e[1]),
        e3: d(e[2]),
        e4: d(e[3]),
        ..ShaoParams::config_i()
    }
}

fn config_i(r: f64, big: f64, e1: f64, e4: f64) -> ShaoParams {
    params(r, big, [e1, 0.0, e4, e4])
}

fn config_ii(r: f64, big: f64, e1: f64, e2: f64, e4: f64) -> ShaoParams {
    params(r, big, [e1, e2, 0.0, e4])
}

fn main_workspace(n: usize) -> SampleGrid {
    let d = 120f64.to_radians();
    shao_grid(d, d, n, n, ShaoReading::default())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn optimal_configuration_i_mfi_is_1_527() {
    let g = main_workspace(41);
    let ev = ShaoEvaluator::new(&g, LafiSign::Compressive);
    let m = ev.map(&config_i(0.3, 1.0, 100.0, 90.0)).unwrap();
    println!(
        "config I: MFI {:.4}, AFI {:.4}, infeasible {}",
        m.mfi, m.afi, m.infeasible
    );
    assert_eq!(
        m.infeasible, 0,
        "the optimal design covers the main workspace"
    );
    assert!(rel(m.mfi, 1.527) < 0.005, "MFI {} vs paper 1.527", m.mfi);
}

#[test]
fn optimal_configuration_ii_mfi_is_1_168() {
    let g = main_workspace(41);
    let ev = ShaoEvaluator::new(&g, LafiSign::Compressive);
    let m = ev.map(&config_ii(0.3, 1.0, 120.0, 25.0, 180.0)).unwrap();
    println!(
        "config II: MFI {:.4}, AFI {:.4}, infeasible {}",
        m.mfi, m.afi, m.infeasible
    );
    assert_eq!(m.infeasible, 0);
    assert!(rel(m.mfi, 1.168) < 0.005, "MFI {} vs paper 1.168", m.mfi);
}

#[test]
fn other_readings_of_the_workspace_do_not_give_both_mfis() {
    // The evidence behind the default reading (docs/SHAO_WORKSPACE.md): the projection
    // rectangle leaves part of it outside config I's static workspace, and the Euler box
    // gives a config I MFI ~7 % below the paper's.
    let d = 120f64.to_radians();
    let rect = ShaoEvaluator::new(
        &shao_grid(d, d, 41, 41, ShaoReading::ProjectionRectangle),
        LafiSign::Compressive,
    );
    let r1 = rect.map(&config_i(0.3, 1.0, 100.0, 90.0)).unwrap();
    assert!(r1.infeasible > 0);
    let euler = ShaoEvaluator::new(
        &shao_grid(d, d, 41, 41, ShaoReading::EulerBox),
        LafiSign::Compressive,
    );
    let e1 = euler.map(&config_i(0.3, 1.0, 100.0, 90.0)).unwrap();
    println!(
        "rectangle: config I infeasible {}; euler box: config I MFI {:.4}",
        r1.infeasible, e1.mfi
    );
    assert!(rel(e1.mfi, 1.527) > 0.05);
}

#[test]
fn lafi_sign_as_printed_is_negative() {
    let g = main_workspace(21);
    let printed = ShaoEvaluator::new(&g, LafiSign::AsPrinted)
        .map(&config_i(0.3, 1.0, 100.0, 90.0))
        .unwrap();
    let abs = ShaoEvaluator::new(&g, LafiSign::Absolute)
        .map(&config_i(0.3, 1.0, 100.0, 90.0))
        .unwrap();
    let comp = ShaoEvaluator::new(&g, LafiSign::Compressive)
        .map(&config_i(0.3, 1.0, 100.0, 90.0))
        .unwrap();
    assert!(printed.values.iter().flatten().all(|v| *v < 0.0));
    for ((a, b), c) in abs.values.iter().zip(&comp.values).zip(&printed.values) {
        let (a, b, c) = (a.unwrap(), b.unwrap(), c.unwrap());
        assert!((a - b).abs() < 1e-12 && (b + c).abs() < 1e-12);
    }
}

#[test]
fn figs_14_15_where_the_mfi_lies() {
    // "The MFI value of configuration I generally appears at the left and right sides of
    // the main workspace, while the location of the MFI value in configuration II is
    // relatively lower." Plot coordinates: horizontal and side projection angles (side < 0:
    // arm lowered).
    let g = main_workspace(41);
    let ev = ShaoEvaluator::new(&g, LafiSign::Compressive);
    let m1 = ev.map(&config_i(0.3, 1.0, 100.0, 90.0)).unwrap();
    let m2 = ev.map(&config_ii(0.3, 1.0, 120.0, 25.0, 180.0)).unwrap();
    let p1 = g.samples[m1.argmax.unwrap()].plot.map(f64::to_degrees);
    let p2 = g.samples[m2.argmax.unwrap()].plot.map(f64::to_degrees);
    println!("config I MFI at {p1:?}°, config II MFI at {p2:?}°");
    assert!(p1[0].abs() > 50.0 && p1[1].abs() < 30.0, "config I: a side");
    assert!(p2[1] < -45.0, "config II: low");
    // Config I's LAFI is left/right symmetric (the design is mirror-symmetric about the
    // base x′z′ plane): the mirror of the argmax has (almost) the same value.
    let mirror = g
        .samples
        .iter()
        .enumerate()
        .min_by(|a, b| {
            let da = (a.1.plot[0] + g.samples[m1.argmax.unwrap()].plot[0]).abs()
                + (a.1.plot[1] - g.samples[m1.argmax.unwrap()].plot[1]).abs();
            let db = (b.1.plot[0] + g.samples[m1.argmax.unwrap()].plot[0]).abs()
                + (b.1.plot[1] - g.samples[m1.argmax.unwrap()].plot[1]).abs();
            da.total_cmp(&db)
        })
        .unwrap()
        .0;
    assert!(rel(m1.values[mirror].unwrap(), m1.mfi) < 0.01);
}

/// Coverage atlas over e1 ∈ [0, 120] × e4 ∈ [0, 180] in 10° steps.
fn atlas(f: impl Fn(f64, f64) -> ShaoParams) -> Vec<(f64, f64, f64)> {
    let g = main_workspace(21);
    let ev = ShaoEvaluator::new(&g, LafiSign::Compressive);
    let mut out = Vec::new();
    for i in 0..=12 {
        for j in 0..=18 {
            let (e1, e4) = (10.0 * i as f64, 10.0 * j as f64);
            out.push((e1, e4, ev.stats(&f(e1, e4)).unwrap().coverage));
        }
    }
    out
}

fn at(a: &[(f64, f64, f64)], e1: f64, e4: f64) -> f64 {
    a.iter().find(|c| c.0 == e1 && c.1 == e4).unwrap().2
}

#[test]
fn fig_8_configuration_i_full_coverage_region() {
    let a = atlas(|e1, e4| config_i(0.3, 0.5, e1, e4));
    let full: Vec<_> = a.iter().filter(|c| c.2 >= 1.0 - 1e-9).collect();
    println!(
        "config I full coverage (e1, e4): {:?}",
        full.iter().map(|c| (c.0, c.1)).collect::<Vec<_>>()
    );
    assert!(!full.is_empty());
    // Below (or on) the line e1 = e4, at the right of the design space.
    assert!(full.iter().all(|c| c.1 <= c.0 && c.0 >= 90.0));
    // "Roughly e1 ∈ [100°, 120°], e4 ∈ [20°, 120°]": most of the region is in that box, and
    // the box's interior core is fully covered.
    let inside = full
        .iter()
        .filter(|c| c.0 >= 100.0 && (20.0..=120.0).contains(&c.1))
        .count();
    assert!(
        inside as f64 >= 0.8 * full.len() as f64,
        "{inside} of {}",
        full.len()
    );
    for e4 in [40.0, 60.0, 80.0] {
        for e1 in [100.0, 110.0, 120.0] {
            assert!(at(&a, e1, e4) >= 1.0 - 1e-9, "({e1}, {e4})");
        }
    }
    // The line e1 = e4 splits the trends: above it, coverage grows with e1; below it,
    // with e4 (2 % tolerance for the sampling).
    for c in &a {
        let (e1, e4, v) = *c;
        if e4 > e1 + 10.0 && e1 + 10.0 <= 120.0 && e4 < 180.0 && e1 > 0.0 {
            assert!(
                at(&a, e1 + 10.0, e4) >= v - 0.02,
                "upper region at ({e1}, {e4})"
            );
        }
        if e4 + 10.0 < e1 - 10.0 && e4 > 0.0 {
            assert!(
                at(&a, e1, e4 + 10.0) >= v - 0.02,
                "lower region at ({e1}, {e4})"
            );
        }
    }
}

#[test]
fn fig_9_configuration_ii_full_coverage_region() {
    let a = atlas(|e1, e4| config_ii(0.3, 0.5, e1, 30.0, e4));
    let full: Vec<_> = a.iter().filter(|c| c.2 >= 1.0 - 1e-9).collect();
    println!(
        "config II full coverage (e1, e4): {:?}",
        full.iter().map(|c| (c.0, c.1)).collect::<Vec<_>>()
    );
    // Above the line e1 = e4, "roughly e1 ∈ [100°, 120°], e4 ∈ [140°, 180°]".
    assert!(!full.is_empty());
    assert!(
        full.iter()
            .all(|c| c.1 > c.0 && c.0 >= 100.0 && c.1 >= 130.0)
    );
    for (e1, e4) in [
        (110.0, 160.0),
        (110.0, 180.0),
        (120.0, 140.0),
        (120.0, 180.0),
    ] {
        assert!(at(&a, e1, e4) >= 1.0 - 1e-9, "({e1}, {e4})");
    }
}

/// Minimum MFI and mean AFI over the inner designs with full coverage (0 when none).
fn min_mfi_mean_afi(ev: &ShaoEvaluator, designs: impl Iterator<Item = ShaoParams>) -> (f64, f64) {
    let (mut best, mut sum, mut k) = (f64::INFINITY, 0.0, 0);
    for p in designs {
        let s = ev.stats(&p).unwrap();
        if s.infeasible == 0 {
            best = best.min(s.mfi);
            sum += s.afi;
            k += 1;
        }
    }
    if k == 0 {
        (0.0, 0.0)
    } else {
        (best, sum / k as f64)
    }
}

#[test]
fn figs_10_11_configuration_i_force_falls_with_r_big_and_rises_with_r_small() {
    let g = main_workspace(21);
    let ev = ShaoEvaluator::new(&g, LafiSign::Compressive);
    let inner = |r: f64, big: f64| {
        (0..3).flat_map(move |i| {
            (0..11).map(move |j| config_i(r, big, 100.0 + 10.0 * i as f64, 20.0 + 10.0 * j as f64))
        })
    };
    let bigs = [0.5, 0.75, 1.0];
    let rs = [0.3, 0.4, 0.5];
    let mut table = vec![[(0.0, 0.0); 3]; 3];
    for (a, big) in bigs.iter().enumerate() {
        for (b, r) in rs.iter().enumerate() {
            table[a][b] = min_mfi_mean_afi(&ev, inner(*r, *big));
        }
    }
    println!("config I (min MFI, mean AFI), rows R = {bigs:?}, cols r = {rs:?}: {table:?}");
    for a in 0..3 {
        for b in 0..3 {
            let (m, f) = table[a][b];
            assert!(m > 0.0 && f > 0.0);
            if a + 1 < 3 {
                assert!(
                    table[a + 1][b].0 < m && table[a + 1][b].1 < f,
                    "falls as R grows"
                );
            }
            if b + 1 < 3 {
                assert!(
                    table[a][b + 1].0 > m && table[a][b + 1].1 > f,
                    "rises as r grows"
                );
            }
        }
    }
}

#[test]
fn figs_12_13_configuration_ii_minimum_force() {
    let g = main_workspace(21);
    let ev = ShaoEvaluator::new(&g, LafiSign::Compressive);
    let inner = |r: f64, big: f64, e2: f64| {
        (0..3).flat_map(move |i| {
            (0..5).map(move |j| {
                config_ii(r, big, 100.0 + 10.0 * i as f64, e2, 140.0 + 10.0 * j as f64)
            })
        })
    };
    let mut best = (f64::INFINITY, 0.0, 0.0, 0.0);
    let mut feasible_cells = Vec::new();
    for e2 in [0.0, 5.0, 10.0, 15.0, 20.0, 25.0] {
        let mut cells = 0;
        for r in [0.3, 0.4, 0.5] {
            for big in [0.5, 0.75, 1.0] {
                let (m, _) = min_mfi_mean_afi(&ev, inner(r, big, e2));
                if m > 0.0 {
                    cells += 1;
                    if m < best.0 {
                        best = (m, e2, r, big);
                    }
                }
            }
        }
        feasible_cells.push((e2, cells));
    }
    println!("config II: feasible (r, R) cells per e2 {feasible_cells:?}; minimum {best:?}");
    // "With the increase of e2, the adoptable range of length parameters increases."
    assert!(feasible_cells.windows(2).all(|w| w[1].1 >= w[0].1));
    assert!(feasible_cells.last().unwrap().1 > feasible_cells.first().unwrap().1);
    // "The minimum force ... under e2 = 25°, r = 0.3 and R = 1", within e2 ≤ 25°.
    assert_eq!((best.1, best.2, best.3), (25.0, 0.3, 1.0));
    // Discrepancy (docs/REPRODUCTIONS.md): e2 = 30° (the value of fig 9) gives a lower
    // minimum MFI still, so the claim holds only if the paper's e2 scan stopped at 25°.
    let (m30, _) = min_mfi_mean_afi(&ev, inner(0.3, 1.0, 30.0));
    println!("config II at e2 = 30°, r = 0.3, R = 1: min MFI {m30:.4}");
    assert!(m30 < best.0);
}
