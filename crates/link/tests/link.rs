//! The host's `BoardLink` against the board's protocol state machine (`board::Board`) served
//! on a thread over a Unix socket pair, the way the firmware serves it over its UART: the
//! handshake, version refusals in both directions, a recorded sensor sequence giving the
//! host `LowLevel`'s commands bit for bit, corrupted frames rejected and counted, the link
//! watchdog, a vanished or silent board as typed errors. tests/board_link.rs of the root
//! package runs the same exchanges against the firmware image in QEMU.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

#[path = "../../../firmware/src/scenario.rs"]
mod scenario;

use std::io::{ErrorKind, Read, Write};
use std::net::Shutdown;
use std::os::unix::net::UnixStream;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use cdpr_controller::low::LowLevel;
use cdpr_link::board::{Board, BoardInfo};
use cdpr_link::codec::{self, Framer, Push};
use cdpr_link::host::{BoardLink, LinkError};
use cdpr_link::*;
use serde::Serialize;

/// Serves `board` on `s` until the peer closes: each received frame is answered at once,
/// and every elapsed control period (`Board::dt`, wall time) is a `tick`.
fn serve(mut s: UnixStream, mut board: Board) -> JoinHandle<Board> {
    std::thread::spawn(move || {
        let mut framer = Framer::<MAX_FRAME>::new();
        let mut buf = [0u8; 512];
        let mut out = [0u8; MAX_FRAME];
        s.set_read_timeout(Some(Duration::from_micros(200)))
            .unwrap();
        let mut next_tick: Option<Instant> = None;
        loop {
            let mut answers = Vec::new();
            match s.read(&mut buf) {
                Ok(0) => return board,
                Ok(n) => {
                    for b in &buf[..n] {
                        match framer.push(*b) {
                            Push::Pending => {}
                            Push::TooLong => answers.push(board.too_long()),
                            Push::Frame(f) => {
                                answers.push(board.receive(f));
                                // A valid frame restarts the period clock.
                                next_tick = None;
                            }
                        }
                    }
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(_) => return board,
            }
            if let Some(dt) = board.dt() {
                let period = Duration::from_secs_f32(dt);
                let due = next_tick.get_or_insert_with(|| Instant::now() + period);
                while Instant::now() >= *due {
                    *due += period;
                    if let Some(a) = board.tick() {
                        answers.push(a);
                    }
                }
            }
            for a in answers {
                let n = board.encode(&a, &mut out).unwrap();
                if s.write_all(&out[..n]).is_err() {
                    return board;
                }
            }
        }
    })
}

fn pair() -> (BoardLink<UnixStream>, UnixStream, JoinHandle<Board>) {
    let (host, board) = UnixStream::pair().unwrap();
    let keep = board.try_clone().unwrap();
    let info = BoardInfo {
        tick_hz: 1_000_000,
        ..BoardInfo::default()
    };
    let h = serve(board, Board::new(info));
    (BoardLink::new(host, Duration::from_secs(5)), keep, h)
}

/// The frame for the scenario's Sophia-4 (`variant`), with a link watchdog of `watchdog`
/// periods.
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

/// A report's controller part as bytes (postcard writes f32 bit patterns): equal bytes are
/// bit-identical commands and status. The bookkeeping fields are zeroed.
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

#[test]
fn handshake_reports_the_boards_version_and_clock() {
    let (mut link, _keep, _h) = pair();
    let ack = link.handshake().unwrap();
    assert!(ack.accepted);
    assert_eq!((ack.magic, ack.version), (MAGIC, VERSION));
    assert_eq!(ack.tick_hz, 1_000_000);
    let c = link.configure(&configure(0, 10_000)).unwrap();
    assert_eq!(c.state, WireState::Idle);
}

/// The recorded sensor sequence of the firmware's replay (every state, force scaling, a
/// silent high level, an emergency stop, a NaN command), through the link: every report is
/// bit-identical to the host's `LowLevel` in f32 on the same inputs.
#[test]
fn recorded_sequence_gives_the_host_low_levels_commands_bit_for_bit() {
    let plant = scenario::robot::<f64>(0).unwrap();
    let records: Vec<_> = (0..scenario::RECORDS)
        .map(|k| scenario::generate(&plant, k))
        .collect();
    for variant in 0..scenario::VARIANTS {
        let (mut link, _keep, _h) = pair();
        link.handshake().unwrap();
        link.configure(&configure(variant, 10_000)).unwrap();
        let mut host = LowLevel::new(
            scenario::robot::<f32>(variant).unwrap(),
            scenario::config::<f32>().unwrap(),
        );
        let mut states = std::collections::BTreeSet::new();
        for (k, r) in records.iter().enumerate() {
            let answer = link.exchange(&sensor(r, k)).unwrap();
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
            assert_eq!(answer.report.periods, k as u32 + 1);
            states.insert(format!("{:?}", answer.report.state));
        }
        assert_eq!(states.len(), 5, "every state visited: {states:?}");
    }
}

#[test]
fn a_version_mismatch_is_refused_by_the_board_with_an_explicit_frame() {
    let (mut link, _keep, _h) = pair();
    match link.handshake_as(VERSION + 1) {
        Err(LinkError::VersionMismatch { host, board }) => {
            assert_eq!((host, board), (VERSION + 1, VERSION));
        }
        other => panic!("expected a version mismatch, got {other:?}"),
    }
    assert!(link.board().is_none());
    assert!(matches!(
        link.configure(&configure(0, 10)),
        Err(LinkError::NotOpen)
    ));
    // The board acts on nothing but a new hello: a configuration is answered NotReady.
    let (seq, bytes) = link
        .encode_next(&HostBody::Configure(configure(0, 10)))
        .unwrap();
    link.send_raw(&bytes).unwrap();
    let env = link.receive(Duration::from_secs(5)).unwrap();
    assert_eq!(
        env.body,
        BoardBody::Fault(LinkFault::NotReady { answers: seq })
    );
    // A hello of this version opens the link again.
    assert!(link.handshake().unwrap().accepted);
}

/// The frozen handshake prefix followed by fields a later version might add.
#[derive(Serialize)]
struct FutureAck {
    seq: u32,
    variant: u32,
    magic: [u8; 4],
    version: u16,
    accepted: bool,
    extra: [u32; 3],
}

#[test]
fn a_board_of_another_version_is_refused_by_the_host_with_an_explicit_frame() {
    let (host, mut fake) = UnixStream::pair().unwrap();
    let mut link = BoardLink::new(host, Duration::from_secs(5));
    let board = std::thread::spawn(move || {
        let mut framer = Framer::<MAX_FRAME>::new();
        let mut buf = [0u8; 64];
        let mut frames = Vec::new();
        fake.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        while frames.len() < 2 {
            let n = fake.read(&mut buf).unwrap();
            assert!(n > 0);
            for b in &buf[..n] {
                if let Push::Frame(f) = framer.push(*b) {
                    frames.push(codec::decode::<HostBody>(f).unwrap());
                    if frames.len() == 1 {
                        let ack = FutureAck {
                            seq: 0,
                            variant: 0,
                            magic: MAGIC,
                            version: 9,
                            accepted: true,
                            extra: [1, 2, 3],
                        };
                        let mut out = [0u8; MAX_FRAME];
                        let bytes = postcard::to_slice_cobs(&WithCrc(&ack), &mut out).unwrap();
                        fake.write_all(bytes).unwrap();
                    }
                }
            }
        }
        frames
    });
    match link.handshake() {
        Err(LinkError::VersionMismatch { host, board }) => assert_eq!((host, board), (VERSION, 9)),
        other => panic!("expected a version mismatch, got {other:?}"),
    }
    let frames = board.join().unwrap();
    assert!(matches!(frames[0].body, HostBody::Hello(_)));
    assert_eq!(
        frames[1].body,
        HostBody::Refuse(Refusal::VersionMismatch {
            host: VERSION,
            board: 9
        })
    );
}

/// Serialises `T` then its CRC-32C (the frame layout of docs/LINK.md), for frames of a
/// layout this version does not have.
struct WithCrc<'a, T>(&'a T);

