//! `cdpr report`: the figures and plots of a recorded session, from its MCAP log alone.
//!
//! [`analyze`] reads a log written by `cdpr session` (any device, mode or controller) and
//! computes the summary that the session prints at its end; [`write_plots`] draws the path
//! against the targets, the commanded tensions against their bounds and the assistance;
//! [`validate`] reads every message back and checks the counts, the timestamps and the JSON
//! bodies against their channels' schemas.
//!
//! The JSON (`summary.json`) is in SI units (s, m or rad, N, µs where named); the table
//! shows positions in mm (planar devices) or degrees (the shoulder and the wrist).

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use cdpr_device::input::{LOG_LIMIT, escape, shown};
use clap::Args;
use cli::session_log::{LogError, LogReader};
use cli::topics::channel;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;
use serde_json::Value;

use crate::out::outln;
use crate::session::logger::METADATA_NAME;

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
// The command.

/// Options of `cdpr report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// The session log: an MCAP file written by `cdpr session` (a regular file of at most
    /// 4 GiB, starting with the MCAP magic). A damaged log is reported up to the damage,
    /// and the command then fails naming its byte offset; a log that was not closed (a
    /// killed session) is reported to its last complete chunk.
    pub file: PathBuf,
    /// Folder for summary.json and the plots; default: the MCAP's folder. Never a folder
    /// in /dev, /proc or /sys.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// Only check the log: read back every message and check the per-period counts against
    /// rate × simulated time, the monotonic log times, and every JSON body against its
    /// channel's schema. Writes nothing; exits non-zero on any violation.
    #[arg(long)]
    pub validate: bool,
    /// Print JSON on stdout (the summary, or with `--validate` the validation) instead of
    /// the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `cdpr report`.
