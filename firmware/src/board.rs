//! Motor-board image: the cdpr low level as a control loop behind the host link
//! (`cdpr_link`, docs/LINK.md). UART0 carries the frames; each valid sensor frame runs one
//! step of `cdpr_controller::low::LowLevel` (f32, the code the host runs) and is answered with
//! its command and status. SysTick is the board's clock: free-running from the core clock,
//! its wrap interrupt extending it to 64 bits; the link watchdog is a deadline on it (one
//! control period after the last valid frame, then every period), at which the board steps
//! its low level itself ([`cdpr_link::board::Board::tick`]), so a silent host leads to
//! SafeHold.
//!
//! Measurements for the host: the handshake answer carries the tick frequency, a
//! calibration (ticks of a loop of known instruction count: under QEMU's `-icount` the
//! ratio is exact) and the ticks per received byte of the receive path; every report
//! carries the ticks of the previous exchange, from its frame's delimiter to the last byte
//! of its answer (decode, checks, the low level's step, encode, transmit); the handshake
//! answer also carries the stack's high-water mark as of the previous handshake.
//!
//! A panic or a hard fault stops the board silently: the host sees a timeout.
#![no_std]
#![no_main]

mod uart;

use core::hint::black_box;
use core::sync::atomic::{AtomicU32, Ordering};

use cdpr_link::board::{Board, BoardInfo};
use cdpr_link::codec::{self, Framer, Push};
use cdpr_link::{BoardBody, Envelope, HostBody, LinkFault, MAX_FRAME, Sensor, WireRequest};
use cortex_m::peripheral::{Peripherals, SCB, SYST, syst::SystClkSource};
use cortex_m_rt::{entry, exception};
use uart::{UART0, Uart};

/// The core clock of mps2-an386 (Hz); SysTick counts it.
const SYSCLK_HZ: u32 = 25_000_000;
/// SysTick's reload: the full 24 bits.
const RELOAD: u32 = 0x00ff_ffff;
/// Iterations of the calibration loop (two instructions each).
const CAL_ITERS: u32 = 250_000;
/// Repetitions of the receive-path calibration.
const RX_REPS: u32 = 64;

/// The stack paint of cortex-m-rt's `paint-stack` feature.
const PAINT: u32 = 0xcccc_cccc;

unsafe extern "C" {
    static _stack_end: u32;
    static _stack_start: u32;
}

/// The deepest the stack has been (bytes): the painted region's untouched words counted
/// from its bottom.
fn stack_high_water() -> u32 {
    // SAFETY: only the addresses of linker-script symbols are taken; the painted region
    // between the end of .bss and the top of the stack is read with volatile word loads.
    unsafe {
        let lo = (&raw const _stack_end) as usize;
        let hi = (&raw const _stack_start) as usize;
        let mut p = lo;
        while p < hi && core::ptr::read_volatile(p as *const u32) == PAINT {
            p += 4;
        }
        (hi - p) as u32
    }
}

/// SysTick wraps since start.
static WRAPS: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// Ticks since start (64-bit: wraps × 2²⁴ + the down-counter's progress). A wrap whose
/// interrupt is still pending (the counter already reloaded) is counted here.
fn now() -> u64 {
    loop {
        let w0 = WRAPS.load(Ordering::Relaxed);
        let c = SYST::get_current();
        let pending = SCB::is_pendst_pending();
        let w1 = WRAPS.load(Ordering::Relaxed);
        if w0 == w1 {
            let w = u64::from(w0) + u64::from(pending && c > RELOAD / 2);
            return (w << 24) + u64::from(RELOAD - c);
        }
    }
}

/// Ticks of a loop of `2 · CAL_ITERS` instructions.
fn calibrate() -> u32 {
    let t0 = now();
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
    u32::try_from(now() - t0).unwrap_or(u32::MAX)
}

/// Ticks per received byte of the receive path (the framer), × 1000: a real sensor frame's
/// bytes pushed `RX_REPS` times through a framer.
fn rx_cost() -> u32 {
    let frame = Envelope {
        seq: 123_456,
        body: HostBody::Sensor(Sensor {
            t_us: 1_234_567,
            counts: [-1234, 2345, -3456, 4567],
            encoder_seq: 1234,
            tension: None,
            command_seq: 1234,
            wrench: [1.5, -2.5],
            estop: false,
            request: WireRequest::None,
        }),
    };
    let mut buf = [0u8; MAX_FRAME];
    let Ok(n) = codec::encode(&frame, &mut buf) else {
        return 0;
    };
    let mut framer = Framer::<MAX_FRAME>::new();
    let t0 = now();
    for _ in 0..RX_REPS {
        for b in &buf[..n] {
            if let Push::Frame(f) = framer.push(black_box(*b)) {
                black_box(f);
            }
        }
    }
    let ticks = now() - t0;
    u32::try_from(ticks * 1000 / (u64::from(RX_REPS) * n as u64)).unwrap_or(u32::MAX)
}

/// Sends `answer` as the board's next frame.
fn send(board: &mut Board, uart: &Uart, answer: &BoardBody, out: &mut [u8; MAX_FRAME]) {
    // Every board frame fits MAX_FRAME (cdpr-link's tests measure the longest).
    if let Ok(n) = board.encode(answer, out) {
        uart.write_all(&out[..n]);
    }
}

#[entry]
fn main() -> ! {
    let Some(mut cp) = Peripherals::take() else {
        halt()
    };
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(RELOAD);
    cp.SYST.clear_current();
    cp.SYST.enable_interrupt();
    cp.SYST.enable_counter();
    // The cleared counter reads 0 until its first reload, which counts no wrap.
    while SYST::get_current() == 0 {}
    // SAFETY: UART0 of mps2-an386, used only here.
    let uart = unsafe { Uart::new(UART0, 16) };

    let info = BoardInfo {
        tick_hz: SYSCLK_HZ,
        cal_instructions: 2 * CAL_ITERS,
        cal_ticks: calibrate(),
        rx_byte_milliticks: rx_cost(),
        stack_high_water: stack_high_water(),
    };
    let mut board = Board::new(info);
    let mut framer = Framer::<MAX_FRAME>::new();
    let mut out = [0u8; MAX_FRAME];
    // The link watchdog's next deadline (ticks), once configured.
    let mut deadline: Option<u64> = None;
    let period = |board: &Board| {
        board
            .dt()
            .map(|dt| (f64::from(dt) * f64::from(SYSCLK_HZ)) as u64)
    };
    loop {
        if let Some(byte) = uart.try_read() {
            let t0 = now();
            let answer = match framer.push(byte) {
                Push::Pending => continue,
                Push::TooLong => board.too_long(),
                Push::Frame(f) => board.receive(f),
            };
            send(&mut board, &uart, &answer, &mut out);
            let t1 = now();
            match answer {
                BoardBody::Report(_) => {
                    board.set_prev_ticks(u32::try_from(t1 - t0).unwrap_or(u32::MAX))
                }
                BoardBody::Fault(LinkFault::Rejected { .. }) => continue,
                // Measured after a handshake (outside any period), for the next one.
                BoardBody::HelloAck(_) => board.set_stack_high_water(stack_high_water()),
                _ => {}
            }
            // A frame the board acted on restarts its period clock.
            deadline = period(&board).map(|p| t1 + p);
            continue;
        }
        if let (Some(d), Some(p)) = (deadline, period(&board))
            && now() >= d
        {
            deadline = Some(d + p);
            if let Some(answer) = board.tick() {
                send(&mut board, &uart, &answer, &mut out);
            }
        }
    }
}

fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    halt()
}
