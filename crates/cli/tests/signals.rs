//! Supervision of `cdpr session` and the safety of its log under hostile conditions
//! (docs/RELIABILITY.md, "Supervision and logs"): real processes, real signals from the
//! kernel, real MCAP files read back with the `mcap` crate and `cdpr report --validate`.
//!
//! * Every way the session process can end (SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGKILL) ends
//!   every child; a stopped session (SIGSTOP) makes them stop on their own; Ctrl-C (SIGINT
//!   to the whole process group) leaves only whole periods in the log. Each test
//!   measures, from real processes, the time from the signal to the plant's safe state
//!   (the plant's own `CLOCK_MONOTONIC` stamp, compared with the test's clock at the
//!   `kill`) and to the last child's exit (`/proc/<pid>` gone or a zombie, polled every
//!   0.2 ms), and asserts both against the bound.
//! * A start-up abort leaves no process behind; no session runs unlogged.
//! * The output folder is locked; a log is never overwritten.
//! * A logger killed at any moment leaves a file that reads up to its last chunk.
//!
//! The tests run one at a time (realtime timing), each with its own prefix and folder under
//! `target/signal-tests/`; each prints its figures and writes them to
//! `target/signal-tests/figures/<test>.txt` (`cargo test -p cli --test signals --
//! --nocapture`).

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use rustix::process::{Pid, Signal};
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// A fresh (removed) output folder path `target/signal-tests/<name>`; not created.
fn out(name: &str) -> PathBuf {
    let d = root().join("target/signal-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.parent().unwrap()).unwrap();
    d
}

fn prefix(name: &str) -> String {
    format!("cdpr/sig-{name}-{}", std::process::id())
}

/// One session at a time: realtime timing is what these tests measure.
static ALONE: Mutex<()> = Mutex::new(());

fn alone() -> MutexGuard<'static, ()> {
    ALONE.lock().unwrap_or_else(|e| e.into_inner())
}

/// The machine's monotonic clock (ns), as the processes stamp their lines.
fn mono() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

fn record(test: &str, text: &str) {
    println!("{text}");
    let d = root().join("target/signal-tests/figures");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join(format!("{test}.txt")), format!("{text}\n")).unwrap();
}

// ---------------------------------------------------------------------------------------
// A running session, its output lines collected as they arrive.

type Lines = Arc<Mutex<Vec<String>>>;

struct Run {
    child: Child,
    dir: PathBuf,
    prefix: String,
    lines: Lines,
    readers: Vec<std::thread::JoinHandle<()>>,
}

struct Ended {
    status: ExitStatus,
    text: String,
    dir: PathBuf,
}

fn collect(
    stream: impl std::io::Read + Send + 'static,
    lines: &Lines,
) -> std::thread::JoinHandle<()> {
    let lines = lines.clone();
    std::thread::spawn(move || {
        for l in BufReader::new(stream).lines().map_while(Result::ok) {
            lines.lock().unwrap().push(l);
        }
    })
}

/// `cdpr session ARGS --prefix P --out DIR`, through `wrap` (a program and its arguments,
/// before the session's command line) when given.
fn start_wrapped(name: &str, dir: &Path, args: &[&str], wrap: &[String]) -> Run {
    start_with(name, dir, args, wrap, false)
}

/// As [`start_wrapped`]; with `own_group`, the session leads a process group of its own
/// (as a shell's foreground job does), so that a signal can go to the whole group as the
/// terminal's Ctrl-C sends it.
fn start_with(name: &str, dir: &Path, args: &[&str], wrap: &[String], own_group: bool) -> Run {
    let prefix = prefix(name);
    let exe = env!("CARGO_BIN_EXE_cdpr");
    let mut cmd: Vec<String> = wrap.to_vec();
    cmd.extend([exe.to_string(), "session".into()]);
    cmd.extend(args.iter().map(|a| a.to_string()));
    cmd.extend([
        "--prefix".into(),
        prefix.clone(),
        "--out".into(),
        dir.display().to_string(),
    ]);
    let mut command = Command::new(&cmd[0]);
    if own_group {
        std::os::unix::process::CommandExt::process_group(&mut command, 0);
    }
    let mut child = command
        .args(&cmd[1..])
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start cdpr session");
    let lines: Lines = Arc::new(Mutex::new(Vec::new()));
    let readers = vec![
        collect(child.stdout.take().unwrap(), &lines),
        collect(child.stderr.take().unwrap(), &lines),
    ];
    Run {
        child,
        dir: dir.to_path_buf(),
        prefix,
        lines,
        readers,
    }
}

fn start(name: &str, dir: &Path, args: &[&str]) -> Run {
    start_wrapped(name, dir, args, &[])
}

impl Run {
    fn text(&self) -> String {
        self.lines.lock().unwrap().join("\n")
    }

