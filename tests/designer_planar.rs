//! Planar design parameters: the Sophia layouts' dimensions as named design
//! parameters for atlases and optimisation ([`cdpr_tension::design::PlanarDesign`]) and their
//! i_F statistics ([`cdpr_tension::indices::PlanarEvaluator`]), checked against an oracle that
//! shares no code with the library (i_F by brute force over the tension box's corners,
//! `tests/common/oracles.rs`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::oracles;

use std::path::Path;

use cdpr_core::planar::Exit;
use cdpr_device::device::{Device, Model, Workspace};
use cdpr_device::sampling::{SampleGrid, ShaoReading};
use cdpr_tension::design::{DesignParamError, PlanarDesign};
use cdpr_tension::indices::PlanarEvaluator;

fn device(name: &str) -> Device {
    Device::load(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("devices")
            .join(name),
    )
    .unwrap()
}

/// The oracle's i_F at the nodes of `grid` (the library's grid: its nodes and weights are
/// checked against the oracle's own in `tests/repro_sophia.rs`), for the device file's
/// geometry.
fn oracle_values(d: &Device, grid: &SampleGrid) -> Vec<f64> {
    let robot = oracles::planar_of(d);
    grid.samples
        .iter()
        .map(|s| {
            oracles::isotropic_force(
                &robot,
                [s.pose[0], s.pose[1]],
                d.tension.f_min,
                d.tension.f_max,
            )
        })
        .collect()
}

/// Area share with i_F ≥ t by the oracle, and the weight of the nodes within 1e-6 N of t.
fn oracle_share(values: &[f64], grid: &SampleGrid, t: f64) -> (f64, f64) {
    let nodes: Vec<([f64; 2], f64)> = grid
        .samples
        .iter()
        .map(|s| ([s.pose[0], s.pose[1]], s.weight / grid.total_weight()))
        .collect();
    oracles::share_above(values, &nodes, t, false, 1e-6)
}

#[test]
fn sophia4_parameters_read_from_the_device_file() {
    let d = device("sophia4.toml");
    let p = PlanarDesign::from_model(&d.model).unwrap();
    assert!((p.get("lower_m").unwrap() - 0.40).abs() < 1e-12);
    assert!((p.get("upper_m").unwrap() - 0.90).abs() < 1e-12);
    assert!((p.get("height_m").unwrap() - 0.60).abs() < 1e-12);
    assert_eq!(p.get("tilt_deg").unwrap(), 0.0);
    // The rebuilt exits are the device file's.
    let Model::Planar4(r) = &d.model else {
        unreachable!()
    };
    for (a, b) in p.exits().iter().zip(r.exits()) {
        let (Exit::Fixed { x: xa, y: ya }, Exit::Fixed { x: xb, y: yb }) = (a, b) else {
            panic!("{a:?} {b:?}")
        };
        assert!((xa - xb).abs() < 1e-12 && (ya - yb).abs() < 1e-12);
    }
    // Sophia-3.
    let d3 = device("sophia3.toml");
    let p3 = PlanarDesign::from_model(&d3.model).unwrap();
    assert!((p3.get("upper_m").unwrap() - 0.90).abs() < 1e-12);
    assert!((p3.get("upper_y_m").unwrap() - 0.25).abs() < 1e-12);
    assert!((p3.get("guide_y_m").unwrap() + 0.25).abs() < 1e-12);
    assert!((p3.get("travel_m").unwrap() - 0.40).abs() < 1e-12);
}

#[test]
fn bad_parameters_name_the_parameter_and_range() {
    let d = device("sophia4.toml");
    let mut p = PlanarDesign::from_model(&d.model).unwrap();
    let e = p.set("lower_m", -0.1).unwrap_err();
    assert!(matches!(
        e,
        DesignParamError::OutOfRange {
            name: "lower_m",
            ..
        }
    ));
    let msg = e.to_string();
    assert!(msg.contains("lower_m") && msg.contains("[0, 10]"), "{msg}");
    let e = p.set("travel_m", 0.3).unwrap_err().to_string();
    assert!(e.contains("travel_m") && e.contains("height_m"), "{e}");
    // Nothing changed.
    assert!((p.get("lower_m").unwrap() - 0.40).abs() < 1e-12);
    // A Shao device has no planar parameters.
    assert!(PlanarDesign::from_model(&device("shao-config1.toml").model).is_err());
}