pub fn run(a: &ReportArgs) -> Result<()> {
    if a.validate {
        let v = validate(&a.file)?;
        if a.json {
            outln!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            v.write(&mut std::io::stdout().lock())
                .map_err(crate::out::error)?;
        }
        if !v.ok {
            bail!(
                "{}: {} violation(s); the first: {}",
                shown(&a.file),
                v.violation_count,
                escape(v.violations.first().map_or("", String::as_str))
            );
        }
        return Ok(());
    }
    let report = analyze(&a.file)?;
    let out = match &a.out {
        Some(o) => o.clone(),
        None => match a.file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        },
    };
    // The folder is checked before anything is printed or written.
    crate::out::output_dir(&out)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        report
            .write_table(&mut std::io::stdout().lock())
            .map_err(crate::out::error)?;
    }
    let mut written = vec![write_summary(&report, &out)?];
    written.extend(write_plots(&report, &out)?);
    for w in written {
        let _ = writeln!(std::io::stderr(), "wrote {}", shown(&w));
    }
    if let Some(e) = &report.log_error {
        bail!(
            "{}: {e}; the report covers the {:.3} s of simulated time before it",
            shown(&a.file),
            report.simulated_s
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Reading the log.

/// Reads a session log: a regular file of at most [`LOG_LIMIT`] bytes that starts with the
/// MCAP magic.
fn read_log(path: &Path) -> Result<Vec<u8>> {
    let data = cdpr_device::input::read_bytes(path, LOG_LIMIT, "a session log")?;
    cli::session_log::check_magic(&data).map_err(|e| anyhow!("{}: {e}", shown(path)))?;
    Ok(data)
}

/// The session's metadata record, from a scan of the log's top-level records.
fn read_metadata(data: &[u8]) -> Option<BTreeMap<String, String>> {
    cli::session_log::find_metadata(data, METADATA_NAME)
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

// ---------------------------------------------------------------------------------------
// The report.

/// One reach of the exercise.
#[derive(Clone, Debug, Serialize)]
pub struct TargetResult {
    /// Movement index (from 0).
    pub movement: u64,
    /// Its target (SI).
    pub target: Vec<f64>,
    /// First status with this movement and its target (s).
    pub start_s: f64,
    /// Last status with this movement (s).
    pub end_s: f64,
    /// Whether the target error got below the tolerance.
    pub reached: bool,
    /// From the start to the first status within tolerance (s).
    pub time_to_reach_s: Option<f64>,
    /// Smallest target error (m or rad).
    pub min_error: f64,
    /// Target error at the end of the movement (m or rad).
    pub final_error: f64,
    /// Whether another movement followed (otherwise the session ended during this one).
    pub finished: bool,
}

/// Commanded tension of one cable.
#[derive(Clone, Debug, Serialize)]
pub struct CableTension {
    /// Cable number, from 1.
    pub cable: usize,
    /// Smallest commanded tension while the controller is active (N).
    pub min_n: f64,
    /// Largest commanded tension while the controller is active (N).
    pub max_n: f64,
}

/// A controller state change.
#[derive(Clone, Debug, Serialize)]
pub struct StateChange {
    /// Simulated time (s).
    pub t: f64,
    /// Previous state (empty for the first status).
    pub from: String,
    /// New state.
    pub to: String,
    /// Fault at that time (`none` when there is none).
    pub fault: String,
}

/// Round-trip latency, plant publish → command received (µs).
#[derive(Clone, Debug, Default, Serialize)]
pub struct RoundTrip {
    /// Periods with a measured round trip.
    pub samples: usize,
    /// Median (µs).
    pub p50: Option<f64>,
    /// 90th percentile (µs).
    pub p90: Option<f64>,
    /// 99th percentile (µs).
    pub p99: Option<f64>,
    /// 99.9th percentile (µs).
    pub p999: Option<f64>,
    /// Largest (µs).
    pub max: Option<f64>,
}

/// Time series kept for the plots (not serialised).
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Status time (s).
    pub t: Vec<f64>,
    /// Pose estimate (SI).
    pub pose: Vec<Vec<f64>>,
    /// Nominal (minimum-jerk) position (SI).
    pub desired: Vec<Vec<f64>>,
    /// Commanded tensions (N).
    pub tension: Vec<Vec<f64>>,
    /// Assistance magnitude.
    pub assistance: Vec<f64>,
    /// Learned (adaptive) assistance magnitude.
    pub learned: Vec<f64>,
}

/// Everything `cdpr report` says about a session.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The MCAP file.
    pub log: String,
    /// From the metadata record.
    pub session: SessionInfo,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Last log time (s of simulated time).
    pub simulated_s: f64,
    /// Control periods (status messages).
    pub periods: u64,
    /// Reach tolerance (m or rad).
    pub tolerance: f64,
    /// Unit of `tolerance`, the errors and the poses (`m` or `rad`).
    pub pose_unit: String,
    /// Reaches that got within tolerance.
    pub targets_reached: usize,
    /// Reaches in the log.
    pub targets_total: usize,
    /// Every reach.
    pub targets: Vec<TargetResult>,
    /// RMS of |pose − desired| over the Running periods (m or rad).
    pub rms_tracking_error: Option<f64>,
    /// Largest |pose − desired| over the Running periods (m or rad).
    pub max_tracking_error: Option<f64>,
    /// Running periods.
    pub running_periods: u64,
    /// Commanded tensions per cable (armed and running periods).
    pub tensions: Vec<CableTension>,
    /// Whether every commanded tension (armed and running) is within [f_min, f_max].
    pub tensions_within_bounds: Option<bool>,
    /// Commanded tensions outside [f_min, f_max] (count of cable-periods).
    pub tension_violations: u64,
    /// Share of the periods in each state (0..1).
    pub state_share: BTreeMap<String, f64>,
    /// Share of the periods in SafeHold (0..1).
    pub safe_hold_share: f64,
    /// Share of the periods in Fault (0..1).
    pub fault_share: f64,
    /// State changes in order.
    pub state_changes: Vec<StateChange>,
    /// Round trips (realtime only).
    pub round_trip_us: RoundTrip,
    /// Commands that arrived too late (realtime; null in lockstep).
    pub deadline_misses: Option<u64>,
    /// Deadline misses per plant step (realtime; null in lockstep).
    pub deadline_miss_share: Option<f64>,
    /// Periods in which the plant had lost the controller.
    pub controller_lost_periods: u64,
    /// Mean assistance magnitude (N or N·m).
    pub mean_assistance: f64,
    /// Largest assistance magnitude (N or N·m).
    pub peak_assistance: f64,
    /// Unit of the assistance (`N` or `N·m`).
    pub assistance_unit: String,
    /// Things the reader should know (missing metadata and the like).
    pub notes: Vec<String>,
    /// The damage that ended the reading (with its byte offset), if the log is corrupt;
    /// everything above covers what was read before it.
    pub log_error: Option<String>,
    /// The time series for the plots.
    #[serde(skip)]
    pub series: Series,
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        .unwrap_or_default()
}

/// The tracking error between a pose and the desired one: on the shoulder the geodesic angle
/// between the two arm rotations (its (α, β, γ) coordinates are polar-like: β is undefined at
/// α = 0, where coordinate differences mean nothing), elsewhere the Euclidean distance.
fn tracking_error(family: Option<&str>, pose: &[f64], desired: &[f64]) -> f64 {
    match (family, pose, desired) {
        (Some("shao"), &[a0, a1, a2], &[b0, b1, b2]) => cdpr_core::shao::geodesic_angle(
            &nalgebra::Vector3::new(a0, a1, a2),
            &nalgebra::Vector3::new(b0, b1, b2),
        ),
        _ => distance(pose, desired),
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Nearest-rank percentile of sorted values.
fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted.get(i).copied()
}

/// Reads a session log and computes its figures.
pub fn analyze(path: &Path) -> Result<Report> {
    let data = read_log(path)?;
    let mut notes = Vec::new();
    let meta = read_metadata(&data);
    let info = SessionInfo::from_metadata(meta.as_ref(), &mut notes);
    let start = start_of(meta.as_ref());
    let units = Units {
        angular: info.angular,
    };
    let tol = units.tolerance();

    let mut messages: BTreeMap<String, u64> = TOPICS.iter().map(|t| (t.to_string(), 0)).collect();
    let mut series = Series::default();
    let mut movements: BTreeMap<u64, TargetResult> = BTreeMap::new();
    let mut state_counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut changes: Vec<StateChange> = Vec::new();
    let mut last_state = String::new();
    let (mut track_sq, mut track_max, mut running) = (0.0f64, 0.0f64, 0u64);
    let mut tension_min: Vec<f64> = Vec::new();
    let mut tension_max: Vec<f64> = Vec::new();
    let mut tension_violations = 0u64;
    let mut rtt: Vec<f64> = Vec::new();
    let mut misses = 0u64;
    let mut lost = 0u64;
    let mut any_rtt = false;
    let mut simulated = 0.0f64;
    let mut periods = 0u64;
    let mut done_at: Option<f64> = None;

    let mut log_error = None;
    let stream = LogReader::new(&data).map_err(|e| anyhow!("{}: {e}", shown(path)))?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e @ LogError::Truncated { .. }) => {
                notes.push(format!("the log ends with an unreadable record ({e})"));
                break;
            }
            Err(e) => {
                notes.push(format!("{e}; the report covers what was read before it"));
                log_error = Some(e.to_string());
                break;
            }
        };
        let topic = m.channel.topic.as_str();
        let since_start = m.log_time.saturating_sub(start) as f64 * 1e-9;
        simulated = simulated.max(since_start);
        *messages.entry(topic.to_string()).or_default() += 1;
        let wanted = matches!(topic, "/controller/status" | "/plant/truth" | "/hmi/target");
        if !wanted {
            continue;
        }
        let Ok(v) = serde_json::from_slice::<Value>(&m.data) else {
            notes.push(format!("a {topic} message is not JSON"));
            continue;
        };
        let t = v["t"].as_f64().unwrap_or(since_start);
        match topic {
            "/controller/status" => {
                periods += 1;
                let state = v["state"].as_str().unwrap_or("unknown").to_string();
                *state_counts.entry(state.clone()).or_default() += 1;
                if state != last_state {
                    changes.push(StateChange {
                        t,
                        from: last_state.clone(),
                        to: state.clone(),
                        fault: v["fault"].as_str().unwrap_or("none").to_string(),
                    });
                    last_state.clone_from(&state);
                }
                let pose = f64s(&v["pose"]);
                let desired = f64s(&v["desired"]);
                let tension = f64s(&v["tension"]);
                if state == "running" && !desired.is_empty() {
                    let e = tracking_error(info.family.as_deref(), &pose, &desired);
                    if e.is_finite() {
                        track_sq += e * e;
                        track_max = track_max.max(e);
                        running += 1;
                    }
                }
                if matches!(state.as_str(), "armed" | "running") {
                    if tension_min.len() < tension.len() {
                        tension_min.resize(tension.len(), f64::INFINITY);
                        tension_max.resize(tension.len(), f64::NEG_INFINITY);
                    }
                    for (i, &f) in tension.iter().enumerate() {
                        tension_min[i] = tension_min[i].min(f);
                        tension_max[i] = tension_max[i].max(f);
                        let below = info
                            .f_min_n
                            .is_some_and(|lo| f < lo - BOUND_SLACK * lo.abs().max(1.0));
                        let above = info
                            .f_max_n
                            .is_some_and(|hi| f > hi + BOUND_SLACK * hi.abs().max(1.0));
                        if below || above || !f.is_finite() {
                            tension_violations += 1;
                        }
                    }
                }
                if let Some(mv) = v["movement"].as_u64()
                    && done_at.is_none_or(|d| t < d)
                {
                    let err = v["target_error"].as_f64().unwrap_or(f64::NAN);
                    let target = f64s(&v["target"]);
                    let fresh = || TargetResult {
                        movement: mv,
                        target: target.clone(),
                        start_s: t,
                        end_s: t,
                        reached: false,
                        time_to_reach_s: None,
                        min_error: f64::INFINITY,
                        final_error: f64::NAN,
                        finished: false,
                    };
                    let e = movements.entry(mv).or_insert_with(fresh);
                    // Before the HMI's first target arrives the controller holds the start
                    // pose as its target: the movement begins when its target is set.
                    if distance(&e.target, &target) > 1e-12 {
                        *e = fresh();
                    }
                    e.end_s = t;
                    if err.is_finite() {
                        e.min_error = e.min_error.min(err);
                        e.final_error = err;
                        if err < tol && !e.reached {
                            e.reached = true;
                            e.time_to_reach_s = Some(t - e.start_s);
                        }
                    }
                }
                series.t.push(t);
                series.pose.push(pose);
                series.desired.push(desired);
                series.tension.push(tension);
                series
                    .assistance
                    .push(v["assistance"].as_f64().unwrap_or(f64::NAN));
                series
                    .learned
                    .push(v["learned"].as_f64().unwrap_or(f64::NAN));
            }
            "/plant/truth" => {
                misses = misses.max(v["deadline_misses"].as_u64().unwrap_or(0));
                if v["controller_lost"].as_bool() == Some(true) {
                    lost += 1;
                }
                if let Some(r) = v["round_trip_us"].as_f64()
                    && r > 0.0
                {
                    any_rtt = true;
                    rtt.push(r);
                }
            }
            _ => {
                // /hmi/target: the reaches end when the exercise is done.
                if v["done"].as_bool() == Some(true) && done_at.is_none() {
                    done_at = Some(t);
                }
            }
        }
    }

    let steps = messages.get("/plant/truth").copied().unwrap_or(0);
    let mut targets: Vec<TargetResult> = movements.into_values().collect();
    let n = targets.len();
    for (i, r) in targets.iter_mut().enumerate() {
        r.finished = i + 1 < n;
        if !r.min_error.is_finite() {
            r.min_error = f64::NAN;
        }
    }
    rtt.sort_by(f64::total_cmp);
    let realtime = if info.mode.is_some() {
        !info.is_lockstep()
    } else {
        any_rtt
    };
    let share = |s: &str| {
        if periods == 0 {
            0.0
        } else {
            state_counts.get(s).copied().unwrap_or(0) as f64 / periods as f64
        }
    };
    let state_share: BTreeMap<String, f64> =
        state_counts.keys().map(|k| (k.clone(), share(k))).collect();
    let tensions: Vec<CableTension> = tension_min
        .iter()
        .zip(&tension_max)
        .enumerate()
        .map(|(i, (&lo, &hi))| CableTension {
            cable: i + 1,
            min_n: lo,
            max_n: hi,
        })
        .collect();
    let assist: Vec<f64> = series
        .assistance
        .iter()
        .copied()
        .filter(|a| a.is_finite())
        .collect();
    let mean_assistance = if assist.is_empty() {
        0.0
    } else {
        assist.iter().sum::<f64>() / assist.len() as f64
    };
    let peak_assistance = assist.iter().copied().fold(0.0, f64::max);
    if periods == 0 {
        notes.push("the log has no /controller/status messages".to_string());
    }
    Ok(Report {
        log: path.display().to_string(),
        messages,
        simulated_s: simulated,
        periods,
        tolerance: tol,
        pose_unit: units.si().to_string(),
        targets_reached: targets.iter().filter(|r| r.reached).count(),
        targets_total: targets.len(),
        targets,
        rms_tracking_error: (running > 0).then(|| (track_sq / running as f64).sqrt()),
        max_tracking_error: (running > 0).then_some(track_max),
        running_periods: running,
        tensions_within_bounds: (info.f_min_n.is_some() && info.f_max_n.is_some())
            .then_some(tension_violations == 0),
        tensions,
        tension_violations,
        safe_hold_share: share("safe-hold"),
        fault_share: share("fault"),
        state_share,
        state_changes: changes,
        round_trip_us: RoundTrip {
            samples: rtt.len(),
            p50: percentile(&rtt, 0.5),
            p90: percentile(&rtt, 0.9),
            p99: percentile(&rtt, 0.99),
            p999: percentile(&rtt, 0.999),
            max: rtt.last().copied(),
        },
        deadline_misses: realtime.then_some(misses),
        deadline_miss_share: (realtime && steps > 0).then(|| misses as f64 / steps as f64),
        controller_lost_periods: lost,
        mean_assistance,
        peak_assistance,
        assistance_unit: units.wrench().to_string(),
        notes,
        log_error,
        session: info,
        series,
    })
}