    /// Waits (at most `timeout`) for a line containing `needle`; returns it.
    fn wait_for(&self, needle: &str, timeout: Duration) -> String {
        let t = Instant::now();
        loop {
            if let Some(l) = self
                .lines
                .lock()
                .unwrap()
                .iter()
                .find(|l| l.contains(needle))
            {
                return l.clone();
            }
            assert!(
                t.elapsed() < timeout,
                "no `{needle}` within {timeout:?}:\n{}",
                self.text()
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn pid(&self) -> Pid {
        Pid::from_raw(self.child.id() as i32).unwrap()
    }

    /// The session's four role processes: (role, pid), from /proc.
    fn roles(&self) -> Vec<(String, i32)> {
        let mine = self.child.id() as i32;
        let kids: Vec<(String, i32)> = processes()
            .into_iter()
            .filter(|p| p.ppid == mine)
            .filter_map(|p| p.argv.get(1).map(|r| (r.clone(), p.pid)))
            .collect();
        let mut names: Vec<&str> = kids.iter().map(|(r, _)| r.as_str()).collect();
        names.sort_unstable();
        assert_eq!(
            names,
            ["controller", "hmi", "logger", "plant"],
            "the session's children: {kids:?}"
        );
        kids
    }

    fn finish(mut self) -> Ended {
        let t = Instant::now();
        let status = loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                break st;
            }
            if t.elapsed() > Duration::from_secs(120) {
                let _ = self.child.kill();
                panic!("the session did not end within 120 s:\n{}", self.text());
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        for r in self.readers.drain(..) {
            let _ = r.join();
        }
        Ended {
            status,
            text: self.text(),
            dir: self.dir.clone(),
        }
    }
}

impl Ended {
    fn outcome(&self) -> Value {
        let t = std::fs::read_to_string(self.dir.join("outcome.json")).expect("no outcome.json");
        serde_json::from_str(&t).unwrap()
    }
}

// ---------------------------------------------------------------------------------------
// Processes, from /proc.

struct Proc {
    pid: i32,
    ppid: i32,
    state: char,
    argv: Vec<String>,
}

fn stat(pid: i32) -> Option<(char, i32)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // `pid (comm) state ppid …`; comm may hold spaces and parentheses.
    let rest = &s[s.rfind(')')? + 2..];
    let mut f = rest.split(' ');
    let state = f.next()?.chars().next()?;
    let ppid = f.next()?.parse().ok()?;
    Some((state, ppid))
}

fn processes() -> Vec<Proc> {
    let mut v = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<i32>().ok()) else {
            continue;
        };
        let Some((state, ppid)) = stat(pid) else {
            continue;
        };
        let argv = std::fs::read(format!("/proc/{pid}/cmdline"))
            .map(|b| {
                b.split(|c| *c == 0)
                    .filter(|a| !a.is_empty())
                    .map(|a| String::from_utf8_lossy(a).into_owned())
                    .collect()
            })
            .unwrap_or_default();
        v.push(Proc {
            pid,
            ppid,
            state,
            argv,
        });
    }
    v
}

/// Live (not zombie) processes whose command line names `prefix`.
fn left_behind(prefix: &str) -> Vec<String> {
    processes()
        .into_iter()
        .filter(|p| !matches!(p.state, 'Z' | 'X'))
        .filter(|p| p.argv.iter().any(|a| a == prefix))
        .map(|p| format!("{} {}", p.pid, p.argv.join(" ")))
        .collect()
}

fn exited(pid: i32) -> bool {
    stat(pid).is_none_or(|(state, _)| matches!(state, 'Z' | 'X'))
}

/// Polls until every process has exited (or `timeout`); each one's exit time (monotonic ns).
fn watch_exits(pids: &[(String, i32)], timeout: Duration) -> Vec<(String, u64)> {
    let mut left: Vec<(String, i32)> = pids.to_vec();
    let mut done = Vec::new();
    let t = Instant::now();
    while !left.is_empty() && t.elapsed() < timeout {
        let now = mono();
        left.retain(|(name, pid)| {
            if exited(*pid) {
                done.push((name.clone(), now));
                false
            } else {
                true
            }
        });
        std::thread::sleep(Duration::from_micros(200));
    }
    assert!(left.is_empty(), "still running after {timeout:?}: {left:?}");
    done
}

/// What a signal to the session led to, measured from the signal.
struct Measured {
    /// To the plant's safe state (ms).
    safe_ms: f64,
    /// To each child's exit (ms), in order of exit.
    exits: Vec<(String, f64)>,
}

impl Measured {
    fn last_exit_ms(&self) -> f64 {
        self.exits.iter().map(|(_, t)| *t).fold(0.0, f64::max)
    }

    fn describe(&self) -> String {
        let exits: Vec<String> = self
            .exits
            .iter()
            .map(|(n, t)| format!("{n} {t:.1}"))
            .collect();
        format!(
            "safe state {:.1} ms, last child's exit {:.1} ms (exits, ms: {})",
            self.safe_ms,
            self.last_exit_ms(),
            exits.join(", ")
        )
    }
}

