//! Closed-loop tests: the controller crate's loops against the sim plants, in process, with
//! no IPC (`cdpr_hil::rig`). Every step of every test checks that the commanded tensions stay in
//! `[f_min, f_max]`.
//!
//! Figures are printed (run with `--nocapture`) and the wall traces are written as CSV to
//! `target/closed-loop/` (`cdpr wall` draws them, paper figs 7 and 8).

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::path::PathBuf;

use cdpr_controller::low::{Hold, Saturation, State};
use cdpr_core::planar::Sophia4;
use cdpr_device::device::Model;
use cdpr_device::scenario::Scenario;
use cdpr_hil::rig::{Assist, Record, Rig};
use cdpr_sim::{Plant, Sophia4Plant};
use nalgebra::SVector;

fn scenario() -> Scenario {
    Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/centre-out-impaired.toml"
    ))
    .unwrap()
}

fn rig(s: &Scenario, assist: Assist) -> Rig<Sophia4Plant, Sophia4, 2, 4> {
    let Model::Planar4(robot) = s.device.model else {
        panic!("not Sophia-4")
    };
    let plant = match cdpr_sim::AnyPlant::from_scenario(s).unwrap() {
        cdpr_sim::AnyPlant::Sophia4(p) => p,
        _ => panic!("not a Sophia-4 plant"),
    };
    Rig::new(s, plant, robot, assist, 1000.0).unwrap()
}

/// One step, with the bounds check every closed-loop test makes.
fn step(r: &mut Rig<Sophia4Plant, Sophia4, 2, 4>, s: &Scenario) -> Record<2, 4> {
    let rec = r.step().unwrap();
    let lo = s.device.tension.f_min.max(s.pretension);
    for t in rec.low.tensions.iter() {
        assert!(
            *t >= lo - 1e-9 && *t <= s.device.tension.f_max + 1e-9,
            "commanded tension {t} outside [{lo}, {}]",
            s.device.tension.f_max
        );
    }
    rec
}

fn out_dir() -> PathBuf {
    let d = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/target/closed-loop"));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn wall_force_scaling_keeps_direction_and_clamping_does_not() {
    let s = scenario();
    let scaled = cdpr_hil::rig::wall_trace(&s, Saturation::ScaleAssistance).unwrap();
    let clamped = cdpr_hil::rig::wall_trace(&s, Saturation::Clamp).unwrap();
    for (trace, name) in [(&scaled, "wall_scaled.csv"), (&clamped, "wall_clamped.csv")] {
        let lo = s.device.tension.f_min.max(s.pretension);
        for p in &trace.samples {
            for t in p.commanded {
                assert!(
                    t >= lo - 1e-9 && t <= s.device.tension.f_max + 1e-9,
                    "commanded tension {t}"
                );
            }
        }
        std::fs::write(out_dir().join(name), trace.csv()).unwrap();
    }
    let (scaled_err, scaled_fx, n1) = (
        scaled.worst_direction_error_deg,
        scaled.max_unwanted_fx,
        scaled.saturated_periods,
    );
    let (clamped_err, clamped_fx, n2) = (
        clamped.worst_direction_error_deg,
        clamped.max_unwanted_fx,
        clamped.saturated_periods,
    );
    println!(
        "wall, force scaling: {n1} saturated periods, worst direction error {scaled_err:.3}°, largest |fx| {scaled_fx:.2} N"
    );
    println!(
        "wall, per-cable clamp: {n2} saturated periods, worst direction error {clamped_err:.3}°, largest |fx| {clamped_fx:.2} N"
    );
    assert!(
        n1 > 100 && n2 > 100,
        "the cables must actually saturate ({n1}, {n2} periods)"
    );
    assert!(
        scaled_err < 1.0,
        "with force scaling the direction error stays below 1°: {scaled_err}°"
    );
    assert!(
        clamped_err > 1.0,
        "without it the error grows past 1°: {clamped_err}°"
    );
    assert!(
        clamped_fx > 2.0 * scaled_fx.max(0.5),
        "an unwanted x force appears without scaling"
    );
}

