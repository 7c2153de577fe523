//! Shared by the end-to-end tests of `cdpr session` (`session.rs`, `faults.rs`): launching a
//! session under the test's own `--prefix` and `--out` folder with its output lines
//! time-stamped as they arrive, synchronising on events (a line seen, the process ended),
//! signalling one of its role processes, and reading what it leaves: the exit status,
//! `summary.json`, `outcome.json` and the MCAP log.
//!
//! Nothing here sleeps to synchronise: waits are on a condition variable that every new
//! output line signals, or on the process's exit, each with a generous timeout that only
//! bounds a hung run.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)] // each test uses a part

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// Where a test file keeps its sessions: `target/<dir>/<name>`, prefixes
/// `cdpr/<tag>-<name>-<pid>`.
#[derive(Clone, Copy, Debug)]
pub struct Group {
    /// Folder under `target/`.
    pub dir: &'static str,
    /// Prefix tag.
    pub tag: &'static str,
}

/// `faults.rs`.
pub const FAULTS: Group = Group {
    dir: "fault-tests",
    tag: "fault",
};
/// `board.rs`.
pub const BOARD: Group = Group {
    dir: "board-tests",
    tag: "board",
};
/// `session.rs`.
pub const SESSIONS: Group = Group {
    dir: "session-tests",
    tag: "session",
};

impl Group {
    /// A fresh (emptied) output folder for test `name`.
    pub fn out(self, name: &str) -> PathBuf {
        let d = root().join("target").join(self.dir).join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The service prefix of test `name` (unique to this test process).
    pub fn prefix(self, name: &str) -> String {
        format!("cdpr/{}-{name}-{}", self.tag, std::process::id())
    }
}

// ---------------------------------------------------------------------------------------
// Sharing the machine: a realtime session takes one slot, a lockstep one (which runs as
// fast as both cores allow) takes both, so lockstep runs never disturb realtime timing.

static SLOTS: Mutex<u32> = Mutex::new(0);
static FREED: Condvar = Condvar::new();
/// Slots of this machine (2 cores).
pub const CAPACITY: u32 = 2;

/// A share of the machine, held while a session runs.
pub struct Slot(u32);

/// Waits for `weight` free slots.
pub fn slot(weight: u32) -> Slot {
    let mut used = SLOTS.lock().unwrap_or_else(|e| e.into_inner());
    while *used + weight > CAPACITY {
        used = FREED.wait(used).unwrap_or_else(|e| e.into_inner());
    }
    *used += weight;
    Slot(weight)
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut used = SLOTS.lock().unwrap_or_else(|e| e.into_inner());
        *used -= self.0;
        FREED.notify_all();
    }
}

// ---------------------------------------------------------------------------------------
// A running session whose output lines are time-stamped as they arrive.

/// Output lines with their arrival times.
type Timed = Vec<(Instant, String)>;

/// Output lines with their arrival times, and a condition variable signalled on each.
#[derive(Clone, Default)]
pub struct Lines(Arc<(Mutex<Timed>, Condvar)>);

impl Lines {
    fn push(&self, line: String) {
        let (lines, arrived) = &*self.0;
        lines.lock().unwrap().push((Instant::now(), line));
        arrived.notify_all();
    }

    fn text(&self) -> String {
        let l = self.0.0.lock().unwrap();
        l.iter()
            .map(|(_, s)| s.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    }
}

/// A `cdpr session` process under a test's prefix and folder.
pub struct Session {
    /// The `cdpr session` process (or its wrapper).
    pub child: Child,
    /// Its `--prefix`.
    pub prefix: String,
    /// Its `--out`.
    pub dir: PathBuf,
    lines: Lines,
    readers: Vec<std::thread::JoinHandle<()>>,
    _slot: Slot,
}

/// What a finished session left.
pub struct Outcome {
    /// Its exit status.
    pub status: ExitStatus,
    /// stdout and stderr, line by line in arrival order.
    pub text: String,
    /// The same lines with their arrival times.
    pub lines: Vec<(Instant, String)>,
    /// Its output folder.
    pub dir: PathBuf,
}

impl Outcome {
    /// The arrival time of the first line containing `needle`.
    pub fn at(&self, needle: &str) -> Option<Instant> {
        self.lines
            .iter()
            .find(|(_, l)| l.contains(needle))
            .map(|(t, _)| *t)
    }

