//! Supervision of a role process by its session, and the termination signals of both.
//!
//! A role process started by `cdpr session` gets the session's pid (`--session-pid`) and:
//!
//! * asks the kernel for SIGTERM when the session process dies, however it dies (SIGKILL,
//!   a crash): `prctl(PR_SET_PDEATHSIG)`. The request is made in the role process itself,
//!   after the fork and the `nice`/`chrt`/`taskset` execs, so a session that died in between
//!   would go unnoticed; [`adopt`] closes that window by comparing the parent with the pid
//!   the session passed, and exits if they differ;
//! * watches the session's heartbeat, a [`ControlMsg`] every [`HEARTBEAT_PERIOD`]: a session
//!   that is stopped (SIGSTOP) or starved for longer than [`heartbeat_timeout`] counts as
//!   gone, exactly like a dead one.
//!
//! Every role process, supervised or not, stops in order on SIGINT, SIGTERM, SIGHUP and
//! SIGQUIT (caught by `signal-hook`; the flag is read by [`Supervision::poll`]). What "in
//! order" means is each role's: the plant runs one last period with every drive at f_min
//! (its safe state) and ends; the controller answers until the plant has gone; the logger
//! takes every message until the writers have gone, then finishes the file.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::bus::BusError;

/// Why a role could not set up its supervision.
#[derive(Debug, thiserror::Error)]
pub enum SupervisionError {
    /// A termination signal's handler could not be installed.
    #[error("cannot catch {signal}: {source}")]
    Catch {
        /// The signal's name.
        signal: String,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The parent-death signal could not be requested.
    #[error("cannot ask for the parent-death signal: {0}")]
    ParentDeath(#[source] rustix::io::Errno),
    /// The session ended while this process started.
    #[error(
        "started for the session process {session}, but the parent is now process {parent}: the session ended during start-up, so this process ends too"
    )]
    Orphaned {
        /// The session's pid.
        session: u32,
        /// The parent's pid now.
        parent: i32,
    },
    /// Reading the control topic failed.
    #[error(transparent)]
    Bus(#[from] BusError),
}

type Result<T, E = SupervisionError> = std::result::Result<T, E>;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use rustix::process::{Pid, Signal};

use super::bus::drain;
use super::msg::ControlMsg;
use super::{Mode, RoleArgs};

/// How often the session sends its heartbeat.
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(10);

/// Heartbeat silence after which a role process takes its session as gone: 50 ms in
/// realtime (the plant's rule for a silent controller, five heartbeats), 1 s in lockstep
/// (where the real-time pair runs flat out at nice -10 and a loaded machine may starve
/// the session at nice 0 longer; nothing there runs on the wall clock).
pub fn heartbeat_timeout(mode: Mode) -> Duration {
    match mode {
        Mode::Realtime => Duration::from_millis(50),
        Mode::Lockstep => Duration::from_secs(1),
    }
}

/// The nice value of a role process once it stops (the real-time pair's fallback; under
/// SCHED_FIFO it does not apply).
const STOP_NICE: i32 = -10;

/// The signals that end a session or a role process in order.
pub const TERMINATION: [i32; 4] = [
    signal_hook::consts::SIGINT,
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGHUP,
    signal_hook::consts::SIGQUIT,
];

/// `SIGTERM` for 15 and so on; `signal N` for the others.
pub fn signal_name(signo: i32) -> String {
    match signo {
        signal_hook::consts::SIGINT => "SIGINT".into(),
        signal_hook::consts::SIGTERM => "SIGTERM".into(),
        signal_hook::consts::SIGHUP => "SIGHUP".into(),
        signal_hook::consts::SIGQUIT => "SIGQUIT".into(),
        n => format!("signal {n}"),
    }
}

/// The monotonic clock (`CLOCK_MONOTONIC`, ns): the same in every process of the machine,
/// so that lines of different processes (and a test's own clock) can be compared.
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    (t.tv_sec.max(0) as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(t.tv_nsec.max(0) as u64)
}

/// The monotonic clock as printed in the processes' lines: `CLOCK_MONOTONIC 12.345678901 s`.
pub fn monotonic_stamp() -> String {
    let ns = monotonic_ns();
    format!(
        "CLOCK_MONOTONIC {}.{:09} s",
        ns / 1_000_000_000,
        ns % 1_000_000_000
    )
}

/// The latest termination signal received (0: none), set by the handlers.
#[derive(Clone)]
pub struct Signals(Arc<AtomicUsize>);

impl Signals {
    /// The latest termination signal received, if any.
    pub fn received(&self) -> Option<i32> {
        match self.0.load(Ordering::SeqCst) {
            0 => None,
            n => i32::try_from(n).ok(),
        }
    }
}

/// Catches [`TERMINATION`] into a flag. `node` is this process's iceoryx2 node: iceoryx2
/// installs its own handlers for these signals (and others) the first time it looks at
/// them, replacing whatever was there, so this makes it do so first.
pub fn catch_signals(node: &Node<ipc::Service>) -> Result<Signals> {
    // iceoryx2's handler latches SIGINT/SIGTERM; one that arrived before ours is kept.
    let early = node.wait(Duration::ZERO).is_err();
    let flag = Arc::new(AtomicUsize::new(if early {
        signal_hook::consts::SIGTERM as usize
    } else {
        0
    }));
    for s in TERMINATION {
        signal_hook::flag::register_usize(s, flag.clone(), s as usize).map_err(|source| {
            SupervisionError::Catch {
                signal: signal_name(s),
                source,
            }
        })?;
    }
    Ok(Signals(flag))
}

/// After a hang-up, the terminal is gone and every write to it fails (EIO): stdout and
/// stderr that are terminals are pointed at `/dev/null`, so that the orderly end does not
/// fail on its own messages. Pipes and files are left alone.
pub fn detach_from_hung_up_terminal() {
    use std::io::IsTerminal;
    let Ok(null) = std::fs::OpenOptions::new().write(true).open("/dev/null") else {
        return;
    };
    if std::io::stdout().is_terminal() {
        let _ = rustix::stdio::dup2_stdout(&null);
    }
    if std::io::stderr().is_terminal() {
        let _ = rustix::stdio::dup2_stderr(&null);
    }
}

/// First thing in a role process started by a session: asks for SIGTERM when the session
/// dies, then checks that the session is still its parent (it may have died before the
/// request was made). Nothing to do for a process started on its own.
pub fn adopt(args: &RoleArgs) -> Result<()> {
    let Some(session) = args.session_pid else {
        return Ok(());
    };
    rustix::process::set_parent_process_death_signal(Some(Signal::TERM))
        .map_err(SupervisionError::ParentDeath)?;
    let parent = Pid::as_raw(rustix::process::getppid());
    if u32::try_from(parent).ok() != Some(session) {
        return Err(SupervisionError::Orphaned { session, parent });
    }
    Ok(())
}

/// Why a role process stops.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The session asked (its stop message).
    Asked,
    /// A termination signal reached this process (e.g. Ctrl-C on the terminal).
    Signal(i32),
    /// The session process died (the parent-death signal, or a new parent).
    SessionDied,
    /// The session's heartbeat was silent this long (the session stopped or starved).
    SessionSilent(Duration),
}

