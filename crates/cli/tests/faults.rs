//! Fault injection in `cdpr session` (the table is in docs/RELIABILITY.md): real
//! processes, real shared memory, real MCAP logs. Each test injects one fault, checks its
//! expected safe outcome, and measures the time to reach it from the log's timestamps (or,
//! where the log cannot hold it, from the wall-clock times of the session's report lines).
//!
//! The rules every test asserts:
//! * no commanded tension ever leaves [f_min, f_max]: every `/controller/status` tension and
//!   every `/controller/command` motor torque (over the drum radius) in the log;
//! * no fault goes unreported: the session's exit status and stderr, and where the fault is
//!   the controller's, the state and fault code of `/controller/status`, name it;
//! * the log keeps everything up to the fault: every record up to it reads back, the
//!   per-period topics hold every step from 1 without a gap, and log times never go back.
//!
//! Each test has its own `--prefix` and `--out` folder (under `target/fault-tests/`), and
//! signals only its own processes (`pkill -f "cdpr <role> --prefix <its prefix> "`). Every
//! test prints its measured figures (`cargo test -p cli --test faults -- --nocapture`).

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

/// The geometry of the exerted force, computed independently (shared with the designer's
/// tests).
#[path = "../../../tests/common/oracles.rs"]
mod oracles;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{
    CAPACITY, FAULTS, Launch, Msg, Outcome, PER_PERIOD, Session, number_after, numbers, root, slot,
    validate,
};
use serde_json::Value;

fn out(name: &str) -> PathBuf {
    FAULTS.out(name)
}

fn prefix(name: &str) -> String {
    FAULTS.prefix(name)
}

fn start(name: &str, args: &[&str]) -> Session {
    common::start(FAULTS, name, args)
}

/// Prints a measured figure and keeps it in `target/fault-tests/figures/<name>.txt` (the
/// name is the text before the first `:`), where docs/RELIABILITY.md's figures come from.
fn report(figure: &str) {
    println!("FAULT FIGURE {figure}");
    keep(
        figure.split(':').next().unwrap_or("figure"),
        &format!("{figure}\n"),
    );
}

fn keep(name: &str, text: &str) {
    let dir = root().join("target/fault-tests/figures");
    std::fs::create_dir_all(&dir).unwrap();
    let file: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect();
    std::fs::write(dir.join(format!("{file}.txt")), text).unwrap();
}

// ---------------------------------------------------------------------------------------
// Killing each process.

#[test]
fn kill_controller_the_plant_holds_f_min_within_50_ms() {
    let s = start("kill-controller", &["--duration", "5"]);
    s.running(Duration::from_millis(1500));
    s.signal("controller", "-KILL");
    let o = s.finish();
    assert!(
        !o.status.success(),
        "a killed controller must fail the session:\n{}",
        o.text
    );
    assert!(
        o.text.contains("the controller process ended unexpectedly"),
        "the session must name the controller:\n{}",
        o.text
    );
    let log = o.log();
    assert!(log.closed, "the logger survives and closes the log");
    log.assert_tensions_in_bounds();
    let last_command = log.topic("/controller/command").last().unwrap().t;
    log.assert_complete_until(last_command);
    // The plant's verdict and the safe state it applies (its true motor torques).
    let lost = log
        .topic("/plant/truth")
        .find(|m| m.v["controller_lost"] == true)
        .expect("the plant never declared the controller lost");
    let to_safe = lost.t - last_command;
    let held = log.assert_holds_f_min_from(lost.t + 0.02, 0.01);
    assert!(held > 100, "only {held} periods logged in the safe state");
    report(&format!(
        "kill-controller: last command {last_command:.3} s, plant safe state (f_min) at {:.3} s: {:.1} ms",
        lost.t,
        to_safe * 1e3
    ));
    // The plant's rule is 50 ms of silence; 2 ms for the last period's own timing.
    assert!(
        to_safe > 0.0 && to_safe <= 0.052,
        "safe state after {:.1} ms",
        to_safe * 1e3
    );
}

/// The session polls its processes every 20 ms: it must notice a death "at once". The bound,
/// 250 ms (docs/RELIABILITY.md), leaves twelve polls for a loaded machine; it is measured
/// from just before the signal was sent, so it cannot flatter.
const NOTICE_S: f64 = 0.25;

#[test]
fn kill_plant_is_reported_at_once_and_the_log_is_closed() {
    let s = start("kill-plant", &["--duration", "5"]);
    s.running(Duration::from_millis(1500));
    let (killed, _) = s.signal_between("plant", "-KILL");
    let o = s.finish();
    assert!(!o.status.success(), "{}", o.text);
    let seen = o
        .at("the plant process ended unexpectedly")
        .unwrap_or_else(|| panic!("the session must name the plant:\n{}", o.text));
    let detect = seen.duration_since(killed).as_secs_f64();
    let log = o.log();
    assert!(log.closed, "the log must be closed properly:\n{}", o.text);
    log.assert_tensions_in_bounds();
    // The plant died between two messages: everything up to its last full step is there.
    let last_truth = log.topic("/plant/truth").last().unwrap();
    let steps = log.assert_complete_until(last_truth.t);
    // Nothing was commanded for a step the plant never measured.
    let last_sensor = log.topic("/plant/sensors").last().unwrap().v["seq"]
        .as_u64()
        .unwrap();
    for m in log.topic("/controller/command") {
        assert!(m.v["seq"].as_u64().unwrap() <= last_sensor);
    }
    report(&format!(
        "kill-plant: reported by the session {:.0} ms after SIGKILL; log complete to step {steps} ({:.3} s)",
        detect * 1e3,
        last_truth.t
    ));
    assert!(
        detect < NOTICE_S,
        "the session noticed after {:.0} ms",
        detect * 1e3
    );
}

