//! End-to-end tests of `cdpr report`: a real short lockstep session, its MCAP read back and
//! checked message by message (`--validate`), and the report drawn from it.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::{PER_PERIOD, numbers, root};
use serde_json::Value;

const TOPICS: [&str; 7] = cdpr_hil::topics::channel::ALL_NAMES;
const PLOTS: [&str; 3] = ["path", "tensions", "assistance"];

fn cdpr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("cannot run cdpr")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn json_file(p: &Path) -> Value {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap()
}

fn assert_plots(dir: &Path) {
    for name in PLOTS {
        let png = std::fs::read(dir.join(format!("{name}.png"))).unwrap();
        assert!(
            png.starts_with(b"\x89PNG") && png.len() > 10_000,
            "{name}.png"
        );
        let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
        assert!(
            svg.contains("<svg") && svg.len() > 10_000,
            "{name}.svg is not a drawing"
        );
    }
}

/// Figures recomputed from a log's messages.
struct Figures {
    messages: std::collections::BTreeMap<&'static str, u64>,
    /// Per cable: smallest and largest commanded tension in the armed and running periods.
    tension: Vec<(f64, f64)>,
    rms: f64,
    running: u64,
    shares: std::collections::BTreeMap<String, f64>,
    /// Per movement: the smallest target error before the HMI said it was done.
    min_error: std::collections::BTreeMap<u64, f64>,
}

fn recompute(mcap: &Path) -> Figures {
    let bytes = std::fs::read(mcap).unwrap();
    let mut messages: std::collections::BTreeMap<&'static str, u64> =
        TOPICS.iter().map(|t| (*t, 0)).collect();
    let mut tension: Vec<(f64, f64)> = Vec::new();
    let (mut sq, mut running, mut periods) = (0.0, 0u64, 0u64);
    let mut states: std::collections::BTreeMap<String, u64> = Default::default();
    let mut min_error: std::collections::BTreeMap<u64, (Vec<f64>, f64)> = Default::default();
    let mut done = false;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = TOPICS
            .iter()
            .find(|t| **t == m.channel.topic)
            .unwrap_or_else(|| panic!("unknown topic {}", m.channel.topic));
        *messages.get_mut(topic).unwrap() += 1;
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        if *topic == "/hmi/target" && v["done"] == true {
            done = true;
        }
        if *topic != "/controller/status" {
            continue;
        }
        periods += 1;
        let state = v["state"].as_str().unwrap().to_string();
        *states.entry(state.clone()).or_default() += 1;
        if state == "armed" || state == "running" {
            let f = numbers(&v["tension"]);
            tension.resize(f.len(), (f64::INFINITY, f64::NEG_INFINITY));
            for (c, x) in tension.iter_mut().zip(f) {
                *c = (c.0.min(x), c.1.max(x));
            }
        }
        if state == "running" {
            let (p, d) = (numbers(&v["pose"]), numbers(&v["desired"]));
            sq += p.iter().zip(&d).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
            running += 1;
        }
        // A movement starts when its target is set: until the HMI's first target arrives
        // the controller holds its start pose as the target.
        if !done {
            let target = numbers(&v["target"]);
            let e = min_error
                .entry(v["movement"].as_u64().unwrap())
                .or_insert((target.clone(), f64::INFINITY));
            if e.0 != target {
                *e = (target, f64::INFINITY);
            }
            e.1 = e.1.min(v["target_error"].as_f64().unwrap());
        }
    }
    Figures {
        messages,
        tension,
        rms: (sq / running as f64).sqrt(),
        running,
        shares: states
            .into_iter()
            .map(|(k, n)| (k, n as f64 / periods as f64))
            .collect(),
        min_error: min_error.into_iter().map(|(k, (_, e))| (k, e)).collect(),
    }
}

