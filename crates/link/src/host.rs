//! The host's side: [`BoardLink`] over any byte stream with read timeouts (a Unix socket to
//! QEMU, a serial port, a TCP socket).

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::os::unix::net::UnixStream;
use std::time::{Duration, Instant};

use crate::adapter::ConfigError;
use crate::codec::{self, DecodeError, Framer, Push};
use crate::frame::{
    BoardBody, Configure, Configured, Envelope, Hello, HelloAck, HostBody, LinkFault, MAGIC,
    MAX_FRAME, Refusal, Report, Sensor, VERSION,
};

/// A byte stream whose reads can time out.
pub trait Stream: Read + Write {
    /// Sets the longest a read blocks (`None`: forever).
    fn set_read_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()>;
}

impl Stream for UnixStream {
    fn set_read_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()> {
        UnixStream::set_read_timeout(self, timeout)
    }
}

impl Stream for std::net::TcpStream {
    fn set_read_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()> {
        std::net::TcpStream::set_read_timeout(self, timeout)
    }
}

/// What went wrong on the link.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The board did not answer in time.
    #[error("no answer from the board within {waited_ms} ms (waiting for {expecting})")]
    Timeout {
        /// How long the host waited (ms).
        waited_ms: u64,
        /// What it waited for.
        expecting: &'static str,
    },
    /// The stream ended: the board (or QEMU) is gone.
    #[error("the board closed the link (its process or port is gone)")]
    Closed,
    /// Another I/O error.
    #[error("link I/O: {0}")]
    Io(io::Error),
    /// Received bytes that are not a valid frame (bad COBS, bad CRC, not of this version).
    #[error("bad frame from the board: {0}")]
    BadFrame(DecodeError),
    /// The board's frames skipped a sequence number (a frame of the board was lost).
    #[error("the board's frames skipped from {expected} to {got} (a frame was lost)")]
    SequenceGap {
        /// The sequence number expected.
        expected: u32,
        /// The one received.
        got: u32,
    },
    /// The two sides speak different versions; both refused the handshake.
    #[error("protocol version mismatch: the host speaks {host}, the board {board}; refused")]
    VersionMismatch {
        /// The host's version.
        host: u16,
        /// The board's.
        board: u16,
    },
    /// The board's handshake did not carry the magic.
    #[error("the board's handshake does not start with the magic CDPR")]
    BadMagic,
    /// The board sent an explicit fault frame (boxed: a stall carries a whole report).
    #[error("{0}")]
    BoardFault(Box<LinkFault>),
    /// The board sent a valid frame that does not answer what the host asked.
    #[error("unexpected {got} frame from the board (waiting for {expecting})")]
    Unexpected {
        /// What came.
        got: &'static str,
        /// What the host waited for.
        expecting: &'static str,
    },
    /// A configuration field is out of range (checked before sending).
    #[error("board configuration: {0}")]
    Config(ConfigError),
    /// No accepted handshake yet.
    #[error("the link has no accepted handshake")]
    NotOpen,
}

impl From<io::Error> for LinkError {
    fn from(e: io::Error) -> Self {
        match e.kind() {
            io::ErrorKind::BrokenPipe
            | io::ErrorKind::ConnectionReset
            | io::ErrorKind::ConnectionAborted
            | io::ErrorKind::UnexpectedEof => LinkError::Closed,
            _ => LinkError::Io(e),
        }
    }
}

/// The answer to one sensor frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Answer {
    /// The low level's command and status for this frame.
    pub report: Report,
    /// Explicit frames the board sent before it (a stall: [`LinkFault::Stalled`]).
    pub notices: Vec<LinkFault>,
}

/// Counters of the host's side.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HostStats {
    /// Writes to the stream (frames, and raw bytes of tests).
    pub sent: u64,
    /// Valid board frames received.
    pub received: u64,
    /// Board reports that answered an older frame (late answers after a timeout), skipped.
    pub stale_answers: u64,
}

/// A name for a board frame, for errors.
fn kind(b: &BoardBody) -> &'static str {
    match b {
        BoardBody::HelloAck(_) => "hello-ack",
        BoardBody::Configured(_) => "configured",
        BoardBody::Report(_) => "report",
        BoardBody::Fault(_) => "fault",
    }
}

/// What one received frame was.
enum Incoming {
    Frame(Envelope<BoardBody>),
    /// A handshake answer of another version (only its frozen prefix was readable).
    ForeignAck {
        answers: u32,
        version: u16,
    },
}

/// The host's end of the link: handshake, configuration, one sensor frame and its answer at
/// a time.
pub struct BoardLink<S: Stream> {
    stream: S,
    framer: Framer<MAX_FRAME>,
    pending: VecDeque<u8>,
    seq: u32,
    board_seq: Option<u32>,
    timeout: Duration,
    ack: Option<HelloAck>,
    stats: HostStats,
}