#[test]
fn kill_hmi_the_controller_holds_safe_hold_within_80_ms() {
    let s = start("kill-hmi", &["--duration", "5"]);
    s.running(Duration::from_millis(1500));
    s.signal("hmi", "-KILL");
    let o = s.finish();
    assert!(!o.status.success(), "{}", o.text);
    assert!(
        o.text.contains("the hmi process ended unexpectedly"),
        "{}",
        o.text
    );
    let log = o.log();
    assert!(log.closed);
    log.assert_tensions_in_bounds();
    let end = log.topic("/plant/truth").last().unwrap().t;
    log.assert_complete_until(end);
    // The HMI answers the status of step k with a target for step k + 20: it was last
    // alive 20 periods before its last target's time (an upper bound on the kill time is
    // 20 ms later, so the figure may overstate by up to 20 ms).
    let rate = log.meta_f64("rate_hz");
    let last_target = log.topic("/hmi/target").last().unwrap().t;
    let alive = last_target - 20.0 / rate;
    let hold = log
        .first_state("safe-hold", alive)
        .expect("the controller never entered safe-hold");
    assert_eq!(hold.v["fault"], "watchdog", "safe-hold names its cause");
    // It stays there (taut cables, no assistance) until the end.
    for m in log.topic("/controller/status").filter(|m| m.t >= hold.t) {
        assert_eq!(m.v["state"], "safe-hold", "left safe-hold at {} s", m.t);
        assert_eq!(m.v["assistance"].as_f64(), Some(0.0));
    }
    let to_safe = hold.t - alive;
    report(&format!(
        "kill-hmi: HMI last alive at {alive:.3} s, controller safe-hold at {:.3} s: {:.1} ms",
        hold.t,
        to_safe * 1e3
    ));
    assert!(
        to_safe > 0.0 && to_safe <= 0.08,
        "safe-hold after {:.1} ms",
        to_safe * 1e3
    );
}

#[test]
fn kill_logger_control_goes_on_and_the_log_reads_up_to_the_kill() {
    let s = start("kill-logger", &["--duration", "5"]);
    s.running(Duration::from_millis(2000));
    let (killed, _) = s.signal_between("logger", "-KILL");
    let o = s.finish();
    assert!(!o.status.success(), "{}", o.text);
    let line = o
        .line("the logger process ended unexpectedly")
        .unwrap_or_else(|| panic!("the session must name the logger:\n{}", o.text))
        .to_string();
    let detect = o.at(&line).unwrap().duration_since(killed).as_secs_f64();
    let kill_t = number_after(&line, "at t = ");
    // Control went on to the end of the exercise without the logger.
    let plant = o.plant_summary();
    let steps = number_after(&plant, "plant: ");
    assert!(steps >= 5000.0, "the plant stopped early: {plant}");
    assert!(
        !o.text.contains("no command from the controller"),
        "{}",
        o.text
    );
    // The file ends mid-chunk; everything before reads, and covers up to shortly before the
    // kill (what the logger held in memory died with it).
    let log = o.log();
    assert!(
        !log.closed && log.truncated.is_some(),
        "a killed logger cannot close its log"
    );
    log.assert_tensions_in_bounds();
    let readable = PER_PERIOD
        .iter()
        .map(|t| log.topic(t).last().map_or(0.0, |m| m.t))
        .fold(f64::INFINITY, f64::min);
    log.assert_complete_until(readable);
    let lost = kill_t - readable;
    report(&format!(
        "kill-logger: reported {:.0} ms after SIGKILL (t = {kill_t:.3} s); log complete to {readable:.3} s: the last {:.0} ms were in the logger's memory; plant ran all {steps} steps",
        detect * 1e3,
        lost * 1e3
    ));
    assert!(
        detect < NOTICE_S,
        "the session noticed after {:.0} ms",
        detect * 1e3
    );
    // What a killed logger loses is what it held: records younger than 0.5 s and one MCAP
    // chunk (about 0.6 s at 1 kHz); 1.5 s leaves 0.4 s for a logger behind on a loaded
    // machine.
    assert!(
        (0.0..1.5).contains(&lost),
        "the log ends {lost:.3} s before the kill"
    );
}

// ---------------------------------------------------------------------------------------
// Stalls and hangs.

#[test]
fn stall_controller_100_ms_the_plant_holds_f_min_and_resumes() {
    let s = start("stall-controller", &["--duration", "4"]);
    s.running(Duration::from_millis(1500));
    // The injected fault: stopped for 100 ms (the sleep is the fault, not a wait).
    s.signal("controller", "-STOP");
    std::thread::sleep(Duration::from_millis(100));
    s.signal("controller", "-CONT");
    let o = s.finish();
    assert!(
        o.status.success(),
        "a recovered stall does not fail the session:\n{}",
        o.text
    );
    assert!(o.text.contains("the controller stalled"), "{}", o.text);
    let incidents = o.outcome()["incidents"].to_string();
    assert!(
        incidents.contains("controller stalled"),
        "outcome.json: {incidents}"
    );
    let v = validate(&o.dir);
    assert_eq!(v["ok"], true, "the log must validate: {v}");
    let log = o.log();
    log.assert_tensions_in_bounds();
    let truth: Vec<&Msg> = log.topic("/plant/truth").collect();
    let first_lost = truth
        .iter()
        .position(|m| m.v["controller_lost"] == true)
        .expect("the plant never held its safe state");
    let back = truth[first_lost..]
        .iter()
        .position(|m| m.v["controller_lost"] == false)
        .map(|i| truth[first_lost + i].t)
        .expect("the controller never came back");
    // The stall began after the last step answered in time (round trip > 0).
    let answered = truth[..first_lost]
        .iter()
        .rev()
        .find(|m| m.v["round_trip_us"].as_f64().unwrap_or(0.0) > 0.0)
        .unwrap()
        .t;
    let to_safe = truth[first_lost].t - answered;
    let (f_min, r) = (log.meta_f64("f_min_n"), log.drum_radius());
    for m in truth
        .iter()
        .filter(|m| m.t > truth[first_lost].t + 0.005 && m.t < back)
    {
        for tau in m.v["motor_torque"].as_array().unwrap() {
            assert!(
                (tau.as_f64().unwrap() / r - f_min).abs() < 0.05,
                "{tau} at {}",
                m.t
            );
        }
    }
    report(&format!(
        "stall-controller 100 ms: last answer {answered:.3} s, plant at f_min from {:.3} s ({:.1} ms), controller back at {back:.3} s",
        truth[first_lost].t,
        to_safe * 1e3
    ));
    assert!(
        to_safe > 0.0 && to_safe <= 0.052,
        "safe state after {:.1} ms",
        to_safe * 1e3
    );
}