impl Stop {
    /// Whether the process stops because its session is gone (a failure: it exits non-zero
    /// after its orderly end).
    pub fn session_gone(self) -> bool {
        matches!(self, Stop::SessionDied | Stop::SessionSilent(_))
    }
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Asked => write!(f, "the session asked"),
            Stop::Signal(s) => write!(f, "{} received", signal_name(*s)),
            Stop::SessionDied => write!(f, "the session process died"),
            Stop::SessionSilent(d) => write!(
                f,
                "the session's heartbeat has been silent for {:.0} ms (stopped or starved)",
                d.as_secs_f64() * 1e3
            ),
        }
    }
}

/// A role process's view of its session: the stop message, the heartbeat, the signals.
pub struct Supervision {
    signals: Signals,
    session: Option<u32>,
    timeout: Duration,
    last_beat: Instant,
    longest_gap: Duration,
    stop: Option<Stop>,
    hung_up: bool,
}

impl Supervision {
    /// Starts watching; `node` is the process's iceoryx2 node (see [`catch_signals`]). The
    /// heartbeat's silence counts from now: create it right after the control subscriber.
    pub fn new(args: &RoleArgs, node: &Node<ipc::Service>) -> Result<Self> {
        Ok(Self {
            signals: catch_signals(node)?,
            session: args.session_pid,
            timeout: heartbeat_timeout(args.mode),
            last_beat: Instant::now(),
            longest_gap: Duration::ZERO,
            stop: None,
            hung_up: false,
        })
    }

    /// Reads the session's control topic and the signals; returns why to stop, once there is
    /// a reason (and from then on, the same one).
    pub fn poll(
        &mut self,
        control: &Subscriber<ipc::Service, ControlMsg, ()>,
    ) -> Result<Option<Stop>> {
        let msgs = drain(control)?;
        if !msgs.is_empty() {
            self.longest_gap = self.longest_gap.max(self.last_beat.elapsed());
            self.last_beat = Instant::now();
        }
        if self.stop.is_some() {
            return Ok(self.stop);
        }
        if let Some(s) = self.signals.received() {
            if s == signal_hook::consts::SIGHUP && !self.hung_up {
                self.hung_up = true;
                detach_from_hung_up_terminal();
            }
            let orphaned = self
                .session
                .is_some_and(|pid| Pid::as_raw(rustix::process::getppid()) != pid as i32);
            self.stop = Some(if orphaned {
                Stop::SessionDied
            } else {
                Stop::Signal(s)
            });
        } else if msgs.iter().any(|c| c.stop) {
            self.stop = Some(Stop::Asked);
        } else if self.session.is_some() && self.last_beat.elapsed() > self.timeout {
            self.stop = Some(Stop::SessionSilent(self.last_beat.elapsed()));
        }
        if self.stop.is_some() {
            // The orderly end is now all that stands between the session and its end: the
            // low priority that kept the logger and the HMI out of the real-time pair's way
            // would let a loaded machine hold it up (measured: the logger at nice 10 took
            // 60-250 ms to finish its file on 2 loaded cores). Best effort: where raising
            // the priority is not permitted, it stays.
            let _ = rustix::process::setpriority_process(None, STOP_NICE);
        }
        Ok(self.stop)
    }

    /// The reason to stop, if one has been seen.
    pub fn stop(&self) -> Option<Stop> {
        self.stop
    }

    /// The longest silence of the heartbeat seen so far (between two reads that found it).
    pub fn longest_gap(&self) -> Duration {
        self.longest_gap
    }

    /// Whether the heartbeat is watched (the process was started by a session).
    pub fn supervised(&self) -> bool {
        self.session.is_some()
    }
}
