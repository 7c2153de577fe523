//! Why a session or one of its roles ended in error.
//!
//! Each operation with failures of its own has its error enum beside it ([`BusError`],
//! [`OutDirError`], [`WriteError`](crate::logger::WriteError), …); [`Error`] is what a role's
//! `run` and the session's [`run`](crate::run::run) return, and keeps them apart by kind.

use std::path::PathBuf;

use cdpr_device::FileError;
use cdpr_device::input::InputError;
use cdpr_device::output::OutputError;

use crate::bus::BusError;
use crate::logger::WriteError;
use crate::outdir::OutDirError;
use crate::run::{Failure, Interrupted, StartUp};
use crate::supervise::SupervisionError;

/// The result of a session's operations.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Why a session, a role or a report failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The shared-memory bus.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The output folder.
    #[error(transparent)]
    OutDir(#[from] OutDirError),
    /// Writing the MCAP log.
    #[error(transparent)]
    Log(#[from] WriteError),
    /// The report of the recorded log.
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
    /// Writing an output file (summary, plots).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Reading an input file.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A device or scenario file.
    #[error(transparent)]
    File(#[from] FileError),
    /// The simulator refused the scenario.
    #[error(transparent)]
    Sim(#[from] cdpr_sim::SimError),
    /// Signals, the parent-death signal, the session's supervision.
    #[error(transparent)]
    Supervision(#[from] SupervisionError),
    /// A JSON body could not be encoded.
    #[error("cannot encode JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// A name that is neither an existing path nor a file in the named folder.
    #[error(
        "no {what} `{name}`: give a path to a .toml file or the name of one in {folder}/{hint}"
    )]
    NotFound {
        /// `device file` or `scenario`.
        what: &'static str,
        /// The name as given (shortened, control characters escaped).
        name: String,
        /// The folder searched.
        folder: &'static str,
        /// What else to try.
        hint: &'static str,
    },
    /// The device given with `--device` is of a family the simulator has no plant for.
    #[error("{}: {message}", cdpr_device::input::shown(path))]
    NotSimulated {
        /// The device file.
        path: PathBuf,
        /// Which family, and the families the simulator has.
        message: String,
    },
    /// No scenario file uses the device given with `--device` alone.
    #[error("no scenario in scenarios/ uses {}; give one with --scenario", device.display())]
    NoScenarioFor {
        /// The device file.
        device: PathBuf,
    },
    /// The scenario folder could not be listed.
    #[error("cannot list scenarios/: {0}")]
    ListScenarios(#[source] std::io::Error),
    /// An option's value is outside its range.
    #[error("{flag} {value} is out of range; allowed: {allowed}")]
    OutOfRange {
        /// The flag.
        flag: &'static str,
        /// The value with its unit.
        value: String,
        /// The allowed range with its unit.
        allowed: &'static str,
    },
    /// The device and scenario give no controller configuration.
    #[error("controller configuration: {0}")]
    Config(String),
    /// The motor board (`--board`) failed: it could not be started, refused the
    /// handshake or configuration, or its link broke mid-run.
    #[error("motor board: cannot {what}: {detail}")]
    Board {
        /// What the controller was doing.
        what: &'static str,
        /// Why it failed.
        detail: String,
    },
    /// The scenario's plant is not of its device's family.
    #[error("the scenario's plant does not match its device")]
    PlantMismatch,
    /// The plant's model refused a step.
    #[error("plant step {step}: {detail}")]
    PlantStep {
        /// The step.
        step: u64,
        /// The simulator's reason.
        detail: String,
    },
    /// The patient model refused its input.
    #[error("patient: {0}")]
    Patient(String),
    /// The controller heard no sensor message after starting.
    #[error(
        "controller: no sensor message within {seconds} s of starting (is the plant running under prefix {prefix}?)"
    )]
    NoSensors {
        /// The session prefix.
        prefix: String,
        /// How long it waited (s).
        seconds: u64,
    },
    /// A role stopped because the session went away (killed, stopped or gone silent).
    #[error("{role}: stopped because {why}{after}")]
    SessionGone {
        /// The role.
        role: &'static str,
        /// What happened to the session.
        why: String,
        /// Where the role left things (`; it ended in the safe state`, …).
        after: &'static str,
    },
    /// The logger's subscriber buffers overflowed.
    #[error(
        "logger: {0} messages were lost to subscriber buffer overflow (the logger fell behind); the log has gaps"
    )]
    Lost(u64),
    /// The live view could not start.
    #[error("live view: {0}")]
    Live(String),
    /// A role process could not be started.
    #[error("cannot {what}: {source}")]
    Spawn {
        /// What failed (`find the cdpr executable`, `start the plant process`).
        what: String,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The session did not start.
    #[error(transparent)]
    StartUp(#[from] StartUp),
    /// The session ran and failed.
    #[error("session finished with errors: {}", crate::run::joined(.0))]
    Failed(Vec<Failure>),
    /// A termination signal stopped the session.
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
}
