//! The report of a recorded session, from its MCAP log alone: its figures ([`analysis`]),
//! its plots ([`plots`]) and the log's check ([`validation`]).
//!
//! [`analyze`] reads a log written by `cdpr session` (any device, mode or controller) and
//! computes the summary that the session prints at its end; [`write_plots`] draws the path
//! against the targets, the commanded tensions against their bounds and the assistance;
//! [`validate`] reads every message back and checks the counts, the timestamps and the JSON
//! bodies against their channels' schemas.
//!
//! The JSON (`summary.json`) is in SI units (s, m or rad, N, µs where named); the table
//! shows positions in mm (planar devices) or degrees (the shoulder and the wrist).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cdpr_device::input::{LOG_LIMIT, shown};
use serde::Serialize;

use crate::logger::METADATA_NAME;
use crate::session_log::{LogError, LogReader};
use crate::topics::channel;

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The log could not be read.
    #[error(transparent)]
    Input(#[from] cdpr_device::input::InputError),
    /// The log is not an MCAP file, or its records cannot be read.
    #[error("{path}: {source}")]
    Log {
        /// The log (for display).
        path: String,
        /// The reader's reason.
        #[source]
        source: LogError,
    },
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] cdpr_device::output::OutputError),
    /// The summary could not be encoded.
    #[error("cannot encode the summary: {0}")]
    Json(#[from] serde_json::Error),
    /// No font for the plots' text.
    #[error("{0}")]
    Font(String),
    /// Drawing a plot failed.
    #[error("cannot draw {path}: {detail}")]
    Draw {
        /// The plot's file (for display).
        path: String,
        /// The backend's reason.
        detail: String,
    },
}

/// The result of a report's operations.
pub type Result<T, E = ReportError> = std::result::Result<T, E>;

/// A reader's error on the log at `path`.
fn log_error(path: &Path) -> impl FnOnce(LogError) -> ReportError {
    let path = shown(path);
    move |source| ReportError::Log { path, source }
}

/// The topics of a session log, in the logger's order.
const TOPICS: [&str; 7] = channel::ALL_NAMES;

/// Topics with one message per control period.
const PER_PERIOD: [&str; 4] = channel::PER_PERIOD_NAMES;

/// Reach tolerance of the planar devices (m).
const PLANAR_TOLERANCE_M: f64 = 0.005;
/// Reach tolerance of the angular devices (degrees).
const ANGULAR_TOLERANCE_DEG: f64 = 1.0;
/// Relative slack when checking tensions against their bounds.
const BOUND_SLACK: f64 = 1e-6;
/// Most violations listed by [`validate`] (all are counted).
const MAX_LISTED: usize = 100;
/// Most points per plotted series (longer ones are thinned, keeping each bucket's extremes).
const MAX_PLOT_POINTS: usize = 4000;

// ---------------------------------------------------------------------------------------
// Reading the log.

/// Reads a session log: a regular file of at most [`LOG_LIMIT`] bytes that starts with the
/// MCAP magic.
fn read_log(path: &Path) -> Result<Vec<u8>> {
    let data = cdpr_device::input::read_bytes(path, LOG_LIMIT, "a session log")?;
    crate::session_log::check_magic(&data).map_err(log_error(path))?;
    Ok(data)
}

/// The session's metadata record, from a scan of the log's top-level records.
fn read_metadata(data: &[u8]) -> Option<BTreeMap<String, String>> {
    crate::session_log::find_metadata(data, METADATA_NAME)
}

/// The session's UTC start (ns since the epoch) from the metadata: log time = start +
/// simulated time. 0 for a log that records none (written before the start was recorded).
fn start_of(meta: Option<&BTreeMap<String, String>>) -> u64 {
    meta.and_then(|m| m.get("start_ns"))
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
}

/// What the metadata record says about the session.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SessionInfo {
    /// cdpr version that wrote the log.
    pub version: Option<String>,
    /// Device name.
    pub device: Option<String>,
    /// Device file path (as given to the session).
    pub device_path: Option<String>,
    /// Device family (`planar`, `shao`, `wrist`), from the device file in the metadata.
    pub family: Option<String>,
    /// Pose coordinates of the device, with SI units.
    pub pose_coords: Vec<String>,
    /// Whether poses are angles (rad); otherwise positions (m).
    pub angular: bool,
    /// Scenario name.
    pub scenario: Option<String>,
    /// Scenario file path.
    pub scenario_path: Option<String>,
    /// High-level controller.
    pub controller: Option<String>,
    /// `realtime` or `lockstep`.
    pub mode: Option<String>,
    /// Control rate (Hz).
    pub rate_hz: Option<f64>,
    /// Seed.
    pub seed: Option<u64>,
    /// Requested simulated duration (s).
    pub duration_s: Option<f64>,
    /// The controller's lower tension bound (N).
    pub f_min_n: Option<f64>,
    /// The controller's upper tension bound (N).
    pub f_max_n: Option<f64>,
    /// The exercise's targets (SI).
    pub targets: Vec<Vec<f64>>,
}

