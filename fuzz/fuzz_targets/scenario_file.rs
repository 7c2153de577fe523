//! The scenario-file parser (`cdpr_device::Scenario::parse`, `scenarios/*.toml`) on arbitrary
//! text, seeded with the real scenario files. The device is the one the text names
//! (`device = "../devices/<name>.toml"`), else one chosen by the input's length.
//!
//! Promises checked on every scenario that parses: its numbers are finite and in range
//! (duration, pretension within the device's bounds, start and targets with the device's
//! pose length), and a plant built from it (`cdpr_sim::AnyPlant::from_scenario`, what the
//! session's plant process does) either is refused with an error or steps without a crash
//! and reports finite sensor readings.

#![no_main]

use std::path::Path;

use cdpr_fuzz::{DEVICE_FILES, devices};
use libfuzzer_sys::fuzz_target;
use cdpr_sim::{AnyPlant, Command, Plant};
use cdpr_device::scenario::Scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let index = DEVICE_FILES
        .iter()
        .position(|(name, _)| text.contains(&format!("{name}.toml")))
        .unwrap_or(data.len() % DEVICE_FILES.len());
    let device = devices()[index].clone();
    let Ok(s) = Scenario::parse(text, Path::new("fuzz.toml"), device) else {
        return;
    };
    let n = s.device.model.pose_coords().len();
    assert!(
        s.duration.is_finite() && s.duration > 0.0,
        "duration {}",
        s.duration
    );
    assert!(
        s.pretension.is_finite() && 0.0 <= s.pretension && s.pretension <= s.device.tension.f_max,
        "pretension {} outside [0, {}]",
        s.pretension,
        s.device.tension.f_max
    );
    assert!(!s.targets.is_empty(), "a scenario without targets");
    for p in std::iter::once(&s.start).chain(s.targets.iter()) {
        assert!(
            p.len() == n && p.iter().all(|v| v.is_finite()),
            "pose {p:?} for a {n}-coordinate device"
        );
    }
    let Ok(plant) = AnyPlant::from_scenario(&s) else {
        return;
    };
    let rated = s.device.winch.rated_torque;
    match plant {
        AnyPlant::Sophia3(p) => run(p, rated),
        AnyPlant::Sophia4(p) => run(p, rated),
        AnyPlant::Shao(p) => run(p, rated),
        AnyPlant::Wrist(p) => run(p, rated),
    }
});

/// Two control periods at 1 kHz: motors off, then every motor at its rated torque.
fn run<P: Plant<N, M>, const N: usize, const M: usize>(mut p: P, rated: f64) {
    for cmd in [Command::zero(), Command::torques([rated; M])] {
        match p.step(&cmd, 1e-3) {
            Ok(s) => assert!(
                s.time.is_finite() && s.tension.iter().all(|v| v.is_finite()),
                "non-finite sensor readings {s:?}"
            ),
            Err(_) => return,
        }
    }
}