/// A realtime session of Sophia-4 that runs; returns it once the controller is running
/// and 1.5 s more have passed.
fn running_session(name: &str) -> Run {
    let r = start(name, &out(name), &["--duration", "20"]);
    r.wait_for("armed -> running", Duration::from_secs(60));
    std::thread::sleep(Duration::from_millis(1500));
    r
}

/// Sends `sig` to the session process and measures what follows.
fn signal_session(r: &Run, sig: Signal) -> Measured {
    signal_and_measure(r, sig, false)
}

/// Sends `sig` to the session process, or with `group` to its whole process group (the
/// session and every role process at once, as the terminal's Ctrl-C does), and measures
/// what follows.
fn signal_and_measure(r: &Run, sig: Signal, group: bool) -> Measured {
    let kids = r.roles();
    // The instrument (this thread only) runs SCHED_FIFO above the session where permitted,
    // so that a loaded machine delays neither the signal nor the polls.
    let tid = rustix::thread::gettid().as_raw_nonzero().to_string();
    let _ = Command::new("chrt").args(["-f", "-p", "50", &tid]).status();
    let t0 = mono();
    if group {
        rustix::process::kill_process_group(r.pid(), sig).unwrap();
    } else {
        rustix::process::kill_process(r.pid(), sig).unwrap();
    }
    let exits = watch_exits(&kids, Duration::from_secs(10));
    let tid = rustix::thread::gettid().as_raw_nonzero().to_string();
    let _ = Command::new("chrt").args(["-o", "-p", "0", &tid]).status();
    let line = r.wait_for("(safe state) from CLOCK_MONOTONIC", Duration::from_secs(1));
    let stamp: f64 = line
        .rsplit("CLOCK_MONOTONIC ")
        .next()
        .and_then(|s| s.trim_end_matches(" s").trim().parse().ok())
        .unwrap_or_else(|| panic!("no stamp in `{line}`"));
    let ms = |ns: u64| (ns as f64 - t0 as f64) * 1e-6;
    Measured {
        safe_ms: (stamp * 1e9 - t0 as f64) * 1e-6,
        exits: exits.into_iter().map(|(n, t)| (n, ms(t))).collect(),
    }
}

// ---------------------------------------------------------------------------------------
// Reading a log back.

struct Log {
    /// (topic, log time ns, body), up to the first unreadable record.
    msgs: Vec<(String, u64, Value)>,
    /// Why reading stopped early, if it did.
    truncated: Option<String>,
    /// Whether the file was finished (its summary section reads).
    finished: bool,
    bytes: usize,
}

fn read_log(path: &Path) -> Log {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut msgs = Vec::new();
    let mut truncated = None;
    match mcap::MessageStream::new(&bytes) {
        Ok(stream) => {
            for m in stream {
                match m {
                    Ok(m) => msgs.push((
                        m.channel.topic.clone(),
                        m.log_time,
                        serde_json::from_slice(&m.data).expect("a readable body is not JSON"),
                    )),
                    Err(e) => {
                        truncated = Some(e.to_string());
                        break;
                    }
                }
            }
        }
        Err(e) => truncated = Some(e.to_string()),
    }
    Log {
        msgs,
        truncated,
        finished: matches!(mcap::Summary::read(&bytes), Ok(Some(_))),
        bytes: bytes.len(),
    }
}

const PER_PERIOD: [&str; 4] = cdpr_hil::topics::channel::PER_PERIOD_NAMES;

impl Log {
    /// What reads is whole: every per-period topic counts its steps from 1 without a gap
    /// and log times never go back. Returns the steps of `/plant/sensors`.
    fn assert_consistent(&self) -> u64 {
        let mut last_time = 0;
        let mut steps = 0;
        for topic in PER_PERIOD {
            let mut prev = 0;
            for (_, _, v) in self.msgs.iter().filter(|(t, _, _)| t == topic) {
                let seq = v["seq"].as_u64().unwrap();
                assert_eq!(seq, prev + 1, "{topic}: step {seq} after {prev}");
                prev = seq;
            }
            if topic == "/plant/sensors" {
                steps = prev;
            }
        }
        for (topic, t, _) in &self.msgs {
            assert!(
                *t >= last_time,
                "{topic}: log time {t} goes back from {last_time}"
            );
            last_time = *t;
        }
        steps
    }

    /// Every period the log holds is whole: each per-period topic ends at the same step as
    /// `/plant/sensors` (a reading whose truth, command or status is missing is a period
    /// that was abandoned half-way). Returns that step.
    fn assert_whole_periods(&self) -> u64 {
        let last = |topic: &str| {
            self.msgs
                .iter()
                .rev()
                .find(|(t, _, _)| t == topic)
                .map_or(0, |(_, _, v)| v["seq"].as_u64().unwrap())
        };
        let steps = last(PER_PERIOD[0]);
        for topic in &PER_PERIOD[1..] {
            assert_eq!(
                last(topic),
                steps,
                "{topic} ends at step {}, /plant/sensors at step {steps}: the last period is not whole",
                last(topic)
            );
        }
        steps
    }

