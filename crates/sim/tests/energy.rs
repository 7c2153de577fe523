//! With no friction, no cables and no patient, every plant conserves mechanical energy:
//! relative drift < 1e-6 over 10 s at a 1 kHz step (10 substeps).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_core::planar::PlanarRobot;
use cdpr_device::device::Model;
use cdpr_device::scenario::PlantOptions;
use cdpr_sim::{Command, Initial, Plant, ShaoPlant, Sophia4Plant, WinchParams, WristPlant};

fn free_options() -> PlantOptions {
    PlantOptions {
        detach_cables: true,
        ..PlantOptions::frictionless()
    }
}

/// Runs `steps` of 1 ms and returns the largest |E − E0| / scale.
fn drift<const N: usize, const M: usize>(
    p: &mut impl Plant<N, M>,
    steps: usize,
    scale: f64,
) -> f64 {
    let e0 = p.true_state().energy;
    let cmd = Command::<M>::zero();
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        p.step(&cmd, 1e-3).expect("step");
        worst = worst.max((p.true_state().energy - e0).abs() / scale);
    }
    worst
}

#[test]
fn planar_point_mass_on_a_tilted_table_conserves_energy() {
    let d = common::device("sophia4");
    let Model::Planar4(r) = d.model else {
        panic!("sophia4 is planar")
    };
    // Same exits and mass, table tilted 30°: the free mass moves as a projectile.
    let tilted = PlanarRobot::<4>::new(*r.exits(), r.mass(), 30f64.to_radians()).expect("robot");
    let w = WinchParams::from_device(&d.winch, &d.cable).expect("winch");
    let init = Initial {
        pose: [0.0, 0.0],
        velocity: [0.3, 0.8],
        tension: [0.0; 4],
    };
    let mut p = Sophia4Plant::new(tilted, &w, None, &init, free_options(), None).expect("plant");
    let e0 = p.true_state().energy;
    let worst = drift(&mut p, 10_000, e0.abs());
    println!("planar: E0 = {e0:.6} J, worst relative drift {worst:.3e}");
    assert!(worst < 1e-6, "relative drift {worst}");
    // It really moved under gravity (uphill first, then back down).
    let s = p.true_state();
    assert!(s.velocity[1] < -10.0, "v = {:?}", s.velocity);
}

#[test]
fn spherical_arm_conserves_energy() {
    let d = common::device("shao-config1");
    let init = Initial {
        pose: [0.5, 0.4, 0.1],
        velocity: [0.7, -0.5, 1.5],
        tension: [0.0; 4],
    };
    let mut p = ShaoPlant::from_device(&d, &init, free_options(), None).expect("plant");
    let i = p.inertia();
    let load = 1.0; // N, from the device file
    let st = p.true_state();
    let ke0 = 0.5 * (i[1] * st.velocity.iter().map(|w| w * w).sum::<f64>());
    // Scale: kinetic energy plus the pendulum's potential range (load · 2h).
    let scale = ke0 + 2.0 * load * 1.0;
    let worst = drift(&mut p, 10_000, scale);
    println!("shao: scale {scale:.4} J, worst relative drift {worst:.3e}");
    assert!(worst < 1e-6, "relative drift {worst}");
}

#[test]
fn universal_joint_wrist_conserves_energy() {
    let d = common::device("wrist-cdwp");
    let init = Initial {
        pose: [0.3, -0.2],
        velocity: [4.0, -6.0],
        tension: [0.0; 3],
    };
    let mut p = WristPlant::from_device(&d, &init, free_options(), None).expect("plant");
    let ke0 = p.true_state().energy + 0.4 * 9.80665 * 0.08; // roughly KE + PE range
    let scale = ke0.abs() + 2.0 * 0.4 * 9.80665 * 0.08;
    let worst = drift(&mut p, 10_000, scale);
    println!("wrist: scale {scale:.4} J, worst relative drift {worst:.3e}");
    assert!(worst < 1e-6, "relative drift {worst}");
}
