//! The board's side of the motor-board link (`cdpr_link::board::Board`, what the firmware
//! runs on every received frame and every period of its timer): a stream of operations,
//! each one of
//! * raw bytes on the wire (through the board's `Framer`, as its UART delivers them);
//! * a checked frame around arbitrary postcard bytes (the CRC-32C and COBS added here, so
//!   that the fuzzer reaches the parser and the protocol state machine behind the CRC);
//! * elapsed periods of the board's timer (the link watchdog).
//!
//! Promises checked on every answer: it encodes within `MAX_FRAME` and decodes back to
//! itself; a frame that does not decode as a frame of this version is never acted on (its
//! answer is a rejection, or a refusing hello-ack for a hello of another layout), and the
//! rejection count is the board's; the low level steps exactly once per report, never on
//! other answers, at most once per timer period; every report's tensions are finite and
//! inside the configured bounds; a stall the board holds is never still running.

#![no_main]

use cdpr_link::board::{Board, BoardInfo};
use cdpr_link::codec::{self, CRC32C, Framer, Push};
use cdpr_link::{BoardBody, Envelope, HostBody, LinkFault, MAX_FRAME, Report, WireState};
use libfuzzer_sys::fuzz_target;

struct Harness {
    board: Board,
    framer: Framer<MAX_FRAME>,
    /// Bounds of the configuration the board accepted last.
    bounds: Option<([f32; 4], [f32; 4])>,
}

fn check_report(r: &Report, bounds: Option<([f32; 4], [f32; 4])>) {
    let Some((lo, hi)) = bounds else {
        panic!("a report without an accepted configuration")
    };
    for i in 0..4 {
        let t = r.tensions[i];
        assert!(
            t.is_finite() && t >= lo[i] && t <= hi[i],
            "tension {i} = {t} outside [{}, {}]",
            lo[i],
            hi[i]
        );
    }
}

impl Harness {
    /// Encodes the answer, decodes it back and checks the promises common to every answer.
    fn answer(&mut self, a: &BoardBody) {
        let mut buf = [0u8; MAX_FRAME];
        let n = self
            .board
            .encode(a, &mut buf)
            .expect("every answer fits MAX_FRAME");
        let back = codec::decode::<BoardBody>(&mut buf[..n - 1]).expect("answers decode");
        assert_eq!(back.body.clone_bits(), a.clone_bits());
        if let BoardBody::Fault(LinkFault::Rejected { count, .. }) = a {
            assert_eq!(*count, self.board.stats().rejected);
        }
    }

    fn frame(&mut self, bytes: &[u8]) {
        let mut copy = bytes.to_vec();
        let parsed = codec::decode::<HostBody>(&mut copy);
        let before = self.board.periods();
        let mut frame = bytes.to_vec();
        let a = self.board.receive(&mut frame);
        self.answer(&a);
        let after = self.board.periods();
        match (&parsed, &a) {
            (Err(_), BoardBody::Fault(LinkFault::Rejected { .. })) => {}
            (Err(_), BoardBody::HelloAck(ack)) => {
                // A hello of another layout: refused, the low level dropped.
                assert!(!ack.accepted);
                self.bounds = None;
            }
            (Err(e), other) => panic!("undecodable frame ({e}) answered with {other:?}"),
            (Ok(_), BoardBody::Report(r)) => {
                assert_eq!(after, before.wrapping_add(1), "one step per report");
                check_report(r, self.bounds);
            }
            (
                Ok(Envelope {
                    body: HostBody::Configure(c),
                    ..
                }),
                BoardBody::Configured(_),
            ) => {
                self.bounds = Some((c.f_min, c.f_max));
                assert_eq!(after, 0);
            }
            (Ok(_), BoardBody::Configured(_)) => panic!("configured without a configuration"),
            // Any hello starts a new session: the low level is dropped.
            (
                Ok(Envelope {
                    body: HostBody::Hello(_),
                    ..
                }),
                BoardBody::HelloAck(_),
            ) => {
                self.bounds = None;
            }
            (Ok(_), BoardBody::HelloAck(_)) => panic!("a hello-ack without a hello"),
            (Ok(env), BoardBody::Fault(_)) => {
                assert_eq!(after, before, "a fault frame stepped");
                if matches!(env.body, HostBody::Refuse(_)) {
                    self.bounds = None;
                }
            }
        }
    }

    fn byte(&mut self, b: u8) {
        match self.framer.push(b) {
            Push::Pending => {}
            Push::TooLong => {
                let before = self.board.periods();
                let a = self.board.too_long();
                self.answer(&a);
                assert_eq!(self.board.periods(), before);
            }
            Push::Frame(f) => {
                let f = f.to_vec();
                self.frame(&f);
            }
        }
    }

    fn tick(&mut self) {
        let before = self.board.periods();
        let a = self.board.tick();
        let steps = self.board.periods().wrapping_sub(before);
        assert!(steps <= 1, "{steps} steps in one period");
        if let Some(a) = a {
            self.answer(&a);
            let BoardBody::Fault(LinkFault::Stalled { report, .. }) = &a else {
                panic!("a tick answered {a:?}")
            };
            check_report(report, self.bounds);
            if steps == 0 {
                assert_ne!(
                    report.state,
                    WireState::Running,
                    "a held stall still running"
                );
            }
        }
    }
}

/// Bit-exact comparison of frames with NaNs: through their encoding.
trait CloneBits {
    fn clone_bits(&self) -> Vec<u8>;
}

impl CloneBits for BoardBody {
    fn clone_bits(&self) -> Vec<u8> {
        let mut buf = [0u8; MAX_FRAME];
        let n = codec::encode(
            &Envelope {
                seq: 0,
                body: *self,
            },
            &mut buf,
        )
        .unwrap_or(0);
        buf[..n].to_vec()
    }
}

fuzz_target!(|data: &[u8]| {
    let mut h = Harness {
        board: Board::new(BoardInfo::default()),
        framer: Framer::new(),
        bounds: None,
    };
    let mut rest = data;
    while let [op, len, tail @ ..] = rest {
        let n = usize::from(*len).min(tail.len());
        let (chunk, next) = tail.split_at(n);
        rest = next;
        match op % 3 {
            0 => {
                for b in chunk {
                    h.byte(*b);
                }
            }
            1 => {
                let mut raw = chunk.to_vec();
                raw.extend_from_slice(&CRC32C.checksum(chunk).to_le_bytes());
                let mut enc = vec![0u8; cobs::max_encoding_length(raw.len())];
                let m = cobs::encode(&raw, &mut enc);
                for b in enc[..m].iter().chain([0u8].iter()) {
                    h.byte(*b);
                }
            }
            _ => {
                for _ in 0..(*len % 8) {
                    h.tick();
                }
            }
        }
    }
});
