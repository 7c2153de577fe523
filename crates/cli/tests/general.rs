//! The general families (point mass, planar body, spatial body) through the `cdpr`
//! binary: `device show`, `kinematics`, `fk`, `solve`, and `session` refusing them.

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

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("not JSON")
}

const GENERAL: [(&str, &str, u64, u64); 3] = [
    ("suspended-8", "spatial-body", 6, 8),
    ("planar-4", "planar-body", 3, 4),
    ("arm-support-4", "point-mass", 3, 4),
];

#[test]
fn device_show_and_list_cover_the_general_families() {
    for (d, family, dof, cables) in GENERAL {
        let o = cdpr(&["device", "show", d]);
        assert!(o.status.success(), "{d}: {}", stderr(&o));
        let out = stdout(&o);
        assert!(
            out.contains(&format!("({family}, {dof} DOF, {cables} cables)")),
            "{out}"
        );
        assert!(out.contains("cable 1: anchor"), "{d}: {out}");
        assert!(out.contains("0 without kinematics"), "{d}: {out}");
        let v = json(&cdpr(&["device", "show", d, "--json"]));
        assert_eq!(v["family"], family);
        assert_eq!(v["grid_kinematics_failures"], 0);
        assert!(v["min_singular_value_of_w"].as_f64().unwrap() > 0.0);
        assert_eq!(v["workspace"]["kind"], "pose_box");
    }
    let out = stdout(&cdpr(&["device", "show", "suspended-8"]));
    assert!(
        out.contains("euler-xyz (CASPR's SPATIAL_EULER_XYZ): R = Rx(rx)·Ry(ry)·Rz(rz)"),
        "{out}"
    );
    assert!(out.contains("rx in [-5.0°, 5.0°]"), "{out}");
    let out = stdout(&cdpr(&["device", "list"]));
    for (d, family, _, _) in GENERAL {
        let line = out
            .lines()
            .find(|l| l.contains(&format!("{d}.toml")))
            .unwrap();
        assert!(line.contains(family) && !line.contains("INVALID"), "{line}");
    }
}

