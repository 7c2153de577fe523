//! A slack cable never pushes: under random motor commands of up to 1.5 × the rated torque
//! (paying out hard, reeling in hard, and saturating), every tension is ≥ 0, a cable is slack
//! exactly when its geometric length does not exceed the paid-out length, a slack cable
//! carries exactly zero tension, and no drive delivers more than its rated torque.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_device::scenario::{PatientParams, PlantOptions};
use cdpr_sim::{
    Command, Initial, Patient, Plant, ShaoPlant, Sophia3Plant, Sophia4Plant, TrueState, WristPlant,
};
use proptest::prelude::*;

/// The slack rules, and the drives' saturation: no true motor torque beyond ± `rated`.
fn check<const N: usize, const M: usize>(
    s: &TrueState<N, M>,
    rated: f64,
) -> Result<(), TestCaseError> {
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
        prop_assert!(
            s.motor_torque[i].abs() <= rated * (1.0 + 1e-12),
            "cable {i}: motor torque {} beyond the rated {rated} N·m",
            s.motor_torque[i]
        );
    }
    Ok(())
}

/// Command sequences: each entry is a torque fraction of the rated torque in [-1, 1.5],
/// held for `hold` steps; one entry, at a random place, drives a random cable to a fraction
/// in [1.05, 1.5] for at least 10 steps, so every case saturates a drive.
type Sequence = (Vec<(Vec<f64>, usize)>, usize);

fn commands(m: usize) -> impl Strategy<Value = Sequence> {
    (
        prop::collection::vec((prop::collection::vec(-1.0f64..1.5, m), 1usize..40), 3..8),
        0usize..8,
        0..m,
        1.05f64..1.5,
        10usize..40,
    )
        .prop_map(move |(mut seq, at, cable, frac, hold)| {
            let at = at.min(seq.len());
            let mut c = seq[at.min(seq.len() - 1)].0.clone();
            c[cable] = frac;
            seq.insert(at, (c, hold));
            (seq, at)
        })
}

/// Runs `seq` on `plant` (the true motor torques checked every step), the saturating
/// entry `at` included: at its end that drive delivers its rated torque, not the command.
fn run_sequence<const N: usize, const M: usize, P: Plant<N, M>>(
    p: &mut P,
    (seq, at): &Sequence,
    rated: f64,
    command: impl Fn(&[f64]) -> Command<M>,
) -> Result<(), TestCaseError> {
    for (k, (frac, hold)) in seq.iter().enumerate() {
        let c = command(frac);
        for _ in 0..*hold {
            p.step(&c, 1e-3).expect("step");
            check(&p.true_state(), rated)?;
        }
        if k == *at {
            let s = p.true_state();
            for (i, f) in frac.iter().enumerate() {
                if *f > 1.0 {
                    // The 0.5 ms current loop has settled after 10 ms (e^-20).
                    prop_assert!(
                        (s.motor_torque[i] - rated).abs() <= 1e-6 * rated,
                        "cable {i} commanded {f} × rated, delivers {} N·m (rated {rated})",
                        s.motor_torque[i]
                    );
                }
            }
        }
    }
    Ok(())
}

fn torques<const M: usize>(frac: &[f64], rated: f64) -> Command<M> {
    Command::torques(std::array::from_fn(|i| frac[i] * rated))
}

