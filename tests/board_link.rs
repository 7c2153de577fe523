//! The control-loop image (`firmware/src/board.rs`, binary `cdpr-board`) in QEMU, through the
//! host's `cdpr_link::qemu::launch` and `BoardLink` over UART0 on a Unix socket: the
//! handshake, a version mismatch refused by the board, the firmware's recorded 480-period
//! sensor sequence giving reports bit-identical to the host `LowLevel` in f32, corrupted
//! frames rejected and counted, a stalled link reaching SafeHold, QEMU killed mid-run as a
//! typed error; and the image's budgets for an STM32G431-class board (170 MHz, 128 KiB
//! flash, 32 KiB RAM): flash, RAM with the stack's high-water mark, and the worst period in
//! instructions (QEMU `-icount shift=0`), frame handling included.
//!
//! QEMU is required: without `qemu-system-arm` this test FAILS (it never skips).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

#[path = "../firmware/src/scenario.rs"]
mod scenario;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use cdpr_controller::low::LowLevel;
use cdpr_link::host::{BoardLink, LinkError};
use cdpr_link::qemu::{QemuOptions, QemuStream, launch};
use cdpr_link::*;

/// Flash of an STM32G431 (B).
const FLASH_BUDGET: usize = 128 * 1024;
/// RAM of an STM32G431 (B).
const RAM_BUDGET: usize = 32 * 1024;
/// Instructions per 1 kHz period on a 170 MHz core, at one instruction a cycle, with 10 %
/// left for the rest of the board's work.
const PERIOD_BUDGET: f64 = 17_000.0;

fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("firmware")
}

fn require_qemu() {
    let found = Command::new("qemu-system-arm")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        found,
        "qemu-system-arm is not installed (or not on PATH). The motor-board test needs it and \
         does not skip: install the Debian package with \
         `apt-get update && apt-get install -y qemu-system-arm`."
    );
}

/// Builds the control-loop image once per test binary.
fn image() -> &'static Path {
    static IMAGE: OnceLock<PathBuf> = OnceLock::new();
    IMAGE.get_or_init(|| {
        require_qemu();
        let dir = firmware_dir();
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        // The firmware's .cargo/config.toml (target, linker script) is found from the
        // working directory; the host's flags must not leak in.
        let out = Command::new(cargo)
            .current_dir(&dir)
            .args([
                "build",
                "--release",
                "--bin",
                "cdpr-board",
                "--manifest-path",
            ])
            .arg(dir.join("Cargo.toml"))
            .env_remove("CARGO_TARGET_DIR")
            .env_remove("CARGO_BUILD_TARGET")
            .env_remove("RUSTFLAGS")
            .env_remove("CARGO_ENCODED_RUSTFLAGS")
            .env_remove("CARGO_BUILD_RUSTFLAGS")
            .output()
            .expect("cargo runs");
        assert!(
            out.status.success(),
            "the control-loop image does not build:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir.join("target/thumbv7em-none-eabihf/release/cdpr-board")
    })
}

fn boot() -> BoardLink<QemuStream> {
    let mut opts = QemuOptions::new(image());
    opts.link_timeout = Duration::from_secs(10);
    launch(&opts).unwrap()
}

/// Section sizes from the ELF32 section header table (as tests/firmware_qemu.rs reads them).
fn sections(elf: &[u8]) -> BTreeMap<String, usize> {
    assert!(
        elf.len() > 52 && &elf[..4] == b"\x7fELF" && elf[4] == 1,
        "not an ELF32 file"
    );
    let u16_at = |o: usize| u16::from_le_bytes([elf[o], elf[o + 1]]) as usize;
    let u32_at =
        |o: usize| u32::from_le_bytes([elf[o], elf[o + 1], elf[o + 2], elf[o + 3]]) as usize;
    let (shoff, shentsize, shnum, shstrndx) =
        (u32_at(0x20), u16_at(0x2e), u16_at(0x30), u16_at(0x32));
    let header = |i: usize| shoff + i * shentsize;
    let strtab = u32_at(header(shstrndx) + 0x10);
    let mut map = BTreeMap::new();
    for i in 0..shnum {
        let h = header(i);
        let name_at = strtab + u32_at(h);
        let end = elf[name_at..].iter().position(|b| *b == 0).unwrap();
        let name = String::from_utf8_lossy(&elf[name_at..name_at + end]).into_owned();
        map.insert(name, u32_at(h + 0x14));
    }
    map
}

