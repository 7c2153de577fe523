//! Scenario files: the exercise's targets and the defaults; bad files are refused with the
//! file, the field, the value and the allowed range.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::path::{Path, PathBuf};

use cdpr_device::scenario::Scenario;
use cdpr_device::{Device, FileError};

/// The repository root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Loads `devices/<name>.toml`.
fn load_device(name: &str) -> Device {
    Device::load(root().join("devices").join(format!("{name}.toml"))).expect("device file loads")
}

/// Path of `scenarios/<name>.toml`.
fn scenario_path(name: &str) -> PathBuf {
    root().join("scenarios").join(format!("{name}.toml"))
}

#[test]
fn centre_out_has_eight_targets_and_returns_to_centre() {
    let s = Scenario::load(scenario_path("centre-out-impaired")).expect("scenario");
    assert_eq!(s.device.name, "Sophia-4");
    assert_eq!(s.targets.len(), 16);
    assert!((s.patient.strength() - 0.3).abs() < 1e-12);
    for (k, t) in s.targets.iter().enumerate() {
        if k % 2 == 1 {
            assert_eq!(t, &vec![0.0, 0.0]);
        } else {
            let a = std::f64::consts::TAU * (k / 2) as f64 / 8.0;
            assert!((t[0] - 0.1 * a.cos()).abs() < 1e-12 && (t[1] - 0.1 * a.sin()).abs() < 1e-12);
        }
    }
    let w = Scenario::load(scenario_path("wrist-centre-out")).expect("scenario");
    assert!(
        (w.targets[0][0] - 30f64.to_radians()).abs() < 1e-12,
        "degrees are converted"
    );
}

fn parse(text: &str, device: &str) -> Result<Scenario, FileError> {
    Scenario::parse(text, Path::new("scenarios/test.toml"), load_device(device))
}

const GOOD: &str = r#"
name = "t"
device = "../devices/sophia4.toml"
seed = 1
duration_s = 10.0
[patient]
impairment = 0.5
stiffness = 100.0
damping = 10.0
max_force = 20.0
reach_time_s = 1.0
dwell_s = 1.0
[exercise]
kind = "centre_out"
centre_m = [0.0, 0.0]
radius_m = 0.1
"#;

#[test]
fn good_text_parses_with_defaults() {
    let s = parse(GOOD, "sophia4").expect("parses");
    assert_eq!(s.targets.len(), 16);
    assert_eq!(s.pretension, 5.0, "defaults to f_min");
    assert_eq!(s.options.seed, 1);
}

#[test]
fn errors_name_file_field_value_and_range() {
    let e = parse(
        &GOOD.replace("impairment = 0.5", "impairment = 1.5"),
        "sophia4",
    )
    .expect_err("out of range");
    let msg = e.to_string();
    assert!(
        msg.contains("scenarios/test.toml")
            && msg.contains("patient.impairment")
            && msg.contains("1.5")
            && msg.contains("[0, 1]"),
        "{msg}"
    );

    let e = parse(
        &GOOD.replace("dwell_s = 1.0", "dwell_s = 1.0\nstrength = 3"),
        "sophia4",
    )
    .expect_err("unknown");
    let msg = e.to_string();
    assert!(
        matches!(e, FileError::Syntax { .. }) && msg.contains("strength"),
        "{msg}"
    );

    let e =
        parse(&GOOD.replace("radius_m = 0.1", "radius_m = 0.5"), "sophia4").expect_err("outside");
    let msg = e.to_string();
    assert!(
        msg.contains("centre-out target 1") && msg.contains("0.5") && msg.contains("workspace"),
        "{msg}"
    );

    let e = parse(&GOOD.replace("seed = 1", "seed = -4"), "sophia4").expect_err("seed");
    assert!(e.to_string().contains("`seed` = -4"), "{e}");

    let e = parse(GOOD, "wrist-cdwp").expect_err("units");
    let msg = e.to_string();
    assert!(
        msg.contains("exercise.centre_m") && msg.contains("centre_deg"),
        "{msg}"
    );

    let e = parse(
        &GOOD.replace("centre_m = [0.0, 0.0]", "centre_m = [0.0, 0.0, 0.0]"),
        "sophia4",
    )
    .expect_err("dims");
    assert!(e.to_string().contains("2 values (x, y)"), "{e}");

    let e = parse(&GOOD.replace("\"centre_out\"", "\"spiral\""), "sophia4").expect_err("kind");
    assert!(
        e.to_string().contains("\"centre_out\" or \"sequence\""),
        "{e}"
    );

    let e = parse(&format!("{GOOD}\n[plant]\nsubsteps = 0\n"), "sophia4").expect_err("substeps");
    assert!(
        e.to_string().contains("plant.substeps") && e.to_string().contains("[1, 10000]"),
        "{e}"
    );

    let e = Scenario::load(root().join("scenarios/does-not-exist.toml")).expect_err("missing");
    assert!(matches!(e, FileError::Read { .. }));
}

#[test]
fn ranges_are_given_in_the_file_units() {
    let e = parse(&GOOD.replace("damping = 10.0", "damping = -1.0"), "sophia4")
        .expect_err("negative damping");
    assert!(
        e.to_string().contains(
            "scenarios/test.toml: field `patient.damping` = -1 is out of range; allowed: [0, 10000] N·s/m"
        ),
        "{e}"
    );
}

#[test]
fn a_bad_device_file_is_named_through_the_scenario() {
    let dir = std::env::temp_dir().join(format!("cdpr-device-scenario-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let path = dir.join("s.toml");
    std::fs::write(
        &path,
        GOOD.replace("../devices/sophia4.toml", "missing.toml"),
    )
    .expect("scenario written");
    let e = Scenario::load(&path).expect_err("no device file");
    std::fs::remove_dir_all(&dir).ok();
    let msg = e.to_string();
    assert!(
        matches!(&e, FileError::Device { device, .. } if matches!(**device, FileError::Read { .. })),
        "{msg}"
    );
    assert!(
        msg.contains("s.toml: field `device`: ") && msg.contains("missing.toml: cannot open"),
        "{msg}"
    );
    assert_eq!(e.path(), path);
}