/// A string from the log for display (control characters escaped), or `unknown`.
fn or_unknown(s: Option<&String>) -> std::borrow::Cow<'_, str> {
    s.map_or(std::borrow::Cow::Borrowed("unknown"), |s| escape(s))
}

impl Report {
    fn units(&self) -> Units {
        Units {
            angular: self.session.angular,
        }
    }

    /// The plot titles: device, scenario and controller.
    fn title(&self) -> String {
        format!(
            "{} · {} · controller {}",
            or_unknown(self.session.device.as_ref()),
            or_unknown(self.session.scenario.as_ref()),
            or_unknown(self.session.controller.as_ref())
        )
    }

    /// Prints the summary as an aligned table on stdout; a write error is reported on
    /// stderr (the session's own summary goes on without its table).
    pub fn print_table(&self) {
        if let Err(e) = self.write_table(&mut std::io::stdout().lock()) {
            let _ = writeln!(std::io::stderr(), "cannot print the report table: {e}");
        }
    }

    /// Writes the summary as an aligned table. Strings from the log (names, states,
    /// faults) are written with their control characters escaped.
    pub fn write_table(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let u = self.units();
        let s = &self.session;
        let row = |w: &mut dyn Write, k: &str, v: String| writeln!(w, "  {k:<22} {v}");
        writeln!(
            w,
            "session report: {} on {}, controller {}, {} at {} Hz, seed {}",
            or_unknown(s.scenario.as_ref()),
            or_unknown(s.device.as_ref()),
            or_unknown(s.controller.as_ref()),
            or_unknown(s.mode.as_ref()),
            s.rate_hz.map_or("?".into(), |r| format!("{r}")),
            s.seed.map_or("?".into(), |r| r.to_string()),
        )?;
        row(w, "log", escape(&self.log).into_owned())?;
        row(
            w,
            "simulated",
            format!(
                "{:.3} s ({} plant steps, {} controller periods)",
                self.simulated_s,
                self.messages.get("/plant/truth").copied().unwrap_or(0),
                self.periods
            ),
        )?;
        let msgs: Vec<String> = self
            .messages
            .iter()
            .map(|(k, v)| format!("{} {v}", escape(k)))
            .collect();
        row(w, "messages", msgs.join(", "))?;
        row(
            w,
            "targets reached",
            format!(
                "{}/{} (tolerance {:.1} {})",
                self.targets_reached,
                self.targets_total,
                u.show(self.tolerance),
                u.unit()
            ),
        )?;
        if !self.targets.is_empty() {
            let un = u.unit();
            writeln!(
                w,
                "    {:>3}  {:>18}  {:>9}  {:>13}  {:>12}  {:>12}  result",
                "#",
                format!("target ({un})"),
                "start (s)",
                "to reach (s)",
                format!("min err ({un})"),
                format!("final ({un})"),
            )?;
            for r in &self.targets {
                let target: Vec<String> = r
                    .target
                    .iter()
                    .map(|x| format!("{:.1}", u.show(*x)))
                    .collect();
                let result = if r.reached {
                    "reached"
                } else if r.finished {
                    "not reached"
                } else {
                    "unfinished (log ended)"
                };
                writeln!(
                    w,
                    "    {:>3}  {:>18}  {:>9.3}  {:>13}  {:>12.2}  {:>12.2}  {result}",
                    r.movement + 1,
                    format!("({})", target.join(", ")),
                    r.start_s,
                    r.time_to_reach_s
                        .map_or("-".to_string(), |t| format!("{t:.3}")),
                    u.show(r.min_error),
                    u.show(r.final_error),
                )?;
            }
        }
        row(
            w,
            "RMS tracking error",
            match (self.rms_tracking_error, self.max_tracking_error) {
                (Some(r), Some(m)) => format!(
                    "{:.2} {} (max {:.2} {}) over {} running periods, pose vs nominal",
                    u.show(r),
                    u.unit(),
                    u.show(m),
                    u.unit(),
                    self.running_periods
                ),
                _ => "n/a (no running periods)".to_string(),
            },
        )?;
        let bounds = match (s.f_min_n, s.f_max_n) {
            (Some(lo), Some(hi)) => format!("bounds [{lo:.2}, {hi:.2}] N"),
            _ => "bounds unknown".to_string(),
        };
        let verdict = match self.tensions_within_bounds {
            Some(true) => "all within bounds".to_string(),
            Some(false) => format!("{} cable-periods OUT OF BOUNDS", self.tension_violations),
            None => "not checked".to_string(),
        };
        row(
            w,
            "commanded tension",
            format!("{bounds}; armed and running periods; {verdict}"),
        )?;
        if !self.tensions.is_empty() {
            writeln!(w, "    {:>5}  {:>9}  {:>9}", "cable", "min (N)", "peak (N)")?;
            for c in &self.tensions {
                writeln!(w, "    {:>5}  {:>9.2}  {:>9.2}", c.cable, c.min_n, c.max_n)?;
            }
        }
        let states: Vec<String> = self
            .state_share
            .iter()
            .map(|(k, v)| format!("{} {:.1} %", escape(k), v * 100.0))
            .collect();
        row(
            w,
            "time in state",
            format!(
                "safe-hold {:.2} %, fault {:.2} % ({})",
                self.safe_hold_share * 100.0,
                self.fault_share * 100.0,
                states.join(", ")
            ),
        )?;
        let r = &self.round_trip_us;
        let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.0}"));
        match self.deadline_misses {
            None => {
                row(w, "round trip", "n/a (lockstep)".to_string())?;
                row(w, "deadline misses", "n/a (lockstep)".to_string())?;
            }
            Some(m) => {
                row(
                    w,
                    "round trip",
                    format!(
                        "p50 {} µs, p99 {} µs, max {} µs over {} periods",
                        fmt(r.p50),
                        fmt(r.p99),
                        fmt(r.max),
                        r.samples
                    ),
                )?;
                row(
                    w,
                    "deadline misses",
                    format!(
                        "{m} ({:.3} % of plant steps)",
                        self.deadline_miss_share.unwrap_or(0.0) * 100.0
                    ),
                )?;
            }
        }
        if self.controller_lost_periods > 0 {
            row(
                w,
                "controller lost",
                format!("{} periods", self.controller_lost_periods),
            )?;
        }
        row(
            w,
            "assistance",
            format!(
                "mean {:.2} {}, peak {:.2} {}",
                self.mean_assistance,
                u.wrench(),
                self.peak_assistance,
                u.wrench()
            ),
        )?;
        row(
            w,
            "state changes",
            format!("{} (simulated time)", self.state_changes.len()),
        )?;
        for c in &self.state_changes {
            let from = if c.from.is_empty() { "start" } else { &c.from };
            let fault = if c.fault == "none" {
                String::new()
            } else {
                format!(" (fault: {})", c.fault)
            };
            writeln!(
                w,
                "    {:>9.3} s  {} -> {}{}",
                c.t,
                escape(from),
                escape(&c.to),
                escape(&fault)
            )?;
        }
        for n in &self.notes {
            writeln!(w, "  note: {}", escape(n))?;
        }
        Ok(())
    }
}

