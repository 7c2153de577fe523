//! Motor-board image: runs the cdpr low-level controller (forward kinematics, force
//! distribution with force scaling, surveillance, fault state machine) on a Cortex-M4F over
//! the recorded input vector of `scenario.rs`, and reports every period's outputs, the
//! per-period SysTick counts and the memory figures through semihosting. The semihosting
//! exit code carries the image's own verdict (pass = every self-check held).
//!
//! The controller runs in f32 ([`Scalar`]): the M4F's FPU does single precision in
//! hardware and f64 in software, about 100× slower.
//!
//! Report lines (all numbers hex unless the key says otherwise):
//! * `CAL iters=<dec> ticks=<dec> empty=<dec> dwt=<dec>`: SysTick ticks over a loop of
//!   `2 · iters` instructions (subs + bne), over an empty measurement, and the DWT cycle
//!   counter's change over the same loop;
//! * `MICRO reps=<dec> <op>=<dec>…`: SysTick ticks of `reps` runs of single operations;
//! * `S <variant> <period> <ticks dec>…`: SysTick ticks of each `cdpr_controller::low::Stage` of
//!   one period (a second replay, through `step_timed`);
//! * `IN records=<dec> bytes=<dec> fnv=<hex>`: the input table and its FNV-1a hash;
//! * `O <variant> <period> <ticks dec> <field>…`: one period's output fields, as
//!   `scenario::fields` (integers, then the f64 bit patterns of the f32 values);
//! * `MEM text=… rodata=… data=… bss=… stack_hw=… stack_size=… vector_table=…` (dec bytes);
//! * `RESULT pass` or `RESULT fail <reason>`.
#![no_std]
#![no_main]

mod scenario;

use cdpr_controller::low::{LowLevel, Stage, StageClock, State};
use cdpr_core::CableRobot;
use cdpr_core::solve::{Objective, solve};
use core::cell::RefCell;
use core::hint::black_box;
use cortex_m::interrupt::Mutex;
use cortex_m::peripheral::{DWT, Peripherals, SYST, syst::SystClkSource};
use cortex_m_rt::{ExceptionFrame, entry, exception};
use cortex_m_semihosting::{debug, hio};

/// The scalar of the controller on this board.
type Scalar = f32;

/// The recorded input vector, generated on the host by build.rs; kept out of .rodata (see
/// memory.x) so that the flash figures are the controller's.
#[unsafe(link_section = ".testdata")]
static INPUTS: [u8; scenario::RECORDS * scenario::RECORD_BYTES] =
    *include_bytes!(concat!(env!("OUT_DIR"), "/inputs.bin"));

/// Iterations of the calibration loop.
const CAL_ITERS: u32 = 250_000;
/// The stack paint of cortex-m-rt's `paint-stack` feature.
const PAINT: u32 = 0xcccc_cccc;
/// Repetitions of each micro-benchmark.
const MICRO_REPS: u32 = 64;

/// SysTick ticks of `MICRO_REPS` runs of `f`, total (the host scales by instructions per tick
/// and divides by the repetitions).
fn measure(mut f: impl FnMut()) -> u32 {
    let before = SYST::get_current();
    for _ in 0..MICRO_REPS {
        f();
    }
    elapsed(before, SYST::get_current())
}

unsafe extern "C" {
    static __vector_table: u32;
    static __stext: u32;
    static __etext: u32;
    static __srodata: u32;
    static __erodata: u32;
    static __sdata: u32;
    static __edata: u32;
    static __sbss: u32;
    static __ebss: u32;
    static _stack_end: u32;
    static _stack_start: u32;
}

/// The semihosting console, opened on first use.
static HOST: Mutex<RefCell<Option<hio::HostStream>>> = Mutex::new(RefCell::new(None));

/// A fixed-size line buffer, written to the host in one semihosting call.
struct Line {
    buf: [u8; 640],
    len: usize,
}

impl Line {
    const fn new() -> Self {
        Line {
            buf: [0; 640],
            len: 0,
        }
    }

    fn byte(&mut self, b: u8) {
        if self.len < self.buf.len() {
            self.buf[self.len] = b;
            self.len += 1;
        }
    }

    fn str(&mut self, s: &str) -> &mut Self {
        for b in s.bytes() {
            self.byte(b);
        }
        self
    }

    fn radix(&mut self, mut v: u64, base: u64) -> &mut Self {
        let mut digits = [0u8; 20];
        let mut n = 0;
        loop {
            let d = (v % base) as u8;
            digits[n] = if d < 10 { b'0' + d } else { b'a' + d - 10 };
            n += 1;
            v /= base;
            if v == 0 {
                break;
            }
        }
        while n > 0 {
            n -= 1;
            self.byte(digits[n]);
        }
        self
    }

    fn hex(&mut self, v: u64) -> &mut Self {
        self.radix(v, 16)
    }

    fn dec(&mut self, v: u64) -> &mut Self {
        self.radix(v, 10)
    }