fn configure(variant: usize, watchdog: u32) -> Configure {
    let robot = scenario::robot::<f32>(variant).unwrap();
    let cfg = scenario::config::<f32>().unwrap();
    Configure::from_config(&robot, &cfg, watchdog).unwrap()
}

fn sensor(r: &scenario::Record, k: usize) -> Sensor {
    Sensor {
        t_us: k as u64 * 1000,
        counts: r.counts,
        encoder_seq: r.encoder_seq,
        tension: None,
        command_seq: r.command_seq,
        wrench: r.wrench,
        estop: r.estop,
        request: match r.request {
            1 => WireRequest::Arm,
            2 => WireRequest::Disarm,
            3 => WireRequest::Reset,
            _ => WireRequest::None,
        },
    }
}

/// A report's controller part as bytes (f32 bit patterns): equal bytes are bit-identical
/// commands and status.
fn controller_bytes(r: &Report) -> Vec<u8> {
    let r = Report {
        answers: 0,
        periods: 0,
        prev_ticks: 0,
        link: LinkStats::default(),
        ..*r
    };
    postcard::to_allocvec(&r).unwrap()
}

fn host_report(out: &cdpr_controller::low::Output<DOF, CABLES, f32>) -> Report {
    cdpr_link::adapter::report(out, 0, 0, 0, LinkStats::default())
}

fn records() -> Vec<scenario::Record> {
    let plant = scenario::robot::<f64>(0).unwrap();
    (0..scenario::RECORDS)
        .map(|k| scenario::generate(&plant, k))
        .collect()
}

/// The frame's bytes on the wire (for the receive path's per-byte cost).
fn wire_len(seq: u32, s: &Sensor) -> usize {
    let mut buf = [0u8; MAX_FRAME];
    codec::encode(
        &Envelope {
            seq,
            body: HostBody::Sensor(*s),
        },
        &mut buf,
    )
    .unwrap()
}

#[test]
fn the_board_runs_the_host_low_level_bit_for_bit_within_the_stm32g431_budgets() {
    let records = records();
    let mut link = boot();
    let ack = link.handshake().unwrap();
    assert!(ack.accepted);
    assert_eq!(ack.version, VERSION);
    let per_tick = link.instructions_per_tick().unwrap();
    let rx_per_byte = f64::from(ack.rx_byte_milliticks) / 1000.0 * per_tick;
    println!("== control-loop image in QEMU (mps2-an386, -icount shift=0), link version {VERSION}");
    println!(
        "calibration: {} instructions = {} ticks -> {per_tick:.3} instructions per tick \
         ({} Hz); receive path {rx_per_byte:.1} instructions per byte",
        ack.cal_instructions, ack.cal_ticks, ack.tick_hz
    );
    let mut worst = 0.0f64;
    let mut worst_at = (0, 0);
    for variant in 0..scenario::VARIANTS {
        link.configure(&configure(variant, 100_000)).unwrap();
        let mut host = LowLevel::new(
            scenario::robot::<f32>(variant).unwrap(),
            scenario::config::<f32>().unwrap(),
        );
        let mut by: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        let mut prev: Option<(String, usize)> = None;
        for (k, r) in records.iter().enumerate() {
            let s = sensor(r, k);
            let answer = link.exchange(&s).unwrap();
            assert!(
                answer.notices.is_empty(),
                "period {k}: {:?}",
                answer.notices
            );
            let want = host_report(&host.step(&r.input::<f32>()));
            assert_eq!(
                controller_bytes(&answer.report),
                controller_bytes(&want),
                "variant {variant}, period {k}: board {:?}\nhost {:?}",
                answer.report,
                want
            );
            // The report carries the previous exchange's ticks (delimiter to the answer's
            // last byte); the frame's other bytes went through the receive path.
            if let Some((cat, bytes)) = prev.take() {
                let n = f64::from(answer.report.prev_ticks) * per_tick
                    + (bytes as f64 - 1.0) * rx_per_byte;
                if n > worst {
                    worst = n;
                    worst_at = (variant, k - 1);
                }
                by.entry(cat).or_default().push(n);
            }
            let cat = format!(
                "{:?}{}",
                answer.report.state,
                if answer.report.scale < 1.0 {
                    ", force-scaled"
                } else {
                    ""
                }
            );
            prev = Some((cat, wire_len(answer.report.answers, &s)));
        }
        println!("variant {variant}: instructions per period, frame handling included");
        for (cat, v) in &by {
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let max = v.iter().cloned().fold(0.0, f64::max);
            println!(
                "  {cat:<24} {:>4} periods  mean {mean:>7.0}  max {max:>7.0}",
                v.len()
            );
        }
    }
    println!(
        "worst period {worst:.0} instructions (variant {}, period {}); budget {PERIOD_BUDGET:.0}",
        worst_at.0, worst_at.1
    );
    assert!(worst > 1000.0, "the measurement measured nothing: {worst}");
    assert!(
        worst <= PERIOD_BUDGET,
        "worst period {worst:.0} > {PERIOD_BUDGET}"
    );

    // The stack: measured by the board after each handshake, reported by the next one.
    link.handshake().unwrap();
    let stack = link.handshake().unwrap().stack_high_water as usize;
    let elf = std::fs::read(image()).unwrap();
    let sec = sections(&elf);
    let size = |s: &str| sec.get(s).copied().unwrap_or(0);
    let flash = size(".vector_table") + size(".text") + size(".rodata") + size(".data");
    let ram = size(".data") + size(".bss") + stack;
    println!(
        "flash .vector_table + .text + .rodata + .data = {} + {} + {} + {} = {flash} B \
         ({:.1} KiB; budget 128 KiB)",
        size(".vector_table"),
        size(".text"),
        size(".rodata"),
        size(".data"),
        flash as f64 / 1024.0
    );
    println!(
        "RAM .data + .bss + stack high-water = {} + {} + {stack} = {ram} B ({:.1} KiB; \
         budget 32 KiB)",
        size(".data"),
        size(".bss"),
        ram as f64 / 1024.0
    );
    assert!(
        stack > 256,
        "the stack measurement measured nothing: {stack}"
    );
    assert!(flash <= FLASH_BUDGET, "flash {flash} B > {FLASH_BUDGET} B");
    assert!(ram <= RAM_BUDGET, "RAM {ram} B > {RAM_BUDGET} B");
}

