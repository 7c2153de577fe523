//! The same seed and inputs give the same trajectory bit for bit (patient noise, tremor
//! and tension-sensor noise included); another seed gives another one.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_device::scenario::Scenario;
use cdpr_sim::{AnyPlant, Command, Plant, Sensors, TrueState};

fn bits<const N: usize, const M: usize>(s: &TrueState<N, M>, r: &Sensors<M>) -> Vec<u64> {
    let mut v: Vec<u64> = Vec::new();
    for a in [
        &s.pose[..],
        &s.velocity[..],
        &s.tension[..],
        &s.motor_torque[..],
        &s.drum_angle[..],
        &s.patient_force[..],
        &r.tension[..],
    ] {
        v.extend(a.iter().map(|x| x.to_bits()));
    }
    v.extend(r.encoder_counts.iter().map(|c| *c as u64));
    v.push(s.slider_position.to_bits());
    v
}

/// Runs a scenario's plant for `steps` with a deterministic, state-dependent command
/// (a crude tension controller on the measured tensions) and returns every step's bits.
fn run(scenario: &Scenario, steps: usize) -> Vec<Vec<u64>> {
    let mut out = Vec::new();
    let plant = AnyPlant::from_scenario(scenario).expect("plant");
    match plant {
        AnyPlant::Sophia4(mut p) => {
            let r = p.info().drum_radius;
            let mut cmd = Command::torques([8.0 * r; 4]);
            for _ in 0..steps {
                let s = p.step(&cmd, 1e-3).expect("step");
                for (c, t) in cmd.motor_torque.iter_mut().zip(s.tension.iter()) {
                    *c = r * (8.0 + 0.2 * (8.0 - t));
                }
                out.push(bits(&p.true_state(), &s));
            }
        }
        AnyPlant::Shao(mut p) => {
            let cmd = Command::torques([0.01; 4]);
            for _ in 0..steps {
                let s = p.step(&cmd, 1e-3).expect("step");
                out.push(bits(&p.true_state(), &s));
            }
        }
        _ => panic!("not used here"),
    }
    out
}

#[test]
fn same_seed_same_bits_other_seed_other_bits() {
    let s = Scenario::load(common::scenario_path("centre-out-impaired")).expect("scenario");
    assert!(s.options.tension_sensor.is_some() && s.patient.noise_std > 0.0);
    let a = run(&s, 1500);
    let b = run(&s, 1500);
    assert_eq!(a, b, "replay differs");
    let mut other = s.clone();
    other.seed += 1;
    other.options.seed += 1;
    let c = run(&other, 1500);
    assert_ne!(a, c, "a different seed should change the noise");
}

#[test]
fn shoulder_replay_is_bit_identical() {
    let s = Scenario::load(common::scenario_path("shoulder-reach")).expect("scenario");
    assert_eq!(run(&s, 400), run(&s, 400));
}