#[test]
fn a_short_lockstep_session_validates_and_reports() {
    let dir = root().join("target/session-tests/report");
    let _ = std::fs::remove_dir_all(&dir);
    let duration = 3.0;
    let o = cdpr(&[
        "session",
        "--lockstep",
        "--duration",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let session_out = text(&o);
    let mcap = dir.join("session.mcap");
    let file = mcap.to_str().unwrap();
    // The session drew its own report beside the log.
    assert!(String::from_utf8_lossy(&o.stdout).contains("targets reached"));
    assert_plots(&dir);

    // Every message read back and checked.
    let o = cdpr(&["report", "--validate", file, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ok"], Value::Bool(true), "{v:#}");
    assert_eq!(v["violation_count"].as_u64(), Some(0), "{v:#}");
    let mut total = 0;
    for topic in TOPICS {
        let t = &v["topics"][topic];
        let n = t["messages"].as_u64().unwrap();
        assert!(n > 0, "nothing checked on {topic}: {v:#}");
        assert_eq!(t["schema_checked"].as_u64(), Some(n), "{topic}: {v:#}");
        total += n;
    }
    assert_eq!(v["checked"].as_u64(), Some(total));
    // One message per control period on the per-period topics: rate × simulated time,
    // within one period, and the session ran (just) its whole duration.
    let rate = v["rate_hz"].as_f64().unwrap();
    let simulated = v["simulated_s"].as_f64().unwrap();
    let steps = v["steps"].as_u64().unwrap();
    assert!(
        (steps as f64 - rate * simulated).abs() <= 1.0,
        "{steps} steps in {simulated} s at {rate} Hz"
    );
    assert!(
        (duration..duration + 0.1).contains(&simulated),
        "simulated {simulated} s of a {duration} s session"
    );
    for topic in PER_PERIOD {
        assert_eq!(
            v["topics"][topic]["messages"].as_u64(),
            Some(steps),
            "{topic}"
        );
    }

    // The report from the log alone, into another folder.
    let out = dir.join("again");
    let o = cdpr(&["report", file, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    for row in [
        "targets reached",
        "RMS tracking error",
        "commanded tension",
        "time in state",
        "round trip",
        "deadline misses",
        "state changes",
    ] {
        assert!(table.contains(row), "no `{row}` in the table:\n{table}");
    }
    assert_plots(&out);
    let s = json_file(&out.join("summary.json"));
    // The same figures as the session's own summary (both are `cdpr report`'s analysis of
    // the same file: this checks that the session wrote it, not that it is right).
    assert_eq!(s, json_file(&dir.join("summary.json")));
    // What is right is recomputed here from the log's messages, as the summary's fields are
    // documented: counts per topic, commanded tensions per cable over the armed and running
    // periods, the RMS of |pose − desired| over the running periods, the states' shares.
    let figures = recompute(&mcap);
    for topic in TOPICS {
        assert_eq!(
            s["messages"][topic].as_u64(),
            Some(figures.messages[topic]),
            "{topic}"
        );
    }
    let cables = s["tensions"].as_array().unwrap();
    assert_eq!(cables.len(), figures.tension.len());
    for (c, (lo, hi)) in cables.iter().zip(&figures.tension) {
        assert_eq!(
            (c["min_n"].as_f64().unwrap(), c["max_n"].as_f64().unwrap()),
            (*lo, *hi),
            "cable {}",
            c["cable"]
        );
    }
    let rms = s["rms_tracking_error"].as_f64().unwrap();
    assert!(
        (rms - figures.rms).abs() <= 1e-12 * figures.rms,
        "RMS tracking error {rms} m, recomputed {} m",
        figures.rms
    );
    assert_eq!(s["running_periods"].as_u64(), Some(figures.running));
    for (state, share) in &figures.shares {
        assert!(
            (s["state_share"][state].as_f64().unwrap() - share).abs() < 1e-12,
            "share of {state}: {} vs {share}",
            s["state_share"][state]
        );
    }
    // Reaches: the summary's count against the tolerance, and against the HMI's own verdict
    // (printed during the run; it also asks for a dwell at rest, so it can only be lower).
    let tol = s["tolerance"].as_f64().unwrap();
    let reached = figures.min_error.values().filter(|e| **e < tol).count() as u64;
    assert_eq!(s["targets_reached"].as_u64(), Some(reached), "{s:#}");
    let hmi = session_out
        .lines()
        .find_map(|l| l.strip_prefix("hmi: ")?.split_once(" reaches reached"))
        .and_then(|(n, _)| n.split('/').next()?.parse::<u64>().ok())
        .unwrap_or_else(|| panic!("no HMI verdict in:\n{session_out}"));
    assert!(hmi >= 1 && hmi <= reached, "HMI {hmi}, summary {reached}");
    for topic in TOPICS {
        assert_eq!(
            s["messages"][topic], v["topics"][topic]["messages"],
            "{topic}"
        );
    }
    // Sane numbers.
    let (lo, hi) = (
        s["session"]["f_min_n"].as_f64().unwrap(),
        s["session"]["f_max_n"].as_f64().unwrap(),
    );
    assert!(0.0 < lo && lo < hi, "bounds [{lo}, {hi}]");
    assert_eq!(s["tensions_within_bounds"], Value::Bool(true), "{s:#}");
    let cables = s["tensions"].as_array().unwrap();
    assert_eq!(cables.len(), 4, "Sophia-4 has four cables");
    for c in cables {
        let (min, max) = (c["min_n"].as_f64().unwrap(), c["max_n"].as_f64().unwrap());
        assert!(
            lo - 1e-6 <= min && min <= max && max <= hi + 1e-6,
            "{c} outside [{lo}, {hi}]"
        );
    }
    assert!(s["targets_reached"].as_u64().unwrap() >= 1, "{s:#}");
    let first = &s["targets"][0];
    assert_eq!(first["reached"], Value::Bool(true), "{first}");
    assert!(first["time_to_reach_s"].as_f64().unwrap() > 0.1, "{first}");
    let rms = s["rms_tracking_error"].as_f64().unwrap();
    assert!(rms > 0.0 && rms < 0.01, "RMS tracking error {rms} m");
    assert_eq!(s["safe_hold_share"].as_f64(), Some(0.0));
    assert_eq!(s["fault_share"].as_f64(), Some(0.0));
    assert_eq!(s["session"]["mode"], "lockstep");
    assert!(s["deadline_misses"].is_null(), "lockstep has no deadlines");
    let states: Vec<&str> = s["state_changes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["to"].as_str().unwrap())
        .collect();
    assert_eq!(states.last(), Some(&"running"), "{states:?}");

    // A cut log does not pass.
    let bytes = std::fs::read(&mcap).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = cdpr(&["report", "--validate", cut.to_str().unwrap(), "--json"]);
    assert!(!o.status.success(), "a cut log validated: {}", text(&o));
}

#[test]
fn report_help_explains_the_outputs_and_units() {
    let o = cdpr(&["report", "--help"]);
    assert!(o.status.success(), "{}", text(&o));
    let h = String::from_utf8_lossy(&o.stdout);
    for word in ["summary.json", "µs", "--validate", "--out", "svg", "mm"] {
        assert!(h.contains(word), "no `{word}` in:\n{h}");
    }
}