/// Runs the centre-out exercise; returns per-reach final errors (m) and mean assistance (N).
fn centre_out(raise_strength_after: Option<usize>, assist: Assist) -> (Vec<f64>, Vec<f64>) {
    let s = scenario();
    let mut r = rig(&s, assist);
    let per_reach = ((s.patient.reach_time + s.patient.dwell) * 1000.0) as usize;
    let (mut errors, mut assist) = (Vec::new(), Vec::new());
    for (m, t) in s.targets.iter().enumerate() {
        if raise_strength_after == Some(m) {
            r.plant.patient_mut().unwrap().set_impairment(0.0).unwrap();
        }
        let target = SVector::<f64, 2>::from_iterator(t.iter().copied());
        r.set_target(target);
        let mut sum = 0.0;
        let mut last = None;
        for _ in 0..per_reach {
            let rec = step(&mut r, &s);
            assert_eq!(
                rec.low.state,
                State::Running,
                "reach {m}: {:?}",
                rec.low.fault
            );
            sum += rec.high.map_or(0.0, |h| h.assistance);
            last = Some(rec);
        }
        let rec = last.unwrap();
        errors.push((SVector::<f64, 2>::from(rec.truth.pose) - target).norm());
        assist.push(sum / per_reach as f64);
    }
    (errors, assist)
}

