//! The protective stop in closed loop, on every device and for every fault the closed loop can
//! provoke: the device must come to rest and hold its own load (IEC 80601-2-78's protective
//! stop), with every tension within its bounds.
//!
//! Each run starts the scenario's first reach and provokes the fault at the reach's peak speed
//! (halfway through it), or where the motion provokes it (workspace, overspeed). From the stop
//! on, the patient relaxes: no voluntary force (passive damping, tremor and noise remain), so
//! what holds the device is the device. Measured on the plant's true state:
//!
//! * **rise**: after the first 50 ms of the stop, by how much the speed ever exceeds the lowest
//!   it has been since (0 when it falls monotonically);
//! * **rest**: the first time the speed is below the stop's `rest_speed`, and the braking
//!   distance to there;
//! * **drift**: how far the device is 2 s after the stop from where it came to rest
//!   (≤ 5 mm planar, ≤ 1° shoulder and wrist).
//!
//! `cargo test --test protective_stop -- --nocapture` prints the table of docs/RELIABILITY.md.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly
#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x <= max)` fails on NaN too

use cdpr_controller::low::{Hold, State};
use cdpr_device::scenario::Scenario;
use cdpr_hil::rig::{AnyRig, Assist, Injection, LowOverrides, Period};

fn scenario(name: &str) -> Scenario {
    Scenario::load(format!(
        "{}/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// How a fault is provoked.
#[derive(Clone, Copy, Debug)]
enum Provoke {
    Inject(Injection),
    /// The workspace box's upper edge halfway along the reach.
    Workspace,
    /// The speed limit at half the reach's peak speed.
    Overspeed,
}

const FAULTS: [(&str, Provoke); 8] = [
    (
        "watchdog (high level silent)",
        Provoke::Inject(Injection::SilentHighLevel),
    ),
    ("emergency stop", Provoke::Inject(Injection::EmergencyStop)),
    (
        "non-finite command",
        Provoke::Inject(Injection::NonFiniteCommand),
    ),
    ("workspace", Provoke::Workspace),
    ("overspeed", Provoke::Overspeed),
    (
        "stale encoders (frozen readings)",
        Provoke::Inject(Injection::FrozenEncoders),
    ),
    (
        "encoder jump (10 000 counts)",
        Provoke::Inject(Injection::EncoderJump {
            cable: 0,
            counts: 10_000,
        }),
    ),
    (
        "kinematics (a cable slips 0.5 m/s)",
        Provoke::Inject(Injection::CableSlip {
            cable: 0,
            counts_per_period: 0,
        }),
    ),
];

const DEVICES: [(&str, &str); 4] = [
    ("Sophia-4", "centre-out-impaired"),
    ("Sophia-3", "sophia3-centre-out"),
    ("shoulder (config I)", "shoulder-home-config1"),
    ("wrist", "wrist-centre-out"),
];

/// One run's figures (SI: m or rad, m/s or rad/s).
#[derive(Clone, Debug)]
struct Stop {
    fault: String,
    /// The hold of the stop's first period and of its last.
    began: Hold,
    hold: Hold,
    detected_after: f64,
    speed_at_stop: f64,
    rise: f64,
    rest_after: Option<f64>,
    braking: f64,
    drift: f64,
    tensions_ok: bool,
    lowest: f64,
    highest: f64,
    /// At the end: |exerted − requested| (the open hold exerts the held load only).
    load_error: f64,
}

fn run(name: &str, provoke: Provoke, what: &str, quiet: bool, at_rest: bool) -> Stop {
    let mut s = scenario(name);
    if quiet {
        s.patient.tremor_amplitude = 0.0;
        s.patient.noise_std = 0.0;
    }
    let angular = cdpr_hil::rig::angular(&s.device);
    let target = s.targets[0].clone();
    let start = s.start.clone();
    let reach = s.patient.reach_time;
    let mut o = LowOverrides::default();
    let mut inject = None;
    // At the reach's peak speed, or resting at the target (in the dwell after the reach).
    let t_inject = if at_rest {
        reach + 0.5 * s.patient.dwell
    } else {
        0.5 * reach
    };
    match provoke {
        Provoke::Inject(Injection::CableSlip { cable, .. }) => {
            // 0.5 m/s of cable, in counts per 1 ms period.
            let counts = (0.5e-3 / s.device.winch.length_per_count()).ceil() as i64;
            inject = Some(Injection::CableSlip {
                cable,
                counts_per_period: counts,
            });
        }
        Provoke::Inject(i) => inject = Some(i),
        Provoke::Workspace => {
            let (_, hi, _, _) = cdpr_hil::rig::limits(&s.device);
            let mut hi = hi;
            hi[0] = 0.5 * (start[0] + target[0]);
            o.workspace_max = Some(hi);
            o.workspace_margin = Some(0.0);
        }
        Provoke::Overspeed => {
            let d = cdpr_hil::rig::AnyRig::new(&s, Assist::None)
                .unwrap()
                .distance(&start, &target);
            o.max_speed = Some(0.5 * 1.875 * d / reach);
        }
    }
    let mut rig = AnyRig::with_overrides(&s, Assist::Adaptive, &o).unwrap();
    if let Some(i) = inject {
        rig.inject(t_inject, i);
    }
    let lo = s.device.tension.f_min.max(s.pretension);
    let hi = s.device.tension.f_max;
    rig.set_target(&target);
    let speed = |p: &Period| p.true_velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut stop_at: Option<(f64, Period)> = None;
    let mut after: Vec<Period> = Vec::new();
    let (mut tensions_ok, mut lowest, mut highest) = (true, f64::INFINITY, 0.0f64);
    for _ in 0..((reach + 3.0) * 1000.0) as usize {
        let p = rig.step().unwrap();
        for f in &p.tensions {
            tensions_ok &= *f >= lo - 1e-9 && *f <= hi + 1e-9;
            lowest = lowest.min(*f);
            highest = highest.max(*f);
        }
        if stop_at.is_none() && matches!(p.state, State::SafeHold | State::Fault) {
            rig.set_impairment(1.0).unwrap();
            stop_at = Some((p.t, p.clone()));
        }
        if let Some((t0, _)) = &stop_at {
            if p.t > t0 + 2.0 + 1e-9 {
                break;
            }
            after.push(p);
        }
    }
    let (t0, first) = stop_at.unwrap_or_else(|| panic!("{name}: {provoke:?} did not stop"));
    // Every run's trace, for plots: target/protective-stop/<scenario>_<fault>.csv.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/protective-stop");
    std::fs::create_dir_all(&dir).unwrap();
    let mut csv = String::from("t_s,speed,hold,pose_true,pose_estimate,tensions_n\n");
    for p in &after {
        csv.push_str(&format!(
            "{:.4},{:.6},{},{:?},{:?},{:?}\n",
            p.t - t0,
            speed(p),
            p.hold.name(),
            p.true_pose,
            p.pose,
            p.tensions
        ));
    }
    let file: String = what
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    let variant = match (quiet, at_rest) {
        (true, false) => "quiet",
        (false, false) => "tremor",
        (_, true) => "at-rest",
    };
    std::fs::write(dir.join(format!("{name}_{file}_{variant}.csv")), csv).unwrap();
    let v0 = speed(&first);
    let rest_speed = s.device.control.stop.rest_speed;
    let mut rise: f64 = 0.0;
    let mut lowest_speed = f64::INFINITY;
    for p in after.iter().filter(|p| p.t >= t0 + 0.05 - 1e-9) {
        let v = speed(p);
        lowest_speed = lowest_speed.min(v);
        rise = rise.max(v - lowest_speed);
    }
    let rest = after.iter().find(|p| speed(p) < rest_speed);
    let last = after.last().unwrap();
    let (braking, drift, rest_after) = match rest {
        Some(r) => (
            rig.distance(&first.true_pose, &r.true_pose),
            rig.distance(&r.true_pose, &last.true_pose),
            Some(r.t - t0),
        ),
        None => (f64::NAN, f64::INFINITY, None),
    };
    let _ = angular;
    Stop {
        fault: format!("{:?}", first.fault),
        began: first.hold,
        hold: last.hold,
        detected_after: match provoke {
            Provoke::Inject(_) => t0 - t_inject,
            _ => f64::NAN,
        },
        speed_at_stop: v0,
        rise,
        rest_after,
        braking,
        drift,
        tensions_ok,
        lowest,
        highest,
        load_error: last
            .exerted
            .iter()
            .zip(&last.requested)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt(),
    }
}

/// Runs the fault matrix in one variant and returns the failures of what it asserts.
fn matrix(title: &str, quiet: bool, at_rest: bool, strict: bool) -> Vec<String> {
    println!("\n{title}\n");
    println!(
        "| device | fault | latched | stop | detected after | speed at stop | speed rise after 50 ms | at rest after | braking distance | drift at 2 s | tensions (N) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    for (device, name) in DEVICES {
        let s = scenario(name);
        let angular = cdpr_hil::rig::angular(&s.device);
        let (unit, k, vunit) = if angular {
            ("°", 180.0 / std::f64::consts::PI, "°/s")
        } else {
            ("mm", 1e3, "mm/s")
        };
        // After the first 50 ms the speed may rise by no more than the stop's rest speed
        // (below which the device counts as at rest).
        let rise_tol = s.device.control.stop.rest_speed;
        let drift_max = if angular { 1f64.to_radians() } else { 5e-3 };
        // Whether the load-holding tensions at the target hold the device there without
        // feedback (the model's prediction; the at-rest open holds below check it).
        let stable = AnyRig::new(&s, Assist::None)
            .unwrap()
            .open_hold_stable(&s.targets[0]);
        for (what, provoke) in FAULTS {
            if at_rest && !matches!(provoke, Provoke::Inject(_)) {
                continue;
            }
            let r = run(name, provoke, what, quiet, at_rest);
            // Sensing failed at the fault: the stop was open from its first period.
            let blind = r.began == Hold::Open;
            println!(
                "| {device} | {what} | {} | {} | {} | {:.1} {vunit} | {:.2} {vunit} | {} | {:.2} {unit} | {:.3} {unit} | {:.2}–{:.2}{} |",
                r.fault.trim_start_matches("Some(").trim_end_matches(')'),
                r.hold.name(),
                if r.detected_after.is_nan() {
                    "—".to_string()
                } else {
                    format!("{:.0} ms", r.detected_after * 1e3)
                },
                r.speed_at_stop * k,
                r.rise * k,
                r.rest_after
                    .map_or("never".into(), |t| format!("{:.0} ms", t * 1e3)),
                r.braking * k,
                r.drift * k,
                r.lowest,
                r.highest,
                if r.tensions_ok { "" } else { " OUT OF BOUNDS" },
            );
            let tag = format!("{title}: {device}, {what}");
            if !r.tensions_ok {
                failures.push(format!("{tag}: a tension left its bounds"));
            }
            // After one jump the stop ends in the open hold where the model says constant
            // tensions hold the device, else in the pose hold on the remaining encoders.
            if matches!(provoke, Provoke::Inject(Injection::EncoderJump { .. })) {
                let expected = if stable { Hold::Open } else { Hold::Pose };
                if r.hold != expected {
                    failures.push(format!(
                        "{tag}: the stop ends in {:?}, not {expected:?}",
                        r.hold
                    ));
                }
            }
            if r.hold == Hold::Open && !(r.load_error < 1e-6) {
                // Nothing fed back: the load held, nothing else exerted.
                failures.push(format!(
                    "{tag}: the open hold exerts {:.2e} beyond the load",
                    r.load_error
                ));
            }
            if blind {
                // At rest, a stale-sensing open hold keeps the device where it is exactly
                // where the model says constant tensions hold it (the wrist's hand falls
                // over: docs/RELIABILITY.md); both outcomes check the model. A slipping
                // cable corrupts the estimate before the fit's tolerance catches it, so
                // what the open hold keeps is already off; it is reported, not asserted.
                let stale = matches!(provoke, Provoke::Inject(Injection::FrozenEncoders));
                if at_rest && stale && !stable && r.drift <= drift_max {
                    failures.push(format!(
                        "{tag}: the model says constant tensions do not hold the device, yet it drifted only {:.3} {unit}",
                        r.drift * k
                    ));
                }
                if !(at_rest && stale && stable) {
                    continue;
                }
            }
            if !(r.drift <= drift_max) {
                failures.push(format!("{tag}: drift {:.3} {unit} at 2 s", r.drift * k));
            }
            if strict && !(r.rise <= rise_tol) {
                failures.push(format!(
                    "{tag}: the speed rose by {:.2} {vunit} after 50 ms",
                    r.rise * k
                ));
            }
        }
    }
    failures
}

/// The patient relaxes at the stop and has neither tremor nor noise: the device alone
/// decides the motion. Every stop with its sensing intact must brake with a speed that falls
/// monotonically after 50 ms (within the rest speed), come to rest and drift at most 5 mm or
/// 1° in 2 s; the open hold (failed sensing) must exert the held load and nothing else.
#[test]
fn the_protective_stop_holds_on_every_device_for_every_fault() {
    let f = matrix("quiet patient, fault at peak speed", true, false, true);
    assert!(f.is_empty(), "{}", f.join("\n"));
}

/// The same with the scenario's tremor and noise, which keep shaking the held device: the
/// drift and the bounds are asserted, the speed's rise (the tremor's) is reported.
#[test]
fn the_protective_stop_holds_against_tremor() {
    let f = matrix(
        "scenario patient (tremor, noise), fault at peak speed",
        false,
        false,
        false,
    );
    assert!(f.is_empty(), "{}", f.join("\n"));
}

/// Failed sensing while at rest at the target: the open hold keeps the load where it was
/// (on the devices whose constant-tension equilibrium is stable; the wrist's is not).
#[test]
fn the_open_hold_keeps_a_resting_device_where_it_is() {
    let f = matrix("quiet patient, fault at rest", true, true, false);
    assert!(f.is_empty(), "{}", f.join("\n"));
}
