//! The host's side of the motor-board link (`cdpr_link::host::BoardLink`): whatever a
//! broken, hostile or foreign board sends. The input is the board's byte stream, as chunks
//! (each read returns at most one), each either raw bytes or a checked frame around
//! arbitrary postcard bytes (CRC-32C and COBS added here, to reach the parser); then EOF.
//! The host runs a session against it: handshake, configuration, up to 64 sensor frames.
//!
//! Promises checked: no panic, no hang (the stream's end is a typed `Closed`); an answer
//! the host returns answers the frame it sent; every byte the host wrote is a well-formed
//! frame of this version.

#![no_main]

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::time::Duration;

use cdpr_link::codec::{self, CRC32C, Framer, Push};
use cdpr_link::host::{BoardLink, Stream};
use cdpr_link::{
    CABLES, Configure, DOF, HostBody, MAX_FRAME, Sensor, WireObjective, WireRequest, WireSaturation, WireStop,
};
use libfuzzer_sys::fuzz_target;

struct Feed {
    chunks: VecDeque<Vec<u8>>,
    written: Vec<u8>,
}

impl Read for Feed {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let Some(mut c) = self.chunks.pop_front() else {
            return Ok(0);
        };
        let n = c.len().min(buf.len());
        buf[..n].copy_from_slice(&c[..n]);
        if n < c.len() {
            c.drain(..n);
            self.chunks.push_front(c);
        }
        Ok(n)
    }
}

impl Write for Feed {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.written.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Stream for Feed {
    fn set_read_timeout(&mut self, _: Option<Duration>) -> io::Result<()> {
        Ok(())
    }
}

/// The scenario's Sophia-4 configuration (a valid one: the host checks it before sending).
fn configure() -> Configure {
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

fuzz_target!(|data: &[u8]| {
    let mut chunks = VecDeque::new();
    let mut rest = data;
    while let [op, len, tail @ ..] = rest {
        let n = usize::from(*len).min(tail.len());
        let (chunk, next) = tail.split_at(n);
        rest = next;
        if op % 2 == 0 {
            chunks.push_back(chunk.to_vec());
        } else {
            let mut raw = chunk.to_vec();
            raw.extend_from_slice(&CRC32C.checksum(chunk).to_le_bytes());
            let mut enc = vec![0u8; cobs::max_encoding_length(raw.len()) + 1];
            let m = cobs::encode(&raw, &mut enc);
            enc.truncate(m);
            enc.push(0);
            chunks.push_back(enc);
        }
    }
    let mut link = BoardLink::new(
        Feed {
            chunks,
            written: Vec::new(),
        },
        // Never reached (the feed never blocks; its end is EOF): no wall time in the run,
        // so a ci run is deterministic.
        Duration::from_secs(3600),
    );
    if link.handshake().is_ok() && link.configure(&configure()).is_ok() {
        for k in 0..64u32 {
            let s = Sensor {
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
            };
            let Ok((seq, bytes)) = link.encode_next(&HostBody::Sensor(s)) else {
                panic!("a sensor frame does not encode")
            };
            if link.send_raw(&bytes).is_err() {
                break;
            }
            match link.await_report(seq) {
                Ok(a) => assert_eq!(a.report.answers, seq, "an answer to another frame"),
                Err(_) => break,
            }
        }
    }
    let written = std::mem::take(&mut link.stream_mut().written);
    let mut framer = Framer::<MAX_FRAME>::new();
    for b in written {
        if let Push::Frame(f) = framer.push(b) {
            assert!(
                codec::decode::<HostBody>(f).is_ok(),
                "the host wrote a malformed frame"
            );
        }
    }
});