#[test]
fn stall_plant_100_ms_is_reported_and_not_blamed_on_the_controller() {
    let s = start("stall-plant", &["--duration", "4"]);
    s.running(Duration::from_millis(1500));
    // The injected fault: stopped for 100 ms (the sleep is the fault, not a wait).
    let (stopped, stop_sent) = s.signal_between("plant", "-STOP");
    std::thread::sleep(Duration::from_millis(100));
    let (cont, cont_sent) = s.signal_between("plant", "-CONT");
    // The plant was stopped between these two spans (s).
    let (shortest, longest) = (
        cont.duration_since(stop_sent).as_secs_f64(),
        cont_sent.duration_since(stopped).as_secs_f64(),
    );
    let o = s.finish();
    assert!(o.status.success(), "{}", o.text);
    let own = o
        .line("the plant stalled for")
        .unwrap_or_else(|| panic!("the plant must report its stall:\n{}", o.text))
        .to_string();
    let stalled_ms = number_after(&own, "stalled for ");
    let seen = o
        .at("session: the plant stalled")
        .expect("the session must report it");
    assert!(
        o.outcome()["incidents"]
            .to_string()
            .contains("plant stalled")
    );
    let v = validate(&o.dir);
    assert_eq!(v["ok"], true, "the log must validate: {v}");
    let log = o.log();
    log.assert_tensions_in_bounds();
    // The simulated time stopped with the plant: the controller is not blamed.
    assert!(
        log.topic("/plant/truth")
            .all(|m| m.v["controller_lost"] == false),
        "a plant stall was taken for a lost controller"
    );
    assert!(log.first_state("fault", 0.0).is_none());
    report(&format!(
        "stall-plant 100 ms: the plant reports a {stalled_ms:.0} ms stall, the session {:.0} ms after SIGSTOP; no safe state needed (simulated time stopped with the plant)",
        seen.duration_since(stopped).as_secs_f64() * 1e3
    ));
    // The plant measures its stall as how late its next period is: the time it was stopped,
    // within one period before, and the scheduling after SIGCONT (50 ms for a loaded
    // machine) after.
    assert!(
        stalled_ms >= (shortest - 0.001) * 1e3 && stalled_ms <= (longest + 0.05) * 1e3,
        "stopped {:.0}–{:.0} ms, the plant says: {own}",
        shortest * 1e3,
        longest * 1e3
    );
}

#[test]
fn stall_hmi_100_ms_holds_then_resumes_running() {
    let s = start("stall-hmi", &["--duration", "4"]);
    s.running(Duration::from_millis(1500));
    // The injected fault: stopped for 100 ms (the sleep is the fault, not a wait).
    let (stopped, _) = s.signal_between("hmi", "-STOP");
    std::thread::sleep(Duration::from_millis(100));
    let (_, cont_sent) = s.signal_between("hmi", "-CONT");
    let longest = cont_sent.duration_since(stopped).as_secs_f64();
    let o = s.finish();
    assert!(
        o.status.success(),
        "a recovered HMI stall does not fail the session:\n{}",
        o.text
    );
    let v = validate(&o.dir);
    assert_eq!(v["ok"], true, "the log must validate: {v}");
    let log = o.log();
    log.assert_tensions_in_bounds();
    let hold = log
        .first_state("safe-hold", 0.0)
        .expect("a 100 ms HMI silence must trip the watchdog");
    assert_eq!(hold.v["fault"], "watchdog", "safe-hold names its cause");
    // The hold is not latched: when the HMI speaks again the high level resumes, its fresh
    // command takes the low level back to running, and it assists again.
    let back = log
        .first_state("running", hold.t)
        .unwrap_or_else(|| panic!("still in safe-hold at the end:\n{}", o.text));
    let held = back.t - hold.t;
    let assists = log
        .topic("/controller/status")
        .filter(|m| m.t > back.t && m.v["state"] == "running")
        .any(|m| m.v["assistance"].as_f64().unwrap_or(0.0) > 0.0);
    assert!(assists, "the high level never assisted after the hold");
    assert!(
        log.first_state("fault", 0.0).is_none(),
        "an HMI stall latched a fault"
    );
    report(&format!(
        "stall-hmi 100 ms: safe-hold (watchdog) at {:.3} s, running again at {:.3} s ({:.0} ms held)",
        hold.t,
        back.t,
        held * 1e3
    ));
    // The hold starts 50 ms into the silence and ends with the HMI's next target: at most
    // the stop itself, plus the HMI's 20 ms period and 80 ms of scheduling after SIGCONT on
    // a loaded machine.
    assert!(
        held > 0.0 && held < longest + 0.1,
        "held {:.0} ms for a stop of at most {:.0} ms",
        held * 1e3,
        longest * 1e3
    );
}

#[test]
fn hung_plant_is_killed_and_reported_within_1_5_s() {
    let s = start("hang-plant", &["--duration", "5"]);
    s.running(Duration::from_millis(1500));
    let (before, after) = s.signal_between("plant", "-STOP");
    let o = s.finish();
    assert!(!o.status.success(), "{}", o.text);
    let seen = o
        .at("the plant stopped publishing (hung)")
        .unwrap_or_else(|| panic!("{}", o.text));
    assert!(
        o.failure_kinds().iter().any(|k| k == "plant-hung"),
        "{:?}",
        o.failure_kinds()
    );
    // From the earliest and the latest moment the STOP can have landed.
    let (latest, earliest) = (
        seen.duration_since(before).as_secs_f64(),
        seen.duration_since(after).as_secs_f64(),
    );
    let detect = latest;
    assert!(
        o.text.contains("killing the hung plant process"),
        "{}",
        o.text
    );
    let log = o.log();
    assert!(log.closed);
    log.assert_tensions_in_bounds();
    let last = log.topic("/plant/truth").last().unwrap().t;
    log.assert_complete_until(last);
    report(&format!(
        "hang-plant: reported and killed {:.0} ms after SIGSTOP; log complete to {last:.3} s",
        detect * 1e3
    ));
    // The rule: a hung plant is one silent for a second. Never sooner: its last truth was at
    // most a period and the session's 20 ms poll before the STOP. Not much later: 1.5 s leaves
    // 0.5 s for a loaded machine.
    assert!(
        latest >= 0.98 && earliest < 1.5,
        "detected {earliest:.3}–{latest:.3} s after the SIGSTOP"
    );
}