    /// The first line containing `needle`.
    pub fn line(&self, needle: &str) -> Option<&str> {
        self.lines
            .iter()
            .find(|(_, l)| l.contains(needle))
            .map(|(_, l)| l.as_str())
    }

    /// `summary.json`.
    pub fn summary(&self) -> Value {
        let t = std::fs::read_to_string(self.dir.join("summary.json")).expect("no summary.json");
        serde_json::from_str(&t).unwrap()
    }

    /// `outcome.json`: `ok`, `failures`, `incidents`.
    pub fn outcome(&self) -> Value {
        let t = std::fs::read_to_string(self.dir.join("outcome.json")).expect("no outcome.json");
        serde_json::from_str(&t).unwrap()
    }

    /// The kinds of `outcome.json`'s failures, in order (`process-ended`, `fault-latched`, …).
    pub fn failure_kinds(&self) -> Vec<String> {
        self.outcome()["failures"]
            .as_array()
            .expect("outcome.json has no failures list")
            .iter()
            .map(|f| {
                f["kind"]
                    .as_str()
                    .expect("a failure without a kind")
                    .to_string()
            })
            .collect()
    }

    /// The MCAP log.
    pub fn log(&self) -> Log {
        Log::read(&self.dir.join("session.mcap"))
    }

    /// The plant's closing line (`plant: N steps, …`).
    pub fn plant_summary(&self) -> String {
        self.lines
            .iter()
            .map(|(_, l)| l)
            .find(|l| l.starts_with("plant: ") && l.contains(" steps, "))
            .cloned()
            .unwrap_or_else(|| panic!("no plant summary:\n{}", self.text))
    }

    /// The HMI's closing verdict `hmi: K/N reaches reached …`: (K, N).
    pub fn hmi_reaches(&self) -> (u64, u64) {
        let l = self
            .line(" reaches reached")
            .unwrap_or_else(|| panic!("no HMI verdict:\n{}", self.text));
        let n = l
            .trim_start_matches("hmi: ")
            .split_whitespace()
            .next()
            .unwrap();
        let (k, n) = n.split_once('/').unwrap();
        (k.parse().unwrap(), n.parse().unwrap())
    }
}

fn collect(
    stream: impl std::io::Read + Send + 'static,
    lines: &Lines,
) -> std::thread::JoinHandle<()> {
    let lines = lines.clone();
    std::thread::spawn(move || {
        for l in BufReader::new(stream).lines().map_while(Result::ok) {
            lines.push(l);
        }
    })
}

/// How to launch a session.
#[derive(Default)]
pub struct Launch<'a> {
    /// A program that runs the session command (e.g. `unshare`) and its arguments before it.
    pub wrap: Option<(&'a str, Vec<String>)>,
    /// Its own process group (so that a signal to the group reaches every role, as a
    /// shell's Ctrl-C does).
    pub own_group: bool,
    /// The prefix (default: the group's for this test's name).
    pub prefix: Option<String>,
}

/// Starts `cdpr session` with `args` under test `name`'s prefix and folder, in one slot
/// (realtime) or both (lockstep).
pub fn start(g: Group, name: &str, args: &[&str]) -> Session {
    start_with(g, name, args, Launch::default(), &|_| {})
}

/// [`start`] with launch options and a `setup` of the fresh output folder.
pub fn start_with(
    g: Group,
    name: &str,
    args: &[&str],
    launch: Launch,
    setup: &dyn Fn(&Path),
) -> Session {
    let lockstep = args.contains(&"--lockstep");
    let s = slot(if lockstep { 2 } else { 1 });
    start_in(s, g, name, args, launch, setup)
}

/// [`start_with`] in a slot already held.
pub fn start_in(
    s: Slot,
    g: Group,
    name: &str,
    args: &[&str],
    launch: Launch,
    setup: &dyn Fn(&Path),
) -> Session {
    use std::os::unix::process::CommandExt;
    let dir = g.out(name);
    setup(&dir);
    let prefix = launch.prefix.unwrap_or_else(|| g.prefix(name));
    let exe = env!("CARGO_BIN_EXE_cdpr");
    let mut session: Vec<String> = vec![exe.into(), "session".into()];
    session.extend(args.iter().map(|a| a.to_string()));
    session.extend([
        "--prefix".into(),
        prefix.clone(),
        "--out".into(),
        dir.display().to_string(),
    ]);
    let mut c = match launch.wrap {
        None => {
            let mut c = Command::new(&session[0]);
            c.args(&session[1..]);
            c
        }
        Some((program, pre)) => {
            let mut c = Command::new(program);
            c.args(pre).args(&session);
            c
        }
    };
    if launch.own_group {
        c.process_group(0);
    }
    let mut child = c
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start cdpr session");
    let lines = Lines::default();
    let readers = vec![
        collect(child.stdout.take().unwrap(), &lines),
        collect(child.stderr.take().unwrap(), &lines),
    ];
    Session {
        child,
        prefix,
        dir,
        lines,
        readers,
        _slot: s,
    }
}

impl Session {
    /// Waits (at most `timeout`) for an output line containing `needle`; its arrival time.
    pub fn wait_for(&self, needle: &str, timeout: Duration) -> Instant {
        let t = Instant::now();
        let (lines, arrived) = &*self.lines.0;
        let mut l = lines.lock().unwrap();
        loop {
            if let Some((at, _)) = l.iter().find(|(_, l)| l.contains(needle)) {
                return *at;
            }
            let left = timeout.saturating_sub(t.elapsed());
            assert!(
                !left.is_zero(),
                "no `{needle}` within {timeout:?}:\n{}",
                l.iter()
                    .map(|(_, s)| s.as_str())
                    .collect::<Vec<_>>()
                    .join("\n")
            );
            l = arrived.wait_timeout(l, left).unwrap().0;
        }
    }