#[test]
fn share_through_the_parameters_equals_the_direct_computation() {
    for (name, t) in [("sophia4.toml", 60.0), ("sophia3.toml", 50.0)] {
        let d = device(name);
        let grid = d.workspace.samples(41, ShaoReading::default());
        let ev = PlanarEvaluator::new(&grid, d.tension.f_min, d.tension.f_max, &[]).unwrap();
        let mut p = PlanarDesign::from_model(&d.model).unwrap();
        // Round trip through the named setters, at the device file's own values.
        for q in p.params() {
            let v = p.get(q.name).unwrap();
            p.set(q.name, v).unwrap();
        }
        let s = ev.stats(&p, &[t]).unwrap();
        let values = oracle_values(&d, &grid);
        let (direct, ties) = oracle_share(&values, &grid, t);
        println!(
            "{name}: i_F ≥ {t} N on {:.2} % (oracle {:.2} %), mean {:.2} N, min {:.2} N, coverage {:.3}",
            100.0 * s.shares[0],
            100.0 * direct,
            s.mean_if,
            s.min_if,
            s.coverage
        );
        assert!(
            (s.shares[0] - direct).abs() <= ties + 1e-12,
            "{} vs the oracle's {direct}",
            s.shares[0]
        );
        assert_eq!(s.samples, 41 * 41);
        assert_eq!(s.failures, 0);
        // Area-weighted mean, min and max i_F by the oracle.
        let mean = values
            .iter()
            .zip(&grid.samples)
            .map(|(v, n)| v * n.weight)
            .sum::<f64>()
            / grid.total_weight();
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let tol = 1e-9 * max;
        assert!(
            (s.mean_if - mean).abs() <= tol
                && (s.min_if - min).abs() <= tol
                && (s.max_if - max).abs() <= tol,
            "mean/min/max {} {} {} vs the oracle's {mean} {min} {max}",
            s.mean_if,
            s.min_if,
            s.max_if
        );
        // Wrench-feasible coverage (the load alone): the holding force inside the available
        // forces, by the oracle's margin.
        let robot = oracles::planar_of(&d);
        let cov = grid
            .samples
            .iter()
            .filter(|n| oracles::planar_margin(&robot, [n.pose[0], n.pose[1]], 5.0, 87.0) >= 0.0)
            .map(|n| n.weight)
            .sum::<f64>()
            / grid.total_weight();
        assert!((s.coverage - cov).abs() < 1e-12, "{} vs {cov}", s.coverage);
        assert!(s.coverage >= s.shares[0] && s.coverage > 0.9);
    }
    // Sophia-4 at the device file's dimensions: the 46 % of tests/repro_sophia.rs.
    let d = device("sophia4.toml");
    let grid = d.workspace.samples(41, ShaoReading::default());
    let ev = PlanarEvaluator::new(&grid, 5.0, 87.0, &[]).unwrap();
    let s = ev
        .stats(&PlanarDesign::from_model(&d.model).unwrap(), &[60.0])
        .unwrap();
    assert!((s.shares[0] - 0.462).abs() < 0.01, "{}", s.shares[0]);
}

/// On a tilted table the cables must first hold the hand's weight, `m g sin(tilt)` along
/// −y: i_F is measured from that holding force. The evaluator against the oracle at 0°,
/// 20° and 40° (both devices, every node of a 21 × 21 grid), and i_F falls with the tilt.
#[test]
fn tilted_tables_agree_with_the_oracle() {
    for name in ["sophia4.toml", "sophia3.toml"] {
        let d = device(name);
        let grid = d.workspace.samples(21, ShaoReading::default());
        let ev = PlanarEvaluator::new(&grid, 5.0, 87.0, &[]).unwrap();
        let mut p = PlanarDesign::from_model(&d.model).unwrap();
        let mut last = f64::INFINITY;
        for tilt in [0.0, 20.0, 40.0] {
            p.set("tilt_deg", tilt).unwrap();
            let model = p.model().unwrap();
            let robot = oracles::planar_of_model(&model);
            assert!((robot.tilt - f64::to_radians(tilt)).abs() < 1e-12);
            let values: Vec<f64> = grid
                .samples
                .iter()
                .map(|s| oracles::isotropic_force(&robot, [s.pose[0], s.pose[1]], 5.0, 87.0))
                .collect();
            let nodes = ev.nodes(&model).unwrap();
            for ((s, o), n) in grid.samples.iter().zip(&values).zip(&nodes) {
                let (v, _) = n.expect("no model failure inside the workspace");
                assert!(
                    (v - o).abs() <= 1e-9 * (1.0 + o),
                    "{name} tilted {tilt}° at {:?}: i_F {v} N, oracle {o} N",
                    s.pose
                );
            }
            let (share, ties) = oracle_share(&values, &grid, 50.0);
            let st = ev.stats(&p, &[50.0]).unwrap();
            assert!((st.shares[0] - share).abs() <= ties + 1e-12);
            println!(
                "{name} tilted {tilt}°: i_F ≥ 50 N on {:.1} %, mean {:.2} N",
                100.0 * st.shares[0],
                st.mean_if
            );
            assert!(st.mean_if < last, "i_F must fall with the tilt");
            last = st.mean_if;
        }
    }
}

/// Shrinking Sophia-4's lower base moves M1 and M2 together toward the middle of the lower
/// edge. Near that edge the two lower cables then both pull almost straight down, so a
/// sideways force must come from the upper cables, whose pull also has a large upward
/// component that the lower cables must cancel: the available-force polygon narrows in x and
/// i_F falls. Asserted over the strip y ∈ [−0.20, −0.10] m of the exercise rectangle.
#[test]
fn shrinking_the_lower_base_lowers_the_share_near_the_lower_edge() {
    let d = device("sophia4.toml");
    let strip = Workspace::Planar {
        x: [-0.25, 0.25],
        y: [-0.20, -0.10],
    };
    let grid = strip.samples(21, ShaoReading::default());
    let ev = PlanarEvaluator::new(&grid, 5.0, 87.0, &[]).unwrap();
    let mut p = PlanarDesign::from_model(&d.model).unwrap();
    let mut last = f64::INFINITY;
    let mut shares = Vec::new();
    for lower in [0.40, 0.30, 0.20, 0.10, 0.02] {
        p.set("lower_m", lower).unwrap();
        let s = ev.stats(&p, &[60.0]).unwrap();
        shares.push((lower, s.shares[0], s.mean_if));
        assert!(s.shares[0] < last, "{shares:?}");
        last = s.shares[0];
    }
    println!("lower base, share ≥ 60 N, mean i_F near the lower edge: {shares:?}");
    assert!(shares[0].1 - shares[4].1 > 0.1, "{shares:?}");
}