impl<T: Serialize> Serialize for WithCrc<'_, T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let body = postcard::to_allocvec(self.0).map_err(serde::ser::Error::custom)?;
        let crc = codec::CRC32C.checksum(&body).to_le_bytes();
        let mut t = s.serialize_tuple(body.len() + 4)?;
        for b in body.iter().chain(crc.iter()) {
            t.serialize_element(b)?;
        }
        t.end()
    }
}

#[test]
fn a_hello_of_another_layout_is_refused_by_the_board() {
    #[derive(Serialize)]
    struct FutureHello {
        seq: u32,
        variant: u32,
        magic: [u8; 4],
        version: u16,
        extra: [u32; 2],
    }
    let mut board = Board::new(BoardInfo::default());
    let mut out = [0u8; MAX_FRAME];
    let hello = FutureHello {
        seq: 4,
        variant: 0,
        magic: MAGIC,
        version: 2,
        extra: [7, 8],
    };
    let n = postcard::to_slice_cobs(&WithCrc(&hello), &mut out)
        .unwrap()
        .len();
    let answer = board.receive(&mut out[..n - 1]);
    let BoardBody::HelloAck(ack) = answer else {
        panic!("expected a hello-ack, got {answer:?}")
    };
    assert!(!ack.accepted);
    assert_eq!((ack.version, ack.answers), (VERSION, 4));
    // Refused: a sensor frame is not acted on.
    let mut buf = [0u8; MAX_FRAME];
    let plant = scenario::robot::<f64>(0).unwrap();
    let s = sensor(&scenario::generate(&plant, 0), 0);
    let n = codec::encode(
        &Envelope {
            seq: 5,
            body: HostBody::Sensor(s),
        },
        &mut buf,
    )
    .unwrap();
    assert_eq!(
        board.receive(&mut buf[..n - 1]),
        BoardBody::Fault(LinkFault::NotReady { answers: 5 })
    );
    assert_eq!(board.periods(), 0);
}