proptest! {
    #![proptest_config(common::seed::config(256))]

    #[test]
    fn sophia4_slack_never_pushes(x in -0.2f64..0.2, y in -0.15f64..0.15, pre in 0.0f64..20.0, seq in commands(4)) {
        let d = common::device("sophia4");
        let mut p = Sophia4Plant::from_device(&d, &Initial::at_rest([x, y], pre), PlantOptions::default(), None).expect("plant");
        let rated = d.winch.rated_torque;
        run_sequence(&mut p, &seq, rated, |f| torques(f, rated))?;
    }

    #[test]
    fn sophia3_slack_never_pushes(x in -0.2f64..0.2, y in -0.15f64..0.15, seq in commands(3), target in -0.3f64..0.3) {
        let d = common::device("sophia3");
        let mut p = Sophia3Plant::from_device(&d, &Initial::at_rest([x, y], 5.0), PlantOptions::default(), None).expect("plant");
        let rated = d.winch.rated_torque;
        run_sequence(&mut p, &seq, rated, |f| {
            let mut c = torques::<3>(f, rated);
            c.slider_position = target;
            c
        })?;
    }

    #[test]
    fn shao_and_wrist_slack_never_pushes(seq in commands(4), seq_wrist in commands(3)) {
        let d = common::device("shao-config1");
        let mut p = ShaoPlant::from_device(&d, &Initial::at_rest([0.35, 0.5, 0.0], 0.5), PlantOptions::default(), None).expect("plant");
        let rated = d.winch.rated_torque;
        run_sequence(&mut p, &seq, rated, |f| torques(f, rated))?;
        let d = common::device("wrist-cdwp");
        let mut w = WristPlant::from_device(&d, &Initial::at_rest([0.1, -0.1], 2.0), PlantOptions::default(), None).expect("plant");
        let rated = d.winch.rated_torque;
        run_sequence(&mut w, &seq_wrist, rated, |f| torques(f, rated))?;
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

/// The slack cables of the 10-minute lockstep soak (docs/RELIABILITY.md) are physical: a
/// winch driven by a torque command can reel in no faster than its commanded tension
/// accelerates its own inertia, `a = T r² / J` (5 N on Sophia-4's drum: 8.5 m/s²). A handle
/// pushed towards an exit below that keeps the cable taut; pushed well above it, the cable
/// goes slack while its command is unchanged.
#[test]
fn a_pretensioned_cable_goes_slack_only_when_the_handle_outruns_its_drum() {
    let d = common::device("sophia4");
    let pre = 5.0;
    let reel_in_limit = pre * d.winch.drum_radius * d.winch.drum_radius / d.winch.inertia;
    assert!((reel_in_limit - 8.53).abs() < 0.01, "{reel_in_limit}");
    // Cable 1 runs from the handle at the centre to M1 (-0.20, -0.30).
    let towards_m1 = [-0.20 / 0.3606 * 0.1, -0.30 / 0.3606 * 0.1];
    let run = |push: f64| {
        let patient = Patient::new(
            PatientParams {
                max_force: push,
                stiffness: 1e5,
                damping: 0.0,
                passive_damping: 0.0,
                reach_time: 1e-3,
                ..PatientParams::healthy_planar()
            },
            vec![towards_m1],
            1,
        )
        .expect("patient");
        let mut p = Sophia4Plant::from_device(
            &d,
            &Initial::at_rest([0.0, 0.0], pre),
            PlantOptions::frictionless(),
            Some(patient),
        )
        .expect("plant");
        let hold = Command::torques([pre * d.winch.drum_radius; 4]);
        let (mut slack, mut min_t1, mut peak_a) = (0, f64::INFINITY, 0.0f64);
        let mut v0 = [0.0; 2];
        for _ in 0..60 {
            p.step(&hold, 1e-3).expect("step");
            let s = p.true_state();
            slack += usize::from(s.slack[0]);
            min_t1 = min_t1.min(s.tension[0]);
            let a =
                ((s.velocity[0] - v0[0]).powi(2) + (s.velocity[1] - v0[1]).powi(2)).sqrt() / 1e-3;
            peak_a = peak_a.max(a);
            v0 = s.velocity;
        }
        (slack, min_t1, peak_a)
    };
    // 2 N: the handle (0.8 kg, plus the drums' reflected inertia once the cables follow)
    // accelerates at ~2.5 m/s², with the cable mode's ringing on top.
    let (slack, min_t1, a) = run(2.0);
    println!(
        "push 2 N: peak acceleration {a:.1} m/s², cable 1 ≥ {min_t1:.2} N, {slack} periods slack"
    );
    assert!(a < reel_in_limit, "{a}");
    assert_eq!(
        slack, 0,
        "below the reel-in limit cable 1 stays taut (min {min_t1} N)"
    );
    assert!(min_t1 > 1.0, "and keeps tension: {min_t1} N");
    // 30 N: far beyond what 5 N can give cable 1's drum.
    let (slack, min_t1, a) = run(30.0);
    println!(
        "push 30 N: peak acceleration {a:.1} m/s², cable 1 ≥ {min_t1:.2} N, {slack} periods slack"
    );
    assert!(a > reel_in_limit, "{a}");
    assert!(slack > 0 && min_t1 == 0.0, "beyond it cable 1 goes slack");
}