#[test]
fn impaired_patient_completes_centre_out_and_assistance_fades_when_strength_returns() {
    let (errors, assist) = centre_out(None, Assist::Adaptive);
    let (unassisted, _) = centre_out(None, Assist::None);
    let worst = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    println!(
        "centre-out, strength 30%: worst final error {:.2} mm with the adaptive controller, {:.2} mm with gravity compensation only",
        worst(&errors) * 1e3,
        worst(&unassisted) * 1e3
    );
    assert!(
        worst(&errors) < worst(&unassisted),
        "assistance must help the impaired patient"
    );
    println!(
        "centre-out, strength 30%: final errors (mm) {:?}",
        errors
            .iter()
            .map(|e| (e * 1e4).round() / 10.0)
            .collect::<Vec<_>>()
    );
    println!(
        "  mean assistance per reach (N) {:?}",
        assist
            .iter()
            .map(|a| (a * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
    assert_eq!(errors.len(), 16);
    for (i, e) in errors.iter().enumerate() {
        assert!(
            *e < 0.005,
            "reach {i}: final error {:.2} mm ≥ 5 mm",
            e * 1e3
        );
    }
    // Strength back to 100% after the first 8 reaches.
    let (_, assist_raised) = centre_out(Some(8), Assist::Adaptive);
    let before: f64 = assist_raised[4..8].iter().sum::<f64>() / 4.0;
    let after: f64 = assist_raised[12..16].iter().sum::<f64>() / 4.0;
    let same_tail: f64 = assist[12..16].iter().sum::<f64>() / 4.0;
    println!(
        "  strength raised after reach 8: mean assistance over reaches 5-8 {before:.2} N, over 13-16 {after:.2} N (still impaired: {same_tail:.2} N)"
    );
    assert!(
        after < before,
        "assistance must fall once the patient is strong ({before:.2} -> {after:.2} N)"
    );
    assert!(
        after < same_tail,
        "and fall below what the impaired patient still gets ({after:.2} vs {same_tail:.2} N)"
    );
}

#[test]
fn low_level_is_in_safehold_within_3_periods_when_the_high_level_stops() {
    let s = scenario();
    let mut r = rig(&s, Assist::Adaptive);
    r.set_target(SVector::<f64, 2>::new(0.1, 0.0));
    for _ in 0..500 {
        assert_eq!(step(&mut r, &s).low.state, State::Running);
    }
    r.high_alive = false;
    let mut periods = 0;
    loop {
        periods += 1;
        let rec = step(&mut r, &s);
        if rec.low.state == State::SafeHold {
            assert_ne!(rec.low.hold, Hold::None, "SafeHold is a protective stop");
            break;
        }
        assert!(
            periods < 3,
            "still {:?} after {periods} periods",
            rec.low.state
        );
    }
    println!("SafeHold after {periods} silent periods");
    assert!(periods <= 3);
    // The cables stay taut and the handle stays put while nobody commands.
    for _ in 0..2000 {
        let rec = step(&mut r, &s);
        assert_eq!(rec.low.state, State::SafeHold);
        assert!(
            rec.truth.slack.iter().all(|s| !s),
            "a cable went slack in SafeHold"
        );
    }
}

/// A 20 ms push of `push` N on the handle at rest at the target (-70.7, 70.7) mm: the peak
/// true speed (m/s) in the first 0.5 s and 1.5–2 s after, and the cable-periods slack.
fn push_response(s: &Scenario, push: f64) -> (f64, f64, usize) {
    let mut r = rig(s, Assist::Adaptive);
    let target = SVector::<f64, 2>::new(-0.0707, 0.0707);
    r.set_target(target);
    for _ in 0..3000 {
        step(&mut r, s);
    }
    // Along M2–M4, the direction that oscillated in the 10-minute soak (docs/RELIABILITY.md).
    r.extra = SVector::<f64, 2>::new(0.74, -0.67) * push;
    for _ in 0..20 {
        step(&mut r, s);
    }
    r.extra = SVector::zeros();
    let (mut early, mut late, mut slack) = (0.0f64, 0.0f64, 0);
    for k in 0..2000 {
        let rec = step(&mut r, s);
        assert_eq!(rec.low.state, State::Running, "{:?}", rec.low.fault);
        let v = SVector::<f64, 2>::from(rec.truth.velocity).norm();
        if k < 500 {
            early = early.max(v);
        } else if k >= 1500 {
            late = late.max(v);
        }
        slack += rec.truth.slack.iter().filter(|x| **x).count();
    }
    (early, late, slack)
}

/// The adaptive assistance with the plant's drum inertia (J/r² ≈ 0.59 kg per drum, about
/// 1.2 kg along any direction, on a 0.8 kg handle): the assisted handle must be damped. With Kd = 8 N·s/m the loop's ~4 Hz
/// mode had negative damping (ζ ≈ −0.05 on a frictionless table), held only by the table's
/// Coulomb friction at small amplitudes: a push grew into a limit cycle with slack cables
/// (the 10-minute lockstep soak's kinematics fault at t = 511.677 s).
#[test]
fn adaptive_assistance_damps_a_push_at_the_target() {
    let s = scenario();
    // A 10 N push for 20 ms, the table as in the scenario.
    let (early, late, slack) = push_response(&s, 10.0);
    println!(
        "push 10 N × 20 ms at (-70.7, 70.7) mm: peak speed {:.0} mm/s in the first 0.5 s, {:.1} mm/s 1.5–2 s after; {slack} cable-periods slack",
        early * 1e3,
        late * 1e3
    );
    assert!(
        late < 0.1 * early,
        "the push must die out: {early:.3} -> {late:.3} m/s"
    );
    assert_eq!(slack, 0, "no cable may go slack after a 10 N push");
    // Without Coulomb friction (and without tremor and noise, which would keep a lightly
    // damped mode ringing), the loop itself must be damped: a 2 N push.
    let mut f = s.clone();
    f.options.coulomb_friction = 0.0;
    f.patient.tremor_amplitude = 0.0;
    f.patient.noise_std = 0.0;
    let (early, late, _) = push_response(&f, 2.0);
    println!(
        "frictionless table, push 2 N × 20 ms: peak speed {:.1} mm/s in the first 0.5 s, {:.2} mm/s 1.5–2 s after",
        early * 1e3,
        late * 1e3
    );
    assert!(
        late < 0.1 * early,
        "the loop must be damped without friction: {early:.4} -> {late:.4} m/s"
    );
}