    /// The last period of the log was run with every drive at the safe state: the plant's
    /// motor torques moved from the period before toward f_min·r, as the current loop
    /// (time constant 0.5 ms) does in one 1 ms period: to within e^-2 ≈ 14 % of the way
    /// (bound 20 %).
    fn assert_ends_in_the_safe_state(&self) -> String {
        // Sophia-4 (devices/sophia4.toml): f_min 5 N, drum radius 16 mm.
        let safe = 5.0 * 0.016;
        let truth: Vec<&Value> = self
            .msgs
            .iter()
            .filter(|(t, _, _)| t == "/plant/truth")
            .map(|(_, _, v)| v)
            .collect();
        let (prev, last) = (truth[truth.len() - 2], truth[truth.len() - 1]);
        let torques = |v: &Value| -> Vec<f64> {
            v["motor_torque"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (a, b) = (torques(prev), torques(last));
        for (i, (before, after)) in a.iter().zip(&b).enumerate() {
            assert!(
                (after - safe).abs() <= 0.2 * (before - safe).abs() + 1e-6,
                "cable {}: motor torque {before} → {after} N·m in the last period, not toward the safe {safe} N·m",
                i + 1
            );
        }
        format!(
            "last step {} at t = {:.3} s: motor torques {:?} N·m (f_min·r = {safe})",
            last["seq"],
            last["t"].as_f64().unwrap_or(f64::NAN),
            b.iter()
                .map(|x| (x * 1e4).round() / 1e4)
                .collect::<Vec<_>>()
        )
    }
}

/// `cdpr report FILE --validate --json`: (ok, the JSON).
fn validate(path: &Path) -> (bool, Value) {
    let o = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .arg("report")
        .arg(path)
        .args(["--validate", "--json"])
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|_| {
        panic!(
            "no JSON from report --validate: {}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
    (o.status.success() && v["ok"] == true, v)
}

// ---------------------------------------------------------------------------------------
// Signals to the session process.

/// A caught signal: the session stops in order within 100 ms, the log is finished and
/// valid and ends in the safe state, summary and outcome (`interrupted`) are written, and
/// the exit status is 128 + the signal's number.
fn caught(test: &str, sig: Signal, name: &str) {
    let _g = alone();
    let r = running_session(test);
    let m = signal_session(&r, sig);
    let e = r.finish();
    let code = 128 + sig.as_raw();
    assert_eq!(
        e.status.code(),
        Some(code),
        "{name}: exit status\n{}",
        e.text
    );
    let o = e.outcome();
    assert_eq!(o["outcome"], "interrupted", "{o}");
    assert_eq!(o["ok"], false, "{o}");
    assert_eq!(o["interrupted"]["signal"], name, "{o}");
    assert_eq!(o["failures"].as_array().map(Vec::len), Some(0), "{o}");
    assert!(e.dir.join("summary.json").is_file(), "no summary.json");
    let mcap = e.dir.join("session.mcap");
    let (ok, v) = validate(&mcap);
    assert!(ok, "{name}: the log does not validate: {v}\n{}", e.text);
    let log = read_log(&mcap);
    assert!(
        log.finished && log.truncated.is_none(),
        "{name}: log not finished"
    );
    let steps = log.assert_consistent();
    let safe = log.assert_ends_in_the_safe_state();
    assert!(
        e.text.contains("stopping (the session asked)"),
        "{name}: the plant's stop:\n{}",
        e.text
    );
    record(
        test,
        &format!(
            "{name} to the session: {}; exit status {code}; outcome `interrupted` ({name}); log finished and valid, {steps} steps; {safe}",
            m.describe()
        ),
    );
    assert!(
        m.safe_ms <= 100.0,
        "{name}: safe state after {:.1} ms",
        m.safe_ms
    );
    assert!(
        m.last_exit_ms() <= 100.0,
        "{name}: last child's exit after {:.1} ms",
        m.last_exit_ms()
    );
}

#[test]
fn sigterm_stops_the_session_in_order_within_100_ms() {
    caught("sigterm", Signal::TERM, "SIGTERM");
}

#[test]
fn sighup_stops_the_session_in_order_within_100_ms() {
    caught("sighup", Signal::HUP, "SIGHUP");
}

#[test]
fn sigquit_stops_the_session_in_order_within_100_ms() {
    caught("sigquit", Signal::QUIT, "SIGQUIT");
}

#[test]
fn sigint_to_the_session_alone_stops_it_in_order_within_100_ms() {
    caught("sigint", Signal::INT, "SIGINT");
}

#[test]
fn ctrl_c_on_the_terminal_stops_every_process_in_order_with_whole_periods() {
    // SIGINT to the session's process group: every role process gets it too, at the same
    // moment as the session, and each stops in order on its own signal (the plant runs a
    // last, safe period; the controller answers it; the logger takes it). Several stops at
    // different moments of the period, since where the signal falls in it varies.
    let _g = alone();
    let mut lines = Vec::new();
    for (i, wait_ms) in [1500u64, 1733, 2017].into_iter().enumerate() {
        let test = format!("ctrl-c-{}", i + 1);
        let r = start_with(&test, &out(&test), &["--duration", "20"], &[], true);
        r.wait_for("armed -> running", Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(wait_ms));
        let prefix = r.prefix.clone();
        let m = signal_and_measure(&r, Signal::INT, true);
        let e = r.finish();
        assert_eq!(
            e.status.code(),
            Some(130),
            "{test}: exit status\n{}",
            e.text
        );
        let o = e.outcome();
        assert_eq!(o["outcome"], "interrupted", "{test}: {o}");
        assert_eq!(o["interrupted"]["signal"], "SIGINT", "{test}: {o}");
        assert_eq!(
            o["failures"].as_array().map(Vec::len),
            Some(0),
            "{test}: {o}"
        );
        assert!(
            e.text.contains("plant: t = ") && e.text.contains("stopping (SIGINT received)"),
            "{test}: the plant's stop:\n{}",
            e.text
        );
        assert!(
            left_behind(&prefix).is_empty(),
            "{:?}",
            left_behind(&prefix)
        );
        let mcap = e.dir.join("session.mcap");
        let (ok, v) = validate(&mcap);
        assert!(ok, "{test}: the log does not validate: {v}\n{}", e.text);
        let log = read_log(&mcap);
        assert!(
            log.finished && log.truncated.is_none(),
            "{test}: log not finished"
        );
        let steps = log.assert_consistent();
        assert_eq!(log.assert_whole_periods(), steps);
        // The summary counts what the log holds: one reading per whole period.
        let summary: Value = serde_json::from_str(
            &std::fs::read_to_string(e.dir.join("summary.json")).expect("no summary.json"),
        )
        .unwrap();
        for topic in PER_PERIOD {
            assert_eq!(
                summary["messages"][topic].as_u64(),
                Some(steps),
                "{test}: summary.json's count of {topic}"
            );
        }
        let safe = log.assert_ends_in_the_safe_state();
        assert!(
            m.safe_ms <= 100.0,
            "{test}: safe state after {:.1} ms",
            m.safe_ms
        );
        assert!(
            m.last_exit_ms() <= 100.0,
            "{test}: last child's exit after {:.1} ms",
            m.last_exit_ms()
        );
        lines.push(format!(
            "SIGINT to the session's process group ({test}, {wait_ms} ms after `running`): {}; exit status 130; outcome `interrupted` (SIGINT); log finished and valid, {steps} whole periods, summary.json counts {steps} of each per-period topic; {safe}",
            m.describe()
        ));
    }
    record("ctrl-c", &lines.join("\n"));
}

#[test]
fn a_killed_session_takes_every_child_down_within_100_ms_with_a_finished_log() {
    let test = "sigkill";
    let _g = alone();
    let r = running_session(test);
    let prefix = r.prefix.clone();
    let m = signal_session(&r, Signal::KILL);
    let e = r.finish();
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&e.status),
        Some(9)
    );
    assert!(
        left_behind(&prefix).is_empty(),
        "{:?}",
        left_behind(&prefix)
    );
    assert!(
        e.text.contains("stopping (the session process died)"),
        "the plant's stop:\n{}",
        e.text
    );
    // The logger, told by the kernel, finished the file.
    let mcap = e.dir.join("session.mcap");
    let (ok, v) = validate(&mcap);
    assert!(ok, "the log does not validate: {v}\n{}", e.text);
    let log = read_log(&mcap);
    assert!(log.finished, "log not finished");
    let steps = log.assert_consistent();
    let safe = log.assert_ends_in_the_safe_state();
    record(
        test,
        &format!(
            "SIGKILL to the session: {}; children ended by the parent-death SIGTERM; log finished and valid, {steps} steps; {safe}",
            m.describe()
        ),
    );
    assert!(m.safe_ms <= 100.0, "safe state after {:.1} ms", m.safe_ms);
    assert!(
        m.last_exit_ms() <= 100.0,
        "last child's exit after {:.1} ms",
        m.last_exit_ms()
    );
}

#[test]
fn a_stopped_session_makes_its_children_stop_on_their_own() {
    let test = "sigstop";
    let _g = alone();
    let r = running_session(test);
    let m = signal_session(&r, Signal::STOP);
    // Wake it: it finds its children gone, says why, and writes its outcome.
    rustix::process::kill_process(r.pid(), Signal::CONT).unwrap();
    let e = r.finish();
    assert_eq!(e.status.code(), Some(2), "{}", e.text);
    assert!(
        e.text
            .contains("stopping (the session's heartbeat has been silent for"),
        "the plant's stop:\n{}",
        e.text
    );
    let o = e.outcome();
    assert_eq!(o["outcome"], "failed", "{o}");
    let text = o.to_string();
    assert!(text.contains("held up for"), "{o}");
    assert!(text.contains("losing the session's heartbeat"), "{o}");
    let mcap = e.dir.join("session.mcap");
    let (ok, v) = validate(&mcap);
    assert!(ok, "the log does not validate: {v}\n{}", e.text);
    let log = read_log(&mcap);
    assert!(log.finished, "log not finished");
    let steps = log.assert_consistent();
    let safe = log.assert_ends_in_the_safe_state();
    record(
        test,
        &format!(
            "SIGSTOP to the session (heartbeat lost after 50 ms): {}; after SIGCONT the session exits 2 naming the hold-up; log finished and valid, {steps} steps; {safe}",
            m.describe()
        ),
    );
    // 50 ms of silence, then one period; then the orderly end of every child.
    assert!(m.safe_ms <= 100.0, "safe state after {:.1} ms", m.safe_ms);
    assert!(
        m.last_exit_ms() <= 100.0,
        "last child's exit after {:.1} ms",
        m.last_exit_ms()
    );
}

#[test]
fn a_role_process_whose_session_is_gone_at_its_start_exits_at_once() {
    // The window after the fork: the session died before the child asked for the
    // parent-death signal. The child sees a parent that is not the session it was started
    // for (here: the test) and ends before doing anything.
    let _g = alone();
    let me = std::process::id();
    let not_the_parent = if me == 1 { 2 } else { 1 };
    let mut took = Vec::new();
    for role in ["plant", "controller", "hmi", "logger"] {
        let dir = out(&format!("orphan-{role}"));
        let mut args = vec![
            role.to_string(),
            "--prefix".into(),
            prefix(&format!("orphan-{role}")),
            "--session-pid".into(),
            not_the_parent.to_string(),
        ];
        if role == "logger" {
            args.extend(["--out".into(), dir.join("x.mcap").display().to_string()]);
        }
        let t = Instant::now();
        let o = Command::new(env!("CARGO_BIN_EXE_cdpr"))
            .args(&args)
            .current_dir(root())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{role}: {err}");
        assert!(
            err.contains(&format!(
                "started for the session process {not_the_parent}, but the parent is now process {me}"
            )),
            "{role}: {err}"
        );
        assert!(!dir.join("x.mcap").exists(), "{role} wrote a log");
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "{role}: {:?}",
            t.elapsed()
        );
        took.push(format!("{role} {:.0} ms", t.elapsed().as_secs_f64() * 1e3));
    }
    record(
        "orphan",
        &format!(
            "a role process whose parent is not its session at its start: exit 2, nothing done, no log written ({}, each from exec to exit)",
            took.join(", ")
        ),
    );
}

// ---------------------------------------------------------------------------------------
// Start-up aborts.

#[test]
fn a_log_path_that_is_a_directory_is_refused_before_any_process_starts() {
    let _g = alone();
    let dir = out("log-is-dir");
    std::fs::create_dir_all(dir.join("session.mcap")).unwrap();
    let t = Instant::now();
    let r = start("log-is-dir", &dir, &["--lockstep", "--duration", "1"]);
    let prefix = r.prefix.clone();
    let e = r.finish();
    let refused = t.elapsed();
    assert_eq!(e.status.code(), Some(2), "{}", e.text);
    assert!(
        e.text.contains("session.mcap already exists (a directory)"),
        "{}",
        e.text
    );
    assert!(!e.text.contains("plant:"), "a plant ran:\n{}", e.text);
    assert!(
        left_behind(&prefix).is_empty(),
        "{:?}",
        left_behind(&prefix)
    );
    assert!(dir.join("session.mcap").is_dir());
    let first = e.text.clone();
    // Not even with --force.
    let t = Instant::now();
    let r = start(
        "log-is-dir",
        &dir,
        &["--lockstep", "--duration", "1", "--force"],
    );
    let e = r.finish();
    let refused_forced = t.elapsed();
    assert_eq!(e.status.code(), Some(2), "{}", e.text);
    assert!(e.text.contains("not a regular file"), "{}", e.text);
    assert!(!e.text.contains("plant:"), "a plant ran:\n{}", e.text);
    assert!(
        left_behind(&prefix).is_empty(),
        "{:?}",
        left_behind(&prefix)
    );
    let line = |text: &str, needle: &str| {
        text.lines()
            .find(|l| l.contains(needle))
            .unwrap_or("")
            .to_string()
    };
    record(
        "log-is-dir",
        &format!(
            "session.mcap is a directory: exit 2 after {:.0} ms, no role process started or left (`{}`); with --force: exit 2 after {:.0} ms (`{}`)",
            refused.as_secs_f64() * 1e3,
            line(&first, "already exists (a directory)"),
            refused_forced.as_secs_f64() * 1e3,
            line(&e.text, "not a regular file")
        ),
    );
}

#[test]
fn a_logger_that_cannot_write_stops_the_session_from_starting() {
    // A full disk at the start: the output folder is an 8 KiB tmpfs in a private mount
    // namespace (`unshare -rm`, with a private /dev/shm and /tmp/iceoryx2 so that this
    // session's iceoryx2 is its own). The session's pid file takes one page; the logger's
    // header does not fit in the other.
    let _g = alone();
    let name = "logger-cannot-write";
    let dir = out(name);
    std::fs::create_dir_all(&dir).unwrap();
    let private = "mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp/iceoryx2";
    let usable = Command::new("unshare")
        .args(["-rm", "sh", "-c", private])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        usable,
        "this test needs `unshare -rm` (user and mount namespaces) to make a full disk"
    );
    let script = format!(
        "{private} && mount -t tmpfs -o size=8k tmpfs {} && exec \"$0\" \"$@\"",
        dir.display()
    );
    let wrap: Vec<String> = vec![
        "unshare".into(),
        "-rm".into(),
        "sh".into(),
        "-c".into(),
        script,
    ];
    let r = start_wrapped(name, &dir, &["--duration", "5"], &wrap);
    let prefix = r.prefix.clone();
    let t = Instant::now();
    let e = r.finish();
    assert_eq!(e.status.code(), Some(2), "{}", e.text);
    assert!(e.text.contains("logger: cannot write"), "{}", e.text);
    assert!(
        e.text.contains("the session does not start unlogged"),
        "{}",
        e.text
    );
    assert!(!e.text.contains("plant:"), "a plant ran:\n{}", e.text);
    assert!(
        left_behind(&prefix).is_empty(),
        "{:?}",
        left_behind(&prefix)
    );
    record(
        "logger-cannot-write",
        &format!(
            "logger cannot write (8 KiB tmpfs): the session refused to start after {:.0} ms, no process left, the plant never started; `{}`",
            t.elapsed().as_secs_f64() * 1e3,
            e.text
                .lines()
                .find(|l| l.contains("does not start unlogged"))
                .unwrap_or("")
        ),
    );
}

