//! CASPR models converted into device files: the imported model's structure matrix W and
//! gravity wrench equal those of the same robot written by hand as a device file, at poses
//! all over its workspace, for each of the three joint types that map.
//!
//! The CASPR-format fixtures in `tests/data/caspr/` are written for these tests (the robots
//! are cdpr's own `devices/suspended-8.toml` and `devices/planar-4.toml`, and a point mass
//! on five cables): no CASPR file is copied.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::path::{Path, PathBuf};

use cdpr_device::device::Device;
use cdpr_device::import::{Source, caspr_device};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn import(stem: &str) -> Device {
    let dir = root().join("tests/data/caspr");
    let b = dir.join(format!("{stem}_bodies.xml"));
    let c = dir.join(format!("{stem}_cables.xml"));
    let m = cdpr_device::caspr::load(&b, &c, None).unwrap();
    let src = Source {
        bodies: "b.xml",
        cables: "c.xml",
        name: None,
    };
    caspr_device(&m, &src, Path::new("imported.toml"))
        .unwrap()
        .device
}

fn shipped(file: &str, edits: &[(&str, &str)]) -> Device {
    let mut text = std::fs::read_to_string(root().join("devices").join(file)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{file} lacks {from:?}");
        text = text.replace(from, to);
    }
    Device::parse(&text, Path::new(file)).unwrap()
}

/// W and the gravity wrench of `a` and `b` at every pose of `b`'s workspace grid, within
/// `1e-12` of the largest entry.
fn same_statics(a: &Device, b: &Device, what: &str) -> usize {
    assert_eq!(a.model.family(), b.model.family(), "{what}");
    assert_eq!(a.model.cables(), b.model.cables(), "{what}");
    let mut poses = 0;
    for q in b.workspace.grid(12) {
        let ka = a.model.kinematics(&q).unwrap();
        let kb = b.model.kinematics(&q).unwrap();
        let scale = kb
            .structure
            .iter()
            .flatten()
            .chain(&kb.gravity_wrench)
            .fold(1.0f64, |m, x| m.max(x.abs()));
        for (ra, rb) in ka.structure.iter().zip(&kb.structure) {
            for (x, y) in ra.iter().zip(rb) {
                assert!(
                    (x - y).abs() <= 1e-12 * scale,
                    "{what} W at {q:?}: {x} vs {y}"
                );
            }
        }
        for (x, y) in ka.gravity_wrench.iter().zip(&kb.gravity_wrench) {
            assert!(
                (x - y).abs() <= 1e-12 * scale,
                "{what} gravity at {q:?}: {x} vs {y}"
            );
        }
        poses += 1;
    }
    poses
}

#[test]
fn a_spatial_body_imports_with_the_statics_of_its_device_file() {
    // Cables 5-8 of the fixture are referenced to the centre of mass; CASPR's gravity is
    // 9.81 m/s², the shipped file's 9.80665.
    let a = import("suspended8");
    let b = shipped("suspended-8.toml", &[("-9.80665", "-9.81")]);
    assert_eq!(
        a.model.general().unwrap().convention(),
        b.model.general().unwrap().convention()
    );
    assert_eq!((a.tension.f_min, a.tension.f_max), (50.0, 4000.0));
    assert_eq!(same_statics(&a, &b, "suspended-8"), 144);
    // The imported box is centred on CASPR's q_initial (0, 0, 2, 0, 0, 0).
    let c = a.workspace.centre();
    assert!((c[2] - 2.0).abs() < 1e-12 && c[3].abs() < 1e-12, "{c:?}");
}

#[test]
fn a_planar_body_imports_with_the_statics_of_its_device_file() {
    let a = import("planar4");
    let b = shipped("planar-4.toml", &[]);
    assert_eq!(same_statics(&a, &b, "planar-4"), 144);
}

#[test]
fn a_translating_body_imports_as_a_point_mass_with_shifted_anchors() {
    // The fixture's cables meet a cuff ring 5 cm wide; a body that only translates is a
    // point mass with each anchor moved by the attachment's offset.
    let a = import("cuff5");
    let text = r#"family = "point-mass"
name = "cuff"
description = "by hand"
[geometry]
mass_kg = 2.0
gravity_m_s2 = [0.0, 0.0, -9.81]
cables = [
  { a_m = [0.55, 0.0, 0.98] },
  { a_m = [0.1699, 0.4279, 0.98] },
  { a_m = [-0.4449, 0.2645, 0.98] },
  { a_m = [-0.4449, -0.2645, 0.98] },
  { a_m = [0.1699, -0.4279, 0.98] },
]
[tension]
f_min_n = 1.0
f_max_n = 40.0
[winch]
motor = "m"
rated_torque_nm = 2.5
drum_radius_m = 0.0625
encoder_ppr = 4096
inertia_kgm2 = 0.01
current_loop_tau_s = 0.001
viscous_friction_nms = 0.01
[cable]
material = "c"
diameter_m = 0.002
axial_stiffness_n = 50000.0
damping_ratio = 0.05
[workspace]
x_m = [-0.2, 0.2]
y_m = [-0.2, 0.2]
z_m = [0.2, 0.6]
"#;
    let b = Device::parse(text, Path::new("cuff.toml")).unwrap();
    assert_eq!(same_statics(&a, &b, "cuff5"), 144);
}