    fn send(&mut self) {
        self.byte(b'\n');
        cortex_m::interrupt::free(|cs| {
            // One host handle for the whole run (one SYS_OPEN, then one SYS_WRITE per line).
            if let Ok(mut host) = HOST.borrow(cs).try_borrow_mut() {
                if host.is_none() {
                    *host = hio::hstdout().ok();
                }
                if let Some(out) = host.as_mut() {
                    let _ = out.write_all(&self.buf[..self.len]);
                }
            }
        });
        self.len = 0;
    }
}

fn fail(reason: &str) -> ! {
    Line::new().str("RESULT fail ").str(reason).send();
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}

/// Per-stage SysTick ticks of one period (a mark's own reading counts in the next stage).
struct Stamps {
    last: u32,
    ticks: [u32; Stage::ALL.len()],
}

impl StageClock for Stamps {
    fn mark(&mut self, stage: Stage) {
        let now = SYST::get_current();
        if let Some(t) = self.ticks.get_mut(stage as usize) {
            *t += elapsed(self.last, now);
        }
        self.last = SYST::get_current();
    }
}

/// SysTick ticks elapsed between two readings of the (down-counting, 24-bit) counter.
fn elapsed(before: u32, after: u32) -> u32 {
    before.wrapping_sub(after) & 0x00ff_ffff
}

fn addr(p: *const u32) -> usize {
    p as usize
}

