//! Planar design parameters (issue 4): the Sophia layouts' dimensions as named design
//! parameters for atlases and optimisation ([`tension::indices::PlanarDesign`]) and their
//! i_F statistics ([`tension::indices::PlanarEvaluator`]).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use cdpr_core::nalgebra::SVector;
use cdpr_core::planar::Exit;
use tension::device::{Device, Model, Workspace};
use tension::indices::{DesignParamError, PlanarDesign, PlanarEvaluator, isotropic_force};
use tension::workspace::{SampleGrid, ShaoReading, coverage_ratio, wrench_feasible};

fn device(name: &str) -> Device {
    Device::load(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("devices")
            .join(name),
    )
    .unwrap()
}

/// Area share with i_F ≥ t, computed directly on the device file's model.
fn direct_share(d: &Device, grid: &SampleGrid, t: f64) -> f64 {
    let mut inside = 0.0;
    for s in &grid.samples {
        let q = SVector::<f64, 2>::new(s.pose[0], s.pose[1]);
        let v = match &d.model {
            Model::Planar3(r) => isotropic_force(r, &q, d.tension.f_min, d.tension.f_max),
            Model::Planar4(r) => isotropic_force(r, &q, d.tension.f_min, d.tension.f_max),
            _ => unreachable!(),
        }
        .unwrap();
        if v >= t {
            inside += s.weight;
        }
    }
    inside / grid.total_weight()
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
        let direct = direct_share(&d, &grid, t);
        println!(
            "{name}: i_F ≥ {t} N on {:.2} % (direct {:.2} %), mean {:.2} N, min {:.2} N, coverage {:.3}",
            100.0 * s.shares[0],
            100.0 * direct,
            s.mean_if,
            s.min_if,
            s.coverage
        );
        assert!(
            (s.shares[0] - direct).abs() < 1e-12,
            "{} vs {direct}",
            s.shares[0]
        );
        assert_eq!(s.samples, 41 * 41);
        assert_eq!(s.failures, 0);
        assert!(s.min_if <= s.mean_if && s.mean_if <= s.max_if);
        // Wrench-feasible coverage (the load alone) against the direct membership test.
        let cov = coverage_ratio(&grid, |n| {
            let q = SVector::<f64, 2>::new(n.pose[0], n.pose[1]);
            let z = [SVector::zeros()];
            match &d.model {
                Model::Planar3(r) => wrench_feasible(r, &q, &z, 5.0, 87.0),
                Model::Planar4(r) => wrench_feasible(r, &q, &z, 5.0, 87.0),
                _ => unreachable!(),
            }
            .unwrap()
        });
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
