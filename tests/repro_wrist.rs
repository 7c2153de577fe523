//! Reproduction attempt of Sanjuan et al. (wrist prosthesis): APLTI (eq 20) over
//! θx, θy ∈ [−70°, 70°] and GAPTI (eq 21) at the paper's optimum (Ra 30.71, Rb 40, h 120,
//! hb 19 mm), and the seeded GA over the Table 1 bounds.
//!
//! The paper's figures (GAPTI 0.7544, APLTI max 0.7959 at (15.94°, −52.81°), min 0.6686 at
//! (−70°, −70°)) are **not** reproduced by any of the nine readings of eqs 17–20 implemented
//! here; the tests assert what the implementation honestly gives (docs/REPRODUCTIONS.md).
//! Resolution: 141 × 141 nodes (1° steps, boundary included) for the optimum; 15 × 15 (10°)
//! inside the GA to keep the debug test fast.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use cdpr_core::wrist::{Wrist, WristParams};
use tension::device::Workspace;
use tension::indices::{WristAxes, WristLever, WristReading, gapti};
use tension::optimize::{Bounds, GaSettings, genetic};
use tension::workspace::{SampleGrid, ShaoReading};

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
    assert!(a.value >= a.history[0]);
    for (v, (lo, hi)) in a.x.iter().zip(b.lo.iter().zip(b.hi.iter())) {
        assert!(v >= lo && v <= hi);
    }
}
