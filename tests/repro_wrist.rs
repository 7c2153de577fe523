//! Reproduction attempt of Sanjuan et al. (wrist prosthesis): APLTI (eq 20) over
//! θx, θy ∈ [−70°, 70°] and GAPTI (eq 21) at the paper's optimum (Ra 30.71, Rb 40, h 120,
//! hb 19 mm), and the seeded GA over the Table 1 bounds.
//!
//! The paper's figures (GAPTI 0.7544, APLTI max 0.7959 at (15.94°, −52.81°), min 0.6686 at
//! (−70°, −70°)) are **not** reproduced by any of the nine readings of eqs 17–20 implemented
//! here; the tests assert what the implementation honestly gives (docs/REPRODUCTIONS.md).
//! Resolution: 141 × 141 nodes (1° steps, boundary included) for the optimum; 15 × 15 (10°)
//! inside the GA to keep the debug test fast.
//!
//! The pinned figures are regression guards; what makes them right is the oracle they are
//! checked against: eqs 7, 10, 11, 13 and 17–21 evaluated directly from the paper
//! (`tests/common/oracles.rs`, sharing no code with the library) at every node.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::oracles::{self, WristDims};

use cdpr_core::wrist::{Wrist, WristParams};
use cdpr_device::device::Workspace;
use cdpr_device::sampling::{SampleGrid, ShaoReading};
use cdpr_tension::indices::{WristAxes, WristLever, WristReading, gapti};
use cdpr_tension::optimize::{Bounds, GaSettings, genetic};

fn wrist(ra: f64, rb: f64, h: f64, hb: f64) -> Wrist {
    Wrist::new(WristParams {
        ra: ra / 1e3,
        rb: rb / 1e3,
        h: h / 1e3,
        hb: hb / 1e3,
        load_mass: 0.0,
        load_com: 0.0,
        gravity_dir: [0.0, 0.0, -1.0],
    })
    .unwrap()
}

fn grid(n: usize) -> SampleGrid {
    let r = 70f64.to_radians();
    SampleGrid::for_workspace(
        &Workspace::Wrist {
            theta_x: [-r, r],
            theta_y: [-r, r],
        },
        n,
        ShaoReading::default(),
    )
}

#[test]
fn gapti_at_the_papers_optimum() {
    let g = grid(141);
    let w = wrist(30.70559, 40.0, 120.0, 19.0);
    let m = gapti(&w, &g, WristReading::default()).unwrap();
    let at = |i: usize| g.samples[i].plot.map(f64::to_degrees);
    println!(
        "default reading: GAPTI {:.4}, max {:.4} at {:?}, min {:.4} at {:?}",
        m.gapti,
        m.max.0,
        at(m.max.1),
        m.min.0,
        at(m.min.1)
    );
    // The oracle: eq 20 at every one of the 19 881 nodes, eq 21 their mean.
    let dims = WristDims {
        ra: 30.70559e-3,
        rb: 40e-3,
        h: 120e-3,
        hb: 19e-3,
    };
    let r70 = 70f64.to_radians();
    let (oracle, oracle_gapti) = oracles::wrist_gapti(dims, -r70, r70, 141);
    assert_eq!(m.values.len(), oracle.len());
    for (i, (v, o)) in m.values.iter().zip(&oracle).enumerate() {
        assert!(
            (v - o).abs() <= 1e-12,
            "APLTI at {:?}°: {v}, eqs 10-20 give {o}",
            at(i)
        );
    }
    let omax = oracle.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let omin = oracle.iter().copied().fold(f64::INFINITY, f64::min);
    println!("oracle: GAPTI {oracle_gapti:.4}, max {omax:.4}, min {omin:.4}");
    assert!(
        (m.gapti - oracle_gapti).abs() <= 1e-12,
        "{} vs {oracle_gapti}",
        m.gapti
    );
    assert!(
        (m.max.0 - omax).abs() <= 1e-12 && (m.min.0 - omin).abs() <= 1e-12,
        "max {} min {} vs the oracle's {omax} {omin}",
        m.max.0,
        m.min.0
    );
    // As computed (paper: 0.7544 / 0.7959 / 0.6686).
    assert!((m.gapti - 0.5424).abs() < 5e-4, "{}", m.gapti);
    assert!((m.max.0 - 0.7496).abs() < 5e-4);
    assert_eq!(
        m.min.0, 0.0,
        "eq 10's 'no antagonist' clause zeroes the corners"
    );
    assert_eq!(
        at(m.min.1),
        [-70.0, -70.0],
        "the minimum is where the paper puts it"
    );
    // No reading reproduces the paper's GAPTI within 0.02.
    for axes in WristAxes::ALL {
        for lever in WristLever::ALL {
            let m = gapti(&w, &g, WristReading { axes, lever }).unwrap();
            println!(
                "{axes:?}/{lever:?}: GAPTI {:.4} max {:.4} min {:.4}",
                m.gapti, m.max.0, m.min.0
            );
            assert!((m.gapti - 0.7544).abs() > 0.02);
        }
    }
}

#[test]
fn ga_over_table_1_bounds_is_seeded_and_improves_on_random_designs() {
    let g = grid(15);
    let b = Bounds::new(vec![22.0, 19.0, 50.0, 13.0], vec![42.0, 40.0, 120.0, 22.0]).unwrap();
    let f = |x: &[f64]| {
        gapti(&wrist(x[0], x[1], x[2], x[3]), &g, WristReading::default())
            .unwrap()
            .gapti
    };
    let s = GaSettings {
        population: 16,
        generations: 12,
        seed: 7,
        ..GaSettings::default()
    };
    let a = genetic(&b, &s, f).unwrap();
    let again = genetic(&b, &s, f).unwrap();
    assert_eq!(a, again, "same seed, same run");
    println!(
        "GA best {:.4} at {:?}; history {:?}",
        a.value, a.x, a.history
    );
    assert!(
        a.history.windows(2).all(|w| w[1] >= w[0]),
        "elitism keeps the best"
    );
    for (v, (lo, hi)) in a.x.iter().zip(b.lo.iter().zip(b.hi.iter())) {
        assert!(v >= lo && v <= hi);
    }
    // The reported optimum is the objective at the reported design.
    assert_eq!(a.value, f(&a.x));
    // Against random search on the same budget: five runs of `a.evaluations` designs drawn
    // uniformly from the same box (a generator of this test's own), their best each.
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = || {
        // xorshift64*: the top 53 bits as a fraction.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut random_best = Vec::new();
    for _ in 0..5 {
        let mut best = f64::NEG_INFINITY;
        for _ in 0..a.evaluations {
            let x: Vec<f64> = (0..4)
                .map(|d| b.lo[d] + (b.hi[d] - b.lo[d]) * uniform())
                .collect();
            best = best.max(f(&x));
        }
        random_best.push(best);
    }
    println!(
        "GA {:.4} after {} evaluations; best of {} random designs, five runs: {random_best:.4?}",
        a.value, a.evaluations, a.evaluations
    );
    for r in &random_best {
        assert!(
            a.value > *r,
            "the GA's {} is not above random search's {r} on the same {} evaluations",
            a.value,
            a.evaluations
        );
    }
}