// ---------------------------------------------------------------------------------------
// Bad sensor data (injected at the plant: what a broken encoder or driver would send).

/// A lockstep session with `--inject <fault>`; the controller must latch `fault` within
/// `bound` s of `at`.
fn injected_fault(name: &str, inject: &str, at: f64, fault: &str, bound: f64) -> (Outcome, f64) {
    let s = start(
        name,
        &[
            "--lockstep",
            "--duration",
            "3",
            "--seed",
            "5",
            "--inject",
            inject,
        ],
    );
    let o = s.finish();
    assert!(
        !o.status.success(),
        "a latched fault must fail the session:\n{}",
        o.text
    );
    assert!(
        o.text.contains("the controller latched a fault at t = ") && o.text.contains(fault),
        "the session must name the fault `{fault}`:\n{}",
        o.text
    );
    assert_eq!(o.failure_kinds(), ["fault-latched"], "{}", o.text);
    let log = o.log();
    assert!(log.closed);
    assert_eq!(
        log.meta.get("fault_injection").map(String::as_str),
        Some(inject)
    );
    log.assert_tensions_in_bounds();
    let end = log.topic("/plant/truth").last().unwrap().t;
    log.assert_complete_until(end);
    assert!(
        log.first_state("fault", 0.0)
            .is_some_and(|m| m.t >= at - 1e-9)
    );
    let latched = log.first_state("fault", at).expect("no fault state");
    assert_eq!(latched.v["fault"], fault, "fault code at {} s", latched.t);
    // The protective stop (cdpr_controller::low): with the sensing failed (stale readings) the
    // open hold, which feeds nothing back; with one encoder jumping, the brake on the other
    // encoders and, at rest, the open hold (constant tensions hold Sophia-4 by themselves).
    // The tensions stay in bounds (rule 1, checked above).
    let holds: &[&str] = if fault == "stale-encoders" {
        &["open"]
    } else {
        &["brake", "open"]
    };
    for m in log.topic("/controller/status").filter(|m| m.t >= latched.t) {
        assert_eq!(m.v["state"], "fault", "the fault is latched");
        let hold = m.v["hold"].as_str().unwrap_or("");
        assert!(
            holds.contains(&hold),
            "protective stop {hold} at {} s, expected one of {holds:?}",
            m.t
        );
    }
    let to_safe = latched.t - at;
    report(&format!(
        "{name}: injected at {at:.3} s, controller in fault ({fault}, {} stop) at {:.3} s: {:.1} ms",
        holds.join("/"),
        latched.t,
        to_safe * 1e3
    ));
    assert!(
        to_safe >= 0.0 && to_safe <= bound,
        "fault after {:.1} ms",
        to_safe * 1e3
    );
    (o, to_safe)
}

#[test]
fn nan_tension_readings_are_refused_and_latch_stale_encoders_within_50_ms() {
    let (o, _) = injected_fault("nan-tension", "nan-tension@1", 1.0, "stale-encoders", 0.051);
    assert!(
        o.text
            .contains("rejected a sensor message: field `tension` is not finite"),
        "{}",
        o.text
    );
    // The log records what arrived: NaN has no JSON form and Foxglove imports no type
    // unions, so a bad reading is logged as 0 and named in the message's `non_finite` list
    // (`tension[i]=NaN`) — at and after the injection only.
    let v = validate(&o.dir);
    assert_eq!(v["ok"], true, "the log must validate: {v}");
    let log = o.log();
    let flagged = |m: &&common::Msg| {
        m.v["non_finite"].as_array().unwrap().iter().any(|f| {
            f.as_str()
                .is_some_and(|f| f.starts_with("tension[") && f.ends_with("]=NaN"))
        })
    };
    let first = log
        .topic("/plant/sensors")
        .find(flagged)
        .expect("the NaN readings are not in the log");
    assert!(first.t >= 1.0, "a NaN reading at {} s", first.t);
    // The flagged entries are 0 in `tension`, and no message before the injection is flagged.
    let i: usize = first.v["non_finite"][0].as_str().unwrap()["tension[".len()..]
        .split(']')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(first.v["tension"][i].as_f64(), Some(0.0));
    assert!(
        log.topic("/plant/sensors")
            .filter(|m| m.t < 1.0)
            .all(|m| !flagged(&m)),
        "a reading flagged before the injection"
    );
}

#[test]
fn absurd_encoder_counts_are_refused_and_latch_stale_encoders_within_50_ms() {
    let (o, _) = injected_fault(
        "absurd-counts",
        "absurd-counts@1",
        1.0,
        "stale-encoders",
        0.051,
    );
    assert!(
        o.text
            .contains("field `encoder_counts` = 9223372036854775807 is out of range"),
        "{}",
        o.text
    );
    assert_eq!(
        validate(&o.dir)["violation_count"],
        0,
        "the counts are logged as they came"
    );
}

#[test]
fn an_encoder_jump_of_1000_counts_latches_encoder_jump_in_the_same_period() {
    let (o, to_safe) = injected_fault(
        "encoder-jump",
        "encoder-jump@1:1000",
        1.0,
        "encoder-jump",
        0.0011,
    );
    assert!(to_safe < 1e-6, "{to_safe}");
    let log = o.log();
    let counts = |t: f64| {
        log.topic("/plant/sensors")
            .find(|m| (m.t - t).abs() < 1e-6)
            .map(|m| m.v["encoder_counts"][0].as_i64().unwrap())
            .unwrap()
    };
    assert!(counts(1.0) - counts(0.999) > 900, "the jump is in the log");
}

