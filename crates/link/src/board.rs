//! The board's side of the link, apart from its transport: [`Board`] takes each received
//! frame (the bytes before a delimiter) and each elapsed period, runs the low level, and
//! gives the frame to send back. The firmware wraps it around a UART and a timer; the host's
//! tests and fuzz targets drive the same code in-process.

use crate::adapter::{self, Low};
use crate::codec::{self, EncodeError};
use crate::frame::{
    BoardBody, Configured, Envelope, HelloAck, HostBody, LinkFault, LinkStats, MAGIC, Reject,
    Report, Sensor, VERSION, WireState,
};

/// What the board tells the host about itself in its handshake answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct BoardInfo {
    /// Frequency of the tick counter of [`crate::frame::Report::prev_ticks`] (Hz).
    pub tick_hz: u32,
    /// Instructions of the calibration loop.
    pub cal_instructions: u32,
    /// Ticks of the calibration loop.
    pub cal_ticks: u32,
    /// Ticks per received byte outside the measured exchange, times 1000.
    pub rx_byte_milliticks: u32,
    /// The deepest the stack has been (bytes; 0: not measured).
    pub stack_high_water: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// No accepted handshake yet.
    Waiting,
    /// The handshake was refused (by either side): only a new hello is answered.
    Refused,
    /// Handshake accepted.
    Open,
}

/// The board's protocol state and its low level.
pub struct Board {
    info: BoardInfo,
    phase: Phase,
    seq: u32,
    last_host: Option<u32>,
    low: Option<Low>,
    link_watchdog: u32,
    last_report: Option<Report>,
    dt: Option<f32>,
    stats: LinkStats,
    periods: u32,
    last_sensor: Option<Sensor>,
    last_answered: u32,
    silent: u32,
    stalled: bool,
    prev_ticks: u32,
}

impl Board {
    /// A board waiting for the host's hello.
    pub fn new(info: BoardInfo) -> Self {
        Self {
            info,
            phase: Phase::Waiting,
            seq: 0,
            last_host: None,
            low: None,
            link_watchdog: u32::MAX,
            last_report: None,
            dt: None,
            stats: LinkStats::default(),
            periods: 0,
            last_sensor: None,
            last_answered: 0,
            silent: 0,
            stalled: false,
            prev_ticks: 0,
        }
    }

    /// The configured control period (s), once configured: the period of [`Board::tick`].
    pub fn dt(&self) -> Option<f32> {
        self.dt
    }

    /// The link's counters.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// Low-level periods run since the last configuration.
    pub fn periods(&self) -> u32 {
        self.periods
    }

    /// Records the stack's high-water mark, for the next handshake answer.
    pub fn set_stack_high_water(&mut self, bytes: u32) {
        self.info.stack_high_water = bytes;
    }

    /// Records the ticks of the exchange just finished (reported with the next report).
    pub fn set_prev_ticks(&mut self, ticks: u32) {
        self.prev_ticks = ticks;
    }

    /// Wraps `body` in the next envelope and encodes it into `buf`; returns the length.
    pub fn encode(&mut self, body: &BoardBody, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let env = Envelope {
            seq: self.seq,
            body: *body,
        };
        self.seq = self.seq.wrapping_add(1);
        codec::encode(&env, buf)
    }

    /// Takes one received frame (the bytes before its delimiter; decoded in place) and
    /// returns the answer. A frame that fails any check is counted and answered with
    /// [`LinkFault::Rejected`], never acted on.
    pub fn receive(&mut self, frame: &mut [u8]) -> BoardBody {
        let payload = match codec::unframe(frame) {
            Ok(p) => p,
            Err(e) => return self.reject(e.reject()),
        };
        match codec::parse::<HostBody>(payload) {
            Ok(env) => self.handle(env),
            Err(_) => match codec::handshake_prefix(payload) {
                // A hello of another version: refused explicitly, in the frozen layout.
                Some(p) if p.magic == MAGIC => {
                    self.phase = Phase::Refused;
                    self.low = None;
                    self.ack(p.seq, false)
                }
                _ => self.reject(Reject::Decode),
            },
        }
    }

    /// A frame longer than the receive buffer ended: counted and answered.
    pub fn too_long(&mut self) -> BoardBody {
        self.reject(Reject::TooLong)
    }

