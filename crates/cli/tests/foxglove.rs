//! Session logs and the live view, checked with Foxglove's own libraries: the Node package
//! `tools/foxglove-check` (`@mcap/core`, `@mcap/support`, `@foxglove/schemas`, Foxglove
//! Studio's JSON-schema importer, `@foxglove/ws-protocol`). These tests need Node.js and the
//! package's modules (`scripts/test` runs `npm ci` there); without them they fail, never
//! skip.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use common::{Group, root, slot};
use serde_json::Value;

const FOXGLOVE: Group = Group {
    dir: "foxglove-tests",
    tag: "foxglove",
};

/// The checker's folder, with its modules installed.
fn tools() -> PathBuf {
    let dir = root().join("tools/foxglove-check");
    assert!(
        dir.join("node_modules/@mcap/core").is_dir()
            && dir.join("node_modules/@foxglove/studio-base").is_dir(),
        "{}: the npm packages are not installed; run `scripts/test --setup-only` (npm ci)",
        dir.display()
    );
    dir
}

/// Runs `node SCRIPT ARGS` in the checker's folder.
fn node(script: &str, args: &[&str]) -> Output {
    let dir = tools();
    Command::new("node")
        .arg(script)
        .args(args)
        .current_dir(&dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run node (Node.js is needed for this test): {e}"))
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// One JSON line per log from `check.mjs`.
fn reports(o: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// Runs a lockstep session of `device` for `duration` s; returns its log.
fn lockstep(device: &str, duration: &str) -> PathBuf {
    let name = Path::new(device).file_stem().unwrap().to_str().unwrap();
    let dir = FOXGLOVE.out(name);
    let o = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args([
            "session",
            "--lockstep",
            "--device",
            device,
            "--duration",
            duration,
        ])
        .args(["--prefix", &FOXGLOVE.prefix(name)])
        .arg("--out")
        .arg(&dir)
        .current_dir(root())
        .output()
        .expect("cannot run cdpr session");
    assert!(o.status.success(), "{device}: {}", text(&o));
    dir.join("session.mcap")
}

#[test]
fn a_lockstep_log_of_every_device_loads_in_foxglove_in_full() {
    let _machine = slot(common::CAPACITY);
    let devices = [
        ("devices/sophia3.toml", "Sophia-3"),
        ("devices/sophia4.toml", "Sophia-4"),
        ("devices/shao-config1.toml", "Shao"),
        ("devices/wrist-cdwp.toml", "CDWP wrist"),
    ];
    let logs: Vec<PathBuf> = devices.iter().map(|(d, _)| lockstep(d, "3")).collect();
    let args: Vec<&str> = logs.iter().map(|p| p.to_str().unwrap()).collect();
    let o = node("check.mjs", &args);
    let rs = reports(&o);
    assert_eq!(rs.len(), devices.len(), "{}", text(&o));
    for (r, (device, name)) in rs.iter().zip(devices) {
        assert_eq!(r["ok"], true, "{device}: {r:#}");
        assert!(
            r["device"].as_str().unwrap_or("").contains(name),
            "{device}: {r}"
        );
        // The lockstep default start: 2000-01-01, not 1970.
        assert_eq!(r["start_time"], "2000-01-01T00:00:00Z", "{r}");
        for topic in ["/scene", "/tf", "/controller/status", "/plant/sensors"] {
            assert!(
                r["topics"][topic].as_u64().unwrap_or(0) > 0,
                "{device}: {r}"
            );
        }
    }
    assert!(o.status.success(), "{}", text(&o));
}

/// Writes a log in the shape of today's bugs: a type union, an object without
/// `properties`, an empty first chunk, log times in 1970 and no session metadata.
fn bad_log(path: &Path) {
    use std::collections::BTreeMap;
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let union = br#"{"type":"object","properties":{"fk_residual":{"type":["number","null"]}}}"#;
    let bare = br#"{"type":"object","properties":{"deletions":{"type":"array","items":{"type":"object"}}}}"#;
    let s1 = w.add_schema("cdpr.StatusMsg", "jsonschema", union).unwrap();
    let s2 = w.add_schema("x.Bare", "jsonschema", bare).unwrap();
    let c1 = w
        .add_channel(s1, "/controller/status", "json", &BTreeMap::new())
        .unwrap();
    let c2 = w
        .add_channel(s2, "/bare", "json", &BTreeMap::new())
        .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "other".into(),
        metadata: BTreeMap::new(),
    })
    .unwrap();
    for (i, (c, body)) in [
        (c1, &br#"{"fk_residual":null}"#[..]),
        (c2, br#"{"deletions":"x"}"#),
    ]
    .into_iter()
    .enumerate()
    {
        let header = mcap::records::MessageHeader {
            channel_id: c,
            sequence: 1,
            log_time: i as u64,
            publish_time: i as u64,
        };
        w.write_to_known_channel(&header, body).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn the_checker_rejects_what_foxglove_rejects() {
    let dir = FOXGLOVE.out("bad");
    let path = dir.join("bad.mcap");
    bad_log(&path);
    let o = node("check.mjs", &[path.to_str().unwrap()]);
    assert!(!o.status.success(), "a bad log passed: {}", text(&o));
    let all = text(&o);
    for expected in [
        r#"Unsupported type [\"number\",\"null\"] for fk_residual"#,
        "Foxglove's importer rejects the schema x.Bare",
        "empty chunk",
        "no cdpr.session metadata record",
        "deletions must be array",
    ] {
        assert!(all.contains(expected), "no `{expected}` in:\n{all}");
    }
}

#[test]
fn the_live_view_serves_scene_and_status_to_foxglove_during_a_realtime_run() {
    let _machine = slot(1);
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let dir = FOXGLOVE.out("live");
    let session = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(["session", "--duration", "10", "--live", &addr])
        .args(["--prefix", &FOXGLOVE.prefix("live")])
        .arg("--out")
        .arg(&dir)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot run cdpr session");
    let url = format!("ws://{addr}");
    let client = node(
        "live.mjs",
        &[
            &url,
            "--topics",
            "/scene,/controller/status",
            "--min",
            "100",
            "--timeout",
            "60",
        ],
    );
    let out = session.wait_with_output().unwrap();
    let r: Value = serde_json::from_slice(
        client
            .stdout
            .split(|b| *b == b'\n')
            .next()
            .unwrap_or_default(),
    )
    .unwrap_or_else(|e| panic!("{e}: {}", text(&client)));
    assert_eq!(r["ok"], true, "{r:#}\nsession:\n{}", text(&out));
    for topic in ["/scene", "/controller/status"] {
        assert!(r["counts"][topic].as_u64().unwrap() >= 100, "{r}");
    }
    // The 1 kHz status is served at the view's default 100 Hz of log time: every tenth
    // message, none in between (the log keeps all of them).
    let rate = r["rates"]["/controller/status"].as_f64().unwrap();
    assert!(
        (rate - 100.0).abs() < 1.0,
        "status served at {rate} Hz: {r}"
    );
    assert!(client.status.success(), "{}", text(&client));
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains(&format!("live view on ws://{addr}")),
        "{}",
        text(&out)
    );
}
