//! `cdpr import caspr` through the binary: it writes a device file that the other commands
//! read, refuses what does not map naming the element, and writes nothing on an error.
//! The CASPR-format fixtures (`tests/data/caspr/`) are written for cdpr's tests.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::path::PathBuf;
use std::process::{Command, Output};

fn cdpr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("cannot run cdpr")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cdpr-import-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const BODIES: &str = "tests/data/caspr/suspended8_bodies.xml";
const CABLES: &str = "tests/data/caspr/suspended8_cables.xml";

#[test]
fn an_imported_model_is_a_device_the_other_commands_read() {
    let dir = scratch("ok");
    let out = dir.join("s8.toml");
    let o = cdpr(&[
        "import",
        "caspr",
        BODIES,
        CABLES,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let said = text(&o.stdout);
    assert!(
        said.contains("(spatial-body, 6 DOF, 8 cables)") && said.contains("SPATIAL_EULER_XYZ"),
        "{said}"
    );
    let file = std::fs::read_to_string(&out).unwrap();
    assert!(file.contains("convention = \"euler-xyz\""), "{file}");
    // The same pose gives the same tensions as the shipped device with CASPR's gravity.
    let mine = cdpr(&[
        "solve",
        "-d",
        out.to_str().unwrap(),
        "-p",
        "0.5,-0.3,2.2,2,-3,4",
        "--json",
    ]);
    assert!(mine.status.success(), "{}", text(&mine.stderr));
    let shipped = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../devices/suspended-8.toml"),
    )
    .unwrap()
    .replace("-9.80665", "-9.81");
    let hand = dir.join("hand.toml");
    std::fs::write(&hand, shipped).unwrap();
    let theirs = cdpr(&[
        "solve",
        "-d",
        hand.to_str().unwrap(),
        "-p",
        "0.5,-0.3,2.2,2,-3,4",
        "--json",
    ]);
    let t = |o: &Output| -> Vec<f64> {
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["tensions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for (a, b) in t(&mine).iter().zip(t(&theirs)) {
        assert!((a - b).abs() <= 1e-9 * b.abs(), "{a} vs {b}");
    }
    // An existing file is kept unless --force.
    let o = cdpr(&[
        "import",
        "caspr",
        BODIES,
        CABLES,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--force"), "{}", text(&o.stderr));
    let o = cdpr(&[
        "import",
        "caspr",
        BODIES,
        CABLES,
        "-o",
        out.to_str().unwrap(),
        "--force",
        "--name",
        "mine",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .contains("name = \"mine\"")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn what_does_not_map_is_refused_naming_the_element_and_nothing_is_written() {
    let dir = scratch("bad");
    let out = dir.join("x.toml");
    let o = cdpr(&[
        "import",
        "caspr",
        BODIES,
        CABLES,
        "--cable-set",
        "BROKEN",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("<cable_vsd name=\"spring 1\">"),
        "{}",
        text(&o.stderr)
    );
    let o = cdpr(&[
        "import",
        "caspr",
        BODIES,
        CABLES,
        "--cable-set",
        "NOPE",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("the file has: WORKING, BROKEN"),
        "{}",
        text(&o.stderr)
    );
    // A second body.
    let two = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(BODIES),
    )
    .unwrap()
    .replace(
        "  </links>",
        "    <link_rigid num=\"2\" name=\"arm\"><joint type=\"R_X\"/></link_rigid>\n  </links>",
    );
    let b2 = dir.join("two_bodies.xml");
    std::fs::write(&b2, two).unwrap();
    let o = cdpr(&[
        "import",
        "caspr",
        b2.to_str().unwrap(),
        CABLES,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(
        e.contains("<link_rigid num=\"2\" name=\"arm\">") && e.contains("multi-link"),
        "{e}"
    );
    // A model outside a device file's ranges: the output path and the field are named.
    let heavy = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(BODIES),
    )
    .unwrap()
    .replace("<mass>100</mass>", "<mass>1e9</mass>");
    let b3 = dir.join("heavy.xml");
    std::fs::write(&b3, heavy).unwrap();
    let o = cdpr(&[
        "import",
        "caspr",
        b3.to_str().unwrap(),
        CABLES,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(
        e.contains("x.toml") && e.contains("geometry.mass_kg"),
        "{e}"
    );
    assert!(!out.exists(), "a file was written on an error");
    let _ = std::fs::remove_dir_all(&dir);
}