// ---------------------------------------------------------------------------------------
// The output folder.

#[test]
fn a_second_session_on_the_same_folder_is_refused_naming_the_first() {
    let _g = alone();
    let dir = out("shared-folder");
    let first = start("shared-folder-a", &dir, &["--duration", "4"]);
    first.wait_for("armed -> running", Duration::from_secs(60));
    let t = Instant::now();
    let second = start("shared-folder-b", &dir, &["--duration", "4"]);
    let prefix_b = second.prefix.clone();
    let e2 = second.finish();
    let refused_in = t.elapsed();
    let pid = first.child.id();
    let e1 = first.finish();
    assert_eq!(e2.status.code(), Some(2), "{}", e2.text);
    let msg = format!(
        "is in use by another session (pid {pid}); give another --out, or wait until it ends"
    );
    assert!(e2.text.contains(&msg), "{}", e2.text);
    assert!(!e2.text.contains("plant:"), "{}", e2.text);
    assert!(left_behind(&prefix_b).is_empty());
    // The first is unharmed.
    assert!(e1.status.success(), "{}", e1.text);
    let (ok, v) = validate(&dir.join("session.mcap"));
    assert!(ok, "the first session's log: {v}");
    assert_eq!(e1.outcome()["outcome"], "ok");
    record(
        "shared-folder",
        &format!(
            "second session on a locked folder: refused in {:.0} ms (`…{msg}`); the first ended ok, its log valid",
            refused_in.as_secs_f64() * 1e3
        ),
    );
}

