//! End-to-end tests of the device-designer commands: `cdpr workspace`,
//! `cdpr index`, `cdpr atlas` and `cdpr optimize`, on coarse grids.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::path::PathBuf;
use std::process::{Command, Output};

/// Independent oracles of i_F and APLTI (shared with the facade crate's tests).
#[path = "../../../tests/common/oracles.rs"]
mod oracles;

fn device(name: &str) -> cdpr_device::device::Device {
    cdpr_device::device::Device::load(
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../devices")).join(name),
    )
    .unwrap()
}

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

fn ok(args: &[&str]) -> Output {
    let o = cdpr(args);
    assert!(
        o.status.success(),
        "cdpr {args:?} failed:\n{}\n{}",
        stdout(&o),
        stderr(&o)
    );
    o
}

fn json_of(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

/// A fresh output directory for one test.
fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cdpr-designer-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn read_json(p: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn assert_files(dir: &std::path::Path, stem: &str, exts: &[&str]) {
    for e in exts {
        let f = dir.join(format!("{stem}.{e}"));
        let len = std::fs::metadata(&f)
            .unwrap_or_else(|_| panic!("{} missing", f.display()))
            .len();
        assert!(len > 0, "{} is empty", f.display());
    }
}

/// A command that must fail cleanly: non-zero exit, no panic, and a message naming `needles`.
fn fails(args: &[&str], needles: &[&str]) {
    let o = cdpr(args);
    let err = stderr(&o);
    assert!(
        !o.status.success(),
        "cdpr {args:?} succeeded: {}",
        stdout(&o)
    );
    assert_ne!(o.status.code(), Some(101), "cdpr {args:?} panicked: {err}");
    assert!(!err.contains("panicked"), "cdpr {args:?} panicked: {err}");
    for n in needles {
        assert!(err.contains(n), "cdpr {args:?}: `{n}` not in: {err}");
    }
}

#[test]
fn workspace_reports_both_workspaces_and_writes_its_files() {
    let dir = out_dir("workspace");
    let d = dir.to_str().unwrap();
    let o = ok(&["workspace", "-d", "sophia4", "-n", "11", "-o", d]);
    let out = stdout(&o);
    assert!(out.contains("static workspace"), "{out}");
    assert!(out.contains("wrench-feasible workspace"), "{out}");
    assert_files(&dir, "workspace", &["csv", "json", "png", "svg"]);
    let s = read_json(&dir.join("workspace-summary.json"));
    assert_eq!(s["samples"], 121);
    let (st, fe) = (
        s["static_ratio"].as_f64().unwrap(),
        s["wrench_feasible_ratio"].as_f64().unwrap(),
    );
    // f ≤ f_max only removes poses: the wrench-feasible workspace lies inside the static one.
    assert!(fe <= st + 1e-12 && fe > 0.9, "{st} {fe}");
    // A required wrench set can only shrink it further.
    let o = ok(&[
        "workspace",
        "-d",
        "sophia4",
        "-n",
        "11",
        "-w",
        "30,0",
        "-w",
        "-30,0",
        "-o",
        d,
    ]);
    let s2 = read_json(&dir.join("workspace-summary.json"));
    assert!(
        s2["wrench_feasible_ratio"].as_f64().unwrap() < fe,
        "{}",
        stdout(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn index_lafi_json_gives_the_paper_mfi_for_configuration_one() {
    let v = json_of(&ok(&[
        "index",
        "lafi",
        "--device",
        "shao-config1",
        "--json",
    ]));
    let obj = v.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(keys, ["afi", "infeasible", "mfi", "samples"]);
    let mfi = v["mfi"].as_f64().unwrap();
    assert!((mfi / 1.527 - 1.0).abs() < 0.005, "MFI {mfi}");
    assert!(v["afi"].as_f64().unwrap() < mfi);
    assert_eq!(v["samples"], 41 * 41);
    assert_eq!(v["infeasible"], 0);
}

#[test]
fn index_if_and_aplti() {
    let v = json_of(&ok(&[
        "index", "if", "-d", "sophia4", "-t", "60", "-t", "50", "--json",
    ]));
    let fr = v["fractions"].as_array().unwrap();
    let f60 = fr[0]["fraction"].as_f64().unwrap();
    let f50 = fr[1]["fraction"].as_f64().unwrap();
    // tests/repro_sophia.rs: 46 % above 60 N, 66 % above 50 N for this geometry.
    assert!(
        (f60 - 0.462).abs() < 0.01 && (f50 - 0.658).abs() < 0.01,
        "{v}"
    );
    // The oracle on the same 41 × 41 nodes: the shares, the smallest and the largest i_F.
    let d = device("sophia4.toml");
    let robot = oracles::planar_of(&d);
    let (bx, by) = oracles::box_of(&d);
    let grid = oracles::trapezoid_grid(bx, by, 41);
    let values: Vec<f64> = grid
        .iter()
        .map(|(p, _)| oracles::isotropic_force(&robot, *p, 5.0, 87.0))
        .collect();
    for (t, got) in [(60.0, f60), (50.0, f50)] {
        let (o, ties) = oracles::share_above(&values, &grid, t, true, 1e-6);
        assert!(
            (got - o).abs() <= ties + 1e-12,
            "share above {t} N: {got}, oracle {o}"
        );
    }
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let (got_max, got_min) = (v["max_n"].as_f64().unwrap(), v["min_n"].as_f64().unwrap());
    assert!(
        (got_max - max).abs() <= 1e-9 * max && (got_min - min).abs() <= 1e-9 * max,
        "i_F max {got_max} N, min {got_min} N; oracle {max} N, {min} N"
    );
    let dir = out_dir("aplti");
    let o = ok(&[
        "index",
        "aplti",
        "-d",
        "wrist-cdwp",
        "-n",
        "11",
        "--json",
        "-o",
        dir.to_str().unwrap(),
    ]);
    let line = stdout(&o);
    let v: serde_json::Value = serde_json::from_str(line.lines().next().unwrap()).unwrap();
    let g = v["gapti"].as_f64().unwrap();
    let (mx, mn) = (
        v["max"]["aplti"].as_f64().unwrap(),
        v["min"]["aplti"].as_f64().unwrap(),
    );
    assert!(
        (0.0..=1.0).contains(&g) && mn <= g && g <= mx && mx <= 1.0,
        "{v}"
    );
    assert_eq!(v["samples"], 121);
    // The oracle (Sanjuan's eqs 7–21 evaluated directly) on the same 11 × 11 nodes.
    let d = device("wrist-cdwp.toml");
    let (tx, ty) = oracles::box_of(&d);
    assert_eq!(tx, ty, "a square workspace");
    let (values, gapti) = oracles::wrist_gapti(oracles::wrist_of(&d), tx[0], tx[1], 11);
    let node = |k: usize| {
        let at = |i: usize| (tx[0] + (tx[1] - tx[0]) * i as f64 / 10.0).to_degrees();
        [at(k / 11), at(k % 11)]
    };
    let (imax, omax) =
        values
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |b, (i, x)| if x > b.1 { (i, x) } else { b },
            );
    let (imin, omin) = values
        .iter()
        .copied()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |b, (i, x)| if x < b.1 { (i, x) } else { b },
        );
    assert!(
        (g - gapti).abs() <= 1e-12 && (mx - omax).abs() <= 1e-12 && (mn - omin).abs() <= 1e-12,
        "GAPTI {g}, max {mx}, min {mn}; oracle {gapti}, {omax}, {omin}"
    );
    for (key, k) in [("max", imax), ("min", imin)] {
        let at: Vec<f64> = v[key]["at_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let want = node(k);
        assert!(
            (at[0] - want[0]).abs() < 1e-9 && (at[1] - want[1]).abs() < 1e-9,
            "{key} APLTI at {at:?}°, the oracle's at {want:?}°"
        );
    }
    assert_files(&dir, "aplti", &["csv", "json", "png", "svg"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shoulder_atlas_writes_its_grid() {
    let dir = out_dir("atlas");
    let o = ok(&[
        "atlas",
        "-d",
        "shao-config1",
        "-q",
        "coverage",
        "-x",
        "e1:0:120:60",
        "-y",
        "e4:0:180:90",
        "--set",
        "R=0.5",
        "--set",
        "r=0.3",
        "--tie",
        "e3=e4",
        "-n",
        "7",
        "--contour",
        "0.999",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(
        stdout(&o).contains("9 designs of 9 evaluated"),
        "{}",
        stdout(&o)
    );
    assert_files(&dir, "atlas", &["csv", "json", "png", "svg"]);
    let s = read_json(&dir.join("atlas-summary.json"));
    assert_eq!(s["status"], "complete");
    let a = &s["atlas"];
    let xs: Vec<f64> = a["x"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(xs, [0.0, 60.0, 120.0]);
    assert_eq!(a["y"]["values"].as_array().unwrap().len(), 3);
    let vals = a["values"].as_array().unwrap();
    assert_eq!(vals.len(), 9);
    for v in vals {
        let v = v.as_f64().expect("every cell is evaluated");
        assert!((0.0..=1.0).contains(&v), "{v}");
    }
    let csv = std::fs::read_to_string(dir.join("atlas.csv")).unwrap();
    assert!(
        csv.lines().filter(|l| !l.starts_with('#')).count() >= 10,
        "{csv}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn optimize_ga_is_reproducible_with_a_seed() {
    let run = |seed: &str| {
        json_of(&ok(&[
            "optimize",
            "-d",
            "wrist-cdwp",
            "-q",
            "gapti",
            "-m",
            "ga",
            "--seed",
            seed,
            "-n",
            "5",
            "--population",
            "6",
            "--generations",
            "3",
            "--json",
        ]))
    };
    let (a, b) = (run("7"), run("7"));
    assert_eq!(a["parameters"], b["parameters"]);
    assert_eq!(a["value"], b["value"]);
    assert_eq!(a["history"], b["history"]);
    // The Table 1 bounds are the defaults, and the best design lies inside them.
    let p = &a["parameters"];
    let ra = p["ra"].as_f64().unwrap();
    assert!((0.022..=0.042).contains(&ra), "{a}");
    assert_eq!(p.as_object().unwrap().len(), 4);
    // The GA keeps its best (elitism): the history never falls.
    let h: Vec<f64> = a["history"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(h.windows(2).all(|w| w[1] >= w[0]), "{h:?}");
}

#[test]
fn planar_atlas_over_the_sophia4_trapezoid() {
    let dir = out_dir("planar");
    let o = ok(&[
        "atlas",
        "-d",
        "sophia4",
        "-q",
        "if-share",
        "--threshold",
        "60",
        "-x",
        "lower_m:0.2:0.6:0.2",
        "-y",
        "height_m:0.4:0.8:0.2",
        "-n",
        "21",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(
        stdout(&o).contains("9 designs of 9 evaluated"),
        "{}",
        stdout(&o)
    );
    assert_files(&dir, "atlas", &["csv", "json", "png", "svg"]);
    let s = read_json(&dir.join("atlas-summary.json"));
    let a = &s["atlas"];
    assert_eq!(a["x"]["name"], "lower_m (m)");
    let v: Vec<f64> = a["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    // Cell (lower 0.4, height 0.6) is the device file's own design: its share is the one
    // `cdpr index if` gives on the device file.
    let direct = json_of(&ok(&[
        "index", "if", "-d", "sophia4", "-t", "60", "-n", "21", "--json",
    ]))["fractions"][0]["fraction"]
        .as_f64()
        .unwrap();
    assert!((v[3 + 1] - direct).abs() < 1e-9, "{} vs {direct}", v[4]);
    // A wider lower base gives more of the workspace above 60 N (height 0.6 m).
    assert!(v[1] < v[4] && v[4] < v[7], "{v:?}");
    // Sophia-3: a 1-D atlas over the block's travel (a line chart).
    let o = ok(&[
        "atlas",
        "-d",
        "sophia3",
        "-q",
        "if-mean",
        "-x",
        "travel_m:0:0.4:0.2",
        "-n",
        "11",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(
        stdout(&o).contains("3 designs of 3 evaluated"),
        "{}",
        stdout(&o)
    );
    assert_files(&dir, "atlas", &["csv", "png", "svg"]);
    let s = read_json(&dir.join("atlas-summary.json"));
    assert_eq!(s["atlas"]["values"].as_array().unwrap().len(), 3);
    // And the planar optimiser: seeded, inside the bounds.
    let run = || {
        json_of(&ok(&[
            "optimize",
            "-d",
            "sophia4",
            "-q",
            "wrench-coverage",
            "-w",
            "20,0",
            "-w",
            "-20,0",
            "-p",
            "lower_m:0.2:0.6",
            "-n",
            "9",
            "--population",
            "6",
            "--generations",
            "2",
            "--json",
        ]))
    };
    let (a, b) = (run(), run());
    assert_eq!(a["parameters"], b["parameters"]);
    let l = a["parameters"]["lower_m"].as_f64().unwrap();
    assert!((0.2..=0.6).contains(&l), "{a}");
    let c = a["value"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&c), "{a}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_arguments_fail_cleanly_and_name_the_parameter() {
    let base = ["atlas", "-d", "sophia4", "-q", "if-mean", "-n", "5"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        base.iter().chain(extra.iter()).copied().collect()
    };
    fails(
        &with(&["-x", "lower_m:-1:0.5:0.5"]),
        &["lower_m", "[0, 10]"],
    );
    fails(
        &with(&["-x", "width:0:1:0.5"]),
        &["width", "lower_m", "height_m"],
    );
    fails(
        &with(&["-x", "lower_m:0.2:0.4:0.1", "--set", "height_m=0"]),
        &["height_m", "[0.01, 10]"],
    );
    fails(
        &[
            "atlas",
            "-d",
            "sophia4",
            "-q",
            "if-share",
            "-x",
            "lower_m:0.2:0.4:0.1",
            "-n",
            "5",
        ],
        &["--threshold"],
    );
    fails(
        &[
            "atlas",
            "-d",
            "sophia4",
            "-q",
            "gapti",
            "-x",
            "lower_m:0.2:0.4:0.1",
            "-n",
            "5",
        ],
        &["gapti", "planar"],
    );
    fails(
        &[
            "atlas",
            "-d",
            "shao-config1",
            "-q",
            "coverage",
            "-x",
            "e1:0:200:10",
            "-n",
            "5",
        ],
        &["e1", "[0, 180]"],
    );
    fails(
        &[
            "atlas",
            "-d",
            "shao-config1",
            "-q",
            "coverage",
            "-x",
            "e9:0:20:10",
            "-n",
            "5",
        ],
        &["e9", "allowed"],
    );
    fails(
        &[
            "optimize",
            "-d",
            "wrist-cdwp",
            "-q",
            "gapti",
            "-p",
            "ra:0.01:2",
            "-n",
            "5",
        ],
        &["ra", "[0.000001, 1]"],
    );
    fails(
        &["optimize", "-d", "sophia3", "-q", "if-mean", "-n", "5"],
        &["--param", "travel_m", "guide_y_m"],
    );
    fails(&["index", "lafi", "-d", "sophia4", "--json"], &["shoulder"]);
    fails(
        &["index", "if", "-d", "sophia4", "-n", "1"],
        &["--samples", "2..=2001"],
    );
}