impl<S: Stream> BoardLink<S> {
    /// A link over `stream`; every wait for an answer ends after `timeout`.
    pub fn new(stream: S, timeout: Duration) -> Self {
        Self {
            stream,
            framer: Framer::new(),
            pending: VecDeque::new(),
            seq: 0,
            board_seq: None,
            timeout,
            ack: None,
            stats: HostStats::default(),
        }
    }

    /// The stream.
    pub fn stream(&self) -> &S {
        &self.stream
    }

    /// The stream, mutably.
    pub fn stream_mut(&mut self) -> &mut S {
        &mut self.stream
    }

    /// The answer-wait limit.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    /// Changes the answer-wait limit.
    pub fn set_timeout(&mut self, timeout: Duration) {
        self.timeout = timeout;
    }

    /// The board's accepted handshake answer.
    pub fn board(&self) -> Option<&HelloAck> {
        self.ack.as_ref()
    }

    /// The host side's counters.
    pub fn stats(&self) -> HostStats {
        self.stats
    }

    /// Instructions per board tick, from the board's calibration (exact under QEMU's
    /// `-icount`, where instructions are virtual time).
    pub fn instructions_per_tick(&self) -> Option<f64> {
        let a = self.ack.as_ref()?;
        (a.cal_ticks > 0).then(|| f64::from(a.cal_instructions) / f64::from(a.cal_ticks))
    }

    /// The handshake of this version.
    pub fn handshake(&mut self) -> Result<HelloAck, LinkError> {
        self.handshake_as(VERSION)
    }

    /// The handshake, claiming `version` (another version than [`VERSION`] tests the
    /// board's refusal). Both sides refuse a mismatch with an explicit frame: the board's
    /// [`HelloAck`] with `accepted = false`, the host's [`HostBody::Refuse`].
    pub fn handshake_as(&mut self, version: u16) -> Result<HelloAck, LinkError> {
        self.ack = None;
        self.board_seq = None;
        // A lone delimiter ends whatever partial frame the board's framer holds.
        self.write(&[0])?;
        let seq = self.send(&HostBody::Hello(Hello {
            magic: MAGIC,
            version,
        }))?;
        let deadline = Instant::now() + self.timeout;
        loop {
            let got = self.next(deadline, "hello-ack")?;
            match got {
                Incoming::ForeignAck {
                    answers,
                    version: board,
                } if answers == seq => {
                    self.send(&HostBody::Refuse(Refusal::VersionMismatch {
                        host: version,
                        board,
                    }))?;
                    return Err(LinkError::VersionMismatch {
                        host: version,
                        board,
                    });
                }
                Incoming::Frame(Envelope {
                    body: BoardBody::HelloAck(a),
                    ..
                }) if a.answers == seq => {
                    if a.magic != MAGIC {
                        self.send(&HostBody::Refuse(Refusal::BadMagic))?;
                        return Err(LinkError::BadMagic);
                    }
                    if a.version != VERSION {
                        self.send(&HostBody::Refuse(Refusal::VersionMismatch {
                            host: VERSION,
                            board: a.version,
                        }))?;
                        return Err(LinkError::VersionMismatch {
                            host: VERSION,
                            board: a.version,
                        });
                    }
                    if !a.accepted {
                        return Err(LinkError::VersionMismatch {
                            host: version,
                            board: a.version,
                        });
                    }
                    self.ack = Some(a);
                    return Ok(a);
                }
                // Whatever the board said before it heard this hello.
                _ => continue,
            }
        }
    }

    /// Sends the device and the low level's configuration (checked here first) and waits
    /// for the board to build its low level.
    pub fn configure(&mut self, cfg: &Configure) -> Result<Configured, LinkError> {
        cfg.validate().map_err(LinkError::Config)?;
        if self.ack.is_none() {
            return Err(LinkError::NotOpen);
        }
        let seq = self.send(&HostBody::Configure(*cfg))?;
        let deadline = Instant::now() + self.timeout;
        loop {
            match self.frame(deadline, "configured")?.body {
                BoardBody::Configured(c) if c.answers == seq => return Ok(c),
                BoardBody::Fault(LinkFault::Stalled { .. }) => continue,
                BoardBody::Report(r) if r.answers != seq => {
                    self.stats.stale_answers += 1;
                    continue;
                }
                BoardBody::Fault(f) => return Err(LinkError::BoardFault(Box::new(f))),
                other => {
                    return Err(LinkError::Unexpected {
                        got: kind(&other),
                        expecting: "configured",
                    });
                }
            }
        }
    }

    /// Sends one sensor frame and waits for its report.
    pub fn exchange(&mut self, sensor: &Sensor) -> Result<Answer, LinkError> {
        if self.ack.is_none() {
            return Err(LinkError::NotOpen);
        }
        let (seq, bytes) = self.encode_next(&HostBody::Sensor(*sensor))?;
        self.write(&bytes)?;
        self.await_report(seq)
    }