    /// Waits until the controller runs (its `armed -> running` transition), then `extra`
    /// more: how long the session has run before a fault is injected, not a synchronisation
    /// (each caller's session lasts well beyond it, and [`Session::signal`] fails if the
    /// process it signals is gone).
    pub fn running(&self, extra: Duration) {
        self.wait_for("armed -> running", Duration::from_secs(60));
        std::thread::sleep(extra);
    }

    /// Whether the session process is still running.
    pub fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    /// Sends `signal` (`-KILL`, `-STOP`, `-CONT`) to this session's `role` process; the time
    /// just before and just after the signal was sent.
    pub fn signal_between(&self, role: &str, signal: &str) -> (Instant, Instant) {
        let pattern = format!("cdpr {role} --prefix {} ", self.prefix);
        let before = Instant::now();
        let st = Command::new("pkill")
            .args([signal, "-f", &pattern])
            .status()
            .unwrap();
        let after = Instant::now();
        assert!(st.success(), "no `{pattern}` process to signal {signal}");
        (before, after)
    }

    /// [`Session::signal_between`]; the time after.
    pub fn signal(&self, role: &str, signal: &str) -> Instant {
        self.signal_between(role, signal).1
    }

    /// SIGINT to the session's process group (it must run in its own: [`Launch::own_group`]),
    /// as a shell's Ctrl-C.
    pub fn interrupt(&self) {
        let sent = Command::new("kill")
            .args(["-INT", "--", &format!("-{}", self.child.id())])
            .status()
            .unwrap();
        assert!(sent.success(), "cannot signal the session's process group");
    }

    /// Everything printed so far.
    pub fn text(&self) -> String {
        self.lines.text()
    }

    /// Waits (at most 120 s) for the session to end.
    pub fn finish(self) -> Outcome {
        self.finish_within(Duration::from_secs(120))
    }

    /// Waits at most `limit` for the session to end (a session on the emulated board runs
    /// at QEMU's pace: a few ms a period).
    pub fn finish_within(self, limit: Duration) -> Outcome {
        let Session {
            mut child,
            dir,
            lines,
            readers,
            _slot,
            ..
        } = self;
        let pid = child.id();
        let (tx, rx) = std::sync::mpsc::channel();
        let waiter = std::thread::spawn(move || {
            let _ = tx.send(child.wait());
        });
        let status = match rx.recv_timeout(limit) {
            Ok(st) => st.unwrap(),
            Err(_) => {
                let _ = Command::new("kill")
                    .args(["-KILL", &pid.to_string()])
                    .status();
                panic!(
                    "the session did not end within {} s:\n{}",
                    limit.as_secs(),
                    lines.text()
                );
            }
        };
        let _ = waiter.join();
        for r in readers {
            let _ = r.join();
        }
        let lines = std::mem::take(&mut *lines.0.0.lock().unwrap());
        let text = lines
            .iter()
            .map(|(_, s)| s.as_str())
            .collect::<Vec<_>>()
            .join("\n");
        Outcome {
            status,
            text,
            lines,
            dir,
        }
    }
}

/// The numbers of a JSON array (a log message's vector field).
pub fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
        .collect()
}

