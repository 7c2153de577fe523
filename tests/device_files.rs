//! Every device file in `devices/` parses and gives finite kinematics over its workspace,
//! and each kind of malformed file gives an error that names the file, the field, the value
//! and the allowed range.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::path::{Path, PathBuf};

use cdpr_device::FileError;
use cdpr_device::device::Device;

fn devices_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("devices")
}

fn device_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(devices_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_device_file_parses_and_has_finite_kinematics() {
    let files = device_files();
    for required in [
        "sophia4",
        "sophia3",
        "shao-config1",
        "shao-config2",
        "wrist-cdwp",
        "suspended-8",
        "planar-4",
        "arm-support-4",
    ] {
        assert!(
            files.iter().any(|p| p.file_stem().unwrap() == required),
            "devices/{required}.toml is missing"
        );
    }
    for path in files {
        let d = Device::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(d.tension.f_min <= d.tension.f_max);
        let poses = d.workspace.grid(15);
        assert_eq!(poses.len(), 225);
        for q in poses {
            let k = d
                .model
                .kinematics(&q)
                .unwrap_or_else(|e| panic!("{}: {q:?}: {e}", path.display()));
            let finite = k.lengths.iter().all(|v| v.is_finite() && *v > 0.0)
                && k.structure.iter().flatten().all(|v| v.is_finite())
                && k.gravity_wrench.iter().all(|v| v.is_finite());
            assert!(finite, "{}: non-finite kinematics at {q:?}", path.display());
            assert_eq!(k.structure.len(), d.model.dof());
            assert!(k.structure.iter().all(|r| r.len() == d.model.cables()));
        }
    }
}

#[test]
fn paper_parameters_are_carried_exactly() {
    use cdpr_device::device::Model;
    let d = Device::load(devices_dir().join("sophia4.toml")).unwrap();
    assert_eq!((d.tension.f_min, d.tension.f_max), (5.0, 87.0));
    assert_eq!((d.winch.rated_torque, d.winch.encoder_ppr), (1.4, 4000));
    let d = Device::load(devices_dir().join("sophia3.toml")).unwrap();
    assert_eq!(d.winch.rated_torque, 2.15);
    assert_eq!(d.slider_drive.as_ref().unwrap().rated_torque, 2.38);
    let d = Device::load(devices_dir().join("shao-config2.toml")).unwrap();
    let Model::Shao(s) = d.model else {
        panic!("not a Shao device")
    };
    let p = s.params();
    assert_eq!(
        (p.base_radius, p.cuff_radius, p.cuff_distance),
        (1.0, 0.3, 1.0)
    );
    let deg = [p.e1, p.e2, p.e3, p.e4].map(|e| e.to_degrees());
    for (a, b) in deg.iter().zip([120.0, 25.0, 0.0, 180.0]) {
        assert!((a - b).abs() < 1e-12);
    }
    let d = Device::load(devices_dir().join("wrist-cdwp.toml")).unwrap();
    let Model::Wrist(w) = d.model else {
        panic!("not a wrist")
    };
    assert_eq!(w.params().ra, 0.03070559);
}

/// Takes a good file, applies one edit, and checks the error message.
fn expect_error(base: &str, from: &str, to: &str, needles: &[&str]) {
    let text = std::fs::read_to_string(devices_dir().join(base)).unwrap();
    assert!(text.contains(from), "{base} does not contain {from:?}");
    let bad = text.replacen(from, to, 1);
    let path = Path::new("bad").join(base);
    let err = Device::parse(&bad, &path).expect_err("malformed file was accepted");
    let msg = err.to_string();
    assert!(
        msg.starts_with("bad/"),
        "message does not name the file: {msg}"
    );
    for n in needles {
        assert!(msg.contains(n), "message {msg:?} lacks {n:?}");
    }
}

#[test]
fn malformed_files_give_their_expected_errors() {
    // Out of range: names field, value and range.
    expect_error(
        "sophia3.toml",
        "tilt_deg = 0.0",
        "tilt_deg = 75.0",
        &["geometry.tilt_deg", "75", "[0, 60]"],
    );
    expect_error(
        "sophia4.toml",
        "f_max_n = 87.0",
        "f_max_n = 2.0",
        &["tension.f_max_n", "2", "(5, 100000]"],
    );
    expect_error(
        "sophia4.toml",
        "mass_kg = 0.8",
        "mass_kg = -1",
        &["geometry.mass_kg", "-1", "(0, 100]"],
    );
    expect_error(
        "shao-config1.toml",
        "e1_deg = 100",
        "e1_deg = 200",
        &["geometry.e1_deg", "200", "[0, 180]"],
    );
    expect_error(
        "wrist-cdwp.toml",
        "ra_m = 0.03070559",
        "ra_m = 0.0",
        &["geometry.ra_m", "0", "(0, 1]"],
    );
    expect_error(
        "wrist-cdwp.toml",
        "theta_x_deg = [-70.0, 70.0]",
        "theta_x_deg = [70.0, -70.0]",
        &["workspace.theta_x_deg", "lo < hi"],
    );
    expect_error(
        "sophia4.toml",
        "encoder_ppr = 4000",
        "encoder_ppr = 0",
        &["winch.encoder_ppr", "0", "[1, 16777216]"],
    );
    expect_error(
        "wrist-cdwp.toml",
        "gravity_dir = [0.0, -1.0, 0.0]",
        "gravity_dir = [0.0, 0.0, 0.0]",
        &["geometry.gravity_dir", "non-zero"],
    );
    expect_error(
        "sophia4.toml",
        "family = \"planar\"",
        "family = \"hexapod\"",
        &["family", "hexapod", "planar"],
    );
    // nan is valid TOML; it must still be rejected by range.
    expect_error(
        "shao-config1.toml",
        "load_n = 1.0",
        "load_n = nan",
        &["geometry.load_n", "NaN"],
    );
    // Unknown, missing and mistyped fields: named by the parser.
    expect_error(
        "sophia4.toml",
        "tilt_deg = 0.0",
        "tilt_deg = 0.0\ntlit_deg = 1.0",
        &["unknown field", "tlit_deg"],
    );
    expect_error(
        "sophia4.toml",
        "mass_kg = 0.8\n",
        "",
        &["missing field", "mass_kg"],
    );
    expect_error(
        "sophia4.toml",
        "drum_radius_m = 0.016",
        "drum_radius_m = \"16 mm\"",
        &["drum_radius_m", "invalid type"],
    );
    expect_error("sophia4.toml", "[winch]", "[winch\n", &["TOML parse error"]);
    // Combinations that cannot work.
    expect_error(
        "sophia4.toml",
        "drum_radius_m = 0.016",
        "drum_radius_m = 0.05",
        &["f_max_n", "cannot be reached", "28.000 N"],
    );
    expect_error(
        "sophia4.toml",
        "{ name = \"M3\", x_m = 0.45, y_m = 0.30 },\n  { name = \"M4\", x_m = -0.45, y_m = 0.30 },",
        "{ name = \"M3\", x_m = 0.45, y_m = -0.30 },\n  { name = \"M4\", x_m = -0.45, y_m = -0.30 },",
        &["degenerate", "one line"],
    );
    expect_error(
        "sophia3.toml",
        "x_min_m = -0.20, ",
        "",
        &["geometry.exits[2]", "x_min_m"],
    );
    expect_error(
        "sophia4.toml",
        "  { name = \"M4\", x_m = -0.45, y_m = 0.30 },\n",
        "  { name = \"M4\", x_m = -0.45, y_m = 0.30 },\n  { name = \"M5\", x_m = 0.0, y_m = 0.40 },\n",
        &["geometry.exits", "5 exits", "3 or 4 exits"],
    );
}

#[test]
fn unreadable_file_is_named() {
    let err = Device::load("devices/does-not-exist.toml").unwrap_err();
    assert!(matches!(err, FileError::Read { .. }));
    assert!(err.to_string().contains("does-not-exist.toml"));
}

/// Inputs that are not what they claim: arrays of the wrong length (an error, never cut to
/// size), tensions pinned at one value, a geometry whose cables cannot exert every wrench,
/// huge numbers (named in exponent form), and files that are not regular files.
#[test]
fn half_read_degenerate_and_special_inputs_are_refused() {
    expect_error(
        "sophia4.toml",
        "x_m = [-0.25, 0.25]",
        "x_m = [-0.25, 0.25, 0.5]",
        &["workspace.x_m", "3 numbers", "exactly 2 numbers"],
    );
    expect_error(
        "wrist-cdwp.toml",
        "theta_x_deg = [-70.0, 70.0]",
        "theta_x_deg = [-70.0]",
        &["workspace.theta_x_deg", "1 numbers", "exactly 2 numbers"],
    );
    expect_error(
        "wrist-cdwp.toml",
        "gravity_dir = [0.0, -1.0, 0.0]",
        "gravity_dir = [0.0, -1.0, 0.0, 7.0]",
        &["geometry.gravity_dir", "exactly 3 numbers"],
    );
    expect_error(
        "sophia4.toml",
        "f_max_n = 87.0",
        "f_max_n = 5.0",
        &["tension.f_max_n", "(5, 100000]"],
    );
    expect_error(
        "sophia4.toml",
        "f_max_n = 87.0",
        "f_max_n = 1e308",
        &["`tension.f_max_n` = 1e308", "(5, 100000]"],
    );
    let flat = std::fs::read_to_string(devices_dir().join("shao-config1.toml"))
        .unwrap()
        .replacen("e1_deg = 100", "e1_deg = 0", 1)
        .replacen("e3_deg = 90", "e3_deg = 0", 1)
        .replacen("e4_deg = 90", "e4_deg = 0", 1);
    let err = Device::parse(&flat, Path::new("flat.toml")).expect_err("a flat design");
    assert!(
        matches!(err, FileError::Geometry { .. })
            && err.to_string().contains("rank-deficient")
            && err.to_string().contains("25 poses"),
        "{err}"
    );
    // e4 = 0 alone leaves a usable design (σmin(W) = 0.13 at worst).
    let one = std::fs::read_to_string(devices_dir().join("shao-config1.toml"))
        .unwrap()
        .replacen("e4_deg = 90", "e4_deg = 0", 1);
    Device::parse(&one, Path::new("one.toml")).unwrap();
    for special in ["/dev/zero", "/dev/null", "/tmp"] {
        let err = Device::load(special).expect_err(special);
        assert!(
            matches!(err, FileError::Read { .. })
                && err.to_string().starts_with(special)
                && err.to_string().contains("not a regular file"),
            "{err}"
        );
    }
}

/// The named fixtures of the library are the shipped device files' geometries.
#[test]
fn the_named_fixtures_are_the_device_files() {
    use cdpr_core::planar::SOPHIA4_EXITS;
    use cdpr_core::shao::ShaoParams;
    use cdpr_device::device::Model;
    let d = Device::load(devices_dir().join("sophia4.toml")).unwrap();
    let Model::Planar4(r) = d.model else {
        panic!("not a 4-cable planar device")
    };
    assert_eq!(r.exits(), &SOPHIA4_EXITS);
    for (file, params) in [
        ("shao-config1.toml", ShaoParams::config_i()),
        ("shao-config2.toml", ShaoParams::config_ii()),
    ] {
        let d = Device::load(devices_dir().join(file)).unwrap();
        let Model::Shao(s) = d.model else {
            panic!("{file}: not a Shao device")
        };
        assert_eq!(s.params(), &params, "{file}");
    }
}

#[test]
fn malformed_general_family_files_give_their_expected_errors() {
    expect_error(
        "suspended-8.toml",
        "b_m = [-0.5, -0.4, 0.0]",
        "b_m = [-0.5, -0.4, 500.0]",
        &["geometry.cables[0].b_m[2]", "500", "[-100, 100] m"],
    );
    expect_error(
        "suspended-8.toml",
        "a_m = [-7.0, -4.7, 5.5]",
        "a_m = [-6.7, -5.0, 5.5]",
        &["geometry.cables[0].a_m and geometry.cables[1].a_m are the same point"],
    );
    expect_error(
        "suspended-8.toml",
        "convention = \"euler-xyz\"",
        "convention = \"xyz\"",
        &["geometry.convention", "\"xyz\"", "\"euler-xyz\""],
    );
    expect_error(
        "planar-4.toml",
        "phi_deg = [-20.0, 20.0]",
        "phi_deg = [-20.0, 300.0]",
        &["workspace.phi_deg[1]", "300", "[-180, 180]"],
    );
    expect_error(
        "arm-support-4.toml",
        "radius_m = 0.025",
        "radius_m = -0.025",
        &["geometry.cables[0].pulley.radius_m", "-0.025", "[0, 10] m"],
    );
}

#[test]
fn a_spatial_pose_means_the_same_as_in_caspr() {
    use cdpr_core::nalgebra::{Matrix3, Vector3};
    // The suspended robot uses CASPR's SPATIAL_EULER_XYZ: R = Rx(a)·Ry(b)·Rz(g). The world
    // position of attachment 1 at a pose, from the kinematics, must be r + Rx·Ry·Rz·b.
    let d = Device::load(devices_dir().join("suspended-8.toml")).unwrap();
    let q = d.model.parse_pose("0.3,-0.2,2.1,4,-3,5").unwrap();
    let k = d.model.kinematics(&q).unwrap();
    let (a, b, g) = (q[3], q[4], q[5]);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, a.cos(), -a.sin(), 0.0, a.sin(), a.cos());
    let ry = Matrix3::new(b.cos(), 0.0, b.sin(), 0.0, 1.0, 0.0, -b.sin(), 0.0, b.cos());
    let rz = Matrix3::new(g.cos(), -g.sin(), 0.0, g.sin(), g.cos(), 0.0, 0.0, 0.0, 1.0);
    let p = Vector3::new(q[0], q[1], q[2]) + rx * ry * rz * Vector3::new(-0.5, -0.4, 0.0);
    let got = Vector3::from(k.platform_points[0]);
    assert!((got - p).norm() < 1e-12, "{got} vs {p}");
}

