//! Writes the checked-in seeds of the link's fuzz targets (`fuzz/seeds/link_board/`,
//! `fuzz/seeds/link_host/`) in their operation format (see `fuzz/fuzz_targets/link_*.rs`):
//! a well-formed session of the firmware's recorded sequence, as raw frames and as checked
//! payloads, a corrupted and an overlong frame, a hello of another version, and the board's
//! answers to the host target's session.
//!
//! `cargo run -p cdpr-link --example fuzz_seeds`
#![allow(clippy::unwrap_used, clippy::expect_used)] // a generator: fails loudly

#[path = "../../../firmware/src/scenario.rs"]
mod scenario;

use std::path::Path;

use cdpr_link::board::{Board, BoardInfo};
use cdpr_link::codec;
use cdpr_link::*;

/// Raw bytes on the wire.
const RAW: u8 = 0;
/// A checked frame around postcard bytes (link_board: op 1 of 3; link_host: op 1 of 2).
const PAYLOAD: u8 = 1;
/// Timer periods (link_board only).
const TICKS: u8 = 2;

fn save(target: &str, name: &str, bytes: &[u8]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/seeds")
        .join(target);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(name), bytes).unwrap();
}

fn encode<B: serde::Serialize>(seq: u32, body: B) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = codec::encode(&Envelope { seq, body }, &mut buf).unwrap();
    buf[..n].to_vec()
}

/// One operation: its code, length, bytes.
fn op(out: &mut Vec<u8>, code: u8, bytes: &[u8]) {
    out.push(code);
    out.push(u8::try_from(bytes.len()).unwrap());
    out.extend_from_slice(bytes);
}

/// `frame` as an operation: the raw frame, or its checked postcard payload.
fn frame_op(out: &mut Vec<u8>, frame: &[u8], payload: bool) {
    if payload {
        let mut f = frame[..frame.len() - 1].to_vec();
        let p = codec::unframe(&mut f).unwrap().to_vec();
        op(out, PAYLOAD, &p);
    } else {
        op(out, RAW, frame);
    }
}

fn hello(seq: u32, version: u16) -> Vec<u8> {
    encode(
        seq,
        HostBody::Hello(Hello {
            magic: MAGIC,
            version,
        }),
    )
}

fn configure() -> Configure {
    let robot = scenario::robot::<f32>(0).unwrap();
    let cfg = scenario::config::<f32>().unwrap();
    Configure::from_config(&robot, &cfg, 1).unwrap()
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

fn main() {
    let plant = scenario::robot::<f64>(0).unwrap();
    let records: Vec<_> = (0..40).map(|k| scenario::generate(&plant, k)).collect();

    // link_board: a session (hello, configure, 40 periods, a stall), raw and as payloads.
    for (name, payload) in [("session-raw", false), ("session-payloads", true)] {
        let mut s = Vec::new();
        frame_op(&mut s, &hello(0, VERSION), payload);
        frame_op(
            &mut s,
            &encode(1, HostBody::Configure(configure())),
            payload,
        );
        for (k, r) in records.iter().enumerate() {
            frame_op(
                &mut s,
                &encode(k as u32 + 2, HostBody::Sensor(sensor(r, k))),
                payload,
            );
        }
        op(&mut s, TICKS, &[0; 7]);
        op(&mut s, TICKS, &[0; 7]);
        save("link_board", name, &s);
    }
    let mut s = Vec::new();
    frame_op(&mut s, &hello(0, VERSION), false);
    frame_op(&mut s, &encode(1, HostBody::Configure(configure())), false);
    let mut bad = encode(2, HostBody::Sensor(sensor(&records[5], 5)));
    bad[10] ^= 0x40;
    op(&mut s, RAW, &bad);
    op(&mut s, RAW, &[7; 255]);
    op(&mut s, RAW, &[7, 7, 0]);
    frame_op(&mut s, &hello(3, VERSION + 1), false);
    save("link_board", "corrupt-long-version", &s);

    // link_host: the board's answers to the host target's session (hello 0, configure 1,
    // sensor frames from 2 on), from the board's own state machine.
    let mut board = Board::new(BoardInfo::default());
    let mut host_frames = vec![
        hello(0, VERSION),
        encode(1, HostBody::Configure(host_configure())),
    ];
    for k in 0..8u32 {
        host_frames.push(encode(k + 2, HostBody::Sensor(host_sensor(k))));
    }
    let mut answers = Vec::new();
    for f in &host_frames {
        let mut f = f[..f.len() - 1].to_vec();
        let a = board.receive(&mut f);
        let mut buf = [0u8; MAX_FRAME];
        let n = board.encode(&a, &mut buf).unwrap();
        answers.push(buf[..n].to_vec());
    }
    for (name, payload) in [("answers-raw", false), ("answers-payloads", true)] {
        let mut s = Vec::new();
        for a in &answers {
            frame_op(&mut s, a, payload);
        }
        save("link_host", name, &s);
    }
}

/// The host target's configuration (fuzz/fuzz_targets/link_host.rs).
fn host_configure() -> Configure {
    Configure {
        exits: [[-0.2, -0.3], [0.2, -0.3], [0.45, 0.3], [-0.45, 0.3]],
        mass: 0.8,
        tilt: 0.0,
        dt: 1e-3,
        f_min: [5.0; CABLES],
        f_max: [87.0; CABLES],
        drum_radius: 0.016,
        length_per_count: 2.513e-5,
        cable_compliance: 0.0,
        home: [0.0; DOF],
        watchdog_periods: 3,
        stale_encoder_periods: 5,
        max_encoder_step: 400,
        workspace_min: [-0.25, -0.2],
        workspace_max: [0.25, 0.2],
        workspace_margin: 0.03,
        max_speed: 2.0,
        velocity_cutoff_hz: 30.0,
        fk_iterations: 4,
        fk_tolerance: 1e-4,
        gravity_compensation: true,
        saturation: WireSaturation::ScaleAssistance,
        axial_force_limit: f32::INFINITY,
        stop: WireStop {
            damping: 20.0,
            stiffness: 100.0,
            rest_speed: 0.005,
            ramp_time: 0.2,
            max_wrench: 40.0,
        },
        objective: WireObjective::MinNorm,
        link_watchdog_periods: 3,
    }
}

/// The host target's sensor frame `k`.
fn host_sensor(k: u32) -> Sensor {
    Sensor {
        t_us: u64::from(k) * 1000,
        counts: [0; CABLES],
        encoder_seq: k + 1,
        tension: None,
        command_seq: k + 1,
        wrench: [0.0; DOF],
        estop: false,
        request: if k == 0 {
            WireRequest::Arm
        } else {
            WireRequest::None
        },
    }
}