// ---------------------------------------------------------------------------------------
// Bad commands.

#[test]
fn a_target_outside_the_workspace_from_the_hmi_is_refused_at_once() {
    let s = start(
        "target-outside",
        &[
            "--lockstep",
            "--duration",
            "3",
            "--seed",
            "5",
            "--inject",
            "target-outside@1",
        ],
    );
    let o = s.finish();
    assert!(!o.status.success(), "{}", o.text);
    assert!(
        o.text
            .contains("the hmi commanded a target outside the workspace"),
        "{}",
        o.text
    );
    assert!(
        o.text
            .contains("refused an HMI target outside the workspace"),
        "{}",
        o.text
    );
    let log = o.log();
    assert!(log.closed);
    log.assert_tensions_in_bounds();
    let end = log.topic("/plant/truth").last().unwrap().t;
    log.assert_complete_until(end);
    // The HMI did send it (from 1 s on) …
    let bad = log
        .topic("/hmi/target")
        .find(|m| m.v["target"][0].as_f64().unwrap() > 0.25)
        .expect("the injected target is not in the log");
    // … and the controller never took it: its target, and the pose, stay in the box.
    let (mut max_x, mut n) = (f64::MIN, 0);
    for m in log
        .topic("/controller/status")
        .filter(|m| m.t >= bad.t - 0.02)
    {
        let t0 = m.v["target"][0].as_f64().unwrap();
        assert!(
            t0 <= 0.25,
            "the controller took the target {t0} at {} s",
            m.t
        );
        max_x = max_x.max(m.v["pose"][0].as_f64().unwrap());
        n += 1;
        assert_ne!(m.v["state"], "fault");
    }
    assert!(n > 1000);
    report(&format!(
        "target-outside: HMI target x = {} m (box x ≤ 0.25 m) from {:.3} s refused in the same period; pose x stayed ≤ {max_x:.3} m",
        bad.v["target"][0], bad.t
    ));
    assert!(max_x < 0.25);
}