#[test]
fn the_suspended_robot_holds_its_weight_over_its_workspace_box() {
    use cdpr_core::solve::Scaling;
    use cdpr_tension::dispatch::{Dispatcher, Method};
    // Its file claims that every corner of the translation box, turned by ±5° about each
    // axis (and unturned), holds the platform's weight within [f_min, f_max].
    let d = Device::load(devices_dir().join("suspended-8.toml")).unwrap();
    let mut solver = Dispatcher::new();
    let mut checked = 0;
    for x in [-2.0, 2.0] {
        for y in [-1.5, 1.5] {
            for z in [1.0, 3.0] {
                for r in 0..9u32 {
                    let turn = |k: u32| {
                        if r == 8 {
                            0.0
                        } else if r >> k & 1 == 1 {
                            5.0
                        } else {
                            -5.0
                        }
                    };
                    let pose = format!("{x},{y},{z},{},{},{}", turn(0), turn(1), turn(2));
                    let q = d.model.parse_pose(&pose).unwrap();
                    let rep = solver
                        .solve_model(
                            &d.model,
                            &q,
                            None,
                            d.tension.f_min,
                            d.tension.f_max,
                            Method::MinNorm,
                            Scaling::Off,
                        )
                        .unwrap();
                    assert!(rep.feasible, "{pose}: {:?}", rep.reason);
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 72);
}
