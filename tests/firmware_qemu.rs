//! The motor-board guard: builds `firmware/` for thumbv7em-none-eabihf (`cargo build
//! --release`), boots it in QEMU's mps2-an386 (Cortex-M4F), and checks that the low level
//! running on the target (in f32, the M4F's hardware precision) gives the host's f32 build
//! of the same code over the same recorded inputs. It also replays the inputs through the
//! host's f64 build and reports how far f32 is from f64. It prints the image's flash and RAM
//! figures and the instructions per low-level period and per stage, the numbers recorded in
//! docs/MOTOR_BOARD.md.
//!
//! QEMU is required: without `qemu-system-arm` this test FAILS (it never skips). CI
//! installs the Debian package `qemu-system-arm`.
//!
//! Target against host f32: bit for bit. Both do IEEE-754 binary32 with correctly rounded
//! `+ − × ÷` (SSE on the host, the M4F's FPU), correctly rounded square roots (libm's
//! `sqrtf` on the target, `sqrtss` on the host) and integer conversions, take `sin` from the
//! same libm code (only when the robot is built), and Rust never contracts `a·b + c` into an
//! FMA; the solvers' `max`/`min` are plain comparisons in f32 (`Real::fmax`). Every output,
//! discrete or floating, must therefore have the same bits; the one exception is NaN, whose
//! payload the two FPUs set differently (a NaN on one side must be a NaN on the other). A
//! toolchain that rounded a square root or a conversion differently would fail here: that
//! is a change of what runs on the board, to be looked at, not absorbed by a tolerance.
//!
//! f32 against f64 (host): the discrete outputs must be the same; the pose may differ by at
//! most a tenth of an encoder count (below what the controller can observe), the tensions by
//! at most 0.1 % of f_max.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cdpr_controller::low::{LowLevel, Stage};

#[path = "../firmware/src/scenario.rs"]
mod scenario;

/// Largest accepted f32-vs-f64 pose difference: a tenth of an encoder count (m).
const POSE_F32_F64: f64 = 0.1 * scenario::LENGTH_PER_COUNT;
/// Largest accepted f32-vs-f64 tension difference: 0.1 % of f_max (N).
const TENSION_F32_F64: f64 = 1e-3 * 87.0;
/// The targets.
const FLASH_TARGET: usize = 64 * 1024;
const RAM_TARGET: usize = 16 * 1024;
const STEP_TARGET: f64 = 20_000.0;
/// Regression ceilings: the measured figures plus under 10 % (docs/MOTOR_BOARD.md: worst
/// periods 7,200 flat and 7,720 tilted, flash 65,284 B). The instruction counts under
/// `-icount` are deterministic (to SysTick's 40-instruction tick), so growth beyond these is
/// a real change of the code, not noise; a change that costs more must raise them with the
/// figures in the doc.
const FLASH_CEILING: usize = 64 * 1024;
const STEP_CEILING_FLAT: f64 = 7_600.0;
const STEP_CEILING_TILTED: f64 = 8_100.0;

fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("firmware")
}

/// Runs `cmd` to completion or kills it after `limit`; returns (success, stdout, stderr).
fn run(mut cmd: Command, limit: Duration, what: &str) -> (bool, String, String) {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        out.read_to_string(&mut s).ok();
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        err.read_to_string(&mut s).ok();
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > limit {
            child.kill().ok();
            child.wait().ok();
            panic!("{what} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    (
        status.success(),
        t_out.join().unwrap(),
        t_err.join().unwrap(),
    )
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

fn build_firmware() -> PathBuf {
    let dir = firmware_dir();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    // The firmware's .cargo/config.toml (target, linker script) is found from the working
    // directory, so build from inside firmware/; the host's flags must not leak in.
    cmd.current_dir(&dir)
        .args(["build", "--release", "--manifest-path"])
        .arg(dir.join("Cargo.toml"))
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("CARGO_BUILD_TARGET")
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_RUSTFLAGS");
    let (ok, _, err) = run(cmd, Duration::from_secs(1800), "cargo build (firmware)");
    assert!(ok, "the firmware does not build:\n{err}");
    dir.join("target/thumbv7em-none-eabihf/release/cdpr-firmware")
}

/// Section sizes from the ELF32 section header table.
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

/// `key=value` pairs of a report line (decimal values).
fn kv(line: &str) -> BTreeMap<String, u64> {
    line.split_whitespace()
        .filter_map(|w| w.split_once('='))
        .map(|(k, v)| (k.to_string(), v.parse().unwrap()))
        .collect()
}

fn line<'a>(out: &'a str, tag: &str) -> &'a str {
    out.lines()
        .find(|l| l.starts_with(tag))
        .unwrap_or_else(|| panic!("no `{tag}` line in the firmware output:\n{out}"))
}