#[test]
fn an_existing_log_is_never_overwritten_unless_forced() {
    let _g = alone();
    let dir = out("no-overwrite");
    let run = |args: &[&str]| start("no-overwrite", &dir, args).finish();
    let e = run(&["--lockstep", "--duration", "1", "--seed", "1"]);
    assert!(e.status.success(), "{}", e.text);
    let log = std::fs::read(dir.join("session.mcap")).unwrap();
    let outcome = std::fs::read(dir.join("outcome.json")).unwrap();
    let t = Instant::now();
    let e = run(&["--lockstep", "--duration", "1", "--seed", "2"]);
    let refused = t.elapsed();
    assert_eq!(e.status.code(), Some(2), "{}", e.text);
    assert!(!e.text.contains("plant:"), "a plant ran:\n{}", e.text);
    let refusal = e
        .text
        .lines()
        .find(|l| l.contains("is never overwritten"))
        .unwrap_or("")
        .to_string();
    assert!(
        e.text.contains("session.mcap already exists (a file of")
            && e.text.contains(
                "a session log is never overwritten; give another --out, or --force to replace it"
            ),
        "{}",
        e.text
    );
    assert!(
        std::fs::read(dir.join("session.mcap")).unwrap() == log,
        "the log changed"
    );
    assert!(std::fs::read(dir.join("outcome.json")).unwrap() == outcome);
    let e = run(&["--lockstep", "--duration", "1", "--seed", "2", "--force"]);
    assert!(e.status.success(), "{}", e.text);
    assert!(e.text.contains("--force: replacing the log"), "{}", e.text);
    let new = std::fs::read(dir.join("session.mcap")).unwrap();
    assert!(new != log, "--force did not replace the log");
    assert!(validate(&dir.join("session.mcap")).0);
    record(
        "no-overwrite",
        &format!(
            "an existing session.mcap ({} bytes): a second session exits 2 after {:.0} ms before any role process starts, the log and outcome.json byte for byte unchanged (`{refusal}`); with --force: `{}`, the new log validates",
            log.len(),
            refused.as_secs_f64() * 1e3,
            e.text
                .lines()
                .find(|l| l.contains("--force: replacing the log"))
                .unwrap_or("")
        ),
    );
}