/// Writes `<out>/summary.json`; returns its path.
pub fn write_summary(report: &Report, out: &Path) -> Result<PathBuf> {
    crate::out::output_dir(out)?;
    let p = out.join("summary.json");
    crate::out::write_file(&p, serde_json::to_string_pretty(report)?.as_bytes())?;
    Ok(p)
}

// ---------------------------------------------------------------------------------------
// Plots.

/// Thins a time series to about `max` points, keeping each bucket's smallest and largest
/// value (so short peaks stay visible).
fn thin(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 4 {
        return points.to_vec();
    }
    let bucket = points.len().div_ceil(max / 2);
    let mut out = Vec::with_capacity(max + 2);
    for chunk in points.chunks(bucket) {
        let lo = chunk.iter().min_by(|a, b| a.1.total_cmp(&b.1));
        let hi = chunk.iter().max_by(|a, b| a.1.total_cmp(&b.1));
        if let (Some(&lo), Some(&hi)) = (lo, hi) {
            if lo.0 <= hi.0 {
                out.extend([lo, hi]);
            } else {
                out.extend([hi, lo]);
            }
        }
    }
    out
}

/// Every k-th point, so that about `max` remain (for paths, where order matters).
fn stride<T: Copy>(points: &[T], max: usize) -> Vec<T> {
    let k = points.len().div_ceil(max.max(1)).max(1);
    let mut v: Vec<T> = points.iter().step_by(k).copied().collect();
    if let Some(&last) = points.last()
        && k > 1
    {
        v.push(last);
    }
    v
}