#[test]
fn a_version_mismatch_is_refused_by_the_board() {
    let mut link = boot();
    match link.handshake_as(VERSION + 1) {
        Err(LinkError::VersionMismatch { host, board }) => {
            assert_eq!((host, board), (VERSION + 1, VERSION))
        }
        other => panic!("expected a version mismatch, got {other:?}"),
    }
    // Refused: the board acts on nothing but a new hello.
    let (seq, bytes) = link
        .encode_next(&HostBody::Configure(configure(0, 10)))
        .unwrap();
    link.send_raw(&bytes).unwrap();
    assert_eq!(
        link.receive(Duration::from_secs(10)).unwrap().body,
        BoardBody::Fault(LinkFault::NotReady { answers: seq })
    );
    assert!(link.handshake().unwrap().accepted);
    link.configure(&configure(0, 10)).unwrap();
}

#[test]
fn a_corrupted_frame_is_rejected_counted_and_never_acted_on() {
    let records = records();
    let mut link = boot();
    link.handshake().unwrap();
    link.configure(&configure(0, 100_000)).unwrap();
    let mut host = LowLevel::new(
        scenario::robot::<f32>(0).unwrap(),
        scenario::config::<f32>().unwrap(),
    );
    let mut corrupted = 0;
    for (k, r) in records.iter().enumerate().take(60) {
        if k % 10 == 9 {
            let (_, mut bytes) = link.encode_next(&HostBody::Sensor(sensor(r, k))).unwrap();
            let i = bytes.len() / 2;
            bytes[i] = bytes[i].wrapping_add(1).max(1);
            link.send_raw(&bytes).unwrap();
            corrupted += 1;
            match link.receive(Duration::from_secs(10)).unwrap().body {
                BoardBody::Fault(LinkFault::Rejected { reason, count }) => {
                    assert!(matches!(reason, Reject::Crc | Reject::Cobs), "{reason:?}");
                    assert_eq!(count, corrupted);
                }
                other => panic!("expected a rejection, got {other:?}"),
            }
            continue;
        }
        let a = link.exchange(&sensor(r, k)).unwrap();
        let want = host_report(&host.step(&r.input::<f32>()));
        assert_eq!(
            controller_bytes(&a.report),
            controller_bytes(&want),
            "period {k}"
        );
        assert_eq!(a.report.link.rejected, corrupted);
        assert_eq!(a.report.link.seq_gaps, corrupted);
        assert_eq!(a.report.periods as usize, k + 1 - corrupted as usize);
    }
    // A frame longer than the board's buffer: rejected as such.
    let mut long = vec![1u8; MAX_FRAME + 10];
    long.push(0);
    link.send_raw(&long).unwrap();
    assert!(matches!(
        link.receive(Duration::from_secs(10)).unwrap().body,
        BoardBody::Fault(LinkFault::Rejected {
            reason: Reject::TooLong,
            ..
        })
    ));
}