#[test]
fn a_corrupted_frame_is_rejected_counted_and_never_acted_on() {
    let plant = scenario::robot::<f64>(0).unwrap();
    let (mut link, _keep, h) = pair();
    link.handshake().unwrap();
    link.configure(&configure(0, 10_000)).unwrap();
    let mut host = LowLevel::new(
        scenario::robot::<f32>(0).unwrap(),
        scenario::config::<f32>().unwrap(),
    );
    let mut corrupted = 0;
    for k in 0..40 {
        let r = scenario::generate(&plant, k);
        if k % 10 == 9 {
            // The same frame with one payload byte changed: rejected, the low level not
            // stepped (the host's reference is not stepped either).
            let (_, mut bytes) = link.encode_next(&HostBody::Sensor(sensor(&r, k))).unwrap();
            let i = bytes.len() / 2;
            bytes[i] = bytes[i].wrapping_add(1).max(1);
            link.send_raw(&bytes).unwrap();
            corrupted += 1;
            match link.receive(Duration::from_secs(5)).unwrap().body {
                BoardBody::Fault(LinkFault::Rejected { reason, count }) => {
                    assert!(matches!(reason, Reject::Crc | Reject::Cobs), "{reason:?}");
                    assert_eq!(count, corrupted);
                }
                other => panic!("expected a rejection, got {other:?}"),
            }
            continue;
        }
        let a = link.exchange(&sensor(&r, k)).unwrap();
        let want = host_report(&host.step(&r.input::<f32>()));
        assert_eq!(
            controller_bytes(&a.report),
            controller_bytes(&want),
            "period {k}"
        );
        assert_eq!(a.report.link.rejected, corrupted);
        // The corrupted frame's sequence number is missing: one gap per corruption.
        assert_eq!(a.report.link.seq_gaps, corrupted);
    }
    // A repeated (replayed) frame is rejected as stale, not acted on.
    let r = scenario::generate(&plant, 40);
    let (_, bytes) = link.encode_next(&HostBody::Sensor(sensor(&r, 40))).unwrap();
    link.send_raw(&bytes).unwrap();
    assert!(matches!(
        link.receive(Duration::from_secs(5)).unwrap().body,
        BoardBody::Report(_)
    ));
    link.send_raw(&bytes).unwrap();
    assert!(matches!(
        link.receive(Duration::from_secs(5)).unwrap().body,
        BoardBody::Fault(LinkFault::Rejected {
            reason: Reject::Stale,
            ..
        })
    ));
    drop(link);
    let board = h.join().unwrap();
    assert_eq!(board.periods(), 40 - 4 + 1);
    assert_eq!(board.stats().rejected, corrupted + 1);
}