/// Intervals of SafeHold or Fault (s), for shading.
fn bad_intervals(r: &Report) -> Vec<(f64, f64, bool)> {
    let mut out = Vec::new();
    let end = r.simulated_s;
    for (i, c) in r.state_changes.iter().enumerate() {
        let fault = c.to == "fault";
        if c.to == "safe-hold" || fault {
            let until = r.state_changes.get(i + 1).map_or(end, |n| n.t);
            out.push((c.t, until, fault));
        }
    }
    out
}

fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(v), a.1.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

type PlotErr<DB> = DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;

fn draw_path<DB: DrawingBackend>(r: &Report, root: &DrawingArea<DB, Shift>) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: PlotErr<DB>| anyhow!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let u = r.units();
    let xy = |p: &Vec<f64>| -> Option<(f64, f64)> {
        match p.as_slice() {
            [a, b, ..] => Some((u.show(*a), u.show(*b))),
            _ => None,
        }
    };
    let path: Vec<(f64, f64)> = r.series.pose.iter().filter_map(xy).collect();
    let desired: Vec<(f64, f64)> = r.series.desired.iter().filter_map(xy).collect();
    let mut targets: Vec<(f64, f64)> = r.session.targets.iter().filter_map(xy).collect();
    if targets.is_empty() {
        targets = r.targets.iter().filter_map(|t| xy(&t.target)).collect();
    }
    let all = || path.iter().chain(&desired).chain(&targets);
    let (x0, x1) = range(all().map(|p| p.0)).unwrap_or((-1.0, 1.0));
    let (y0, y1) = range(all().map(|p| p.1)).unwrap_or((-1.0, 1.0));
    let tol = u.show(r.tolerance);
    // Equal scales on both axes (the drawing is square), with a margin.
    let half = ((x1 - x0).max(y1 - y0) / 2.0 + tol) * 1.12 + 1e-9;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let names: Vec<String> = match r.session.pose_coords.as_slice() {
        [a, b, ..] => [a, b]
            .iter()
            .map(|c| {
                let name = c.split(' ').next().unwrap_or("");
                format!("{name} ({})", u.unit())
            })
            .collect(),
        _ => vec![format!("x ({})", u.unit()), format!("y ({})", u.unit())],
    };
    let mut c = ChartBuilder::on(root)
        .caption(
            format!("Path and targets: {}", r.title()),
            ("sans-serif", 18),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(names.first().cloned().unwrap_or_default())
        .y_desc(names.get(1).cloned().unwrap_or_default())
        .draw()
        .map_err(err)?;
    let grey = RGBColor(150, 150, 150);
    c.draw_series(LineSeries::new(
        stride(&desired, MAX_PLOT_POINTS),
        grey.stroke_width(1),
    ))
    .map_err(err)?
    .label("nominal (minimum jerk)")
    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey.stroke_width(1)));
    c.draw_series(LineSeries::new(
        stride(&path, MAX_PLOT_POINTS),
        BLUE.stroke_width(2),
    ))
    .map_err(err)?
    .label("pose estimate")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLUE.stroke_width(2)));
    // Tolerance circles around the targets, in data coordinates.
    let mut unique: Vec<(f64, f64)> = Vec::new();
    for t in &targets {
        if !unique
            .iter()
            .any(|q| (q.0 - t.0).abs() + (q.1 - t.1).abs() < 1e-9)
        {
            unique.push(*t);
        }
    }
    for t in &unique {
        let ring: Vec<(f64, f64)> = (0..=48)
            .map(|k| {
                let a = k as f64 / 48.0 * std::f64::consts::TAU;
                (t.0 + tol * a.cos(), t.1 + tol * a.sin())
            })
            .collect();
        c.draw_series(std::iter::once(PathElement::new(ring, RED.stroke_width(1))))
            .map_err(err)?;
    }
    c.draw_series(unique.iter().map(|t| Circle::new(*t, 5, RED.filled())))
        .map_err(err)?
        .label(format!(
            "targets (rings: tolerance {:.1} {})",
            tol,
            u.unit()
        ))
        .legend(|(x, y)| Circle::new((x + 9, y), 5, RED.filled()));
    for (i, t) in unique.iter().enumerate() {
        c.draw_series(std::iter::once(Text::new(
            format!("{}", i + 1),
            (t.0 + tol * 1.3, t.1 + tol * 1.3),
            ("sans-serif", 13),
        )))
        .map_err(err)?;
    }
    if let Some(&start) = path.first() {
        c.draw_series(std::iter::once(Circle::new(start, 5, GREEN.filled())))
            .map_err(err)?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 9, y), 5, GREEN.filled()));
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

const CABLE_COLOURS: [RGBColor; 4] = [RED, BLUE, GREEN, MAGENTA];