#[test]
fn six_dof_poses_are_metres_and_degrees_in_the_device_convention() {
    let v = json(&cdpr(&[
        "kinematics",
        "-d",
        "suspended-8",
        "-p",
        "0.1,-0.2,2,10,-5,3",
        "--json",
    ]));
    let pose: Vec<f64> = v["pose"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(&pose[..3], &[0.1, -0.2, 2.0]);
    for (got, deg) in pose[3..].iter().zip([10.0f64, -5.0, 3.0]) {
        assert!((got - deg.to_radians()).abs() < 1e-15);
    }
    assert_eq!(v["structure"].as_array().unwrap().len(), 6);
    assert_eq!(v["lengths"].as_array().unwrap().len(), 8);
    // Keys carry their units; the same pose.
    let k = json(&cdpr(&[
        "kinematics",
        "-d",
        "suspended-8",
        "-p",
        "x_m=0.1,y_m=-0.2,z_m=2,rx_deg=10,ry_deg=-5,rz_deg=3",
        "--json",
    ]));
    assert_eq!(k["lengths"], v["lengths"]);
    // Too few values name the six coordinates with their units.
    let o = cdpr(&["kinematics", "-d", "suspended-8", "-p", "0,0,2"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("x (m), y (m), z (m), rx (deg), ry (deg), rz (deg)"),
        "{e}"
    );
    // The help documents the convention.
    let h = stdout(&cdpr(&["kinematics", "--help"]));
    assert!(
        h.contains("x,y,z,rx,ry,rz") && h.contains("SPATIAL_EULER_XYZ"),
        "{h}"
    );
}

#[test]
fn fk_recovers_the_pose_of_the_inverse_kinematics() {
    for (d, pose) in [
        ("suspended-8", "0.3,-0.2,2.2,3,-2,4"),
        ("planar-4", "0.1,-0.15,12"),
        ("arm-support-4", "0.05,-0.1,0.3"),
    ] {
        let k = json(&cdpr(&["kinematics", "-d", d, "-p", pose, "--json"]));
        let lengths: Vec<String> = k["lengths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| format!("{:.12}", l.as_f64().unwrap()))
            .collect();
        let v = json(&cdpr(&["fk", "-d", d, "-l", &lengths.join(","), "--json"]));
        assert_eq!(v["converged"], true, "{d}: {v}");
        assert!(v["residual"].as_f64().unwrap() <= 1e-6);
        for (a, b) in v["pose"]
            .as_array()
            .unwrap()
            .iter()
            .zip(k["pose"].as_array().unwrap())
        {
            assert!(
                (a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-6,
                "{d}: {v} vs {k}"
            );
        }
        let o = cdpr(&["fk", "-d", d, "-l", &lengths.join(",")]);
        assert!(stdout(&o).contains("converged"), "{}", stdout(&o));
    }
    // Wrong count and bad values are errors with a reason.
    let o = cdpr(&["fk", "-d", "planar-4", "-l", "1,1,1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("has 3 values; this device has 4 cables"),
        "{}",
        stderr(&o)
    );
    let o = cdpr(&["fk", "-d", "planar-4", "-l", "1,1,nan,1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("length of cable 3"), "{}", stderr(&o));
    // Lengths no pose has: not converged, exit status 1.
    let o = cdpr(&["fk", "-d", "arm-support-4", "-l", "0.1,3,0.1,3"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).contains("NOT converged"), "{}", stdout(&o));
}

#[test]
fn solve_covers_the_general_families_with_core_and_reference_solvers() {
    for (d, pose) in [
        ("suspended-8", "0,0,2,0,0,0"),
        ("planar-4", "0.1,0,0"),
        ("arm-support-4", "0,0,0.3"),
    ] {
        let mut sums = Vec::new();
        for method in ["min-norm", "min-sum", "qp", "lp"] {
            let v = json(&cdpr(&[
                "solve", "-d", d, "-p", pose, "-m", method, "--json",
            ]));
            assert_eq!(v["feasible"], true, "{d} {method}: {v}");
            let t: Vec<f64> = v["tensions"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert!(v["residual"].as_f64().unwrap() < 1e-6, "{d} {method}: {v}");
            sums.push((
                method,
                t.iter().sum::<f64>(),
                t.iter().map(|x| x * x).sum::<f64>(),
            ));
        }
        // The core and the Clarabel reference agree on the optimum.
        let (_, _, n_core) = sums[0];
        let (_, _, n_ref) = sums[2];
        assert!(
            (n_core - n_ref).abs() <= 1e-5 * n_ref.max(1.0),
            "{d}: {sums:?}"
        );
        let (_, s_core, _) = sums[1];
        let (_, s_ref, _) = sums[3];
        assert!(
            (s_core - s_ref).abs() <= 1e-5 * s_ref.max(1.0),
            "{d}: {sums:?}"
        );
    }
    // A 6-D wrench on top of the load: force and moment keys with units.
    let v = json(&cdpr(&[
        "solve",
        "-d",
        "suspended-8",
        "-p",
        "0,0,2,0,0,0",
        "-w",
        "fx_n=0,fy_n=0,fz_n=900,mx_nm=0,my_nm=0,mz_nm=0",
        "--json",
    ]));
    assert_eq!(v["feasible"], true, "{v}");
}

#[test]
fn session_refuses_a_general_family_before_starting() {
    let out = std::env::temp_dir().join(format!("cdpr-general-session-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = cdpr(&[
        "session",
        "--device",
        "suspended-8",
        "--lockstep",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    for n in [
        "suspended-8.toml",
        "spatial-body",
        "no plant for this family",
        "planar, shao, wrist",
    ] {
        assert!(e.contains(n), "{e:?} lacks {n:?}");
    }
    assert!(!out.exists(), "the session created its output folder");
}
