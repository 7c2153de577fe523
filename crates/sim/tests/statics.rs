//! Statics: the core minimum-sum tensions, held constant by the motors (`τ = r f`), hold
//! Shao configuration I against gravity at five poses: the cuff drifts < 1 mm over 5 s.
//! This checks that the plant's cable torques equal the model's `W f` and its gravity the
//! model's `gravity_wrench`.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_core::solve::{Bounds, Objective, Scaling, solve_robot};
use cdpr_device::device::Model;
use cdpr_device::scenario::PlantOptions;
use cdpr_sim::{Command, Initial, Plant, ShaoPlant};

/// Poses (deg) inside the static workspace where three cables carry load.
const POSES_DEG: [[f64; 3]; 5] = [
    [20.0, 30.0, 0.0],
    [40.0, 30.0, 0.0],
    [-20.0, -30.0, 0.0],
    [40.0, -30.0, 0.0],
    [-40.0, 60.0, 10.0],
];

/// Holds the arm at `pose` (deg) for 5 s with the minimum-sum tensions.
fn hold(pose: [f64; 3]) {
    let d = common::device("shao-config1");
    let Model::Shao(exo) = d.model else {
        panic!("shao device")
    };
    let bounds = Bounds::<4>::uniform(d.tension.f_min, d.tension.f_max).expect("bounds");
    let q = SVector::<f64, 3>::from(pose.map(f64::to_radians));
    let sol = solve_robot(&exo, &q, None, &bounds, Objective::MinSum, Scaling::Off)
        .expect("feasible pose");
    let f: [f64; 4] = sol.tensions.into();
    let init = Initial {
        pose: q.into(),
        velocity: [0.0; 3],
        tension: f,
    };
    let mut p =
        ShaoPlant::from_device(&d, &init, PlantOptions::frictionless(), None).expect("plant");
    // The plant's geometry is the model's.
    let k = exo.kinematics(&q).expect("kinematics");
    let st = p.true_state();
    for i in 0..4 {
        assert!((st.cable_length[i] - k.lengths[i]).abs() < 1e-12);
        assert!(
            (st.tension[i] - f[i]).abs() < 1e-9,
            "pretension {:?} vs {f:?}",
            st.tension
        );
    }
    let c0 = p.cuff_position();
    assert!((c0 - exo.cuff_centre(&q).expect("cuff")).norm() < 1e-12);
    let cmd = Command::torques(f.map(|t| t * d.winch.drum_radius));
    let mut worst: f64 = 0.0;
    for _ in 0..5000 {
        p.step(&cmd, 1e-3).expect("step");
        worst = worst.max((p.cuff_position() - c0).norm());
    }
    println!("pose {pose:?} deg: min-sum f = {f:.4?} N, cuff drift max {worst:.3e} m");
    assert!(worst < 1e-3, "cuff drifted {worst} m at {pose:?}");
    let end = p.true_state().pose;
    for (a, b) in end.iter().zip(q.iter()) {
        assert!((a - b).abs() < 1e-6, "pose {end:?} vs {q:?}");
    }
}

#[test]
fn min_sum_tensions_hold_the_arm_at_pose_1() {
    hold(POSES_DEG[0]);
}

#[test]
fn min_sum_tensions_hold_the_arm_at_pose_2() {
    hold(POSES_DEG[1]);
}

#[test]
fn min_sum_tensions_hold_the_arm_at_pose_3() {
    hold(POSES_DEG[2]);
}

#[test]
fn min_sum_tensions_hold_the_arm_at_pose_4() {
    hold(POSES_DEG[3]);
}

#[test]
fn min_sum_tensions_hold_the_arm_at_pose_5() {
    hold(POSES_DEG[4]);
}

#[test]
fn without_cable_tension_the_arm_falls() {
    // The same start with zero motor torque: gravity is not balanced, so the statics test
    // above is not passing trivially.
    let d = common::device("shao-config1");
    let q = POSES_DEG[0].map(f64::to_radians);
    let mut p = ShaoPlant::from_device(
        &d,
        &Initial::at_rest(q, 0.0),
        PlantOptions::frictionless(),
        None,
    )
    .expect("plant");
    let c0 = p.cuff_position();
    for _ in 0..500 {
        p.step(&Command::zero(), 1e-3).expect("step");
    }
    assert!((p.cuff_position() - c0).norm() > 0.01);
}
