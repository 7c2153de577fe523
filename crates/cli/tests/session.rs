//! End-to-end tests of `cdpr session`: real processes, real iceoryx2 shared memory, real
//! MCAP files. Each test uses its own output folder and its own service prefix.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn out(name: &str) -> PathBuf {
    let d = root().join("target/session-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn session(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .arg("session")
        .args(args)
        .arg("--out")
        .arg(dir)
        .current_dir(root())
        .output()
        .expect("cannot run cdpr session")
}

fn summary(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("no summary.json");
    serde_json::from_str(&text).unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn lockstep_with_the_same_seed_gives_the_same_mcap_message_for_message() {
    let (a, b, c) = (out("det-a"), out("det-b"), out("det-c"));
    let args = ["--lockstep", "--duration", "3", "--seed", "7"];
    let oa = session(&args, &a);
    let ob = session(&args, &b);
    assert!(oa.status.success(), "{}", text(&oa));
    assert!(ob.status.success(), "{}", text(&ob));
    let ma = std::fs::read(a.join("session.mcap")).unwrap();
    let mb = std::fs::read(b.join("session.mcap")).unwrap();
    assert!(ma.len() > 100_000, "a 3 s log is not {} bytes", ma.len());
    assert!(ma == mb, "same seed, different logs");
    let s = summary(&a);
    for topic in [
        "/plant/sensors",
        "/plant/truth",
        "/controller/command",
        "/controller/status",
        "/hmi/target",
        "/scene",
    ] {
        assert!(
            s["messages"][topic].as_u64().unwrap_or(0) > 0,
            "no {topic} in the log: {s}"
        );
    }
    // Every control period is logged on every per-period topic.
    let n = s["messages"]["/plant/sensors"].as_u64().unwrap();
    assert_eq!(s["messages"]["/controller/command"].as_u64().unwrap(), n);
    assert_eq!(s["messages"]["/plant/truth"].as_u64().unwrap(), n);
    // Another seed, another patient (tremor and noise): another log.
    let oc = session(&["--lockstep", "--duration", "3", "--seed", "8"], &c);
    assert!(oc.status.success(), "{}", text(&oc));
    assert!(std::fs::read(c.join("session.mcap")).unwrap() != ma);
}

#[test]
fn two_sessions_at_once_do_not_cross() {
    let (a, b) = (out("par-a"), out("par-b"));
    let spawn = |dir: &Path| {
        Command::new(env!("CARGO_BIN_EXE_cdpr"))
            .args([
                "session",
                "--lockstep",
                "--duration",
                "2",
                "--seed",
                "3",
                "--out",
            ])
            .arg(dir)
            .current_dir(root())
            .output()
    };
    let (ra, rb) = std::thread::scope(|s| {
        let ha = s.spawn(|| spawn(&a));
        let hb = s.spawn(|| spawn(&b));
        (ha.join().unwrap().unwrap(), hb.join().unwrap().unwrap())
    });
    assert!(ra.status.success(), "{}", text(&ra));
    assert!(rb.status.success(), "{}", text(&rb));
    // Crossed topics would interleave two plants' messages: the logs would differ.
    assert!(
        std::fs::read(a.join("session.mcap")).unwrap()
            == std::fs::read(b.join("session.mcap")).unwrap()
    );
}

#[test]
fn a_prefix_in_use_is_refused_with_a_clear_message() {
    let a = out("prefix-a");
    let prefix = format!("cdpr/test-prefix-{}", std::process::id());
    let mut first = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args([
            "session",
            "--lockstep",
            "--duration",
            "6",
            "--prefix",
            &prefix,
            "--out",
        ])
        .arg(&a)
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the first session's log exists (its services are up).
    let t = Instant::now();
    while !a.join("session.mcap").exists() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = session(
        &["--lockstep", "--duration", "1", "--prefix", &prefix],
        &out("prefix-b"),
    );
    let _ = first.wait();
    assert!(
        !o.status.success(),
        "a second session on a live prefix must be refused"
    );
    assert!(
        text(&o).contains("another session with this prefix is running"),
        "{}",
        text(&o)
    );
}

#[test]
fn realtime_session_measures_round_trips_and_deadline_misses() {
    let d = out("realtime");
    let o = session(&["--duration", "3"], &d);
    assert!(o.status.success(), "{}", text(&o));
    let s = summary(&d);
    let rtt = &s["round_trip_us"];
    assert!(rtt["samples"].as_u64().unwrap() > 2000, "{s}");
    let p50 = rtt["p50"].as_f64().unwrap();
    assert!(
        p50 > 0.0 && p50 < 1000.0,
        "median round trip {p50} µs at 1 kHz"
    );
    assert!(s["deadline_misses"].as_u64().is_some());
    let simulated = s["simulated_s"].as_f64().unwrap();
    assert!((simulated - 3.0).abs() < 0.2, "simulated {simulated} s");
    println!(
        "realtime 3 s: round trip p50 {p50} µs, p99 {} µs, deadline misses {}",
        rtt["p99"], s["deadline_misses"]
    );
}

#[test]
fn shoulder_and_wrist_sessions_run() {
    for dev in ["shao-config1", "wrist-cdwp"] {
        let d = out(dev);
        let o = session(&["--lockstep", "--device", dev, "--duration", "4"], &d);
        assert!(o.status.success(), "{dev}: {}", text(&o));
        let s = summary(&d);
        assert!(
            s["messages"]["/controller/status"].as_u64().unwrap() >= 4000,
            "{dev}: {s}"
        );
        let states: Vec<&str> = s["state_changes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["to"].as_str().unwrap())
            .collect();
        assert!(!states.contains(&"fault"), "{dev}: {states:?}");
        assert!(
            text(&o).contains("reached"),
            "{dev}: no reach completed\n{}",
            text(&o)
        );
    }
}

#[test]
fn bad_arguments_are_errors_not_panics() {
    let d = out("bad");
    for (args, needle) in [
        (vec!["--rate", "50000"], "allowed: [100, 10000] Hz"),
        (vec!["--scenario", "nope"], "no scenario `nope`"),
        (vec!["--duration", "-3"], "--duration -3 s is out of range"),
        (vec!["--prefix", "bad prefix!"], "is invalid"),
    ] {
        let o = session(&args, &d);
        assert!(!o.status.success());
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
        assert!(!text(&o).contains("panicked"));
    }
}

#[test]
fn services_left_by_a_killed_session_are_cleaned_up() {
    let a = out("stale-a");
    let prefix = format!("cdpr/test-stale-{}", std::process::id());
    let mut first = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args([
            "session",
            "--lockstep",
            "--duration",
            "30",
            "--prefix",
            &prefix,
            "--out",
        ])
        .arg(&a)
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !a.join("session.mcap").exists() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    // SIGKILL the session and every role process: nothing gets to clean up.
    let killed = Command::new("pkill")
        .args(["-9", "-f", &prefix])
        .status()
        .unwrap();
    assert!(
        killed.success(),
        "pkill found no process of the first session"
    );
    let _ = first.wait();
    let o = session(
        &["--lockstep", "--duration", "1", "--prefix", &prefix],
        &out("stale-b"),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("stale iceoryx2 node"), "{}", text(&o));
}

/// Every message of one topic: (log time in s, JSON body).
fn read_topic(mcap_path: &Path, topic: &str) -> Vec<(f64, Value)> {
    let bytes = std::fs::read(mcap_path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.expect("unreadable MCAP record"))
        .filter(|m| m.channel.topic == topic)
        .map(|m| {
            (
                m.log_time as f64 * 1e-9,
                serde_json::from_slice(&m.data).unwrap(),
            )
        })
        .collect()
}

#[test]
fn killing_the_controller_mid_run_leads_to_the_safe_state_and_a_readable_log() {
    let d = out("kill-controller");
    let prefix = format!("cdpr/test-kill-{}", std::process::id());
    let child = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(["session", "--duration", "8", "--prefix", &prefix, "--out"])
        .arg(&d)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(3500));
    let killed = Command::new("pkill")
        .args(["-9", "-f", &format!("cdpr controller --prefix {prefix}")])
        .status()
        .unwrap();
    assert!(killed.success(), "no controller process to kill");
    let o = child.wait_with_output().unwrap();
    let all = text(&o);
    assert!(
        !o.status.success(),
        "a killed controller must make the session fail:\n{all}"
    );
    assert!(
        all.contains("controller"),
        "the message must name the controller:\n{all}"
    );
    // The log reads to its end and holds the safe state after the kill.
    let log = d.join("session.mcap");
    let commands = read_topic(&log, "/controller/command");
    let truth = read_topic(&log, "/plant/truth");
    assert!(
        commands.len() > 1000 && truth.len() > commands.len(),
        "{} commands, {} truth",
        commands.len(),
        truth.len()
    );
    let last_command = commands.last().unwrap().0;
    let lost = truth
        .iter()
        .find(|(_, v)| v["controller_lost"] == true)
        .expect("the plant never declared the controller lost");
    let detection = lost.0 - last_command;
    println!(
        "controller killed: last command at {last_command:.3} s, plant safe state at {:.3} s ({:.0} ms later)",
        lost.0,
        detection * 1e3
    );
    assert!(
        detection > 0.0 && detection <= 0.06,
        "detection took {:.1} ms",
        detection * 1e3
    );
    // Safe state: every drive at f_min·r, cables taut.
    let f_min = 5.0;
    let r = 0.016;
    let (_, later) = truth
        .iter()
        .rev()
        .find(|(t, _)| *t > lost.0 + 0.2)
        .expect("no truth 200 ms after the safe state");
    for tau in later["motor_torque"].as_array().unwrap() {
        assert!(
            (tau.as_f64().unwrap() - f_min * r).abs() < 1e-3,
            "motor torque {tau} in the safe state"
        );
    }
}

#[test]
fn ctrl_c_ends_the_session_cleanly_with_a_complete_log_and_summary() {
    use std::os::unix::process::CommandExt;
    let d = out("ctrl-c");
    let child = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(["session", "--duration", "30", "--out"])
        .arg(&d)
        .current_dir(root())
        .process_group(0) // its own group, like a shell job, so Ctrl-C reaches every process
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(3000));
    let pgid = child.id();
    let sent = Command::new("kill")
        .args(["-INT", "--", &format!("-{pgid}")])
        .status()
        .unwrap();
    assert!(sent.success());
    let t = Instant::now();
    let o = child.wait_with_output().unwrap();
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "Ctrl-C took {:?} to end the session",
        t.elapsed()
    );
    let s = summary(&d);
    let n = s["messages"]["/plant/sensors"].as_u64().unwrap();
    assert!(n > 1500, "the log holds {n} periods: {}", text(&o));
    // The file was finished: it has its summary section and every record reads.
    let r = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .arg("report")
        .arg(d.join("session.mcap"))
        .arg("--out")
        .arg(d.join("report"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", text(&r));
    assert_eq!(
        read_topic(&d.join("session.mcap"), "/plant/sensors").len() as u64,
        n
    );
}
