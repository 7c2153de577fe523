//! Winches: encoder quantisation at the device's ppr, torque saturation at the rated
//! torque, the first-order current loop, and the initial-condition helper.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_device::scenario::PlantOptions;
use cdpr_sim::{Command, Initial, Plant, Sophia4Plant, WristPlant};

#[test]
fn encoders_quantise_at_the_device_ppr() {
    let d = common::device("sophia4");
    assert_eq!(d.winch.encoder_ppr, 4000);
    let mut p = Sophia4Plant::from_device(
        &d,
        &Initial::at_rest([0.0, 0.0], 5.0),
        PlantOptions::default(),
        None,
    )
    .expect("plant");
    let info = p.info();
    let res = 2.0 * std::f64::consts::PI * 0.016 / 4000.0;
    assert!(
        (info.length_per_count - res).abs() < 1e-15,
        "{} m per count",
        info.length_per_count
    );
    // Drive the handle around: pull on cable 3 (upper right), hold the others.
    let mut cmd = Command::torques([0.016 * 5.0; 4]);
    cmd.motor_torque[2] = 0.016 * 15.0;
    let mut distinct = std::collections::BTreeSet::new();
    for k in 0..600 {
        let s = p.step(&cmd, 1e-3).expect("step");
        let t = p.true_state();
        for i in 0..4 {
            let expect = (t.drum_angle[i] * 4000.0 / (2.0 * std::f64::consts::PI)).floor() as i64;
            assert_eq!(s.encoder_counts[i], expect);
            // The measured length is the paid-out length rounded down to one count.
            let measured =
                info.encoder_zero_lengths[i] + s.encoder_counts[i] as f64 * info.length_per_count;
            let err = t.paid_out[i] - measured;
            assert!(
                (-1e-12..res + 1e-12).contains(&err),
                "step {k} cable {i}: error {err}"
            );
        }
        distinct.insert(s.encoder_counts[2]);
    }
    assert!(
        distinct.len() > 50,
        "cable 3 should have moved through many counts"
    );
    // Zero lengths: geometric length minus the stretch of the pretension.
    let l0 = (0.45f64.powi(2) + 0.30f64.powi(2)).sqrt();
    let u0 = d.cable.axial_stiffness * l0 / (d.cable.axial_stiffness + 5.0);
    assert!((info.encoder_zero_lengths[2] - u0).abs() < 1e-12);
}

#[test]
fn wrist_encoder_uses_its_own_ppr() {
    let d = common::device("wrist-cdwp");
    let p = WristPlant::from_device(
        &d,
        &Initial::at_rest([0.0, 0.0], 2.0),
        PlantOptions::default(),
        None,
    )
    .expect("plant");
    let res = 2.0 * std::f64::consts::PI * 0.005 / 1024.0;
    assert!((p.info().length_per_count - res).abs() < 1e-15);
}

#[test]
fn torque_saturates_at_the_rated_torque_through_a_first_order_current_loop() {
    let d = common::device("sophia4");
    let rated = d.winch.rated_torque;
    let tau = d.winch.current_loop_tau;
    // Detached cables: the drums only see the motor torque.
    let opts = PlantOptions {
        detach_cables: true,
        ..PlantOptions::default()
    };
    let mut p = Sophia4Plant::from_device(&d, &Initial::at_rest([0.0, 0.0], 0.0), opts, None)
        .expect("plant");
    let cmd = Command::torques([10.0 * rated, 0.5 * rated, -10.0 * rated, f64::NAN]);
    let dt = tau / 10.0;
    let mut worst: f64 = 0.0;
    for k in 1..=100 {
        p.step(&cmd, dt).expect("step");
        let s = p.true_state();
        let t = k as f64 * dt;
        let shape = 1.0 - (-t / tau).exp();
        // Exact first-order response to the saturated command, within RK4 accuracy.
        worst = worst.max((s.motor_torque[0] - rated * shape).abs());
        worst = worst.max((s.motor_torque[1] - 0.5 * rated * shape).abs());
        worst = worst.max((s.motor_torque[2] + rated * shape).abs());
        assert!(s.motor_torque[0] <= rated && s.motor_torque[2] >= -rated);
        assert_eq!(s.motor_torque[3], 0.0, "a non-finite command is taken as 0");
        if k == 10 {
            assert!((s.motor_torque[0] / rated - (1.0 - (-1.0f64).exp())).abs() < 1e-6);
        }
    }
    assert!(worst < 1e-6 * rated, "first-order response error {worst}");
    // After 10 τ the torque sits at the rating.
    assert!((p.true_state().motor_torque[0] - rated).abs() < 1e-4 * rated);
}

#[test]
fn pretensioned_initial_condition_is_in_equilibrium_at_the_drums() {
    let d = common::device("sophia4");
    let init = Initial {
        pose: [0.05, -0.02],
        velocity: [0.0; 2],
        tension: [6.0, 7.0, 8.0, 9.0],
    };
    let p = Sophia4Plant::from_device(&d, &init, PlantOptions::default(), None).expect("plant");
    let s = p.true_state();
    for i in 0..4 {
        assert!((s.tension[i] - init.tension[i]).abs() < 1e-9);
        assert!((s.motor_torque[i] - d.winch.drum_radius * init.tension[i]).abs() < 1e-12);
        assert!(!s.slack[i]);
    }
    assert!(s.slider_position.is_nan());
    // A bad initial condition is refused.
    let bad = Initial {
        tension: [-1.0, 0.0, 0.0, 0.0],
        ..init
    };
    assert!(Sophia4Plant::from_device(&d, &bad, PlantOptions::default(), None).is_err());
    let mut p = p;
    assert!(p.step(&Command::zero(), 0.0).is_err());
    assert!(p.step(&Command::zero(), f64::NAN).is_err());
}