/// A number after `key` in a line, e.g. `at t = 2.446 s` with key `at t = `.
pub fn number_after(line: &str, key: &str) -> f64 {
    let rest = &line[line
        .find(key)
        .unwrap_or_else(|| panic!("no `{key}` in `{line}`"))
        + key.len()..];
    let n: String = rest
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
        .collect();
    n.parse()
        .unwrap_or_else(|_| panic!("no number after `{key}` in `{line}`"))
}

// ---------------------------------------------------------------------------------------
// Reading a log, up to its first unreadable record (a killed logger or a full disk leaves
// a file that ends mid-chunk).

/// One message.
pub struct Msg {
    /// Its topic.
    pub topic: String,
    /// Simulated time (s): log time less the session's start.
    pub t: f64,
    /// Its JSON body.
    pub v: Value,
}

/// An MCAP log, read back.
pub struct Log {
    /// Every readable message, in file order.
    pub msgs: Vec<Msg>,
    /// Why reading stopped early, if it did.
    pub truncated: Option<String>,
    /// Whether the file was closed (its summary section reads).
    pub closed: bool,
    /// The session's metadata record.
    pub meta: BTreeMap<String, String>,
    /// The logger's own record (losses), when the file was closed.
    pub logger: Option<BTreeMap<String, String>>,
}

/// The topics with one message per control period.
pub const PER_PERIOD: [&str; 4] = cdpr_hil::topics::channel::PER_PERIOD_NAMES;

