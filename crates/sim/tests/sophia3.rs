//! Sophia-3's moving block: it follows its set-point with the drive's speed limit, stops at
//! its travel limits, and the lower cable runs from the block's actual position.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_device::scenario::PlantOptions;
use cdpr_sim::{Command, Initial, Plant, Sophia3Plant};

#[test]
fn block_tracks_with_speed_limit_and_travel_limits() {
    let d = common::device("sophia3");
    let sd = d.slider_drive.clone().expect("slider drive");
    let v_max = sd.max_speed * sd.screw_lead / std::f64::consts::TAU; // 0.5 m/s
    let mut p = Sophia3Plant::from_device(
        &d,
        &Initial::at_rest([0.0, 0.0], 5.0),
        PlantOptions::default(),
        None,
    )
    .expect("plant");
    let s0 = p.true_state();
    assert_eq!(s0.slider_position, 0.0, "starts at the ideal position");
    let r = d.winch.drum_radius;
    let mut cmd = Command::torques([5.0 * r; 3]);
    cmd.slider_position = 0.15;
    let mut peak: f64 = 0.0;
    let mut lag_seen = false;
    for k in 0..400 {
        p.step(&cmd, 1e-3).expect("step");
        let s = p.true_state();
        peak = peak.max(s.slider_velocity.abs());
        // The lower cable is computed from the block's actual position, not the model's
        // ideal one (which would be the handle's x).
        let dx = s.slider_position - s.pose[0];
        let dy = -0.25 - s.pose[1];
        assert!((s.cable_length[2] - (dx * dx + dy * dy).sqrt()).abs() < 1e-12);
        if k == 50 {
            lag_seen = s.slider_position < 0.1;
        }
    }
    assert!(lag_seen, "the block has its own dynamics (it cannot jump)");
    assert!(peak <= v_max * 1.001, "speed {peak} > {v_max}");
    assert!(
        peak > 0.9 * v_max,
        "the drive saturates at its speed on a long move: {peak}"
    );
    let s = p.true_state();
    assert!(
        (s.slider_position - 0.15).abs() < 2e-3,
        "settles near the set-point: {}",
        s.slider_position
    );
    let lpc = p.info().slider_length_per_count;
    assert!((lpc - 0.02 / 4000.0).abs() < 1e-15);
    // Set-points beyond the travel are clamped: the block stops at x_max.
    cmd.slider_position = 5.0;
    for _ in 0..600 {
        let r = p.step(&cmd, 1e-3).expect("step");
        assert!(p.true_state().slider_position <= 0.20);
        assert_eq!(
            r.slider_counts,
            (p.true_state().slider_position / lpc).floor() as i64
        );
    }
    assert!((p.true_state().slider_position - 0.20).abs() < 1e-3);
}

#[test]
fn block_at_its_end_stop_cannot_follow_the_handle() {
    let d = common::device("sophia3");
    // Handle beyond the travel: the block starts clamped at x_min.
    let p = Sophia3Plant::from_device(
        &d,
        &Initial::at_rest([-0.24, 0.0], 5.0),
        PlantOptions::default(),
        None,
    )
    .expect("plant");
    let s = p.true_state();
    assert_eq!(s.slider_position, -0.20);
    assert!((s.tension[2] - 5.0).abs() < 1e-9);
}