#[test]
fn a_stalled_link_drives_the_low_level_to_safe_hold_and_says_so() {
    let plant = scenario::robot::<f64>(0).unwrap();
    let (mut link, _keep, _h) = pair();
    link.handshake().unwrap();
    // Real-time watchdog (the board steps on its own from the first silent period), 20 ms
    // periods: well above the host's scheduling jitter.
    let mut cfg = configure(0, 1);
    cfg.dt = 0.02;
    link.configure(&cfg).unwrap();
    let robot = scenario::robot::<f32>(0).unwrap();
    let mut host = LowLevel::new(robot, cfg.parts().unwrap().1);
    let mut last = None;
    for k in 0..30 {
        let r = scenario::generate(&plant, k);
        let a = link.exchange(&sensor(&r, k)).unwrap();
        assert!(a.notices.is_empty(), "period {k}: {:?}", a.notices);
        host.step(&r.input::<f32>());
        last = Some((a.report, sensor(&r, k)));
    }
    let (last, last_sensor) = last.unwrap();
    assert_eq!(last.state, WireState::Running);
    // What the host's low level does with a silent peer: stale readings, 3 periods.
    let stale = cdpr_link::adapter::stale_input(&last_sensor);
    let want: Vec<_> = (0..3).map(|_| host_report(&host.step(&stale))).collect();
    let t0 = Instant::now();
    let mut notices = Vec::new();
    while notices.len() < 2 {
        match link.receive(Duration::from_secs(5)).unwrap().body {
            BoardBody::Fault(LinkFault::Stalled {
                silent_periods,
                report,
            }) => notices.push((silent_periods, report)),
            other => panic!("expected a stall frame, got {other:?}"),
        }
    }
    let waited = t0.elapsed();
    // First silent period: the board runs on its own (still Running).
    assert_eq!(notices[0].0, 1);
    assert_eq!(notices[0].1.state, WireState::Running);
    assert_eq!(controller_bytes(&notices[0].1), controller_bytes(&want[0]));
    // Third: SafeHold, bit for bit what the host's low level gives.
    let (silent, report) = notices[1];
    assert_eq!(silent, 3);
    assert_eq!(report.state, WireState::SafeHold);
    assert_eq!(report.fault.map(|f| f.code), Some(10), "the watchdog cause");
    assert_eq!(controller_bytes(&report), controller_bytes(&want[2]));
    assert_eq!(report.answers, last.answers);
    assert_eq!(report.link.watchdog_trips, 1);
    assert!(waited >= Duration::from_millis(50), "{waited:?}");
    // Nothing more while silent: the board holds.
    assert!(matches!(
        link.receive(Duration::from_millis(200)),
        Err(LinkError::Timeout { .. })
    ));
    // The next valid frame is answered (the low level resumes from SafeHold).
    let r = scenario::generate(&plant, 30);
    let a = link.exchange(&sensor(&r, 30)).unwrap();
    assert_eq!(
        controller_bytes(&a.report),
        controller_bytes(&host_report(&host.step(&r.input::<f32>())))
    );
    assert_eq!(a.report.state, WireState::Running);
}

#[test]
fn a_vanished_board_is_a_typed_error_within_the_timeout() {
    let plant = scenario::robot::<f64>(0).unwrap();
    let (mut link, keep, h) = pair();
    link.set_timeout(Duration::from_millis(500));
    link.handshake().unwrap();
    link.configure(&configure(0, 10_000)).unwrap();
    link.exchange(&sensor(&scenario::generate(&plant, 0), 0))
        .unwrap();
    keep.shutdown(Shutdown::Both).unwrap();
    drop(keep);
    h.join().unwrap();
    let t0 = Instant::now();
    let mut err = None;
    for k in 1..10 {
        match link.exchange(&sensor(&scenario::generate(&plant, k), k)) {
            Ok(_) => {}
            Err(e) => {
                err = Some(e);
                break;
            }
        }
    }
    assert!(matches!(err, Some(LinkError::Closed)), "{err:?}");
    assert!(t0.elapsed() < Duration::from_millis(600));
}

#[test]
fn a_silent_board_is_a_timeout() {
    let (host, _silent) = UnixStream::pair().unwrap();
    let mut link = BoardLink::new(host, Duration::from_millis(200));
    let t0 = Instant::now();
    match link.handshake() {
        Err(LinkError::Timeout { expecting, .. }) => assert_eq!(expecting, "hello-ack"),
        other => panic!("expected a timeout, got {other:?}"),
    }
    let waited = t0.elapsed();
    assert!(
        waited >= Duration::from_millis(200) && waited < Duration::from_secs(2),
        "{waited:?}"
    );
}

#[test]
fn a_configuration_out_of_range_names_the_field_and_the_range() {
    let (mut link, _keep, _h) = pair();
    link.handshake().unwrap();
    let mut cfg = configure(0, 10);
    cfg.mass = -1.0;
    let e = link.configure(&cfg).unwrap_err();
    assert_eq!(
        e.to_string(),
        "board configuration: mass = -1: must be finite and in [0.000001, 100]"
    );
    // Sent anyway (as a faulty host would), the board refuses it with the same field.
    let (seq, bytes) = link.encode_next(&HostBody::Configure(cfg)).unwrap();
    link.send_raw(&bytes).unwrap();
    assert_eq!(
        link.receive(Duration::from_secs(5)).unwrap().body,
        BoardBody::Fault(LinkFault::BadConfig {
            answers: seq,
            field: ConfigField::Mass,
            value: -1.0
        })
    );
}
