//! Inputs that are not what they claim, through the real `cdpr` binary: special files
//! where a file is expected, oversized and half-read inputs, damaged session logs, absurd
//! numbers, work that cannot fit, degenerate designs, extreme magnitudes, closed or full
//! standard output, and control characters in names.
//!
//! `CDPR_TEST_BIN=/path/to/cdpr` runs the same tests against another build (to show that
//! they fail on a build without the fixes).

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn bin() -> PathBuf {
    std::env::var_os("CDPR_TEST_BIN")
        .map_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_cdpr")), PathBuf::from)
}

fn command(args: &[&str]) -> Command {
    let mut c = Command::new(bin());
    c.args(args).current_dir(root()).stdin(Stdio::null());
    c
}

/// A fresh folder for one test.
fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("inputs")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Waits for `child` at most `limit`; kills it (by its pid) when it takes longer.
fn wait_limited(mut child: Child, limit: Duration) -> (Option<ExitStatus>, String, String) {
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut out = String::new();
    let mut err = String::new();
    if let Some(mut s) = child.stdout.take() {
        let _ = s.read_to_string(&mut out);
    }
    if let Some(mut s) = child.stderr.take() {
        let _ = s.read_to_string(&mut err);
    }
    (status, out, err)
}

type Shared = std::sync::Arc<std::sync::Mutex<String>>;

/// A pipe's text as it arrives, read on a thread of its own.
fn collect(mut r: impl Read + Send + 'static) -> Shared {
    let buf = Shared::default();
    let b = std::sync::Arc::clone(&buf);
    std::thread::spawn(move || {
        let mut chunk = [0u8; 4096];
        while let Ok(n) = r.read(&mut chunk) {
            if n == 0 {
                break;
            }
            b.lock()
                .unwrap()
                .push_str(&String::from_utf8_lossy(&chunk[..n]));
        }
    });
    buf
}

fn text_of(s: &Shared) -> String {
    s.lock().unwrap().clone()
}