impl SessionInfo {
    fn from_metadata(meta: Option<&BTreeMap<String, String>>, notes: &mut Vec<String>) -> Self {
        let Some(m) = meta else {
            notes.push(format!(
                "the log has no `{METADATA_NAME}` metadata record: device, bounds and targets unknown"
            ));
            return Self::default();
        };
        let text = |k: &str| m.get(k).filter(|s| !s.is_empty()).cloned();
        let num = |k: &str| m.get(k).and_then(|s| s.parse::<f64>().ok());
        let mut info = Self {
            version: text("version"),
            device: text("device"),
            device_path: text("device_path"),
            scenario: text("scenario"),
            scenario_path: text("scenario_path"),
            controller: text("controller"),
            mode: text("mode"),
            rate_hz: num("rate_hz"),
            seed: m.get("seed").and_then(|s| s.parse().ok()),
            duration_s: num("duration_s"),
            f_min_n: num("f_min_n"),
            f_max_n: num("f_max_n"),
            targets: m
                .get("targets")
                .and_then(|s| serde_json::from_str(s).ok())
                .unwrap_or_default(),
            ..Self::default()
        };
        let path = PathBuf::from(info.device_path.clone().unwrap_or_default());
        let device = match m.get("device_file").filter(|s| !s.is_empty()) {
            Some(file) => cdpr_device::device::Device::parse(file, &path)
                .map_err(|e| format!("the device file in the metadata does not parse ({e})")),
            None => {
                // An older or incomplete record: try the device file on disk, as given and
                // relative to the scenario's folder.
                let scenario_dir = info
                    .scenario_path
                    .as_deref()
                    .and_then(|p| Path::new(p).parent().map(Path::to_path_buf))
                    .unwrap_or_default();
                [path.clone(), scenario_dir.join(&path)]
                    .iter()
                    .find_map(|p| cdpr_device::device::Device::load(p).ok())
                    .inspect(|_| {
                        notes.push(format!(
                            "the metadata has no device file; read {} from disk",
                            path.display()
                        ));
                    })
                    .ok_or_else(|| "the metadata has no device file".to_string())
            }
        };
        match device {
            Ok(d) => {
                info.family = Some(d.model.family().to_string());
                info.angular = d.model.family() != "planar";
                info.pose_coords = d
                    .model
                    .pose_coords()
                    .iter()
                    .map(|c| format!("{} ({})", c.name, c.unit))
                    .collect();
            }
            Err(e) => notes.push(format!("{e}; assuming a planar device")),
        }
        info
    }

    fn is_lockstep(&self) -> bool {
        self.mode.as_deref() == Some("lockstep")
    }
}

/// Display units: mm for positions, degrees for angles.
#[derive(Clone, Copy, Debug)]
struct Units {
    angular: bool,
}

impl Units {
    fn show(self, si: f64) -> f64 {
        if self.angular {
            si.to_degrees()
        } else {
            si * 1e3
        }
    }
    fn unit(self) -> &'static str {
        if self.angular { "°" } else { "mm" }
    }
    fn si(self) -> &'static str {
        if self.angular { "rad" } else { "m" }
    }
    fn wrench(self) -> &'static str {
        if self.angular { "N·m" } else { "N" }
    }
    fn tolerance(self) -> f64 {
        if self.angular {
            ANGULAR_TOLERANCE_DEG.to_radians()
        } else {
            PLANAR_TOLERANCE_M
        }
    }
}

pub mod analysis;
pub mod plots;
pub mod validation;

pub use analysis::*;
pub use plots::*;
pub use validation::*;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_peaks_and_percentiles_use_nearest_rank() {
        let mut pts: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, 0.0)).collect();
        pts[5_001].1 = 9.0;
        let th = plots::thin(&pts, 100);
        assert!(th.len() <= 102);
        assert!(th.iter().any(|p| p.1 == 9.0));
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(analysis::percentile(&v, 0.5), Some(50.0));
        assert_eq!(analysis::percentile(&v, 0.99), Some(99.0));
        assert_eq!(analysis::percentile(&[], 0.5), None);
    }
}