#[test]
fn a_scenario_target_outside_the_workspace_is_refused_before_anything_starts() {
    let dir = out("scenario-outside");
    let text = std::fs::read_to_string(root().join("scenarios/fault-force-beyond-fmax.toml"))
        .unwrap()
        .replace(
            "../devices/sophia4.toml",
            &root().join("devices/sophia4.toml").display().to_string(),
        )
        .lines()
        .map(|l| {
            if l.starts_with("targets_m") {
                "targets_m = [[0.10, 0.0], [0.40, 0.0]]".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let file = dir.join("outside.toml");
    std::fs::write(&file, text).unwrap();
    let t = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .arg("session")
        .arg("--scenario")
        .arg(&file)
        .args(["--prefix", &prefix("scenario-outside"), "--out"])
        .arg(dir.join("run"))
        .current_dir(root())
        .output()
        .unwrap();
    let took = t.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success());
    assert!(
        err.contains("outside.toml")
            && err.contains("targets_m[1]")
            && err.contains("out of range"),
        "the refusal names the file, the field and the range: {err}"
    );
    assert!(!dir.join("run/session.mcap").exists(), "nothing may start");
    report(&format!(
        "scenario-outside: refused in {:.0} ms before any process started: {}",
        took * 1e3,
        err.lines().last().unwrap_or("")
    ));
}

#[test]
fn a_request_beyond_f_max_is_scaled_down_and_every_tension_stays_in_bounds() {
    let s = start(
        "force-beyond-fmax",
        &[
            "--lockstep",
            "--scenario",
            "fault-force-beyond-fmax",
            "--duration",
            "8",
        ],
    );
    let o = s.finish();
    assert!(o.status.success(), "{}", o.text);
    assert_eq!(validate(&o.dir)["ok"], true);
    let log = o.log();
    let checked = log.assert_tensions_in_bounds();
    let f_max = log.meta_f64("f_max_n");
    // The cable geometry from the device file the log carries.
    let device = cdpr_device::device::Device::parse(
        log.meta
            .get("device_file")
            .expect("no device file in the log"),
        Path::new("sophia4.toml"),
    )
    .unwrap();
    let robot = oracles::planar_of(&device);
    let (mut scaled, mut min_scale, mut at_max, mut worst_angle) = (0, 1.0f64, 0, 0.0f64);
    for m in log.topic("/controller/status") {
        let s = m.v["scale"].as_f64().unwrap();
        let (tension, pose) = (numbers(&m.v["tension"]), numbers(&m.v["pose"]));
        let (requested, exerted) = (numbers(&m.v["requested"]), numbers(&m.v["exerted"]));
        // What the tensions exert at the estimated pose, W f, is what the status says.
        let dirs = oracles::planar_directions(&robot, [pose[0], pose[1]]).unwrap();
        let wf = (0..2)
            .map(|k| {
                dirs.iter()
                    .zip(&tension)
                    .map(|(d, f)| d[k] * f)
                    .sum::<f64>()
            })
            .collect::<Vec<f64>>();
        assert!(
            (wf[0] - exerted[0]).abs().max((wf[1] - exerted[1]).abs()) <= 1e-9 * f_max,
            "at {} s the tensions exert {wf:?}, the status says {exerted:?}",
            m.t
        );
        if s < 0.999 {
            scaled += 1;
            // The cables saturate rather than the request being dropped: the most loaded
            // cable at exactly f_max, the exerted force the requested one scaled by s.
            let peak = tension.iter().copied().fold(0.0, f64::max);
            if (peak - f_max).abs() < 1e-6 {
                at_max += 1;
            }
            assert!(s > 0.0, "the assistance was dropped entirely at {} s", m.t);
            let (rx, ry, ex, ey) = (requested[0], requested[1], exerted[0], exerted[1]);
            let angle = (rx * ey - ry * ex).atan2(rx * ex + ry * ey).abs();
            worst_angle = worst_angle.max(angle);
            assert!(
                angle < 1e-6,
                "at {} s the exerted {exerted:?} turned {angle:e} rad from the requested {requested:?}",
                m.t
            );
            let ratio = ex.hypot(ey) / rx.hypot(ry);
            assert!(
                (ratio - s).abs() < 1e-6,
                "at {} s |exerted|/|requested| = {ratio}, scale {s}",
                m.t
            );
        }
        min_scale = min_scale.min(s);
        assert!(
            m.v["state"] == "running" || m.v["state"] == "armed",
            "{} at {} s",
            m.v["state"],
            m.t
        );
    }
    report(&format!(
        "force-beyond-fmax: {scaled} periods scaled (smallest factor {min_scale:.3}), {at_max} with a cable at f_max = {f_max} N, direction kept within {worst_angle:.1e} rad; {checked} tensions checked, none outside"
    ));
    assert!(
        scaled >= 50,
        "the scenario must exceed f_max (scaled periods: {scaled})"
    );
    assert_eq!(at_max, scaled, "every scaled period has a cable at f_max");
}

// ---------------------------------------------------------------------------------------
// The logger: overflow and a full disk.

#[test]
fn overflowing_the_logger_buffers_in_realtime_is_reported_not_silent() {
    // 9.5 s stopped at 1 kHz: more than the 8192 messages each subscriber buffer holds.
    let s = start("overflow-realtime", &["--duration", "12"]);
    s.running(Duration::from_millis(500));
    // The injected fault: the logger stopped for 9.5 s (the sleep is the fault, not a wait).
    s.signal("logger", "-STOP");
    std::thread::sleep(Duration::from_millis(9500));
    let resumed = s.signal("logger", "-CONT");
    let o = s.finish();
    assert!(
        !o.status.success(),
        "a log with gaps must fail the session:\n{}",
        o.text
    );
    let seen = o
        .at("its subscriber buffer of 8192 overflowed")
        .unwrap_or_else(|| panic!("the logger must report the loss:\n{}", o.text));
    assert!(
        o.text.contains("messages are missing from it"),
        "{}",
        o.text
    );
    let log = o.log();
    assert!(log.closed);
    log.assert_tensions_in_bounds();
    // The loss the logger states in the log equals the gaps in it.
    let stated: u64 = log
        .logger
        .as_ref()
        .expect("no cdpr.logger record")
        .get("lost_to_overflow")
        .unwrap()
        .parse()
        .unwrap();
    let mut gaps = 0;
    // The log is complete up to the message before the first gap on any topic.
    let mut complete_to = f64::INFINITY;
    for topic in PER_PERIOD {
        let (mut prev, mut prev_t) = (0, 0.0);
        for m in log.topic(topic) {
            let seq = m.v["seq"].as_u64().unwrap();
            if seq > prev + 1 {
                gaps += seq - prev - 1;
                complete_to = complete_to.min(prev_t);
            }
            (prev, prev_t) = (seq, m.t);
        }
    }
    assert_eq!(stated, gaps, "the logger's own count");
    // Up to the stall everything is there, and control was not disturbed.
    log.assert_complete_until(complete_to);
    assert!(
        log.topic("/plant/truth")
            .all(|m| m.v["controller_lost"] == false)
    );
    report(&format!(
        "overflow-realtime: logger stopped 9.5 s; {gaps} messages lost and stated in the log (cdpr.logger), reported {:.0} ms after SIGCONT; log complete to {complete_to:.3} s",
        seen.duration_since(resumed).as_secs_f64() * 1e3
    ));
    assert!(gaps > 1000);
}

#[test]
fn a_stalled_logger_in_lockstep_is_waited_for_and_nothing_is_lost() {
    // 30 s of simulated time is about 1 s of wall at lockstep speed: the stop falls in it,
    // and without the writers' waiting 3 s would be some 60 000 steps, far past 8192.
    let s = start("overflow-lockstep", &["--lockstep", "--duration", "30"]);
    s.running(Duration::ZERO);
    let stopped = s.signal("logger", "-STOP");
    // The injected fault: the logger stopped for 3 s (the sleep is the fault, not a wait).
    std::thread::sleep(Duration::from_millis(3000));
    // The stop must have caught the plant mid-run (otherwise it tested nothing): it is still
    // there when the logger resumes. 30 000 steps are far more than the 8192 it may run
    // ahead of a stopped logger.
    let plant = format!("cdpr plant --prefix {} ", s.prefix);
    let waiting = Command::new("pgrep")
        .args(["-f", &plant])
        .stdout(Stdio::null())
        .status()
        .unwrap()
        .success();
    assert!(
        waiting,
        "the plant was gone before the logger resumed:\n{}",
        s.text()
    );
    s.signal("logger", "-CONT");
    let o = s.finish();
    let took = stopped.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", o.text);
    let v = validate(&o.dir);
    assert_eq!(v["ok"], true, "{v}");
    let log = o.log();
    log.assert_tensions_in_bounds();
    let lost = log.logger.as_ref().unwrap()["lost_to_overflow"].clone();
    assert_eq!(lost, "0");
    // The writers did wait: the plant stood still through the stop.
    let plant = o.plant_summary();
    let wall = number_after(&plant, "simulated in ");
    report(&format!(
        "overflow-lockstep: logger stopped 3 s; the plant waited ({wall:.1} s wall for {} steps), 0 messages lost, log validates",
        v["steps"]
    ));
    assert!(
        wall >= 3.0,
        "the plant did not wait for the logger: {plant}"
    );
    assert!(took >= 3.0);
}

#[test]
fn a_full_disk_under_the_logger_is_reported_and_control_goes_on() {
    // A 512 KiB tmpfs in a private mount namespace (`unshare -rm`; root not needed where
    // user namespaces are allowed). Where they are not (some CI runners), the closest
    // honest equivalent: the log is a symlink to /dev/full, so the very first write fails
    // (not a disk that fills up mid-run).
    let name = "disk-full";
    // The namespace also gets its own /dev/shm and /tmp/iceoryx2, so the session in it has
    // an iceoryx2 of its own and cannot touch (or be touched by) any other session on the
    // machine. CDPR_FAULTS_DEV_FULL=1 forces the /dev/full variant.
    let private = "mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp/iceoryx2";
    let probe = std::env::var_os("CDPR_FAULTS_DEV_FULL").is_none()
        && Command::new("unshare")
            .args(["-rm", "sh", "-c", private])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
    let dir = root().join("target/fault-tests").join(name);
    let copy = root()
        .join("target/fault-tests")
        .join(format!("{name}-copy"));
    let _ = std::fs::remove_dir_all(&copy);
    std::fs::create_dir_all(&copy).unwrap();
    let s = if probe {
        // Mount over the output folder, run, then copy the folder out of the namespace.
        let script = format!(
            "{private} && mount -t tmpfs -o size=512k tmpfs {d} && \"$0\" \"$@\"; rc=$?; cp -a {d}/. {c}/; exit $rc",
            d = dir.display(),
            c = copy.display()
        );
        let wrap = vec!["-rm".into(), "sh".into(), "-c".into(), script];
        let launch = Launch {
            wrap: Some(("unshare", wrap)),
            ..Launch::default()
        };
        common::start_with(FAULTS, name, &["--duration", "5"], launch, &|_| {})
    } else {
        common::start_with(
            FAULTS,
            name,
            &["--duration", "5"],
            Launch::default(),
            &|d| {
                std::os::unix::fs::symlink("/dev/full", d.join("session.mcap")).unwrap();
            },
        )
    };
    let mut o = s.finish();
    if probe {
        o.dir = copy;
    }
    assert!(!o.status.success(), "{}", o.text);
    let failed = o
        .line("logger: cannot write")
        .unwrap_or_else(|| panic!("the logger must say why:\n{}", o.text))
        .to_string();
    assert!(failed.contains("No space left on device"), "{failed}");
    let reported = o
        .at("the logger process ended unexpectedly")
        .expect("the session reports it");
    let delay = reported
        .duration_since(o.at(&failed).unwrap())
        .as_secs_f64();
    let plant = o.plant_summary();
    assert!(
        number_after(&plant, "plant: ") >= 5000.0,
        "control went on: {plant}"
    );
    let how = if probe { "512 KiB tmpfs" } else { "/dev/full" };
    if probe {
        let log = o.log();
        assert!(!log.closed && log.truncated.is_some());
        log.assert_tensions_in_bounds();
        let readable = PER_PERIOD
            .iter()
            .map(|t| log.topic(t).last().map_or(0.0, |m| m.t))
            .fold(f64::INFINITY, f64::min);
        log.assert_complete_until(readable);
        let full_at = number_after(&failed, "at t = ");
        report(&format!(
            "disk-full ({how}): write failed at the record of t = {full_at:.3} s, log complete to {readable:.3} s, session reported it {:.0} ms after the logger; plant ran to the end",
            delay * 1e3
        ));
    } else {
        report(&format!(
            "disk-full ({how}): the first write failed; session reported it {:.0} ms after the logger; plant ran to the end",
            delay * 1e3
        ));
    }
    assert!(delay < 0.25, "reported after {delay:.3} s");
}

// ---------------------------------------------------------------------------------------
// A second session on the same names.

#[test]
fn a_second_session_on_the_same_prefix_is_refused_and_the_first_is_unharmed() {
    let mut first = start("same-prefix-a", &["--duration", "4"]);
    first.running(Duration::from_millis(500));
    let second = out("same-prefix-b");
    let t = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args([
            "session",
            "--duration",
            "2",
            "--prefix",
            &first.prefix,
            "--out",
        ])
        .arg(&second)
        .current_dir(root())
        .output()
        .unwrap();
    let refused_in = t.elapsed().as_secs_f64();
    assert!(
        first.alive(),
        "the first session ended before the second was refused"
    );
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(
        !o.status.success(),
        "a second session on a live prefix must be refused"
    );
    assert!(
        err.contains("another session with this prefix is running"),
        "{err}"
    );
    assert!(
        !second.join("session.mcap").exists(),
        "the refused session must not start a log"
    );
    let a = first.finish();
    assert!(
        a.status.success(),
        "the first session must be unharmed:\n{}",
        a.text
    );
    assert_eq!(validate(&a.dir)["ok"], true);
    a.log().assert_tensions_in_bounds();
    report(&format!(
        "same-prefix: second session refused in {:.0} ms; the first finished cleanly with a valid log",
        refused_in * 1e3
    ));
}

// ---------------------------------------------------------------------------------------
// Soak: a realtime session with the resident memory of every process sampled every second.

/// Memory of one process at one sample (KiB, from /proc/<pid>/status).
#[derive(Clone, Copy, Default)]
struct Rss {
    total: u64,
    anon: u64,
    shmem: u64,
}

fn rss(pid: u32) -> Option<Rss> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |k: &str| {
        text.lines()
            .find(|l| l.starts_with(k))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<u64>().ok())
    };
    Some(Rss {
        total: field("VmRSS:")?,
        anon: field("RssAnon:").unwrap_or(0),
        shmem: field("RssShmem:").unwrap_or(0),
    })
}