    /// One period of the board's timer elapsed. From the `link_watchdog_periods`-th period
    /// without a valid frame on, the board runs its low level itself, one step per period,
    /// on the last frame's readings with no fresh encoder reading and no fresh command (what
    /// the host's low level sees from a silent peer), until it leaves Running (SafeHold
    /// after the low level's own `watchdog_periods`); then it holds that output. It says so
    /// with [`LinkFault::Stalled`]: at the first such period and when the low level leaves
    /// Running. At most one step per call.
    pub fn tick(&mut self) -> Option<BoardBody> {
        if self.phase != Phase::Open {
            return None;
        }
        let low = self.low.as_mut()?;
        let last = self.last_sensor?;
        self.silent = self.silent.saturating_add(1);
        if self.silent < self.link_watchdog || self.stalled {
            return None;
        }
        let first = self.silent == self.link_watchdog;
        if first {
            self.stats.watchdog_trips = self.stats.watchdog_trips.saturating_add(1);
        }
        let report = if adapter::running(low) {
            let out = low.step(&adapter::stale_input(&last));
            self.periods = self.periods.wrapping_add(1);
            let report = adapter::report(
                &out,
                self.last_answered,
                self.periods,
                self.prev_ticks,
                self.stats,
            );
            self.last_report = Some(report);
            if adapter::running(low) {
                return first.then_some(BoardBody::Fault(LinkFault::Stalled {
                    silent_periods: self.silent,
                    report,
                }));
            }
            report
        } else {
            let mut report = self.last_report?;
            report.link = self.stats;
            report
        };
        self.stalled = true;
        Some(BoardBody::Fault(LinkFault::Stalled {
            silent_periods: self.silent,
            report,
        }))
    }

    fn reject(&mut self, reason: Reject) -> BoardBody {
        self.stats.rejected = self.stats.rejected.saturating_add(1);
        BoardBody::Fault(LinkFault::Rejected {
            reason,
            count: self.stats.rejected,
        })
    }

    fn ack(&self, answers: u32, accepted: bool) -> BoardBody {
        BoardBody::HelloAck(HelloAck {
            magic: MAGIC,
            version: VERSION,
            accepted,
            answers,
            tick_hz: self.info.tick_hz,
            cal_instructions: self.info.cal_instructions,
            cal_ticks: self.info.cal_ticks,
            rx_byte_milliticks: self.info.rx_byte_milliticks,
            stack_high_water: self.info.stack_high_water,
        })
    }

    fn handle(&mut self, env: Envelope<HostBody>) -> BoardBody {
        let answers = env.seq;
        if let HostBody::Hello(h) = env.body {
            if h.magic != MAGIC {
                return self.reject(Reject::Decode);
            }
            // A new session: nothing of the previous one is kept.
            let accepted = h.version == VERSION;
            *self = Self {
                phase: if accepted {
                    Phase::Open
                } else {
                    Phase::Refused
                },
                last_host: Some(env.seq),
                seq: self.seq,
                ..Self::new(self.info)
            };
            return self.ack(answers, accepted);
        }
        if self.phase != Phase::Open {
            return BoardBody::Fault(LinkFault::NotReady { answers });
        }
        // Sequence: +1 is normal; a jump forward means frames were lost (counted, acted
        // on: the frame is valid and fresh); a repeat or an older frame is not acted on.
        if let Some(last) = self.last_host {
            let ahead = env.seq.wrapping_sub(last);
            if ahead == 0 || ahead >= 1 << 31 {
                return self.reject(Reject::Stale);
            }
            if ahead > 1 {
                self.stats.seq_gaps = self.stats.seq_gaps.saturating_add(1);
            }
        }
        self.last_host = Some(env.seq);
        self.silent = 0;
        match env.body {
            HostBody::Hello(_) => BoardBody::Fault(LinkFault::NotReady { answers }),
            HostBody::Refuse(_) => {
                self.phase = Phase::Refused;
                self.low = None;
                BoardBody::Fault(LinkFault::Refused { answers })
            }
            HostBody::Configure(c) => match c.build() {
                Ok(low) => {
                    self.low = Some(low);
                    self.dt = Some(c.dt);
                    self.link_watchdog = c.link_watchdog_periods;
                    self.last_report = None;
                    self.periods = 0;
                    self.last_sensor = None;
                    self.stalled = false;
                    BoardBody::Configured(Configured {
                        answers,
                        state: WireState::Idle,
                    })
                }
                Err(e) => BoardBody::Fault(LinkFault::BadConfig {
                    answers,
                    field: e.field,
                    value: e.value,
                }),
            },
            HostBody::Sensor(s) => {
                let Some(low) = self.low.as_mut() else {
                    return BoardBody::Fault(LinkFault::NotReady { answers });
                };
                let out = low.step(&adapter::input(&s));
                self.periods = self.periods.wrapping_add(1);
                self.last_sensor = Some(s);
                self.last_answered = answers;
                self.stalled = false;
                let report =
                    adapter::report(&out, answers, self.periods, self.prev_ticks, self.stats);
                self.last_report = Some(report);
                BoardBody::Report(report)
            }
        }
    }
}