#[entry]
fn main() -> ! {
    let Some(mut cp) = Peripherals::take() else {
        fail("peripherals")
    };
    // SysTick free-running from the core clock, no interrupt.
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00ff_ffff);
    cp.SYST.clear_current();
    cp.SYST.disable_interrupt();
    cp.SYST.enable_counter();
    cp.DCB.enable_trace();
    cp.DWT.enable_cycle_counter();

    Line::new()
        .str("FW cdpr-firmware ")
        .str(env!("CARGO_PKG_VERSION"))
        .send();

    // Calibration: a loop of exactly two instructions per iteration.
    let c0 = DWT::cycle_count();
    let t0 = SYST::get_current();
    // SAFETY: a register-only countdown loop; touches no memory and no stack.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {0}, {0}, #1",
            "bne 2b",
            inout(reg) CAL_ITERS => _,
            options(nomem, nostack),
        );
    }
    let t1 = SYST::get_current();
    let c1 = DWT::cycle_count();
    let e0 = SYST::get_current();
    let e1 = SYST::get_current();
    Line::new()
        .str("CAL iters=")
        .dec(u64::from(CAL_ITERS))
        .str(" ticks=")
        .dec(u64::from(elapsed(t0, t1)))
        .str(" empty=")
        .dec(u64::from(elapsed(e0, e1)))
        .str(" dwt=")
        .dec(u64::from(c1.wrapping_sub(c0)))
        .send();

    // The input table.
    Line::new()
        .str("IN records=")
        .dec(scenario::RECORDS as u64)
        .str(" bytes=")
        .dec(INPUTS.len() as u64)
        .str(" fnv=")
        .hex(scenario::fnv1a(scenario::FNV_OFFSET, &INPUTS))
        .send();

    // Micro-benchmarks: what one operation costs on this core (mean over MICRO_REPS).
    let Some(robot) = scenario::robot::<Scalar>(0) else {
        fail("robot")
    };
    let home = cdpr_core::nalgebra::SVector::<Scalar, 2>::new(0.05, 0.02);
    let x = black_box(1.234_567 as Scalar);
    let y = black_box(0.987_654 as Scalar);
    let ops = [
        measure(|| {
            black_box(black_box(x) + black_box(y));
        }),
        measure(|| {
            black_box(black_box(x) * black_box(y));
        }),
        measure(|| {
            black_box(black_box(x) / black_box(y));
        }),
        measure(|| {
            black_box(cdpr_core::math::sqrt(black_box(x)));
        }),
        measure(|| {
            black_box(cdpr_core::math::sin(black_box(x)));
        }),
        measure(|| {
            let _ = black_box(robot.kinematics(black_box(&home)));
        }),
        measure(|| {
            if let (Ok(k), Some(c)) = (robot.kinematics(&home), scenario::config::<Scalar>()) {
                let w = cdpr_core::nalgebra::SVector::<Scalar, 2>::new(3.0, 1.0);
                let _ = black_box(solve(
                    &k.structure,
                    black_box(&w),
                    &c.bounds,
                    Objective::MinNorm,
                ));
            }
        }),
    ];
    let names = [
        "add",
        "mul",
        "div",
        "sqrt",
        "sin",
        "kinematics",
        "kinematics+solve",
    ];
    let mut line = Line::new();
    line.str("MICRO reps=").dec(u64::from(MICRO_REPS));
    for (n, t) in names.iter().zip(ops) {
        line.str(" ").str(n).str("=").dec(u64::from(t));
    }
    line.send();

    let Some(cfg) = scenario::config::<Scalar>() else {
        fail("config")
    };
    let mut ok = true;
    for variant in 0..scenario::VARIANTS {
        let Some(robot) = scenario::robot::<Scalar>(variant) else {
            fail("robot")
        };
        let mut low = LowLevel::new(robot, cfg);
        let mut seen = [false; 5];
        let mut scaled = 0u32;
        let mut line = Line::new();
        for (k, chunk) in INPUTS.chunks_exact(scenario::RECORD_BYTES).enumerate() {
            let mut rec = [0u8; scenario::RECORD_BYTES];
            rec.copy_from_slice(chunk);
            let input = scenario::Record::from_bytes(&rec).input::<Scalar>();
            let before = SYST::get_current();
            let out = low.step(&input);
            let after = SYST::get_current();
            let ticks = elapsed(before, after);

            seen[usize::from(out.state.code())] = true;
            if out.scale < 1.0 {
                scaled += 1;
            }
            for i in 0..4 {
                let t = out.tensions[i];
                if !(t >= cfg.bounds.min[i] && t <= cfg.bounds.max[i]) {
                    ok = false;
                }
            }
            line.str("O ")
                .dec(variant as u64)
                .str(" ")
                .dec(k as u64)
                .str(" ")
                .dec(u64::from(ticks));
            for f in scenario::fields(&out) {
                line.str(" ").hex(f);
            }
            line.send();
        }
        // The scenario visits every state and makes force scaling act.
        let all = [
            State::Idle,
            State::Armed,
            State::Running,
            State::SafeHold,
            State::Fault,
        ];
        if all.iter().any(|s| !seen[usize::from(s.code())]) || scaled == 0 {
            ok = false;
        }
        Line::new()
            .str("SELF variant=")
            .dec(variant as u64)
            .str(" scaled_periods=")
            .dec(u64::from(scaled))
            .str(" final_state=")
            .str(low.state().name())
            .send();
    }

    // Per-stage times: a second replay through `step_timed` (the plain replay above stays
    // free of the marks' own cost).
    for variant in 0..scenario::VARIANTS {
        let Some(robot) = scenario::robot::<Scalar>(variant) else {
            fail("robot")
        };
        let mut low = LowLevel::new(robot, cfg);
        let mut line = Line::new();
        for (k, chunk) in INPUTS.chunks_exact(scenario::RECORD_BYTES).enumerate() {
            let mut rec = [0u8; scenario::RECORD_BYTES];
            rec.copy_from_slice(chunk);
            let input = scenario::Record::from_bytes(&rec).input::<Scalar>();
            let mut clock = Stamps {
                last: SYST::get_current(),
                ticks: [0; Stage::ALL.len()],
            };
            let _ = low.step_timed(&input, &mut clock);
            line.str("S ").dec(variant as u64).str(" ").dec(k as u64);
            for t in clock.ticks {
                line.str(" ").dec(u64::from(t));
            }
            line.send();
        }
    }

    // Memory: sections from the linker's symbols, stack high-water from the paint.
    // SAFETY: only the addresses of linker-script symbols are taken; the painted region
    // between the end of .bss and the top of the stack is read with volatile word loads.
    let (vt, text, rodata, data, bss, stack_hw, stack_size) = unsafe {
        let lo = addr(&raw const _stack_end);
        let hi = addr(&raw const _stack_start);
        let mut p = lo;
        while p < hi && core::ptr::read_volatile(p as *const u32) == PAINT {
            p += 4;
        }
        (
            addr(&raw const __stext) - addr(&raw const __vector_table),
            addr(&raw const __etext) - addr(&raw const __stext),
            addr(&raw const __erodata) - addr(&raw const __srodata),
            addr(&raw const __edata) - addr(&raw const __sdata),
            addr(&raw const __ebss) - addr(&raw const __sbss),
            hi - p,
            hi - lo,
        )
    };
    Line::new()
        .str("MEM text=")
        .dec(text as u64)
        .str(" rodata=")
        .dec(rodata as u64)
        .str(" data=")
        .dec(data as u64)
        .str(" bss=")
        .dec(bss as u64)
        .str(" stack_hw=")
        .dec(stack_hw as u64)
        .str(" stack_size=")
        .dec(stack_size as u64)
        .str(" vector_table=")
        .dec(vt as u64)
        .send();
    if stack_hw >= stack_size {
        fail("stack paint exhausted (overflow)");
    }
    if !ok {
        fail("self-check (tension bounds, states visited or force scaling)");
    }
    Line::new().str("RESULT pass").send();
    debug::exit(debug::EXIT_SUCCESS);
    #[allow(clippy::empty_loop)]
    loop {}
}

#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    Line::new()
        .str("HARDFAULT pc=")
        .hex(u64::from(ef.pc()))
        .str(" lr=")
        .hex(u64::from(ef.lr()))
        .send();
    fail("hard fault")
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    let mut line = Line::new();
    line.str("PANIC");
    if let Some(l) = info.location() {
        line.str(" ")
            .str(l.file())
            .str(":")
            .dec(u64::from(l.line()));
    }
    line.send();
    fail("panic")
}