struct SoakResult {
    /// Per process: name, VmRSS at the end of the warm-up, at the end, peak after warm-up,
    /// and RssAnon at the same two points (KiB).
    growth: Vec<(String, Rss, Rss, u64)>,
    summary: Value,
    plant: String,
    samples: usize,
    /// Whether the session itself succeeded, and what it reported.
    ok: bool,
    failures: String,
    incidents: String,
}

/// Runs a realtime session of `duration` s at 1 kHz, sampling every second; memory growth
/// is counted from `warmup` s (shared-memory pages become resident as the 8192-slot
/// buffers fill, which takes about 8 s at 1 kHz). Writes `<out>/rss.csv`.
fn soak(name: &str, duration: f64, warmup: f64) -> SoakResult {
    let d = duration.to_string();
    // Alone on the machine (both slots): another test's session would slow the logger, and
    // a logger that falls behind holds more records in memory (a high-water mark, not a
    // leak, but it shows as growth).
    let args = ["--scenario", "fault-soak", "--duration", &d];
    let s = common::start_in(
        slot(CAPACITY),
        FAULTS,
        name,
        &args,
        Launch::default(),
        &|_| {},
    );
    s.wait_for("armed -> running", Duration::from_secs(60));
    let t0 = Instant::now();
    let mut pids: Vec<(String, u32)> = vec![("session".into(), s.child.id())];
    for role in ["plant", "controller", "hmi", "logger"] {
        let o = Command::new("pgrep")
            .args(["-f", &format!("cdpr {role} --prefix {} ", s.prefix)])
            .output()
            .unwrap();
        let pid: u32 = String::from_utf8_lossy(&o.stdout)
            .split_whitespace()
            .next()
            .unwrap_or_else(|| panic!("no {role} process"))
            .parse()
            .unwrap();
        pids.push((role.into(), pid));
    }
    let mut csv = String::from("t_s,process,pid,vmrss_kib,rss_anon_kib,rss_shmem_kib\n");
    let mut series: Vec<Vec<(f64, Rss)>> = vec![Vec::new(); pids.len()];
    let mut k = 0u32;
    loop {
        let t = t0.elapsed().as_secs_f64();
        let mut any = false;
        for ((name, pid), ser) in pids.iter().zip(series.iter_mut()) {
            if let Some(r) = rss(*pid) {
                any = true;
                csv.push_str(&format!(
                    "{t:.3},{name},{pid},{},{},{}\n",
                    r.total, r.anon, r.shmem
                ));
                ser.push((t, r));
            }
        }
        if !any || t > duration + 60.0 {
            break;
        }
        k += 1;
        // Every second on the wall clock, not drifting with the sampling's own time.
        let next = t0 + Duration::from_secs(u64::from(k));
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
    let o = s.finish();
    std::fs::write(o.dir.join("rss.csv"), &csv).unwrap();
    let end = duration - 1.0; // the last sample while the exercise still ran
    let mut growth = Vec::new();
    let mut samples = 0;
    for ((name, _), ser) in pids.iter().zip(series.iter()) {
        let after: Vec<&(f64, Rss)> = ser
            .iter()
            .filter(|(t, _)| *t >= warmup && *t <= end)
            .collect();
        assert!(
            after.len() >= 5,
            "{name}: only {} samples after the warm-up",
            after.len()
        );
        samples = samples.max(ser.len());
        let (first, last) = (after[0].1, after[after.len() - 1].1);
        let peak = after.iter().map(|(_, r)| r.total).max().unwrap();
        growth.push((name.clone(), first, last, peak));
    }
    SoakResult {
        growth,
        summary: o.summary(),
        plant: o.plant_summary(),
        samples,
        ok: o.status.success(),
        failures: o.outcome()["failures"].to_string(),
        incidents: o.outcome()["incidents"].to_string(),
    }
}

impl SoakResult {
    /// Prints the report and keeps it in `target/fault-tests/figures/<file>.txt`.
    fn print(&self, title: &str, file: &str) {
        use std::fmt::Write;
        let mut t = String::new();
        let _ = writeln!(t, "{title}");
        let _ = writeln!(
            t,
            "  process      VmRSS at warm-up  VmRSS at end  growth     peak growth  RssAnon growth"
        );
        for (name, first, last, peak) in &self.growth {
            let _ = writeln!(
                t,
                "  {name:<11} {:>10} KiB  {:>8} KiB  {:>+6} KiB  {:>+7} KiB  {:>+8} KiB",
                first.total,
                last.total,
                last.total as i64 - first.total as i64,
                *peak as i64 - first.total as i64,
                last.anon as i64 - first.anon as i64
            );
        }
        let rtt = &self.summary["round_trip_us"];
        let us = |v: &Value| v.as_f64().map_or("n/a".to_string(), |x| format!("{x:.0}"));
        let _ = writeln!(
            t,
            "  round trip p50 {} µs, p99 {} µs, p99.9 {} µs, max {} µs over {} periods; deadline misses {} of {} steps",
            us(&rtt["p50"]),
            us(&rtt["p99"]),
            us(&rtt["p999"]),
            us(&rtt["max"]),
            rtt["samples"],
            self.summary["deadline_misses"],
            self.summary["messages"]["/plant/sensors"]
        );
        let _ = writeln!(t, "  {}", self.plant);
        let _ = writeln!(
            t,
            "  session ok: {}; failures {}; incidents {}",
            self.ok, self.failures, self.incidents
        );
        let _ = writeln!(t, "  {} samples per process (1 s apart)", self.samples);
        print!("{t}");
        keep(file, &t);
    }

    /// The largest growth (end − warm-up, and peak − warm-up) of any process (KiB).
    fn worst(&self) -> i64 {
        self.growth
            .iter()
            .map(|(_, f, l, p)| (l.total as i64 - f.total as i64).max(*p as i64 - f.total as i64))
            .max()
            .unwrap()
    }
}

/// The soak: 20 s with growth counted from 10 s in CI; `scripts/soak.sh` sets
/// `CDPR_SOAK_S` (600) and `CDPR_SOAK_WARMUP_S` (30) for the full run, alone on an idle
/// machine.
#[test]
fn soak_memory_stays_flat_after_warm_up() {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let full = env("CDPR_SOAK_S");
    let duration = full.unwrap_or(20.0);
    let warmup = env("CDPR_SOAK_WARMUP_S").unwrap_or(if full.is_some() { 30.0 } else { 10.0 });
    let name = if full.is_some() { "soak" } else { "soak-20s" };
    let r = soak(name, duration, warmup);
    r.print(
        &format!(
            "SOAK {duration:.0} s realtime at 1 kHz (growth counted from {warmup:.0} s; rss.csv in target/fault-tests/{name}):"
        ),
        name,
    );
    assert!(r.ok, "the soak session failed: {}", r.failures);
    assert!(r.worst() <= 1024, "a process grew by {} KiB", r.worst());
}
