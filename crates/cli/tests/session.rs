//! End-to-end tests of `cdpr session`: real processes, real iceoryx2 shared memory, real
//! MCAP files. Each test uses its own output folder (under `target/session-tests/`) and its
//! own service prefix, and synchronises on what the session says or leaves (a line on its
//! output, its exit, its files), never on a sleep. The shared machinery is in `common/`.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use common::{Launch, Log, SESSIONS, number_after, root, slot};
use serde_json::Value;

/// A fresh output folder `target/session-tests/<name>`, removed (the session creates it).
fn out(name: &str) -> std::path::PathBuf {
    let d = SESSIONS.out(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `cdpr session ARGS --out DIR` to its end (the caller holds the machine's slots).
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
    let _machine = slot(common::CAPACITY);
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
    for topic in cdpr_hil::topics::channel::ALL_NAMES {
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
    let _machine = slot(common::CAPACITY);
    let (a, b) = (out("par-a"), out("par-b"));
    let args = ["--lockstep", "--duration", "2", "--seed", "3"];
    let (ra, rb) = std::thread::scope(|s| {
        let ha = s.spawn(|| session(&args, &a));
        let hb = s.spawn(|| session(&args, &b));
        (ha.join().unwrap(), hb.join().unwrap())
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
fn realtime_session_measures_round_trips_and_deadline_misses() {
    let s = common::start(SESSIONS, "realtime", &["--duration", "3"]);
    let o = s.finish();
    assert!(o.status.success(), "{}", o.text);
    let s = o.summary();
    let steps = s["messages"]["/plant/truth"].as_u64().unwrap();
    let rtt = &s["round_trip_us"];
    // Every period answered in time has a round trip: all but a few.
    let samples = rtt["samples"].as_u64().unwrap();
    assert!(
        samples * 100 >= steps * 95 && samples <= steps,
        "{samples} round trips over {steps} periods"
    );
    let p50 = rtt["p50"].as_f64().unwrap();
    let p99 = rtt["p99"].as_f64().unwrap();
    assert!(0.0 < p50 && p50 <= p99, "p50 {p50} µs, p99 {p99} µs");
    // The target is p99 ≤ 200 µs on an idle machine (PERFORMANCE.md: 58–63 µs there, 52–59
    // µs *median* under load). This machine is shared, so the bound is on the median: 200
    // µs, three times what it measures under load.
    assert!(p50 <= 200.0, "median round trip {p50} µs");
    // Deadline misses: the summary's count is the plant's own (its closing line), and stays
    // below 5 % of the steps: ten times the 0.5 % target (met idle, 0.3–0.6 % measured under
    // load), because other jobs share this machine.
    let misses = s["deadline_misses"]
        .as_u64()
        .expect("realtime counts misses");
    let plant = o.plant_summary();
    let own: u64 = plant
        .split(" deadline misses")
        .next()
        .and_then(|l| l.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no deadline misses in `{plant}`"));
    assert_eq!(misses, own, "summary {misses}, plant: {plant}");
    assert!(
        misses * 20 <= steps,
        "{misses} deadline misses in {steps} steps"
    );
    let simulated = s["simulated_s"].as_f64().unwrap();
    assert!((simulated - 3.0).abs() < 0.2, "simulated {simulated} s");
    println!(
        "realtime 3 s: round trip p50 {p50} µs, p99 {p99} µs, deadline misses {misses} of {steps}"
    );
}

/// The closed loop of the shoulder and the wrist, from the log's summary: every reach the
/// exercise finished was reached, and the HMI agrees; every commanded tension within the
/// log's own bounds; the tracking error of the minimum-jerk plan bounded.
#[test]
fn shoulder_and_wrist_sessions_run() {
    // RMS of |pose − desired| over the running periods. Measured (lockstep, deterministic):
    // shoulder 0.0167 rad, wrist 0.0088 rad; the bounds are those plus half (a controller
    // that stopped tracking its plan is off by tenths of a radian).
    for (dev, rms_bound) in [("shao-config1", 0.025), ("wrist-cdwp", 0.013)] {
        let s = common::start(
            SESSIONS,
            dev,
            &["--lockstep", "--device", dev, "--duration", "8"],
        );
        let o = s.finish();
        assert!(o.status.success(), "{dev}: {}", o.text);
        let s = o.summary();
        assert!(
            s["messages"]["/controller/status"].as_u64().unwrap() >= 8000,
            "{dev}: {s}"
        );
        let states: Vec<&str> = s["state_changes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["to"].as_str().unwrap())
            .collect();
        assert!(
            !states.contains(&"fault") && !states.contains(&"safe-hold"),
            "{dev}: {states:?}"
        );
        // Reaches: every finished one reached, at least two of them.
        let targets = s["targets"].as_array().unwrap();
        let finished: Vec<&Value> = targets.iter().filter(|t| t["finished"] == true).collect();
        assert!(
            finished.len() >= 2,
            "{dev}: {} reaches finished",
            finished.len()
        );
        for t in &finished {
            assert_eq!(t["reached"], true, "{dev}: {t}");
        }
        let (k, n) = o.hmi_reaches();
        assert!(
            k == n && n >= 2,
            "{dev}: the HMI says {k}/{n} reaches reached"
        );
        // Tensions: the summary's verdict and each cable's range, against the log's bounds.
        let log = o.log();
        let (lo, hi) = (log.meta_f64("f_min_n"), log.meta_f64("f_max_n"));
        assert_eq!(s["tensions_within_bounds"], true, "{dev}: {s}");
        for c in s["tensions"].as_array().unwrap() {
            let (min, max) = (c["min_n"].as_f64().unwrap(), c["max_n"].as_f64().unwrap());
            assert!(
                lo - 1e-6 <= min && max <= hi + 1e-6,
                "{dev}: {c} outside [{lo}, {hi}]"
            );
        }
        log.assert_tensions_in_bounds();
        let tol = s["tolerance"].as_f64().unwrap();
        let rms = s["rms_tracking_error"].as_f64().unwrap();
        println!("{dev}: {k}/{n} reaches, RMS tracking error {rms:.4} rad (tolerance {tol:.4})");
        assert!(
            rms > 0.0 && rms <= rms_bound,
            "{dev}: RMS tracking error {rms} rad (bound {rms_bound}, tolerance {tol})"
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
    // iceoryx2's dead nodes are machine-wide, and every session cleans all of them when it
    // starts: another session starting on this machine between the kill and the second start
    // would clean them first. Where user namespaces are allowed, both sessions therefore run
    // in a private mount namespace with their own /dev/shm and /tmp/iceoryx2 (as the
    // full-disk fault test does), so that only the second can clean them; elsewhere the two
    // run directly and another session on the machine could take the cleaning away.
    let private = "mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp/iceoryx2";
    let probe = Command::new("unshare")
        .args(["-rm", "sh", "-c", private])
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    let prefix = SESSIONS.prefix("stale");
    let (a, b) = (out("stale-a"), out("stale-b"));
    if probe {
        let _machine = slot(common::CAPACITY);
        // A realtime session, far longer than the test: it is certainly running when every
        // one of its processes is SIGKILLed, once its controller runs (a line in its output).
        let script = format!(
            r#"{private}
"$0" session --duration 60 --prefix "$1" --out "$2" > "$3" 2>&1 &
first=$!
i=0
until grep -q 'armed -> running' "$3"; do
  i=$((i + 1)); if [ $i -gt 1200 ]; then echo "the first session never ran" >&2; kill -9 $first; exit 3; fi
  sleep 0.05
done
pkill -9 -f -- "--prefix $1 "
wait $first
echo "first session: exit status $?"
exec "$0" session --lockstep --duration 1 --prefix "$1" --out "$4""#
        );
        let log = root().join("target/session-tests/stale-a.log");
        let o = Command::new("unshare")
            .args([
                "-rm",
                "sh",
                "-c",
                &script,
                env!("CARGO_BIN_EXE_cdpr"),
                &prefix,
            ])
            .arg(&a)
            .arg(&log)
            .arg(&b)
            .current_dir(root())
            .output()
            .unwrap();
        let first = std::fs::read_to_string(&log).unwrap_or_default();
        // 128 + 9: the first session was SIGKILLed, mid-run.
        assert!(
            text(&o).contains("first session: exit status 137"),
            "{}\nfirst session:\n{first}",
            text(&o)
        );
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("stale iceoryx2 node"), "{}", text(&o));
        return;
    }
    let first = common::start_with(
        SESSIONS,
        "stale-a",
        &["--duration", "60"],
        Launch {
            prefix: Some(prefix.clone()),
            ..Launch::default()
        },
        &|_| {},
    );
    first.wait_for("armed -> running", Duration::from_secs(60));
    // SIGKILL the session and every role process: nothing gets to clean up.
    let killed = Command::new("pkill")
        .args(["-9", "-f", &prefix])
        .status()
        .unwrap();
    assert!(
        killed.success(),
        "pkill found no process of the first session"
    );
    let a = first.finish();
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(a.status.signal(), Some(9), "the first session was killed");
    let _machine = slot(common::CAPACITY);
    let o = session(&["--lockstep", "--duration", "1", "--prefix", &prefix], &b);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("stale iceoryx2 node"), "{}", text(&o));
}

#[test]
fn killing_the_controller_mid_run_leads_to_the_safe_state_and_a_readable_log() {
    let s = common::start(SESSIONS, "kill-controller", &["--duration", "8"]);
    s.running(Duration::from_millis(1500));
    s.signal("controller", "-KILL");
    let o = s.finish();
    assert!(
        !o.status.success(),
        "a killed controller must make the session fail:\n{}",
        o.text
    );
    assert!(
        o.text.contains("the controller process ended unexpectedly"),
        "the message must name the controller:\n{}",
        o.text
    );
    // outcome.json records it by kind: first the controller's process ended; after it only
    // its consequences (the controller lost, its topics missing from the log's check), no
    // latched fault and no hung plant.
    let kinds = o.failure_kinds();
    assert_eq!(
        kinds.first().map(String::as_str),
        Some("process-ended"),
        "{kinds:?}\n{}",
        o.text
    );
    assert!(
        kinds
            .iter()
            .all(|k| ["process-ended", "controller-lost", "log-invalid"].contains(&k.as_str())),
        "{kinds:?}\n{}",
        o.text
    );
    // The log reads to its end and holds the safe state after the kill.
    let log = o.log();
    assert!(log.closed, "the logger survives and closes the log");
    let commands: Vec<f64> = log.topic("/controller/command").map(|m| m.t).collect();
    let truth = log.topic("/plant/truth").count();
    assert!(
        commands.len() > 1000 && truth > commands.len(),
        "{} commands, {truth} truth",
        commands.len()
    );
    let last_command = *commands.last().unwrap();
    log.assert_complete_until(last_command);
    let lost = log
        .topic("/plant/truth")
        .find(|m| m.v["controller_lost"] == true)
        .expect("the plant never declared the controller lost")
        .t;
    let detection = lost - last_command;
    println!(
        "controller killed: last command at {last_command:.3} s, plant safe state at {lost:.3} s ({:.0} ms later)",
        detection * 1e3
    );
    // The plant's rule is 50 ms of silence; 2 ms for the last period's own timing.
    assert!(
        detection > 0.0 && detection <= 0.052,
        "detection took {:.1} ms",
        detection * 1e3
    );
    // Safe state: every drive at f_min·r (the log's own), cables taut, to the end.
    let held = log.assert_holds_f_min_from(lost + 0.02, 0.01);
    assert!(held > 100, "only {held} periods logged in the safe state");
}

#[test]
fn ctrl_c_ends_the_session_cleanly_with_a_complete_log_and_summary() {
    let launch = Launch {
        own_group: true,
        ..Launch::default()
    };
    let s = common::start_with(SESSIONS, "ctrl-c", &["--duration", "30"], launch, &|_| {});
    // The HMI's first verdict on a reach: by then the log holds at least that much.
    s.wait_for("hmi: reach ", Duration::from_secs(60));
    let t = Instant::now();
    s.interrupt();
    let o = s.finish();
    // Ctrl-C stops every role at once and the logger closes the file; 10 s covers a loaded
    // machine (measured: well under 2 s).
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "Ctrl-C took {:?} to end the session",
        t.elapsed()
    );
    let reach = o.line("hmi: reach ").unwrap().to_string();
    let reach_t = number_after(&reach, " in ");
    let s = o.summary();
    let n = s["messages"]["/plant/sensors"].as_u64().unwrap();
    let log = Log::read(&o.dir.join("session.mcap"));
    assert!(
        n as f64 >= reach_t * log.meta_f64("rate_hz"),
        "the log holds {n} periods, the first reach took {reach_t} s: {}",
        o.text
    );
    // The file was finished: it has its summary section, every record reads, and every
    // period is there.
    assert!(log.closed && log.truncated.is_none());
    let last = log.topic("/plant/truth").last().unwrap().t;
    assert_eq!(log.assert_complete_until(last), n);
    let r = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .arg("report")
        .arg(o.dir.join("session.mcap"))
        .arg("--out")
        .arg(o.dir.join("report"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", text(&r));
}
