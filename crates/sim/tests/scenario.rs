//! Scenario files: every file in `scenarios/` loads, builds its plant and runs; bad files
//! are refused with the file, the field, the value and the allowed range.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use std::path::Path;

use cdpr_sim::{AnyPlant, Command, Plant, Scenario, ScenarioError};

/// 200 steps of 1 ms at motor torques `t`; every step's true state finite, every tension
/// finite and ≥ 0, and some cable taut at the end (the drives hold the pretension).
fn hold<const N: usize, const M: usize>(p: &mut impl Plant<N, M>, t: [f64; M], name: &str) {
    for k in 0..200 {
        p.step(&Command::torques(t), 1e-3).expect("step");
        let s = p.true_state();
        assert!(
            s.tension.iter().all(|f| f.is_finite() && *f >= 0.0),
            "{name}, step {k}: tensions {:?}",
            s.tension
        );
        assert!(
            s.pose
                .iter()
                .chain(s.velocity.iter())
                .all(|v| v.is_finite()),
            "{name}, step {k}: pose {:?}, velocity {:?}",
            s.pose,
            s.velocity
        );
    }
    let s = p.true_state();
    assert!(
        s.tension.iter().any(|f| *f > 0.0),
        "{name}: every cable slack while the drives hold the pretension: {:?}",
        s.tension
    );
}

#[test]
fn every_scenario_loads_builds_and_runs() {
    let mut n = 0;
    let dir = common::root().join("scenarios");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("scenarios dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    for path in paths {
        let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!s.targets.is_empty());
        let plant =
            AnyPlant::from_scenario(&s).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(plant.dof(), s.device.model.dof());
        assert_eq!(plant.cables(), s.device.model.cables());
        // 200 ms with the motors holding the pretension: no error, tensions stay finite
        // and non-negative, and so does the state.
        let r = s.device.winch.drum_radius;
        let t = r * s.pretension;
        let name = path.display().to_string();
        match plant {
            AnyPlant::Sophia3(mut p) => hold(&mut p, [t; 3], &name),
            AnyPlant::Sophia4(mut p) => hold(&mut p, [t; 4], &name),
            AnyPlant::Shao(mut p) => hold(&mut p, [t; 4], &name),
            AnyPlant::Wrist(mut p) => hold(&mut p, [t; 3], &name),
        }
        n += 1;
    }
    assert!(
        n >= 3,
        "expected at least the Sophia-4, shoulder and wrist scenarios"
    );
}

#[test]
fn centre_out_has_eight_targets_and_returns_to_centre() {
    let s = Scenario::load(common::scenario_path("centre-out-impaired")).expect("scenario");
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
    let w = Scenario::load(common::scenario_path("wrist-centre-out")).expect("scenario");
    assert!(
        (w.targets[0][0] - 30f64.to_radians()).abs() < 1e-12,
        "degrees are converted"
    );
}

fn parse(text: &str, device: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse(
        text,
        Path::new("scenarios/test.toml"),
        common::device(device),
    )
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
        matches!(e, ScenarioError::Syntax { .. }) && msg.contains("strength"),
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

    let e =
        Scenario::load(common::root().join("scenarios/does-not-exist.toml")).expect_err("missing");
    assert!(matches!(e, ScenarioError::Read { .. }));
}