#[test]
fn a_stalled_link_drives_the_boards_low_level_to_safe_hold_and_says_so() {
    let records = records();
    let mut link = boot();
    link.handshake().unwrap();
    // The real-time watchdog: the board steps on its own from the first silent period.
    let cfg = configure(0, 1);
    link.configure(&cfg).unwrap();
    let mut host = LowLevel::new(
        scenario::robot::<f32>(0).unwrap(),
        scenario::config::<f32>().unwrap(),
    );
    // Arm and run, without waiting between frames (the board's 1 ms periods are virtual
    // time: instructions under -icount; a slow host may still let one pass, which the
    // host's reference then steps too).
    let mut last = None;
    for (k, r) in records.iter().enumerate().take(30) {
        let a = link.exchange(&sensor(r, k)).unwrap();
        for n in &a.notices {
            let LinkFault::Stalled { report, .. } = n else {
                panic!("{n:?}")
            };
            let stale = cdpr_link::adapter::stale_input(&last.unwrap());
            assert_eq!(
                controller_bytes(report),
                controller_bytes(&host_report(&host.step(&stale)))
            );
        }
        assert_eq!(
            controller_bytes(&a.report),
            controller_bytes(&host_report(&host.step(&r.input::<f32>()))),
            "period {k}"
        );
        last = Some(sensor(r, k));
    }
    let stale = cdpr_link::adapter::stale_input(&last.unwrap());
    let want: Vec<_> = (0..3).map(|_| host_report(&host.step(&stale))).collect();
    let t0 = Instant::now();
    let mut notices = Vec::new();
    while notices.len() < 2 {
        match link.receive(Duration::from_secs(10)).unwrap().body {
            BoardBody::Fault(LinkFault::Stalled {
                silent_periods,
                report,
            }) => notices.push((silent_periods, report)),
            other => panic!("expected a stall frame, got {other:?}"),
        }
    }
    println!("stall reported {:?} after the last frame", t0.elapsed());
    assert_eq!(notices[0].0, 1);
    assert_eq!(notices[0].1.state, WireState::Running);
    assert_eq!(controller_bytes(&notices[0].1), controller_bytes(&want[0]));
    let (silent, report) = notices[1];
    assert_eq!(silent, 3, "SafeHold after 3 periods without a frame");
    assert_eq!(report.state, WireState::SafeHold);
    assert_eq!(report.fault.map(|f| f.code), Some(10), "the watchdog cause");
    assert!(!report.tensions.iter().any(|t| !t.is_finite()));
    assert_eq!(controller_bytes(&report), controller_bytes(&want[2]));
    // The next valid frame resumes.
    let r = &records[30];
    let a = link.exchange(&sensor(r, 30)).unwrap();
    assert_eq!(
        controller_bytes(&a.report),
        controller_bytes(&host_report(&host.step(&r.input::<f32>())))
    );
    assert_eq!(a.report.state, WireState::Running);
}

#[test]
fn qemu_killed_mid_run_is_a_typed_error_within_the_timeout() {
    let records = records();
    let mut link = boot();
    link.set_timeout(Duration::from_secs(2));
    link.handshake().unwrap();
    link.configure(&configure(0, 100_000)).unwrap();
    for (k, r) in records.iter().enumerate().take(20) {
        link.exchange(&sensor(r, k)).unwrap();
    }
    link.stream_mut().kill().unwrap();
    let t0 = Instant::now();
    let err = link.exchange(&sensor(&records[20], 20)).unwrap_err();
    let waited = t0.elapsed();
    assert!(matches!(err, LinkError::Closed), "{err:?}");
    assert!(waited < Duration::from_secs(2), "{waited:?}");
    println!("QEMU killed: {err} after {waited:?}");
}