/// Waits until `needle` has arrived in `s`; fails after `limit`.
fn wait_text(s: &Shared, needle: &str, limit: Duration) {
    let t = Instant::now();
    while !text_of(s).contains(needle) {
        assert!(
            t.elapsed() < limit,
            "no {needle:?} in {limit:?}: {}",
            text_of(s)
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Runs `cdpr args` for at most `secs` s under a 4 GiB address-space limit (so a build
/// that reads `/dev/zero` fails instead of taking the machine's memory).
fn run(args: &[&str], secs: u64) -> (Option<ExitStatus>, String, String) {
    let mut c = Command::new("sh");
    c.arg("-c")
        .arg("ulimit -v 4194304; exec \"$0\" \"$@\"")
        .arg(bin())
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    wait_limited(c.spawn().unwrap(), Duration::from_secs(secs))
}

fn output(args: &[&str]) -> Output {
    command(args).output().expect("cannot run cdpr")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `cdpr args` fails with status `code`, says every needle, and does not panic.
fn fails_with(args: &[&str], code: i32, needles: &[&str]) -> String {
    let o = output(args);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(code), "cdpr {args:?}:\n{t}");
    for n in needles {
        assert!(t.contains(n), "cdpr {args:?} does not say `{n}`:\n{t}");
    }
    assert!(!t.contains("panicked"), "cdpr {args:?} panicked:\n{t}");
    t
}

fn device_text(name: &str) -> String {
    std::fs::read_to_string(root().join("devices").join(format!("{name}.toml"))).unwrap()
}

/// A copy of a real device file with `key = …` replaced (the first line that starts with
/// `key =`).
fn edited(name: &str, key: &str, value: &str) -> String {
    let text = device_text(name);
    let mut done = false;
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            if !done && l.trim_start().starts_with(&format!("{key} =")) {
                done = true;
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(done, "{name} has no `{key} =` line");
    lines.join("\n") + "\n"
}

fn write(path: &Path, text: &str) -> String {
    std::fs::write(path, text).unwrap();
    path.display().to_string()
}

fn mkfifo(path: &Path) {
    let s = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(s.success(), "mkfifo {}", path.display());
}

// ---------------------------------------------------------------------------------------
// Special files, sizes.

#[test]
fn a_scenario_whose_device_is_dev_zero_is_refused_at_once() {
    let d = dir("dev-zero");
    let scenario = std::fs::read_to_string(root().join("scenarios/centre-out-impaired.toml"))
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("device =") {
                "device = \"/dev/zero\"".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let s = write(&d.join("zero.toml"), &scenario);
    let out = d.join("wall").display().to_string();
    let t = Instant::now();
    let (status, o, e) = run(&["wall", "-s", &s, "-o", &out], 20);
    let status = status.expect("cdpr wall did not finish in 20 s");
    assert_eq!(status.code(), Some(2), "{o}{e}");
    assert!(
        e.contains("field `device`")
            && e.contains("/dev/zero")
            && e.contains("not a regular file")
            && e.contains("character device"),
        "{e}"
    );
    assert_eq!(e.matches("not a regular file").count(), 1, "said once: {e}");
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
}

#[test]
fn fifos_and_folders_are_refused_never_opened_for_reading() {
    let d = dir("fifo");
    let fifo = d.join("device.toml");
    mkfifo(&fifo);
    let f = fifo.display().to_string();
    // A FIFO as the device file, as the scenario, as the pose file: refused, no hang.
    for args in [
        vec!["device", "show", f.as_str()],
        vec!["kinematics", "-d", f.as_str(), "-p", "0,0"],
        vec!["wall", "-s", f.as_str(), "-o", "/nonexistent/never"],
        vec!["solve", "-d", "sophia4", "--poses", f.as_str()],
        vec!["report", f.as_str()],
    ] {
        let (status, o, e) = run(&args, 20);
        let status = status.unwrap_or_else(|| panic!("cdpr {args:?} hangs on a FIFO"));
        assert_eq!(status.code(), Some(2), "{args:?}: {o}{e}");
        assert!(
            e.contains("not a regular file") && e.contains("FIFO"),
            "{args:?}: {e}"
        );
    }
    // A folder as a device file.
    let folder = d.join("folder.toml");
    std::fs::create_dir_all(&folder).unwrap();
    fails_with(
        &["device", "show", folder.to_str().unwrap()],
        2,
        &["folder.toml", "not a regular file", "directory"],
    );
}

#[test]
fn device_list_checks_every_entry() {
    let d = dir("list");
    std::fs::write(d.join("a-good.toml"), device_text("sophia4")).unwrap();
    mkfifo(&d.join("b-fifo.toml"));
    std::fs::create_dir_all(d.join("c-folder.toml")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", d.join("d-zero.toml")).unwrap();
    let (status, o, e) = run(&["device", "list", d.to_str().unwrap()], 20);
    let status = status.expect("cdpr device list hangs on a FIFO entry");
    assert!(status.success(), "{o}{e}");
    let lines: Vec<&str> = o.lines().collect();
    assert_eq!(lines.len(), 4, "{o}");
    assert!(
        lines[0].contains("a-good.toml") && lines[0].contains("Sophia-4"),
        "{o}"
    );
    for (line, kind) in lines[1..]
        .iter()
        .zip(["FIFO", "directory", "character device"])
    {
        assert!(line.contains("INVALID") && line.contains(kind), "{line}");
    }
}

#[test]
fn an_oversized_device_file_is_refused_with_its_size() {
    let d = dir("oversized");
    let mut text = device_text("sophia4");
    text.push_str(&format!("# {}\n", "x".repeat(2 << 20)));
    let f = write(&d.join("big.toml"), &text);
    fails_with(
        &["device", "show", &f],
        2,
        &[
            "big.toml",
            "too large for a device file",
            "2.0 MiB",
            "at most 1.0 MiB",
        ],
    );
}

// ---------------------------------------------------------------------------------------
// cdpr report: what it reads and where it writes.

fn files_in(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn report_refuses_what_is_not_an_mcap_and_writes_nothing() {
    let d = dir("not-mcap");
    let empty = write(&d.join("empty.mcap"), "");
    let textual = write(&d.join("notes.mcap"), "just some notes\n");
    fails_with(
        &["report", &empty],
        2,
        &["empty.mcap", "not an MCAP file", "empty"],
    );
    fails_with(
        &["report", &textual],
        2,
        &["notes.mcap", "not an MCAP file", "just som"],
    );
    // Nothing was written beside them.
    assert_eq!(files_in(&d), ["empty.mcap", "notes.mcap"]);
    fails_with(
        &["report", "/dev/null"],
        2,
        &["/dev/null", "not a regular file", "character device"],
    );
    let t = fails_with(
        &["report", "/nonexistent/session.mcap"],
        2,
        &["/nonexistent/session.mcap: cannot open"],
    );
    assert_eq!(t.matches("No such file").count(), 1, "said once: {t}");
}

/// The small lockstep Sophia-4 log checked in as a fuzz seed (a chunk of schemas and
/// channels, then one chunk of messages).
fn seed_log() -> Vec<u8> {
    std::fs::read(root().join("fuzz/seeds/session_log/lockstep-sophia4.mcap")).unwrap()
}

/// A real lockstep session's log with three chunks (1.2 s of Sophia-4 at 1 kHz), in `d`.
fn session_log(d: &Path) -> Vec<u8> {
    let out = d.join("session");
    let o = output(&[
        "session",
        "--lockstep",
        "--seed",
        "1",
        "--device",
        "sophia4",
        "--duration",
        "1.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read(out.join("session.mcap")).unwrap()
}

/// The top-level records of an MCAP: (offset, opcode, body length).
fn records(data: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= data.len() {
        let op = data[at];
        let len = u64::from_le_bytes(data[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((at, op, len));
        if op == 0x02 {
            break; // footer
        }
        at += 9 + len;
    }
    out
}

/// The last chunk: its offset, and the offset and length of its compressed records.
fn last_chunk(data: &[u8]) -> (usize, usize, usize) {
    let (at, _, len) = records(data)
        .into_iter()
        .rfind(|r| r.1 == 0x06)
        .expect("no chunk");
    let body = at + 9;
    // start, end, uncompressed size, crc, compression (u32 length + text), size, records.
    let clen = u32::from_le_bytes(data[body + 28..body + 32].try_into().unwrap()) as usize;
    let records_at = body + 32 + clen + 8;
    (at, records_at, body + len - records_at)
}

/// (A build without the check writes its seven files into /dev.)
#[test]
fn report_refuses_to_write_into_kernel_folders() {
    let d = dir("kernel-folders");
    let log = d.join("session.mcap");
    std::fs::write(&log, seed_log()).unwrap();
    for out in ["/dev", "/proc/self", "/sys"] {
        fails_with(
            &["report", log.to_str().unwrap(), "--out", out],
            2,
            &["refusing to write output files", "kernel file system"],
        );
    }
}

#[test]
fn a_flipped_bit_in_a_compressed_chunk_is_named_and_the_rest_reported() {
    let clean = seed_log();
    let (chunk_at, records_at, records_len) = last_chunk(&clean);
    // The chunk's compressed records are damaged at 40 places, one bit each (one of them,
    // at 417, made the mcap crate's reader reserve 844 TB and abort): every one is an error
    // naming the chunk's offset or harmless, never an abort.
    let d = dir("flipped");
    let mut failed = 0;
    for k in (0..records_len).step_by(records_len / 40) {
        let mut data = clean.clone();
        data[records_at + k] ^= 0x10;
        let log = d.join(format!("flip-{k}.mcap"));
        std::fs::write(&log, &data).unwrap();
        let (status, o, e) = run(&["report", "--validate", log.to_str().unwrap()], 60);
        let status = status.expect("cdpr report --validate hangs");
        assert!(
            !e.contains("memory allocation") && !e.contains("panicked"),
            "flip at {k}: {e}"
        );
        assert!(
            status.code().is_some(),
            "flip at {k}: killed by a signal: {e}"
        );
        if !status.success() {
            failed += 1;
            assert!(
                o.contains(&format!("the log is corrupt at byte {chunk_at}")),
                "flip at {k}: {o}{e}"
            );
        }
    }
    assert!(failed > 0, "no flip was noticed");
    // The full report of a longer damaged log: the table of what was read before the
    // damaged chunk, the files, and an error naming its offset.
    let data = session_log(&d);
    let (chunk_at, records_at, records_len) = last_chunk(&data);
    let mut data = data;
    data[records_at + records_len / 2] ^= 0x01;
    let log = d.join("damaged.mcap");
    std::fs::write(&log, &data).unwrap();
    let out = d.join("report");
    let o = output(&[
        "report",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains(&format!("the log is corrupt at byte {chunk_at}")),
        "{t}"
    );
    assert!(t.contains("session report:"), "{t}");
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(
        summary["log_error"]
            .as_str()
            .is_some_and(|e| e.contains(&format!("byte {chunk_at}"))),
        "{summary}"
    );
    assert!(summary["periods"].as_u64().unwrap() > 100, "{summary}");
    for plot in ["path", "tensions", "assistance"] {
        assert!(out.join(format!("{plot}.png")).is_file(), "{plot}.png");
    }
}

#[test]
fn a_chunk_that_claims_a_huge_size_is_refused_before_decompression() {
    let clean = seed_log();
    let (chunk_at, _, _) = last_chunk(&clean);
    let mut data = clean.clone();
    // The chunk header's uncompressed size (bytes 16..24 of the body): 2^63 more.
    data[chunk_at + 9 + 23] ^= 0x80;
    let d = dir("huge-chunk");
    let log = d.join("session.mcap");
    std::fs::write(&log, &data).unwrap();
    let (status, o, e) = run(&["report", "--validate", log.to_str().unwrap()], 60);
    assert_eq!(status.and_then(|s| s.code()), Some(2), "{o}{e}");
    assert!(
        o.contains(&format!("the log is corrupt at byte {chunk_at}"))
            && o.contains("exceeds the limit"),
        "{o}{e}"
    );
}

#[test]
fn a_log_cut_short_is_reported_to_its_last_complete_chunk() {
    let d = dir("cut");
    let data = session_log(&d);
    let (chunk_at, _, records_len) = last_chunk(&data);
    let log = d.join("cut.mcap");
    std::fs::write(&log, &data[..chunk_at + records_len / 2]).unwrap();
    let o = output(&[
        "report",
        log.to_str().unwrap(),
        "--json",
        "--out",
        d.join("r").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(r["periods"].as_u64().unwrap() > 100, "{r}");
    assert!(r["log_error"].is_null(), "{r}");
    assert!(
        r["notes"].to_string().contains("was not closed"),
        "{}",
        r["notes"]
    );
}

// ---------------------------------------------------------------------------------------
// Numbers on the command line.

#[test]
fn non_finite_or_absurd_timeouts_are_refused_before_any_process_starts() {
    for v in ["nan", "inf", "1e30", "-1", "0"] {
        let session = [
            "session",
            "--lockstep",
            "--duration",
            "0.1",
            "--peer-timeout",
            v,
        ];
        fails_with(
            &session,
            2,
            &["--peer-timeout", "out of range", "(0, 3600] s"],
        );
        for role in ["plant", "controller", "hmi"] {
            fails_with(
                &[role, "--peer-timeout", v],
                2,
                &["--peer-timeout", "out of range", "(0, 3600] s"],
            );
        }
        fails_with(
            &["logger", "--idle-timeout", v],
            2,
            &["--idle-timeout", "out of range"],
        );
        fails_with(
            &["session", "--duration", v],
            2,
            &["--duration", "out of range"],
        );
    }
    for v in ["nan", "inf", "1e30", "-1", "0"] {
        for cmd in ["session", "logger"] {
            fails_with(
                &[cmd, "--live-rate", v],
                2,
                &["--live-rate", "out of range", "(0, 100000] Hz"],
            );
        }
    }
    fails_with(
        &["session", "--live-rate", "fast"],
        2,
        &["--live-rate", "not a number"],
    );
}

#[test]
fn numbers_in_messages_stay_readable() {
    let d = dir("numbers");
    let f = write(&d.join("huge.toml"), &edited("sophia4", "f_max_n", "1e308"));
    let t = fails_with(&["device", "show", &f], 2, &["tension.f_max_n", "1e308"]);
    assert!(!t.contains("00000000000000000000"), "{t}");
    let t = fails_with(
        &[
            "atlas",
            "-d",
            "sophia4",
            "-q",
            "if-share",
            "-x",
            "lower_m:0.1:0.3:0.1",
            "--threshold=-1e300",
        ],
        2,
        &["-1e300"],
    );
    assert!(!t.contains("00000000000000000000"), "{t}");
}

// ---------------------------------------------------------------------------------------
// Inputs that were silently ignored or half read.

#[test]
fn half_read_or_ignored_inputs_are_errors() {
    let d = dir("ignored");
    let poses = write(&d.join("poses.csv"), "0,0\n");
    fails_with(
        &["solve", "-d", "sophia4", "--poses", &poses, "-w", "1,0"],
        2,
        &["--poses", "--wrench"],
    );
    fails_with(
        &["solve", "-d", "sophia4", "--poses", &poses, "-p", "0,0"],
        2,
        &["--poses", "--pose"],
    );
    fails_with(
        &["kinematics", "-d", "sophia4", "-p", "0.1,,0"],
        2,
        &["value 2 is empty"],
    );
    fails_with(
        &["solve", "-d", "sophia4", "-p", "0,0", "-w", "1,0,"],
        2,
        &["value 3 is empty"],
    );
    let three = write(
        &d.join("three.toml"),
        &edited("sophia4", "x_m", "[-0.25, 0.25, 0.5]"),
    );
    fails_with(
        &["device", "show", &three],
        2,
        &["workspace.x_m", "3 numbers", "exactly 2 numbers"],
    );
    let atlas = ["atlas", "-d", "shao-config1", "-q", "coverage", "-n", "3"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        atlas.iter().chain(extra).copied().collect()
    };
    fails_with(
        &with(&["-x", "e1:0:20:10", "--tie", "e3=zz"]),
        2,
        &["--tie e3=zz", "zz"],
    );
    fails_with(
        &[
            "atlas",
            "-d",
            "shao-config1",
            "-q",
            "min-mfi",
            "-n",
            "3",
            "-x",
            "e1:0:20:10",
            "--inner",
            "zz:0:10:5",
        ],
        2,
        &["--inner", "zz"],
    );
    fails_with(
        &with(&["-x", "e1:0:20:10", "-y", "e1:0:20:10"]),
        2,
        &["-x and -y both vary `e1`"],
    );
    fails_with(
        &with(&["-x", "e1:0:20:10", "--inner", "e4:0:10:5"]),
        2,
        &["--inner applies to -q min-mfi and mean-afi only"],
    );
    fails_with(
        &with(&["-x", "e3:0:20:10", "--tie", "e3=e4"]),
        2,
        &["`e3` is varied by -x"],
    );
    let opt = ["optimize", "-d", "wrist-cdwp", "-q", "gapti", "-n", "3"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        opt.iter().chain(extra).copied().collect()
    };
    fails_with(
        &with(&["-p", "ra:0.022:0.042", "-p", "ra:0.03:0.04"]),
        2,
        &["--param ra is given twice"],
    );
    fails_with(
        &with(&["-p", "ra:0.022:0.042:0.001"]),
        2,
        &["--param ra", "no STEP"],
    );
    fails_with(
        &with(&["-p", "ra:0.022:0.042", "--set", "ra=0.03"]),
        2,
        &["`ra` is varied by --param and also fixed by --set"],
    );
    fails_with(
        &[
            "session",
            "--mode",
            "realtime",
            "--lockstep",
            "--duration",
            "0.1",
        ],
        2,
        &["--lockstep", "--mode"],
    );
}

// ---------------------------------------------------------------------------------------
// Work that cannot fit.

#[test]
fn work_that_cannot_fit_is_refused_before_it_starts() {
    let shao = ["atlas", "-d", "shao-config1", "-q", "coverage", "-n", "3"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        shao.iter().chain(extra).copied().collect()
    };
    let t = Instant::now();
    fails_with(
        &with(&["-x", "e1:0:120:1e-9"]),
        2,
        &["would evaluate 120000000001 designs", "--max-designs"],
    );
    fails_with(
        &with(&["-x", "e1:0:120:1e-300", "-y", "e4:0:180:1"]),
        2,
        &[
            "would evaluate 2.172e304 designs",
            "1.2e302 × 181 cells",
            "--max-designs",
        ],
    );
    let opt = ["optimize", "-d", "wrist-cdwp", "-q", "gapti", "-n", "3"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        opt.iter().chain(extra).copied().collect()
    };
    fails_with(
        &with(&["--population", "100000000"]),
        2,
        &[
            "would evaluate 10100000000 designs",
            "population 100000000 × 101 generations",
        ],
    );
    fails_with(
        &with(&["-m", "grid", "--steps", "1000000"]),
        2,
        &[
            "would evaluate 1e24 designs",
            "1000000 steps over 4 parameter(s)",
        ],
    );
    assert!(t.elapsed() < Duration::from_secs(20), "{:?}", t.elapsed());
    // The ceiling can be raised; a small grid within it runs.
    let o = output(&[
        "atlas",
        "-d",
        "shao-config1",
        "-q",
        "coverage",
        "-n",
        "3",
        "-x",
        "e1:0:20:10",
        "--max-designs",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = output(&[
        "atlas",
        "-d",
        "shao-config1",
        "-q",
        "coverage",
        "-n",
        "3",
        "-x",
        "e1:0:20:10",
        "--max-designs",
        "3",
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn ctrl_c_on_a_large_atlas_still_writes_valid_outputs() {
    let d = dir("ctrl-c");
    let out = d.join("atlas");
    let mut c = command(&[
        "atlas",
        "-d",
        "shao-config1",
        "-q",
        "coverage",
        "-n",
        "9",
        "-x",
        "e1:0:120:0.25",
        "-y",
        "e4:0:180:0.25",
        "-o",
        out.to_str().unwrap(),
    ]);
    c.stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut child = c.spawn().unwrap();
    let (out_text, err_text) = (
        collect(child.stdout.take().unwrap()),
        collect(child.stderr.take().unwrap()),
    );
    let ctrl_c = |child: &Child| {
        let k = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
    };
    // Ctrl-C while the cells are being evaluated (the atlas takes minutes; its handler is
    // installed before the first cell), then again once the outputs are being written: the
    // stdout line that counts the finished cells comes after that phase has begun, and the
    // outputs take seconds to write.
    std::thread::sleep(Duration::from_millis(3000));
    ctrl_c(&child);
    wait_text(&err_text, "cancelling:", Duration::from_secs(60));
    wait_text(
        &out_text,
        "cancelled: the finished cells are kept",
        Duration::from_secs(120),
    );
    ctrl_c(&child);
    let (status, _, _) = wait_limited(child, Duration::from_secs(120));
    let status = status.expect("the cancelled atlas did not finish writing in 120 s");
    let (o, e) = (text_of(&out_text), text_of(&err_text));
    assert!(status.success(), "{o}{e}");
    assert!(o.contains("cancelled: the finished cells are kept"), "{o}");
    assert!(
        e.contains("Ctrl-C is ignored until they are complete"),
        "{e}"
    );
    let cells = 481 * 721;
    let csv = std::fs::read_to_string(out.join("atlas.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        cells + 2,
        "header lines and one line per cell"
    );
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("atlas.json")).unwrap()).unwrap();
    assert_eq!(json["values"].as_array().unwrap().len(), cells);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("atlas-summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["status"], "cancelled");
    let png = std::fs::read(out.join("atlas.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.ends_with(b"IEND\xaeB`\x82"));
    let svg = std::fs::read_to_string(out.join("atlas.svg")).unwrap();
    assert!(svg.trim_end().ends_with("</svg>"));
    // No temporary file is left behind.
    assert!(
        files_in(&out).iter().all(|f| !f.starts_with('.')),
        "{:?}",
        files_in(&out)
    );
}

// ---------------------------------------------------------------------------------------
// Degenerate designs, extreme magnitudes.

#[test]
fn degenerate_designs_are_refused_at_load() {
    let d = dir("degenerate");
    let mut text = device_text("shao-config1");
    for k in ["e1_deg", "e3_deg", "e4_deg"] {
        let f = d.join("tmp.toml");
        std::fs::write(&f, &text).unwrap();
        text = {
            let t = std::fs::read_to_string(&f).unwrap();
            t.lines()
                .map(|l| {
                    if l.trim_start().starts_with(&format!("{k} =")) {
                        format!("{k} = 0.0")
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n")
        };
    }
    let f = write(&d.join("flat.toml"), &text);
    fails_with(
        &["device", "show", &f],
        2,
        &["flat.toml", "rank-deficient", "every one of the 25 poses"],
    );
    let f_max = device_text("sophia4")
        .lines()
        .find_map(|l| l.strip_prefix("f_min_n = ").map(str::to_string))
        .unwrap();
    let f = write(
        &d.join("pinned.toml"),
        &edited("sophia4", "f_max_n", &f_max),
    );
    fails_with(
        &["device", "show", &f],
        2,
        &[
            "tension.f_max_n",
            "out of range",
            &format!("({}, 100000]", f_max.trim().parse::<f64>().unwrap()),
        ],
    );
}

fn solve_json(args: &[&str]) -> (Option<i32>, Value) {
    let mut a = vec!["solve", "--json"];
    a.extend_from_slice(args);
    let o = output(&a);
    let v = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{a:?}: not JSON ({e}): {}", text(&o)));
    (o.status.code(), v)
}

#[test]
fn extreme_magnitudes_give_the_right_answer_or_a_correct_refusal() {
    // The largest force along +x at the centre of Sophia-4, from a wrench of moderate size
    // (150 N: beyond what the cables reach along x, within the solvers' comfortable range).
    let (_, moderate) = solve_json(&[
        "-d", "sophia4", "-p", "0,0", "-w", "150,0", "-m", "lp", "--scale",
    ]);
    let largest = moderate["scale"].as_f64().unwrap() * 150.0;
    assert!((90.0..110.0).contains(&largest), "{moderate}");
    for method in ["qp", "lp", "min-norm", "min-sum"] {
        let (code, v) = solve_json(&[
            "-d", "sophia4", "-p", "0,0", "-w", "1e9,0", "-m", method, "--scale",
        ]);
        assert_eq!(code, Some(0), "{method}: {v}");
        let s = v["scale"].as_f64().unwrap();
        let exact = largest / 1e9;
        assert!(
            ((s - exact) / exact).abs() < 1e-6,
            "{method}: s = {s:e}, exact {exact:e}"
        );
    }
    // Far beyond the cables: infeasible, and said so correctly (exit status 1).
    let o = output(&["solve", "-d", "sophia4", "-p", "0,0", "-w", "1e308,0"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("exceeds what the cables can exert"), "{t}");
    assert!(!t.contains("boundary"), "{t}");
    // A pose far outside any frame: refused with the range, not "zero length".
    fails_with(
        &["kinematics", "-d", "sophia4", "-p", "0,1e160"],
        2,
        &["`y` = 1e160 m is out of range", "[-100, 100] m"],
    );
}

#[test]
fn solve_exit_status_says_solved_infeasible_or_bad_input() {
    let o = output(&["solve", "-d", "sophia4", "-p", "0,0"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = output(&["solve", "-d", "sophia4", "-p", "0,0", "-w", "500,0"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("infeasible"), "{}", text(&o));
    assert!(!text(&o).contains("error:"), "{}", text(&o));
    fails_with(
        &["solve", "-d", "sophia4", "-p", "zz,0"],
        2,
        &["`zz` is not a number"],
    );
    let help = text(&output(&["solve", "--help"]));
    assert!(
        help.contains("0 when every problem is solved")
            && help.contains("1 when one is infeasible"),
        "{help}"
    );
}

// ---------------------------------------------------------------------------------------
// Standard output, terminal safety.

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_disk_is_an_error() {
    // The reader is gone before the first line is written.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let mut c = command(&["device", "list"]);
    c.stdout(writer).stderr(Stdio::piped());
    let (status, _, e) = wait_limited(c.spawn().unwrap(), Duration::from_secs(20));
    let status = status.expect("device list hangs on a closed pipe");
    assert_eq!(status.code(), Some(0), "{e}");
    assert!(e.is_empty(), "{e}");
    // Standard output on a full disk.
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let mut c = command(&["device", "list"]);
    c.stdout(full).stderr(Stdio::piped());
    let (status, _, e) = wait_limited(c.spawn().unwrap(), Duration::from_secs(20));
    assert_eq!(status.and_then(|s| s.code()), Some(2), "{e}");
    assert!(
        e.contains("cannot write to standard output") && e.contains("No space left on device"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn names_from_files_reach_the_terminal_escaped_and_errors_quote_short_excerpts() {
    let d = dir("escapes");
    let f = write(
        &d.join("ansi.toml"),
        &edited("sophia4", "name", "\"Sophia\\u001b[2J\\u001b[31m-4\""),
    );
    for args in [
        vec!["device", "show", f.as_str()],
        vec!["kinematics", "-d", f.as_str(), "-p", "0,0"],
    ] {
        let o = output(&args);
        assert!(o.status.success(), "{args:?}: {}", text(&o));
        assert!(
            !o.stdout.contains(&0x1b),
            "{args:?}: a raw ESC reached stdout"
        );
        assert!(
            text(&o).contains("Sophia\\u{1b}[2J\\u{1b}[31m-4"),
            "{}",
            text(&o)
        );
    }
    let o = output(&["device", "list", d.to_str().unwrap()]);
    assert!(!o.stdout.contains(&0x1b), "a raw ESC reached stdout");
    // A huge bad value is quoted as a short excerpt.
    let bad = write(
        &d.join("bad.toml"),
        &edited("sophia4", "f_min_n", &format!("{}x", "1".repeat(500_000))),
    );
    let t = fails_with(&["device", "show", &bad], 2, &["bad.toml", "more)"]);
    assert!(t.len() < 2000, "{} bytes of error", t.len());
}

#[test]
fn options_of_another_optimisation_method_are_errors() {
    let base = ["optimize", "-d", "wrist-cdwp", "-q", "gapti", "-n", "3"];
    for (extra, needle) in [
        (
            ["-m", "grid", "--population", "8"],
            "--population does not apply to -m grid; it is for -m ga or -m ga-nm",
        ),
        (
            ["-m", "ga", "--steps", "5"],
            "--steps does not apply to -m ga; it is for -m grid",
        ),
        (
            ["-m", "grid", "--max-evals", "5"],
            "--max-evals does not apply to -m grid",
        ),
        (
            ["-m", "nelder-mead", "--seed", "3"],
            "--seed does not apply to -m nelder-mead",
        ),
    ] {
        let args: Vec<&str> = base.iter().chain(extra.iter()).copied().collect();
        fails_with(&args, 2, &[needle]);
    }
}
