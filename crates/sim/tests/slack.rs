//! A slack cable never pushes: under random motor commands (including paying out hard),
//! every tension is ≥ 0, a cable is slack exactly when its geometric length does not exceed
//! the paid-out length, and a slack cable carries exactly zero tension.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use proptest::prelude::*;
use sim::{
    Command, Initial, Patient, PatientParams, Plant, PlantOptions, ShaoPlant, Sophia3Plant,
    Sophia4Plant, TrueState, WristPlant,
};

fn check<const N: usize, const M: usize>(s: &TrueState<N, M>) -> Result<(), TestCaseError> {
    for i in 0..M {
        prop_assert!(s.tension[i] >= 0.0, "cable {i} pushes: {:?}", s.tension);
        prop_assert_eq!(
            s.slack[i],
            s.cable_length[i] <= s.paid_out[i],
            "slack flag of cable {}",
            i
        );
        if s.slack[i] {
            prop_assert_eq!(s.tension[i], 0.0);
        }
    }
    Ok(())
}

/// Command sequences: each entry is a torque fraction of the rated torque in [-1, 1.5]
/// (beyond 1 tests saturation too), held for `hold` steps.
fn commands(m: usize) -> impl Strategy<Value = Vec<(Vec<f64>, usize)>> {
    prop::collection::vec((prop::collection::vec(-1.0f64..1.5, m), 1usize..40), 3..8)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn sophia4_slack_never_pushes(x in -0.2f64..0.2, y in -0.15f64..0.15, pre in 0.0f64..20.0, seq in commands(4)) {
        let d = common::device("sophia4");
        let mut p = Sophia4Plant::from_device(&d, &Initial::at_rest([x, y], pre), PlantOptions::default(), None).expect("plant");
        let rated = d.winch.rated_torque;
        for (frac, hold) in &seq {
            let mut t = [0.0; 4];
            for (ti, f) in t.iter_mut().zip(frac) { *ti = f * rated * 0.05; }
            for _ in 0..*hold {
                p.step(&Command::torques(t), 1e-3).expect("step");
                let s = p.true_state();
                check(&s)?;
            }
        }
    }

    #[test]
    fn sophia3_slack_never_pushes(x in -0.2f64..0.2, y in -0.15f64..0.15, seq in commands(3), target in -0.3f64..0.3) {
        let d = common::device("sophia3");
        let mut p = Sophia3Plant::from_device(&d, &Initial::at_rest([x, y], 5.0), PlantOptions::default(), None).expect("plant");
        for (frac, hold) in &seq {
            let mut c = Command::<3>::zero();
            for (ti, f) in c.motor_torque.iter_mut().zip(frac) { *ti = f * d.winch.rated_torque * 0.05; }
            c.slider_position = target;
            for _ in 0..*hold {
                p.step(&c, 1e-3).expect("step");
                check(&p.true_state())?;
            }
        }
    }

    #[test]
    fn shao_and_wrist_slack_never_pushes(seq in commands(4)) {
        let d = common::device("shao-config1");
        let mut p = ShaoPlant::from_device(&d, &Initial::at_rest([0.35, 0.5, 0.0], 0.5), PlantOptions::default(), None).expect("plant");
        let dw = common::device("wrist-cdwp");
        let mut w = WristPlant::from_device(&dw, &Initial::at_rest([0.1, -0.1], 2.0), PlantOptions::default(), None).expect("plant");
        for (frac, hold) in seq.iter().take(4) {
            let mut t = [0.0; 4];
            for (ti, f) in t.iter_mut().zip(frac) { *ti = f * 0.02; }
            let tw = [frac[0] * 0.02, frac[1] * 0.02, frac[2] * 0.02];
            for _ in 0..(*hold).min(15) {
                p.step(&Command::torques(t), 1e-3).expect("step");
                check(&p.true_state())?;
                w.step(&Command::torques(tw), 1e-3).expect("step");
                check(&w.true_state())?;
            }
        }
    }
}

#[test]
fn paying_out_makes_cables_slack_and_the_handle_moves_as_if_free() {
    // All motors pay out while a patient pushes the handle from rest: every cable goes
    // slack, and the handle moves exactly (bit for bit) as in a plant whose cables are cut:
    // the slack cables exert no force at all.
    let d = common::device("sophia4");
    let opts = PlantOptions::default();
    let init = Initial::at_rest([0.0, 0.0], 0.0);
    let patient =
        || Patient::new(PatientParams::healthy_planar(), vec![[0.12, 0.08]], 3).expect("patient");
    let mut p = Sophia4Plant::from_device(&d, &init, opts, Some(patient())).expect("plant");
    let mut free = Sophia4Plant::from_device(
        &d,
        &init,
        PlantOptions {
            detach_cables: true,
            ..opts
        },
        Some(patient()),
    )
    .expect("plant");
    let out = Command::torques([-d.winch.rated_torque; 4]);
    for _ in 0..600 {
        p.step(&out, 1e-3).expect("step");
        free.step(&out, 1e-3).expect("step");
        let s = p.true_state();
        assert!(
            s.slack.iter().all(|v| *v),
            "all slack: {:?} {:?} {:?}",
            s.slack,
            s.cable_length,
            s.paid_out
        );
        assert_eq!(s.pose, free.true_state().pose);
    }
    let s = p.true_state();
    assert!(
        s.pose[0] > 0.05,
        "the patient moved the handle: {:?}",
        s.pose
    );
}