    /// Encodes `body` as the next frame (taking its sequence number) without sending it:
    /// with [`BoardLink::send_raw`], for tests of the board's checks.
    pub fn encode_next(&mut self, body: &HostBody) -> Result<(u32, Vec<u8>), LinkError> {
        let seq = self.seq;
        let mut buf = [0u8; MAX_FRAME];
        let n = codec::encode(&Envelope { seq, body: *body }, &mut buf).map_err(|_| {
            LinkError::Unexpected {
                got: "a frame too long to encode",
                expecting: "frames of this version",
            }
        })?;
        self.seq = self.seq.wrapping_add(1);
        Ok((seq, buf[..n].to_vec()))
    }

    /// Writes bytes as they are.
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        self.write(bytes)
    }

    /// Waits for the report answering host frame `seq`; stall notices and rejections before
    /// it are collected (line noise the board rejected is not the frame it answers), reports
    /// of older frames skipped, any other fault frame is an error. No report in time after
    /// a rejection: the rejection is the error (the host's own frame was the one rejected).
    pub fn await_report(&mut self, seq: u32) -> Result<Answer, LinkError> {
        let deadline = Instant::now() + self.timeout;
        let mut notices = Vec::new();
        loop {
            let env = match self.frame(deadline, "report") {
                Ok(env) => env,
                Err(e @ LinkError::Timeout { .. }) => {
                    return Err(notices
                        .into_iter()
                        .rev()
                        .find(|n| matches!(n, LinkFault::Rejected { .. }))
                        .map_or(e, |f| LinkError::BoardFault(Box::new(f))));
                }
                Err(e) => return Err(e),
            };
            match env.body {
                BoardBody::Report(report) if report.answers == seq => {
                    return Ok(Answer { report, notices });
                }
                BoardBody::Report(_) => self.stats.stale_answers += 1,
                BoardBody::Fault(f @ (LinkFault::Stalled { .. } | LinkFault::Rejected { .. })) => {
                    notices.push(f)
                }
                BoardBody::Fault(f) => return Err(LinkError::BoardFault(Box::new(f))),
                other => {
                    return Err(LinkError::Unexpected {
                        got: kind(&other),
                        expecting: "report",
                    });
                }
            }
        }
    }

    /// The next valid board frame within `wait` (whatever it is).
    pub fn receive(&mut self, wait: Duration) -> Result<Envelope<BoardBody>, LinkError> {
        self.frame(Instant::now() + wait, "any frame")
    }

    fn send(&mut self, body: &HostBody) -> Result<u32, LinkError> {
        let (seq, bytes) = self.encode_next(body)?;
        self.write(&bytes)?;
        Ok(seq)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        self.stream.write_all(bytes)?;
        self.stream.flush()?;
        self.stats.sent += 1;
        Ok(())
    }

    fn frame(
        &mut self,
        deadline: Instant,
        expecting: &'static str,
    ) -> Result<Envelope<BoardBody>, LinkError> {
        match self.next(deadline, expecting)? {
            Incoming::Frame(f) => Ok(f),
            Incoming::ForeignAck { .. } => Err(LinkError::Unexpected {
                got: "hello-ack of another version",
                expecting,
            }),
        }
    }

    fn next(&mut self, deadline: Instant, expecting: &'static str) -> Result<Incoming, LinkError> {
        let start = Instant::now();
        let mut buf = [0u8; 512];
        loop {
            while let Some(b) = self.pending.pop_front() {
                let frame = match self.framer.push(b) {
                    Push::Pending => continue,
                    Push::TooLong => return Err(LinkError::BadFrame(DecodeError::TooLong)),
                    Push::Frame(f) => f,
                };
                let payload = codec::unframe(frame).map_err(LinkError::BadFrame)?;
                let env = match codec::parse::<BoardBody>(payload) {
                    Ok(env) => env,
                    Err(e) => {
                        return match codec::ack_prefix(payload) {
                            Some(p) if p.head.magic == MAGIC => Ok(Incoming::ForeignAck {
                                // The frozen prefix has no `answers`: the board's hello
                                // answer of another version answers the latest hello.
                                answers: self.seq.wrapping_sub(1),
                                version: p.head.version,
                            }),
                            _ => Err(LinkError::BadFrame(e)),
                        };
                    }
                };
                self.stats.received += 1;
                let expected = self.board_seq.map(|s| s.wrapping_add(1));
                self.board_seq = Some(env.seq);
                if let Some(expected) = expected
                    && env.seq != expected
                    && !matches!(env.body, BoardBody::HelloAck(_))
                {
                    return Err(LinkError::SequenceGap {
                        expected,
                        got: env.seq,
                    });
                }
                return Ok(Incoming::Frame(env));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(LinkError::Timeout {
                    waited_ms: now.duration_since(start).as_millis() as u64,
                    expecting,
                });
            }
            // At least 1 ms: a zero read timeout means "block forever".
            let wait = (deadline - now).max(Duration::from_millis(1));
            self.stream.set_read_timeout(Some(wait))?;
            match self.stream.read(&mut buf) {
                Ok(0) => return Err(LinkError::Closed),
                Ok(n) => self.pending.extend(&buf[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock
                            | io::ErrorKind::TimedOut
                            | io::ErrorKind::Interrupted
                    ) => {}
                Err(e) => return Err(e.into()),
            }
        }
    }
}