impl Log {
    /// Reads `path`.
    pub fn read(path: &Path) -> Log {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut raw: Vec<(String, u64, Value)> = Vec::new();
        let mut truncated = None;
        match mcap::MessageStream::new(&bytes) {
            Ok(stream) => {
                for m in stream {
                    match m {
                        Ok(m) => raw.push((
                            m.channel.topic.clone(),
                            m.log_time,
                            serde_json::from_slice(&m.data).expect("a body is not JSON"),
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
        let mut meta = BTreeMap::new();
        let mut logger = None;
        if let Ok(reader) = mcap::read::LinearReader::new(&bytes) {
            for r in reader {
                match r {
                    Ok(mcap::records::Record::Metadata(m)) if m.name == "cdpr.session" => {
                        meta = m.metadata;
                    }
                    Ok(mcap::records::Record::Metadata(m)) if m.name == "cdpr.logger" => {
                        logger = Some(m.metadata);
                    }
                    Ok(_) => {}
                    Err(_) => break,
                }
            }
        }
        let closed = matches!(mcap::Summary::read(&bytes), Ok(Some(_)));
        // Log time = the session's UTC start + simulated time.
        let start: u64 = meta
            .get("start_ns")
            .and_then(|s| s.parse().ok())
            .expect("no start_ns in the log's metadata");
        let msgs = raw
            .into_iter()
            .map(|(topic, log_time, v)| {
                assert!(log_time >= start, "{topic}: log time before the start");
                Msg {
                    topic,
                    t: (log_time - start) as f64 * 1e-9,
                    v,
                }
            })
            .collect();
        Log {
            msgs,
            truncated,
            closed,
            meta,
            logger,
        }
    }

    /// The messages of one topic.
    pub fn topic<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a Msg> + 'a {
        self.msgs.iter().filter(move |m| m.topic == topic)
    }

    /// A number of the session's metadata.
    pub fn meta_f64(&self, key: &str) -> f64 {
        self.meta
            .get(key)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no `{key}` in the log's metadata"))
    }

    /// The drum radius (m), from the device file in the metadata.
    pub fn drum_radius(&self) -> f64 {
        self.device_number("drum_radius_m")
    }

    /// A `key = number` line of the device file in the metadata.
    pub fn device_number(&self, key: &str) -> f64 {
        let dev = self
            .meta
            .get("device_file")
            .expect("no device file in the log");
        let line = dev
            .lines()
            .find(|l| l.trim_start().starts_with(key))
            .unwrap_or_else(|| panic!("no {key} in the device file"));
        line.split('=').nth(1).unwrap().trim().parse().unwrap()
    }

    /// Rule 1: every commanded tension inside [f_min, f_max]. Returns the number of tension
    /// values checked.
    pub fn assert_tensions_in_bounds(&self) -> usize {
        let (lo, hi) = (self.meta_f64("f_min_n"), self.meta_f64("f_max_n"));
        let r = self.drum_radius();
        let tol = 1e-6;
        let mut n = 0;
        for m in self.topic("/controller/status") {
            for f in m.v["tension"].as_array().unwrap() {
                let f = f.as_f64().expect("a commanded tension is not a number");
                assert!(
                    f >= lo - tol && f <= hi + tol,
                    "/controller/status at {:.3} s: tension {f} N outside [{lo}, {hi}] N",
                    m.t
                );
                n += 1;
            }
        }
        for m in self.topic("/controller/command") {
            for tau in m.v["motor_torque"].as_array().unwrap() {
                let f = tau.as_f64().expect("a motor torque is not a number") / r;
                assert!(
                    f >= lo - tol && f <= hi + tol,
                    "/controller/command at {:.3} s: torque for {f} N outside [{lo}, {hi}] N",
                    m.t
                );
                n += 1;
            }
        }
        assert!(n > 0, "no commanded tension in the log");
        n
    }

    /// Rule 3: every per-period topic holds steps 1, 2, … without a gap, and `until` (s,
    /// log time) is covered by all of them; log times never go back. Returns the steps.
    pub fn assert_complete_until(&self, until: f64) -> u64 {
        let mut last_t = 0.0;
        for m in &self.msgs {
            assert!(
                m.t >= last_t,
                "{} at {} s goes back from {last_t} s",
                m.topic,
                m.t
            );
            last_t = m.t;
        }
        let mut steps = u64::MAX;
        for topic in PER_PERIOD {
            let mut prev = 0;
            let mut covered = 0.0;
            for m in self.topic(topic).filter(|m| m.t <= until + 1e-9) {
                let seq = m.v["seq"].as_u64().unwrap();
                assert_eq!(
                    seq,
                    prev + 1,
                    "{topic}: step {seq} after {prev} (at {} s)",
                    m.t
                );
                prev = seq;
                covered = m.t;
            }
            assert!(
                covered >= until - 2.5e-3,
                "{topic} ends at {covered} s, before {until} s"
            );
            steps = steps.min(prev);
        }
        steps
    }

    /// The first status in `state` (by name) at or after `from` (s).
    pub fn first_state(&self, state: &str, from: f64) -> Option<&Msg> {
        self.topic("/controller/status")
            .find(|m| m.t >= from - 1e-9 && m.v["state"] == state)
    }

    /// The plant's safe state after a lost controller, from `from` (s) to the end: every
    /// truth message says `controller_lost` and every drive's true torque holds f_min (the
    /// log's own f_min and drum radius) within `tol` N. Returns the periods checked.
    pub fn assert_holds_f_min_from(&self, from: f64, tol: f64) -> usize {
        let (f_min, r) = (self.meta_f64("f_min_n"), self.drum_radius());
        let held: Vec<&Msg> = self.topic("/plant/truth").filter(|m| m.t > from).collect();
        for m in &held {
            assert_eq!(
                m.v["controller_lost"], true,
                "the safe state ended at {} s",
                m.t
            );
            for tau in m.v["motor_torque"].as_array().unwrap() {
                assert!(
                    (tau.as_f64().unwrap() / r - f_min).abs() < tol,
                    "drive at {tau} N·m in the safe state at {} s (f_min {f_min} N, drum {r} m)",
                    m.t
                );
            }
        }
        held.len()
    }
}

/// `cdpr report FILE --validate --json`.
pub fn validate(dir: &Path) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .arg("report")
        .arg(dir.join("session.mcap"))
        .args(["--validate", "--json"])
        .output()
        .unwrap();
    serde_json::from_slice(&o.stdout).unwrap_or_else(|_| {
        panic!(
            "no JSON from report --validate: {}",
            String::from_utf8_lossy(&o.stderr)
        )
    })
}
