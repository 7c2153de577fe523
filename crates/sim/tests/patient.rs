//! The patient: a healthy subject reaches the target on a minimum-jerk path, an impaired
//! one lags it and stops farther off against friction, a fully impaired one does not move, and tremor and noise
//! are seeded.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_device::scenario::{PatientParams, PlantOptions};
use cdpr_sim::{Command, Initial, Patient, Plant, Sophia4Plant};

fn reach(impairment: f64, seed: u64, tremor: f64) -> (Sophia4Plant, Vec<[f64; 2]>) {
    let d = common::device("sophia4");
    let mut pp = PatientParams::healthy_planar();
    pp.impairment = impairment;
    pp.tremor_amplitude = tremor;
    pp.noise_std = tremor;
    let patient = Patient::new(pp, vec![[0.1, 0.0]], seed).expect("patient");
    // Cables paid out and slack (no robot force); only the table's friction resists.
    let opts = PlantOptions {
        detach_cables: true,
        ..PlantOptions::default()
    };
    let mut p =
        Sophia4Plant::from_device(&d, &Initial::at_rest([0.0, 0.0], 0.0), opts, Some(patient))
            .expect("plant");
    let mut path = Vec::new();
    for _ in 0..1500 {
        p.step(&Command::zero(), 1e-3).expect("step");
        path.push(p.true_state().pose);
    }
    (p, path)
}

#[test]
fn healthy_patient_reaches_and_impairment_scales_the_effort() {
    let (p, path) = reach(0.0, 1, 0.0);
    let s = p.true_state();
    assert!(
        (s.pose[0] - 0.1).abs() < 3e-3 && s.pose[1].abs() < 1e-9,
        "healthy ends at {:?}",
        s.pose
    );
    assert_eq!(s.patient_target, [0.1, 0.0]);
    // Bell-shaped speed: the path is near the minimum-jerk midpoint at half the reach time.
    assert!(
        (path[499][0] - 0.05).abs() < 0.01,
        "at 0.5 s: {:?}",
        path[499]
    );
    // Impaired (strength 30%): the same intended path, 30% of the effort, so against the
    // table's friction it lags the path and stops farther from the target.
    let (p, path_imp) = reach(0.7, 1, 0.0);
    let x_imp = p.true_state().pose[0];
    assert!(
        path_imp[499][0] < path[499][0] - 1e-3,
        "lags: {:?} vs {:?}",
        path_imp[499],
        path[499]
    );
    assert!(
        (0.1 - x_imp) > (0.1 - s.pose[0]),
        "impaired ends farther: {x_imp} vs {}",
        s.pose[0]
    );
    assert!(
        (0.1 - x_imp) < 0.39 / (0.3 * 300.0) + 1e-4,
        "but within μN / (s K): {x_imp}"
    );
    let (p, _) = reach(1.0, 1, 0.0);
    assert_eq!(
        p.true_state().pose,
        [0.0, 0.0],
        "no voluntary force at impairment 1"
    );
}

#[test]
fn tremor_and_noise_are_seeded() {
    let (_, a) = reach(0.3, 9, 0.5);
    let (_, b) = reach(0.3, 9, 0.5);
    let (_, c) = reach(0.3, 10, 0.5);
    assert_eq!(a, b);
    assert_ne!(a, c);
    // With tremor the handle leaves the straight line.
    assert!(a.iter().any(|q| q[1].abs() > 1e-5));
}