#[test]
fn the_default_folder_is_always_a_fresh_one() {
    // Two sessions started in the same second under `runs/` of the same folder.
    let _g = alone();
    let cwd = out("default-folder");
    std::fs::create_dir_all(&cwd).unwrap();
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_cdpr"))
            .args(["session", "--lockstep", "--duration", "1"])
            .current_dir(&cwd)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let dirs: Vec<PathBuf> = std::fs::read_dir(cwd.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(dirs.len(), 2, "{dirs:?}");
    for d in &dirs {
        assert!(validate(&d.join("session.mcap")).0, "{}", d.display());
        assert!(
            !d.join("session.pid").exists(),
            "a pid file was left in {}",
            d.display()
        );
    }
    let names: Vec<String> = dirs
        .iter()
        .map(|d| format!("runs/{}", d.file_name().unwrap().to_string_lossy()))
        .collect();
    record(
        "default-folder",
        &format!(
            "two sessions started at once in one folder: {}, both logs valid, no session.pid left",
            names.join(" and ")
        ),
    );
}

// ---------------------------------------------------------------------------------------
// A logger killed at any moment.

/// Kills the logger (SIGKILL) at `when`, then ends the session with SIGTERM; reads the log
/// back. Returns the figure line.
fn kill_logger_and_read(test: &str, when: &str) -> String {
    let r = start(test, &out(test), &["--duration", "20"]);
    r.wait_for("armed -> running", Duration::from_secs(60));
    let logger = r
        .roles()
        .into_iter()
        .find(|(n, _)| n == "logger")
        .map(|(_, p)| Pid::from_raw(p).unwrap())
        .unwrap();
    match when {
        "start" => {}
        "running" => std::thread::sleep(Duration::from_millis(2500)),
        // While it writes its last records and its summary.
        "finishing" => {
            std::thread::sleep(Duration::from_millis(2500));
            rustix::process::kill_process(r.pid(), Signal::TERM).unwrap();
            std::thread::sleep(Duration::from_millis(15));
        }
        _ => unreachable!(),
    }
    let _ = rustix::process::kill_process(logger, Signal::KILL);
    std::thread::sleep(Duration::from_millis(300));
    let _ = rustix::process::kill_process(r.pid(), Signal::TERM);
    let e = r.finish();
    let log = read_log(&e.dir.join("session.mcap"));
    // The file is an MCAP (magic, header) and every record up to where it ends reads.
    let bytes = std::fs::read(e.dir.join("session.mcap")).unwrap();
    assert!(bytes.starts_with(b"\x89MCAP0\r\n"), "{when}: no MCAP magic");
    // Written (and flushed) before the logger subscribed: the session's description.
    let described = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .map_while(Result::ok)
        .any(|r| matches!(r, mcap::records::Record::Metadata(m) if m.name == "cdpr.session"));
    assert!(described, "{when}: no session metadata in the log");
    let steps = log.assert_consistent();
    let last_t = log.msgs.last().map_or(0.0, |(_, t, _)| *t as f64 * 1e-9);
    format!(
        "logger killed {when}: {} bytes, {} messages read back ({steps} whole steps, to t = {last_t:.3} s), {}",
        log.bytes,
        log.msgs.len(),
        match (&log.truncated, log.finished) {
            (None, true) => "finished (the kill came after the summary)".to_string(),
            (Some(e), _) => format!("ends at its last whole chunk ({e})"),
            (None, false) => "ends at its last whole chunk".to_string(),
        }
    )
}

#[test]
fn a_logger_killed_at_any_moment_leaves_a_log_readable_to_its_last_chunk() {
    let _g = alone();
    let mut lines = Vec::new();
    for when in ["start", "running", "finishing"] {
        lines.push(kill_logger_and_read(&format!("kill-logger-{when}"), when));
    }
    // Running 2.5 s at 1 kHz fills several 1 MiB chunks: they read back.
    assert!(
        !lines[1].contains(" 0 whole steps"),
        "nothing read back from a logger killed while running: {}",
        lines[1]
    );
    record("kill-logger", &lines.join("\n"));
}
