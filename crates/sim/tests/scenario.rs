//! Scenario files: every file in `scenarios/` loads, builds its plant and runs.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_device::scenario::Scenario;
use cdpr_sim::{AnyPlant, Command, Plant};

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