struct Period {
    ticks: u64,
    fields: [u64; scenario::FIELDS],
    /// SysTick ticks of each `cdpr_controller::low::Stage` (the timed replay).
    stages: Vec<u64>,
}

fn category(f: &[u64; scenario::FIELDS]) -> &'static str {
    let scaled = f64::from_bits(f[9]) < 1.0;
    match f[0] {
        0 => "idle",
        1 => "armed",
        2 if scaled => "running, force-scaled",
        2 => "running",
        3 => "safe-hold",
        _ => "fault",
    }
}

#[test]
fn firmware_matches_host_under_qemu_and_fits_the_motor_board() {
    require_qemu();
    let elf_path = build_firmware();
    let elf = std::fs::read(&elf_path).unwrap();
    let sec = sections(&elf);
    let size = |n: &str| sec.get(n).copied().unwrap_or(0);

    let mut qemu = Command::new("qemu-system-arm");
    qemu.args([
        "-cpu",
        "cortex-m4",
        "-machine",
        "mps2-an386",
        "-nographic",
        "-semihosting-config",
        "enable=on,target=native",
        "-icount",
        "shift=0",
        "-kernel",
    ])
    .arg(&elf_path);
    let (ok, out, err) = run(qemu, Duration::from_secs(600), "qemu-system-arm");
    let tail: Vec<&str> = out.lines().filter(|l| !l.starts_with("O ")).collect();
    assert!(
        ok && line(&out, "RESULT").trim() == "RESULT pass",
        "the image failed on the target (semihosting exit code / RESULT line):\n{}\n{err}",
        tail.join("\n")
    );

    // Identical inputs: the host regenerates the table and compares the hash.
    let robot = scenario::robot::<f64>(0).unwrap();
    let mut h = scenario::FNV_OFFSET;
    let records: Vec<scenario::Record> = (0..scenario::RECORDS)
        .map(|k| {
            let r = scenario::generate(&robot, k);
            h = scenario::fnv1a(h, &r.to_bytes());
            r
        })
        .collect();
    let input = line(&out, "IN ");
    assert_eq!(
        input.rsplit_once("fnv=").map(|(_, v)| v.trim()),
        Some(format!("{h:x}").as_str()),
        "the image did not replay the host's input vector"
    );

    // The target's periods.
    let mut target: BTreeMap<(usize, usize), Period> = BTreeMap::new();
    for l in out.lines().filter(|l| l.starts_with("O ")) {
        let w: Vec<&str> = l.split_whitespace().collect();
        assert_eq!(w.len(), 4 + scenario::FIELDS, "malformed line {l}");
        let mut fields = [0u64; scenario::FIELDS];
        for (f, s) in fields.iter_mut().zip(&w[4..]) {
            *f = u64::from_str_radix(s, 16).unwrap();
        }
        let key = (w[1].parse().unwrap(), w[2].parse().unwrap());
        target.insert(
            key,
            Period {
                ticks: w[3].parse().unwrap(),
                fields,
                stages: Vec::new(),
            },
        );
    }
    assert_eq!(target.len(), scenario::VARIANTS * scenario::RECORDS);
    for l in out.lines().filter(|l| l.starts_with("S ")) {
        let w: Vec<&str> = l.split_whitespace().collect();
        assert_eq!(w.len(), 3 + Stage::ALL.len(), "malformed line {l}");
        let key: (usize, usize) = (w[1].parse().unwrap(), w[2].parse().unwrap());
        target.get_mut(&key).unwrap().stages = w[3..].iter().map(|v| v.parse().unwrap()).collect();
    }
    assert!(
        target.values().all(|p| p.stages.len() == Stage::ALL.len()),
        "the image did not time every period's stages"
    );

    // The host's f32 build of the same code over the same inputs (bit for bit), and its f64
    // build (how far single precision is from double).
    let cfg32 = scenario::config::<f32>().unwrap();
    let cfg64 = scenario::config::<f64>().unwrap();
    let (mut max_abs, mut max_rel, mut max_ulp, mut identical, mut compared) =
        (0.0f64, 0.0f64, 0u64, 0usize, 0usize);
    // Floating outputs whose bits differ (reported in full after the figures).
    let mut different: Vec<String> = Vec::new();
    // Largest |f32 − f64| per output group, and where.
    let mut vs64: BTreeMap<&str, (f64, usize, usize)> = BTreeMap::new();
    for variant in 0..scenario::VARIANTS {
        let mut low32 = LowLevel::new(scenario::robot::<f32>(variant).unwrap(), cfg32);
        let mut low64 = LowLevel::new(scenario::robot::<f64>(variant).unwrap(), cfg64);
        for (k, rec) in records.iter().enumerate() {
            let host = scenario::fields(&low32.step(&rec.input::<f32>()));
            let double = scenario::fields(&low64.step(&rec.input::<f64>()));
            let dev = &target[&(variant, k)].fields;
            for (i, ((a, b), d)) in host.iter().zip(dev.iter()).zip(double.iter()).enumerate() {
                let name = scenario::FIELD_NAMES[i];
                if i < scenario::FIRST_FLOAT {
                    assert_eq!(
                        a, d,
                        "variant {variant}, period {k}: {name} differs between f32 and f64"
                    );
                } else {
                    let (x, y) = (f64::from_bits(*a), f64::from_bits(*d));
                    if !(x.is_nan() && y.is_nan()) {
                        let group = name.trim_end_matches(|c: char| c.is_ascii_digit());
                        let group = group.trim_end_matches("_x").trim_end_matches("_y");
                        let e = vs64.entry(group).or_insert((0.0, 0, 0));
                        let diff = (x - y).abs();
                        // NaN in one precision only counts as infinitely far.
                        let diff = if diff.is_nan() { f64::INFINITY } else { diff };
                        if diff > e.0 {
                            *e = (diff, variant, k);
                        }
                    }
                }
                compared += 1;
                if a == b {
                    identical += 1;
                    continue;
                }
                assert!(
                    i >= scenario::FIRST_FLOAT,
                    "variant {variant}, period {k}: {name} differs: host {a}, target {b}"
                );
                let (x, y) = (f64::from_bits(*a), f64::from_bits(*b));
                if x.is_nan() && y.is_nan() {
                    identical += 1;
                    continue;
                }
                let abs = (x - y).abs();
                let rel = abs / x.abs().max(y.abs()).max(1.0);
                max_abs = max_abs.max(abs);
                max_rel = max_rel.max(rel);
                max_ulp = max_ulp.max((x as f32).to_bits().abs_diff((y as f32).to_bits()).into());
                different.push(format!(
                    "variant {variant}, period {k}: {name} host {x:e} target {y:e} (rel {rel:e})"
                ));
            }
        }
    }

    // Figures.
    let cal = kv(line(&out, "CAL "));
    let per_tick = 2.0 * cal["iters"] as f64 / cal["ticks"] as f64;
    let mem = kv(line(&out, "MEM "));
    let micro = kv(line(&out, "MICRO "));
    for (name, s) in [
        ("text", ".text"),
        ("rodata", ".rodata"),
        ("data", ".data"),
        ("bss", ".bss"),
    ] {
        assert_eq!(mem[name] as usize, size(s), "{s}: linker symbols vs ELF");
    }
    let flash = size(".text") + size(".rodata");
    let ram_static = size(".data") + size(".bss");
    let stack = mem["stack_hw"] as usize;
    let ram = ram_static + stack;

    println!("== motor board image (thumbv7em-none-eabihf, f32 controller, opt-level 3, fat LTO)");
    println!("{}", line(&out, "FW "));
    println!(
        "flash .text + .rodata = {} + {} = {flash} B ({:.1} KiB; target 64 KiB: {}); \
         .vector_table {} B, .data load image {} B",
        size(".text"),
        size(".rodata"),
        flash as f64 / 1024.0,
        if flash <= FLASH_TARGET {
            "met"
        } else {
            "MISSED"
        },
        size(".vector_table"),
        size(".data"),
    );
    println!(
        "input table (.testdata, test data only, not counted) = {} B",
        size(".testdata")
    );
    println!(
        "RAM .data + .bss + stack high-water = {} + {} + {stack} = {ram} B ({:.1} KiB; \
         target 16 KiB: {}); stack region {} B",
        size(".data"),
        size(".bss"),
        ram as f64 / 1024.0,
        if ram <= RAM_TARGET { "met" } else { "MISSED" },
        mem["stack_size"],
    );
    println!(
        "instruction counting: qemu -icount shift=0, SysTick on the core clock: calibration \
         loop of {} instructions = {} ticks -> {per_tick:.3} instructions per tick; DWT \
         CYCCNT advanced by {} (not emulated)",
        2 * cal["iters"],
        cal["ticks"],
        cal["dwt"],
    );
    let reps = micro["reps"] as f64;
    let ops: Vec<String> = [
        "add",
        "mul",
        "div",
        "sqrt",
        "sin",
        "kinematics",
        "kinematics+solve",
    ]
    .iter()
    .map(|n| format!("{n} {:.0}", micro[*n] as f64 * per_tick / reps))
    .collect();
    println!(
        "instructions per f32 operation (incl. loop overhead): {}",
        ops.join(", ")
    );
    let mut worst = [0.0f64; scenario::VARIANTS];
    for variant in 0..scenario::VARIANTS {
        let label = if variant == 0 {
            "devices/sophia4.toml (flat table)"
        } else {
            "same robot tilted 20° (gravity compensation: force scaling on top of a base load)"
        };
        println!("instructions per low-level period, variant {variant}: {label}");
        let mut by: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        let mut stages: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        let mut all = Vec::new();
        for k in 0..scenario::RECORDS {
            let p = &target[&(variant, k)];
            let n = p.ticks as f64 * per_tick;
            let cat = category(&p.fields);
            by.entry(cat).or_default().push(n);
            let st = stages
                .entry(cat)
                .or_insert_with(|| vec![0.0; Stage::ALL.len()]);
            for (a, t) in st.iter_mut().zip(&p.stages) {
                *a += *t as f64 * per_tick;
            }
            all.push(n);
        }
        by.insert("all periods", all);
        let names: Vec<String> = Stage::ALL
            .iter()
            .map(|s| format!("{:>13}", s.name()))
            .collect();
        println!(
            "  {:<22} {:>7} {:>9} {:>9}  | mean per stage (timed replay):",
            "", "periods", "mean", "max"
        );
        println!("  {:<52}|{}", "", names.join(""));
        for (cat, v) in &by {
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let max = v.iter().copied().fold(0.0, f64::max);
            let st = stages.get(cat).map_or(String::new(), |st| {
                st.iter()
                    .map(|t| format!("{:>13.0}", t / v.len() as f64))
                    .collect::<Vec<_>>()
                    .join("")
            });
            println!("  {cat:<22} {:>7} {mean:>9.0} {max:>9.0}  |{st}", v.len());
        }
        worst[variant] = by["all periods"].iter().copied().fold(0.0, f64::max);
        println!(
            "  worst period {:.0} instructions (target 20,000: {})",
            worst[variant],
            if worst[variant] <= STEP_TARGET {
                "met"
            } else {
                "MISSED"
            }
        );
    }
    println!(
        "host f32 vs target f32: {compared} values, {identical} bit-identical; max |diff| \
         {max_abs:e}, max relative {max_rel:e}, max {max_ulp} ulp (required: bit-identical)"
    );
    let far = |g: &str| vs64.get(g).copied().unwrap_or((0.0, 0, 0));
    println!(
        "f32 vs f64 (host, same inputs; discrete outputs identical), largest |difference| \
         (variant, period):"
    );
    for (g, unit) in [
        ("tension", "N"),
        ("torque", "N·m"),
        ("pose", "m"),
        ("velocity", "m/s"),
        ("scale", ""),
        ("exerted", "N"),
        ("requested", "N"),
        ("fk_residual", "m"),
    ] {
        let (d, v, k) = far(g);
        println!("  {g:<12} {d:.3e} {unit} ({v}, {k})");
    }
    let (dt, _, _) = far("tension");
    let (dp, _, _) = far("pose");
    println!(
        "  pose: {:.2e} of the {:.1} µm encoder count; tensions: {:.2e} of f_max = 87 N \
         (bounds 5–87 N)",
        dp / scenario::LENGTH_PER_COUNT,
        scenario::LENGTH_PER_COUNT * 1e6,
        dt / 87.0
    );

    // Guards.
    assert!(
        different.is_empty(),
        "{} of {compared} outputs differ between the board and the host's f32 build:\n{}",
        different.len(),
        different
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert_eq!(identical, compared);
    assert!(
        dp <= POSE_F32_F64,
        "f32 pose {dp:e} m from f64 (limit {POSE_F32_F64:e} m)"
    );
    assert!(
        dt <= TENSION_F32_F64,
        "f32 tensions {dt:e} N from f64 (limit {TENSION_F32_F64:e} N)"
    );
    assert!(stack < mem["stack_size"] as usize, "stack overflow");
    assert!(ram <= RAM_TARGET, "RAM {ram} B > 16 KiB");
    assert!(
        flash <= FLASH_CEILING,
        "flash {flash} B grew past {FLASH_CEILING} B"
    );
    assert!(
        worst[0] <= STEP_CEILING_FLAT,
        "worst period {} instructions grew past {STEP_CEILING_FLAT}",
        worst[0]
    );
    assert!(
        worst[1] <= STEP_CEILING_TILTED,
        "worst tilted period {} instructions grew past {STEP_CEILING_TILTED}",
        worst[1]
    );
}
