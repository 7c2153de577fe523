//! The general families (point mass, planar body, spatial body) through the `cdpr`
//! binary: `device show`, `kinematics`, `fk`, `solve`, `workspace`, `index margin`, and
//! `session`, `atlas` and `optimize` refusing them.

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

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("cdpr-general-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Rows of a workspace CSV: the header's names and one map per row.
fn csv_rows(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn workspace_of_the_suspended_robot_writes_its_grid_and_slices() {
    let out = temp_dir("ws");
    let o = cdpr(&[
        "workspace",
        "-d",
        "suspended-8",
        "--grid",
        "6",
        "--orientation",
        "20,0,0",
        "--closure",
        "--margin",
        "--orientations",
        "9",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("grid: 6 × 6 × 6 = 216 positions"), "{text}");
    assert!(text.contains("rx = 20°"), "{text}");
    let (header, rows) = csv_rows(&out.join("workspace.csv"));
    assert_eq!(
        header,
        [
            "x_m",
            "y_m",
            "z_m",
            "feasible",
            "closure",
            "margin",
            "orientation_share"
        ]
    );
    assert_eq!(rows.len(), 216);
    let feasible = rows.iter().filter(|r| r[3] == 1.0).count();
    assert!(feasible > 0 && feasible < 216, "{feasible} feasible");
    // A suspended robot: every cable pulls up, so nowhere wrench closure.
    assert!(rows.iter().all(|r| r[4] == 0.0));
    // The margin is positive where the pose is feasible (beyond the solver's tolerance).
    for r in &rows {
        if r[5].abs() > 1e-6 {
            assert_eq!(r[5] > 0.0, r[3] == 1.0, "{r:?}");
        }
        assert!((0.0..=1.0).contains(&r[6]), "{r:?}");
    }
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("workspace-summary.json")).unwrap())
            .unwrap();
    assert_eq!(sum["positions"], 216);
    assert_eq!(sum["wrench_feasible"], feasible as u64);
    assert_eq!(sum["orientations"], 9);
    assert!(text.contains(&format!("{feasible} / 216")), "{text}");
    for kind in ["feasible", "closure", "margin", "orientations"] {
        for z in ["000", "003", "005"] {
            for ext in ["png", "svg", "csv", "json"] {
                let f = out.join(format!("workspace-{kind}-z{z}.{ext}"));
                assert!(
                    f.metadata().map(|m| m.len() > 0).unwrap_or(false),
                    "{} missing",
                    f.display()
                );
            }
        }
    }
    // --json: the same count.
    let v = json(&cdpr(&[
        "workspace",
        "-d",
        "suspended-8",
        "--grid",
        "6",
        "--orientation",
        "20,0,0",
        "--json",
    ]));
    assert_eq!(v["wrench_feasible"], feasible as u64);
    assert_eq!(v["positions"], 216);
    assert!(v["seconds"].as_f64().unwrap() >= 0.0);
    let _ = std::fs::remove_dir_all(&out);
}

/// An independent oracle: Clarabel's QP through `cdpr solve -m qp` agrees with the
/// workspace CSV on feasibility at a handful of grid poses, feasible and not.
#[test]
fn workspace_feasibility_agrees_with_the_clarabel_reference() {
    let out = temp_dir("oracle");
    let o = cdpr(&[
        "workspace",
        "-d",
        "suspended-8",
        "--grid",
        "5",
        "--orientation",
        "20,0,5",
        "--margin",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = csv_rows(&out.join("workspace.csv"));
    // Away from the boundary (|margin| > 1), five of each kind, spread over the grid.
    let pick = |want: f64| -> Vec<&Vec<f64>> {
        let all: Vec<&Vec<f64>> = rows
            .iter()
            .filter(|r| r[3] == want && r[4].abs() > 1.0)
            .collect();
        let step = (all.len() / 5).max(1);
        all.into_iter().step_by(step).take(5).collect()
    };
    let (yes, no) = (pick(1.0), pick(0.0));
    assert!(
        yes.len() == 5 && no.len() == 5,
        "{} {}",
        yes.len(),
        no.len()
    );
    for r in yes.into_iter().chain(no) {
        let pose = format!("{},{},{},20,0,5", r[0], r[1], r[2]);
        let o = cdpr(&[
            "solve",
            "-d",
            "suspended-8",
            "-p",
            &pose,
            "-m",
            "qp",
            "--json",
        ]);
        let v: serde_json::Value =
            serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("{pose}: {}", stderr(&o)));
        assert_eq!(
            v["feasible"].as_bool(),
            Some(r[3] == 1.0),
            "{pose}: CSV {r:?}, reference {v}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn workspace_covers_the_planar_body_and_the_point_mass() {
    let out = temp_dir("planar");
    let o = cdpr(&[
        "workspace",
        "-d",
        "planar-4",
        "--grid",
        "7",
        "--orientation",
        "15",
        "--closure",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = csv_rows(&out.join("workspace.csv"));
    assert_eq!(header, ["x_m", "y_m", "feasible", "closure"]);
    assert_eq!(rows.len(), 49);
    // On a table (no gravity), feasible means some f ≥ f_min > 0 with W f = 0: closure.
    assert!(rows.iter().any(|r| r[3] == 1.0));
    for r in &rows {
        if r[2] == 1.0 {
            assert_eq!(r[3], 1.0, "{r:?}");
        }
    }
    for ext in ["png", "svg", "csv", "json"] {
        assert!(out.join(format!("workspace-feasible.{ext}")).exists());
    }
    let v = json(&cdpr(&[
        "workspace",
        "-d",
        "arm-support-4",
        "--grid",
        "4",
        "--json",
    ]));
    assert_eq!(v["positions"], 64);
    assert!(v["wrench_feasible"].as_u64().unwrap() > 0);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn workspace_input_errors_name_the_flag_and_the_range() {
    for (args, needles) in [
        (
            vec!["--grid", "0"],
            vec!["--grid = 0 is out of range", "2..=150"],
        ),
        (
            vec!["--grid", "100000"],
            vec!["--grid = 100000 is out of range", "2..=150"],
        ),
        (
            vec!["--orientation", "400,0,0"],
            vec!["--orientation rx = 400° is out of range", "[-180, 180]°"],
        ),
        (
            vec!["--orientation", "1,2"],
            vec!["--orientation `1,2`", "rx,ry,rz"],
        ),
        (
            vec!["--orientation", "1,nan,2"],
            vec!["--orientation", "ry", "not a finite number"],
        ),
        (
            vec!["--orientations", "0"],
            vec!["--orientations = 0 is out of range", "1..=100"],
        ),
        (
            vec!["--grid", "4", "--slices", "9"],
            vec!["--slices = 9 is out of range", "1..=4"],
        ),
    ] {
        let mut a = vec!["workspace", "-d", "suspended-8"];
        a.extend(args.iter());
        let o = cdpr(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stdout(&o));
        let e = stderr(&o);
        for n in needles {
            assert!(e.contains(n), "{args:?}: {e:?} lacks {n:?}");
        }
        assert!(!e.contains("panicked"), "{e}");
    }
    let o = cdpr(&["workspace", "-d", "planar-4", "--grid", "1001"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("2..=1000"), "{}", stderr(&o));
    let o = cdpr(&["workspace", "-d", "arm-support-4", "--orientation", "1,2,3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no orientation"), "{}", stderr(&o));
    // The general flags on a papers' device are refused, naming the flag.
    let o = cdpr(&["workspace", "-d", "sophia4", "--grid", "5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--grid applies to the general families"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn capacity_margin_at_a_pose() {
    let v = json(&cdpr(&[
        "index",
        "margin",
        "-d",
        "suspended-8",
        "-p",
        "0,0,2,0,0,0",
        "--json",
    ]));
    let m = v["margin"].as_f64().unwrap();
    assert!(m > 0.0, "{v}");
    assert_eq!(v["wrench_feasible"], true);
    // Without -p: the workspace box's centre, the same pose here.
    let c = json(&cdpr(&["index", "margin", "-d", "suspended-8", "--json"]));
    assert_eq!(c["margin"], v["margin"]);
    // A pose the workspace finds infeasible has a negative margin.
    let v = json(&cdpr(&[
        "index",
        "margin",
        "-d",
        "suspended-8",
        "-p",
        "-2,-1.5,1,20,0,0",
        "--json",
    ]));
    assert!(v["margin"].as_f64().unwrap() < 0.0, "{v}");
    let o = cdpr(&["index", "margin", "-d", "suspended-8", "-p", "0,0,2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--pose"), "{}", stderr(&o));
    let o = cdpr(&["index", "margin", "-d", "planar-4", "-p", "0,0,0"]);
    assert!(stdout(&o).contains("capacity margin"), "{}", stderr(&o));
}

#[test]
fn atlas_and_optimize_refuse_a_general_family() {
    for args in [
        vec![
            "atlas",
            "-d",
            "suspended-8",
            "-q",
            "coverage",
            "-x",
            "e1:0:10:5",
        ],
        vec!["optimize", "-d", "suspended-8", "-q", "gapti"],
    ] {
        let o = cdpr(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let e = stderr(&o);
        assert!(e.contains("spatial-body"), "{args:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
}