fn shade<DB: DrawingBackend>(
    r: &Report,
    c: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    y: (f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    for (a, b, fault) in bad_intervals(r) {
        let col = if fault {
            RGBColor(255, 160, 160)
        } else {
            RGBColor(255, 220, 150)
        };
        c.draw_series(std::iter::once(Rectangle::new(
            [(a, y.0), (b, y.1)],
            col.mix(0.5).filled(),
        )))
        .map_err(|e| anyhow!("plot: {e:?}"))?;
    }
    Ok(())
}

fn draw_tensions<DB: DrawingBackend>(r: &Report, root: &DrawingArea<DB, Shift>) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: PlotErr<DB>| anyhow!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let t_end = r.simulated_s.max(1e-3);
    let data_max = range(r.series.tension.iter().flatten().copied()).map_or(1.0, |x| x.1);
    let top = r.session.f_max_n.unwrap_or(data_max).max(data_max) * 1.1;
    let mut c = ChartBuilder::on(root)
        .caption(
            format!("Commanded tensions: {}", r.title()),
            ("sans-serif", 18),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, 0.0..top)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("simulated time (s); shaded: safe-hold (orange), fault (red)")
        .y_desc("commanded tension (N)")
        .draw()
        .map_err(err)?;
    shade(r, &mut c, (0.0, top))?;
    let cables = r.series.tension.iter().map(Vec::len).max().unwrap_or(0);
    for i in 0..cables {
        let col = CABLE_COLOURS[i % CABLE_COLOURS.len()];
        let pts: Vec<(f64, f64)> = r
            .series
            .t
            .iter()
            .zip(&r.series.tension)
            .filter_map(|(t, f)| f.get(i).map(|f| (*t, *f)))
            .collect();
        c.draw_series(LineSeries::new(
            thin(&pts, MAX_PLOT_POINTS),
            col.stroke_width(1),
        ))
        .map_err(err)?
        .label(format!("f{}", i + 1))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    for (name, bound) in [("f_min", r.session.f_min_n), ("f_max", r.session.f_max_n)] {
        if let Some(b) = bound {
            c.draw_series(DashedLineSeries::new(
                [(0.0, b), (t_end, b)],
                8,
                5,
                BLACK.stroke_width(1),
            ))
            .map_err(err)?;
            c.draw_series(std::iter::once(Text::new(
                format!("{name} = {b:.1} N"),
                (t_end * 0.01, b + top * 0.03),
                ("sans-serif", 13),
            )))
            .map_err(err)?;
        }
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

fn draw_assistance<DB: DrawingBackend>(r: &Report, root: &DrawingArea<DB, Shift>) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: PlotErr<DB>| anyhow!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let u = r.units();
    let t_end = r.simulated_s.max(1e-3);
    let hi = range(r.series.assistance.iter().chain(&r.series.learned).copied())
        .map_or(1.0, |x| x.1)
        .max(1e-3)
        * 1.1;
    let mut c = ChartBuilder::on(root)
        .caption(format!("Assistance: {}", r.title()), ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, 0.0..hi)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("simulated time (s); shaded: safe-hold (orange), fault (red)")
        .y_desc(format!("assistance magnitude ({})", u.wrench()))
        .draw()
        .map_err(err)?;
    shade(r, &mut c, (0.0, hi))?;
    let series: [(&str, &Vec<f64>, RGBColor); 2] = [
        ("assistance (total)", &r.series.assistance, BLACK),
        ("learned (adaptive part)", &r.series.learned, BLUE),
    ];
    for (name, values, col) in series {
        let pts: Vec<(f64, f64)> = r
            .series
            .t
            .iter()
            .zip(values)
            .filter(|(_, v)| v.is_finite())
            .map(|(t, v)| (*t, *v))
            .collect();
        c.draw_series(LineSeries::new(
            thin(&pts, MAX_PLOT_POINTS),
            col.stroke_width(1),
        ))
        .map_err(err)?
        .label(name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The three plots of a report.
#[derive(Clone, Copy, Debug)]
enum Plot {
    Path,
    Tensions,
    Assistance,
}

impl Plot {
    fn draw<DB: DrawingBackend>(self, r: &Report, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        match self {
            Plot::Path => draw_path(r, root),
            Plot::Tensions => draw_tensions(r, root),
            Plot::Assistance => draw_assistance(r, root),
        }
    }
}

/// Draws `<out>/{path,tensions,assistance}.{png,svg}`; returns the files written.
pub fn write_plots(report: &Report, out: &Path) -> Result<Vec<PathBuf>> {
    crate::out::output_dir(out)?;
    crate::plot::register_font()?;
    let plots: [(&str, (u32, u32), Plot); 3] = [
        ("path", (800, 800), Plot::Path),
        ("tensions", (1000, 600), Plot::Tensions),
        ("assistance", (1000, 500), Plot::Assistance),
    ];
    let mut written = Vec::new();
    for (name, size, plot) in plots {
        let png = out.join(format!("{name}.png"));
        crate::out::write_with(&png, |tmp| {
            plot.draw(report, &BitMapBackend::new(tmp, size).into_drawing_area())
                .with_context(|| format!("cannot draw {}", shown(&png)))
        })?;
        let svg = out.join(format!("{name}.svg"));
        crate::out::write_with(&svg, |tmp| {
            plot.draw(report, &SVGBackend::new(tmp, size).into_drawing_area())
                .with_context(|| format!("cannot draw {}", shown(&svg)))
        })?;
        written.extend([png, svg]);
    }
    Ok(written)
}

// ---------------------------------------------------------------------------------------
// Validation.

/// What was checked on one topic.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TopicCheck {
    /// Messages read.
    pub messages: u64,
    /// Bodies validated against the schema.
    pub schema_checked: u64,
    /// First log time (s).
    pub first_s: Option<f64>,
    /// Last log time (s).
    pub last_s: Option<f64>,
}

/// The result of [`validate`].
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    /// The MCAP file.
    pub log: String,
    /// Whether nothing was wrong.
    pub ok: bool,
    /// Messages read and checked.
    pub checked: u64,
    /// Per topic.
    pub topics: BTreeMap<String, TopicCheck>,
    /// Control rate (Hz) from the metadata.
    pub rate_hz: Option<f64>,
    /// Requested duration (s) from the metadata.
    pub duration_s: Option<f64>,
    /// Plant steps (highest /plant/sensors sequence number).
    pub steps: u64,
    /// Last /plant/sensors log time (s).
    pub simulated_s: f64,
    /// rate × simulated time.
    pub expected_steps: Option<f64>,
    /// Violations found (all of them).
    pub violation_count: u64,
    /// The first violations, described.
    pub violations: Vec<String>,
}

/// Schema keywords the validator understands (annotations included).
const KEYWORDS: [&str; 14] = [
    "type",
    "properties",
    "items",
    "required",
    "oneOf",
    "const",
    "minimum",
    "maximum",
    "description",
    "title",
    "$schema",
    "$id",
    "$comment",
    "contentEncoding",
];

/// Collects the keywords of `schema` that [`check_schema`] does not understand.
fn unsupported(schema: &Value, at: &str, out: &mut Vec<String>) {
    let Some(obj) = schema.as_object() else {
        out.push(format!("{at}: a schema must be an object"));
        return;
    };
    for (k, v) in obj {
        if !KEYWORDS.contains(&k.as_str()) {
            out.push(format!("{at}: unsupported schema keyword `{k}`"));
        }
        match k.as_str() {
            "properties" => match v.as_object() {
                Some(props) => {
                    for (name, s) in props {
                        unsupported(s, &format!("{at}.{name}"), out);
                    }
                }
                None => out.push(format!("{at}: `properties` must be an object")),
            },
            "items" => unsupported(v, &format!("{at}[]"), out),
            "oneOf" => match v.as_array() {
                Some(alternatives) => {
                    for (i, a) in alternatives.iter().enumerate() {
                        unsupported(a, &format!("{at}.oneOf[{i}]"), out);
                    }
                }
                None => out.push(format!("{at}: `oneOf` must be an array")),
            },
            _ => {}
        }
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_i64() || n.is_u64() => "integer",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

fn has_type(t: &str, v: &Value) -> bool {
    match t {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "null" => v.is_null(),
        "number" => v.is_number(),
        // JSON Schema: an integer is a number with a zero fractional part.
        "integer" => v.as_f64().is_some_and(|x| x.fract() == 0.0),
        _ => false,
    }
}

/// Checks `v` against the subset of JSON Schema the session uses (`type`, `properties`,
/// `items`, `required`); pushes one line per mismatch.
fn check_schema(schema: &Value, v: &Value, at: &str, out: &mut Vec<String>) {
    if let Some(t) = schema.get("type") {
        let ok = match t {
            Value::String(s) => has_type(s, v),
            Value::Array(a) => a.iter().any(|s| s.as_str().is_some_and(|s| has_type(s, v))),
            _ => false,
        };
        if !ok {
            out.push(format!("{at}: expected {t}, found {}", type_name(v)));
            return;
        }
    }
    if let Some(c) = schema.get("const")
        && !same_value(c, v)
    {
        out.push(format!("{at}: expected {c}, found {v}"));
        return;
    }
    if let Some(Value::Array(alternatives)) = schema.get("oneOf") {
        let matching = alternatives
            .iter()
            .filter(|a| {
                let mut e = Vec::new();
                check_schema(a, v, at, &mut e);
                e.is_empty()
            })
            .count();
        if matching != 1 {
            out.push(format!(
                "{at}: {v} matches {matching} of the `oneOf` alternatives (one expected)"
            ));
            return;
        }
    }
    if let (Some(lo), Some(x)) = (schema.get("minimum").and_then(Value::as_f64), v.as_f64())
        && x < lo
    {
        out.push(format!("{at}: {x} is below the minimum {lo}"));
    }
    if let (Some(hi), Some(x)) = (schema.get("maximum").and_then(Value::as_f64), v.as_f64())
        && x > hi
    {
        out.push(format!("{at}: {x} is above the maximum {hi}"));
    }
    if let (Some(Value::Array(req)), Value::Object(obj)) = (schema.get("required"), v) {
        for k in req.iter().filter_map(Value::as_str) {
            if !obj.contains_key(k) {
                out.push(format!("{at}: required property `{k}` is missing"));
            }
        }
    }
    if let (Some(Value::Object(props)), Value::Object(obj)) = (schema.get("properties"), v) {
        for (k, s) in props {
            if let Some(x) = obj.get(k) {
                check_schema(s, x, &format!("{at}.{k}"), out);
            }
        }
    }
    if let (Some(items), Value::Array(arr)) = (schema.get("items"), v) {
        for (i, x) in arr.iter().enumerate() {
            check_schema(items, x, &format!("{at}[{i}]"), out);
        }
    }
}

/// JSON equality with numbers compared by value (`1` equals `1.0`).
fn same_value(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

struct Violations {
    count: u64,
    list: Vec<String>,
}

impl Violations {
    fn push(&mut self, s: String) {
        self.count += 1;
        if self.list.len() < MAX_LISTED {
            self.list.push(s);
        }
    }
}

/// Reads back every message of a session log and checks it: the per-period topics each hold
/// one message per plant step (sequence numbers 1, 2, …) and the steps match rate ×
/// simulated time within one period; log times never go back, per channel and overall;
/// every body is JSON that validates against its channel's `jsonschema`; the summary's
/// statistics match what was read; the metadata record is there.
pub fn validate(path: &Path) -> Result<Validation> {
    let data = read_log(path)?;
    let mut bad = Violations {
        count: 0,
        list: Vec::new(),
    };
    let meta = read_metadata(&data);
    match &meta {
        None => bad.push(format!("no `{METADATA_NAME}` metadata record")),
        Some(m) => {
            for k in ["version", "device_file", "scenario_file", "rate_hz"] {
                if m.get(k).is_none_or(String::is_empty) {
                    bad.push(format!("the metadata record has no `{k}`"));
                }
            }
        }
    }
    let num = |k: &str| {
        meta.as_ref()
            .and_then(|m| m.get(k))
            .and_then(|s| s.parse::<f64>().ok())
    };
    let (rate, duration) = (num("rate_hz"), num("duration_s"));
    let start = start_of(meta.as_ref());
    if meta.as_ref().is_some_and(|m| !m.contains_key("start_ns")) {
        bad.push("the metadata record has no `start_ns` (the session's UTC start)".to_string());
    }

    let mut topics: BTreeMap<String, TopicCheck> = TOPICS
        .iter()
        .map(|t| (t.to_string(), TopicCheck::default()))
        .collect();
    let mut schemas: HashMap<u16, Option<Value>> = HashMap::new();
    let mut per_channel_last: HashMap<u16, u64> = HashMap::new();
    let mut per_channel_count: BTreeMap<u16, u64> = BTreeMap::new();
    let mut last_seq: HashMap<String, u64> = HashMap::new();
    let mut last_time = 0u64;
    let mut checked = 0u64;
    let mut steps = 0u64;
    let mut sensors_last = 0u64;
    let mut stream = LogReader::new(&data).map_err(|e| anyhow!("{}: {e}", shown(path)))?;
    let mut stopped = false;
    for m in stream.by_ref() {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                bad.push(format!("unreadable record after {checked} messages: {e}"));
                stopped = true;
                break;
            }
        };
        checked += 1;
        let ch = &m.channel;
        let topic = ch.topic.clone();
        let tc = topics.entry(topic.clone()).or_default();
        tc.messages += 1;
        if m.log_time < start {
            bad.push(format!(
                "{topic}: log time {} ns is before the session's start {start} ns",
                m.log_time
            ));
        }
        // Simulated time (s): log time less the session's start.
        let ts = m.log_time.saturating_sub(start) as f64 * 1e-9;
        tc.first_s.get_or_insert(ts);
        tc.last_s = Some(ts);
        *per_channel_count.entry(ch.id).or_default() += 1;
        if m.log_time < last_time {
            bad.push(format!(
                "{topic}: log time {} ns goes back from {last_time} ns (file order)",
                m.log_time
            ));
        }
        last_time = last_time.max(m.log_time);
        if let Some(prev) = per_channel_last.insert(ch.id, m.log_time)
            && m.log_time < prev
        {
            bad.push(format!(
                "{topic}: log time {} ns goes back from {prev} ns on its channel",
                m.log_time
            ));
        }
        let schema = schemas.entry(ch.id).or_insert_with(|| {
            if ch.message_encoding != "json" {
                bad.push(format!(
                    "{topic}: message encoding `{}`, not json",
                    ch.message_encoding
                ));
            }
            let Some(s) = &ch.schema else {
                bad.push(format!("{topic}: the channel has no schema"));
                return None;
            };
            if s.encoding != "jsonschema" {
                bad.push(format!(
                    "{topic}: schema encoding `{}`, not jsonschema",
                    s.encoding
                ));
                return None;
            }
            match serde_json::from_slice::<Value>(&s.data) {
                Ok(v) => {
                    let mut un = Vec::new();
                    unsupported(&v, &format!("schema {}", s.name), &mut un);
                    for l in crate::session::schema::lint(&v) {
                        un.push(format!("Foxglove cannot import the schema {}: {l}", s.name));
                    }
                    for u in un {
                        bad.push(format!("{topic}: {u}"));
                    }
                    Some(v)
                }
                Err(e) => {
                    bad.push(format!("{topic}: the schema {} is not JSON: {e}", s.name));
                    None
                }
            }
        });
        let body: Value = match serde_json::from_slice(&m.data) {
            Ok(v) => v,
            Err(e) => {
                bad.push(format!("{topic} at {ts:.6} s: the body is not JSON: {e}"));
                continue;
            }
        };
        if let Some(s) = schema {
            let mut errs = Vec::new();
            check_schema(s, &body, "$", &mut errs);
            for e in errs {
                bad.push(format!("{topic} at {ts:.6} s: {e}"));
            }
            tc.schema_checked += 1;
        }
        // The body's own time is the log time.
        if let Some(t) = body.get("t").and_then(Value::as_f64)
            && (t * 1e9 - m.log_time.saturating_sub(start) as f64).abs() > 1e3
        {
            bad.push(format!(
                "{topic}: body time {t} s differs from the log time {ts} s"
            ));
        }
        if PER_PERIOD.contains(&topic.as_str()) {
            let seq = body.get("seq").and_then(Value::as_u64).unwrap_or(0);
            let prev = last_seq.insert(topic.clone(), seq).unwrap_or(0);
            if seq != prev + 1 {
                bad.push(format!(
                    "{topic}: step {seq} follows step {prev} (every step must be logged once)"
                ));
            }
            if topic == channel::SENSORS.name {
                steps = steps.max(seq);
                sensors_last = m.log_time.saturating_sub(start);
            }
        }
    }
    for topic in PER_PERIOD {
        let n = topics.get(topic).map_or(0, |t| t.messages);
        if n != steps {
            bad.push(format!(
                "{topic}: {n} messages for {steps} plant steps (one per step expected)"
            ));
        }
    }
    for (topic, t) in &topics {
        if t.messages == 0 {
            bad.push(format!("{topic}: no messages"));
        }
    }
    let simulated = sensors_last as f64 * 1e-9;
    let expected = rate.map(|r| r * simulated);
    if let Some(e) = expected
        && (steps as f64 - e).abs() > 1.0
    {
        bad.push(format!(
            "{steps} plant steps, but rate × simulated time = {e:.1} (more than one period apart)"
        ));
    }
    // The summary section comes after the messages: read when the stream reached the end
    // (a log that stopped at damage has its violation already).
    match (stream.has_footer(), stream.statistics()) {
        _ if stopped => {}
        (true, stats) => {
            if let Some(stats) = stats {
                if stats.message_count != checked {
                    bad.push(format!(
                        "the summary counts {} messages, {checked} were read",
                        stats.message_count
                    ));
                }
                for (id, n) in &per_channel_count {
                    let s = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                    if s != *n {
                        bad.push(format!(
                            "channel {id}: the summary counts {s} messages, {n} were read"
                        ));
                    }
                }
            }
        }
        (false, _) => {
            bad.push("the log has no summary section (it was not closed)".to_string());
        }
    }
    Ok(Validation {
        log: path.display().to_string(),
        ok: bad.count == 0,
        checked,
        topics,
        rate_hz: rate,
        duration_s: duration,
        steps,
        simulated_s: simulated,
        expected_steps: expected,
        violation_count: bad.count,
        violations: bad.list,
    })
}

impl Validation {
    /// Writes the validation as text (strings from the log escaped).
    pub fn write(&self, w: &mut dyn Write) -> std::io::Result<()> {
        writeln!(
            w,
            "validation of {}: {} messages read, {}",
            escape(&self.log),
            self.checked,
            if self.ok {
                "no violations".to_string()
            } else {
                format!("{} VIOLATION(S)", self.violation_count)
            }
        )?;
        writeln!(
            w,
            "  {:<22} {:>9} {:>14} {:>12} {:>12}",
            "topic", "messages", "schema-checked", "first (s)", "last (s)"
        )?;
        let f = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        for (k, t) in &self.topics {
            writeln!(
                w,
                "  {:<22} {:>9} {:>14} {:>12} {:>12}",
                escape(k),
                t.messages,
                t.schema_checked,
                f(t.first_s),
                f(t.last_s)
            )?;
        }
        writeln!(
            w,
            "  plant steps {} over {:.3} s simulated; rate × time = {}",
            self.steps,
            self.simulated_s,
            self.expected_steps
                .map_or("unknown (no rate)".to_string(), |e| format!("{e:.1}"))
        )?;
        for v in &self.violations {
            writeln!(w, "  violation: {}", escape(v))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_schema_subset_catches_wrong_types_in_objects_and_arrays() {
        let schema = json!({"type": "object", "required": ["a"], "properties": {
            "a": {"type": "integer"}, "b": {"type": "array", "items": {"type": "number"}},
            "c": {"type": "object", "properties": {"d": {"type": "boolean"}}}}});
        let mut out = Vec::new();
        check_schema(
            &schema,
            &json!({"a": 3, "b": [1.5, 2], "c": {"d": true}}),
            "$",
            &mut out,
        );
        assert!(out.is_empty(), "{out:?}");
        check_schema(
            &schema,
            &json!({"a": 3.5, "b": [1.0, null], "c": {"d": 1}}),
            "$",
            &mut out,
        );
        assert_eq!(out.len(), 3, "{out:?}");
        out.clear();
        check_schema(&schema, &json!({"b": []}), "$", &mut out);
        assert_eq!(out, ["$: required property `a` is missing"]);
        let mut un = Vec::new();
        unsupported(&json!({"type": "string", "enum": ["x"]}), "s", &mut un);
        assert_eq!(un.len(), 1);
    }

    #[test]
    fn thinning_keeps_the_peaks_and_percentiles_use_nearest_rank() {
        let mut pts: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, 0.0)).collect();
        pts[5_001].1 = 9.0;
        let th = thin(&pts, 100);
        assert!(th.len() <= 102);
        assert!(th.iter().any(|p| p.1 == 9.0));
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), Some(50.0));
        assert_eq!(percentile(&v, 0.99), Some(99.0));
        assert_eq!(percentile(&[], 0.5), None);
    }
}
