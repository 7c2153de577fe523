//! End-to-end tests of the `cdpr` binary.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::process::{Command, Output};

fn cdpr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("cannot run cdpr")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn device_show_works_for_every_device() {
    for d in [
        "sophia4",
        "sophia3",
        "shao-config1",
        "shao-config2",
        "wrist-cdwp",
    ] {
        let o = cdpr(&["device", "show", d]);
        assert!(o.status.success(), "{d}: {}", stderr(&o));
        let out = stdout(&o);
        assert!(out.contains("tensions: f_min"), "{d}: {out}");
        assert!(out.contains("0 without kinematics"), "{d}: {out}");
        let o = cdpr(&["device", "show", d, "--json"]);
        let v: serde_json::Value =
            serde_json::from_slice(&o.stdout).expect("device show --json is not JSON");
        assert_eq!(v["grid_kinematics_failures"], 0);
        assert!(v["min_singular_value_of_w"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn kinematics_json_matches_the_library() {
    let o = cdpr(&[
        "kinematics",
        "--device",
        "sophia4",
        "--pose",
        "0.1,-0.05",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Cable 3 runs from (0.1, -0.05) to the exit M3 at (0.45, 0.30).
    let l3 = v["lengths"][2].as_f64().unwrap();
    assert!((l3 - (0.35f64.powi(2) + 0.35f64.powi(2)).sqrt()).abs() < 1e-12);
    let w = v["structure"].as_array().unwrap();
    assert_eq!(w.len(), 2);
    assert_eq!(w[0].as_array().unwrap().len(), 4);

    // Degrees on the command line become radians in the output.
    let o = cdpr(&[
        "kinematics",
        "-d",
        "shao-config1",
        "-p",
        "alpha_deg=30,beta_deg=-45",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let a = v["pose"][0].as_f64().unwrap();
    assert!((a - 30f64.to_radians()).abs() < 1e-15);
    assert_eq!(v["structure"].as_array().unwrap().len(), 3);
}

#[test]
fn bad_input_is_an_error_with_a_reason_not_a_panic() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["kinematics", "-d", "sophia4", "-p", "0.1"],
            "needs 2: x (m), y (m)",
        ),
        (
            &["kinematics", "-d", "sophia4", "-p", "0.1,abc"],
            "`abc` is not a number",
        ),
        (
            &["kinematics", "-d", "sophia4", "-p", "0.1,inf"],
            "not finite",
        ),
        (
            &["kinematics", "-d", "wrist-cdwp", "-p", "theta_z_deg=3"],
            "allowed keys: theta_x_deg",
        ),
        (
            &["kinematics", "-d", "sophia4", "-p", "0.2,-0.3"],
            "cable 2 has zero length",
        ),
        (
            &["kinematics", "-d", "nonexistent", "-p", "0,0"],
            "no device file `nonexistent`",
        ),
    ];
    for (args, needle) in cases {
        let o = cdpr(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn help_explains_units() {
    let o = cdpr(&["kinematics", "--help"]);
    let h = stdout(&o);
    for needle in ["degrees", "in m", "N·m", "--json"] {
        assert!(
            h.contains(needle),
            "kinematics --help lacks {needle:?}:\n{h}"
        );
    }
    let o = cdpr(&["--help"]);
    assert!(stdout(&o).contains("SI"));
}

#[test]
fn solve_json_is_feasible_and_exact_and_matches_the_reference() {
    let o = cdpr(&["solve", "-d", "shao-config1", "-p", "10,20", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["feasible"], true);
    assert!(v["residual"].as_f64().unwrap() < 1e-9);
    let core: Vec<f64> = v["tensions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let o = cdpr(&[
        "solve",
        "-d",
        "shao-config1",
        "-p",
        "10,20",
        "--method",
        "qp",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let qp: Vec<f64> = v["tensions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (a, b) in core.iter().zip(&qp) {
        assert!(
            (a - b).abs() < 1e-6 * (1.0 + b.abs()),
            "core {core:?} vs Clarabel {qp:?}"
        );
    }
    // Beyond f_max: infeasible with a reason, or scaled down with --scale.
    let o = cdpr(&[
        "solve", "-d", "sophia4", "-p", "0,0.1", "-w", "0,400", "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["feasible"], false);
    assert!(v["reason"].as_str().unwrap().contains("f_max"));
    let o = cdpr(&[
        "solve", "-d", "sophia4", "-p", "0,0.1", "-w", "0,400", "--scale", "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let s = v["scale"].as_f64().unwrap();
    assert!(v["feasible"] == true && s > 0.0 && s < 1.0, "{v}");
}

#[test]
fn solve_poses_file_prints_one_line_per_pose_and_reports_bad_poses_in_place() {
    let dir = std::env::temp_dir().join(format!("cdpr-solve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("poses.csv");
    std::fs::write(&f, "# x, y [, fx, fy]\n0,0\n0.1,0.1,3,4\n0.2,-0.3\n").unwrap();
    let o = cdpr(&[
        "solve",
        "-d",
        "sophia4",
        "--poses",
        f.to_str().unwrap(),
        "--json",
    ]);
    // Exit status 1: one of the poses is infeasible (all are still reported).
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = stdout(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[0]["feasible"], true);
    assert_eq!(lines[1]["feasible"], true);
    assert_eq!(
        lines[2]["feasible"], false,
        "the handle on an exit has a zero-length cable"
    );
    assert!(lines[2]["reason"].as_str().unwrap().contains("zero length"));
}
