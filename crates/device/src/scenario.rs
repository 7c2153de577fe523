//! Scenario files (`scenarios/*.toml`): the device to simulate, the patient, the exercise
//! and plant options.
//!
//! Units follow the device files: SI with the unit in the key, angles in degrees
//! (`_deg`). The patient's force-like values are in N (planar devices) or N·m (Shao, wrist),
//! its stiffness in N/m or N·m/rad and its damping in N·s/m or N·m·s/rad. Unknown keys are
//! errors, and every range error names the file, the field, the value and the allowed
//! range; a device file that cannot be used is a [`FileError::Device`] naming both files.
//!
//! The values a scenario gives the simulator are in SI in [`PatientParams`],
//! [`PlantOptions`] and [`TensionSensor`]; the plants of `cdpr-sim` are built from them.
//!
//! ```toml
//! name = "centre-out-impaired"
//! device = "../devices/sophia4.toml"   # relative to this file
//! seed = 42
//! duration_s = 48.0
//! pretension_n = 5.0                   # optional: default f_min, or 2% of f_max if f_min = 0
//!
//! [patient]
//! impairment = 0.7                     # voluntary strength 1 − impairment
//! stiffness = 300.0
//! damping = 25.0
//! passive_damping = 2.0                # optional, default 0
//! spasticity = 0.0                     # optional velocity-dependent resistance, default 0
//! max_force = 30.0
//! reach_time_s = 1.5
//! dwell_s = 1.5
//! tremor_amplitude = 0.3               # optional tremor and noise, default 0
//! tremor_frequency_hz = 5.0
//! noise_std = 0.2
//! noise_bandwidth_hz = 10.0
//!
//! [exercise]
//! kind = "centre_out"                  # or "sequence" with targets_m / targets_deg
//! centre_m = [0.0, 0.0]                # centre_deg for the angular devices
//! radius_m = 0.10
//! count = 8
//! repetitions = 1                      # optional: the whole exercise this many times
//!
//! [plant]                              # optional, see PlantOptions
//! substeps = 10
//! coulomb_friction = 0.05
//! viscous_friction_ns_per_m = 0.5
//! [plant.tension_sensor]               # optional: fits tension sensors
//! noise_std_n = 0.2
//! bias_n = 0.5
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::device::{Device, Model, Workspace};
use crate::error::FileError;
use crate::input::excerpt;
use crate::validate::{Validator, closed, positive};

/// A validated scenario, in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Display name.
    pub name: String,
    /// Free-text description.
    pub description: String,
    /// The file it was read from.
    pub source: PathBuf,
    /// The device file, resolved.
    pub device_path: PathBuf,
    /// The device.
    pub device: Device,
    /// Seed of every random process.
    pub seed: u64,
    /// Suggested session length (s).
    pub duration: f64,
    /// Initial pretension of every cable (N).
    pub pretension: f64,
    /// The patient.
    pub patient: PatientParams,
    /// Starting pose (SI: m or rad).
    pub start: Vec<f64>,
    /// The exercise's targets in order (SI).
    pub targets: Vec<Vec<f64>>,
    /// Plant options (with `seed` set to the scenario's seed).
    pub options: PlantOptions,
}

/// Patient parameters (SI; "force" means N for planar devices and N·m otherwise, and
/// "stiffness" N/m or N·m/rad accordingly).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatientParams {
    /// Impairment in [0, 1]: the voluntary strength is `1 − impairment`.
    pub impairment: f64,
    /// Arm/hand stiffness about the intended point (N/m or N·m/rad).
    pub stiffness: f64,
    /// Arm/hand damping about the intended velocity (N·s/m or N·m·s/rad).
    pub damping: f64,
    /// Passive damping of the relaxed limb (N·s/m or N·m·s/rad).
    pub passive_damping: f64,
    /// Spasticity: velocity-dependent resistance of the impaired limb (N·s/m or
    /// N·m·s/rad), part of the force deficit; 0 in a healthy subject.
    pub spasticity: f64,
    /// Largest voluntary force of a healthy subject (N or N·m).
    pub max_force: f64,
    /// Duration of each minimum-jerk reach (s).
    pub reach_time: f64,
    /// Time spent at each target after the reach (s).
    pub dwell: f64,
    /// Tremor amplitude (N or N·m).
    pub tremor_amplitude: f64,
    /// Tremor frequency (Hz).
    pub tremor_frequency: f64,
    /// Standard deviation of the force noise (N or N·m).
    pub noise_std: f64,
    /// Corner frequency of the force noise (Hz).
    pub noise_bandwidth: f64,
}

impl PatientParams {
    /// Voluntary strength `1 − impairment`.
    pub fn strength(&self) -> f64 {
        1.0 - self.impairment
    }

    /// A healthy planar subject without tremor (useful defaults for tests).
    pub fn healthy_planar() -> Self {
        Self {
            impairment: 0.0,
            stiffness: 300.0,
            damping: 25.0,
            passive_damping: 2.0,
            spasticity: 0.0,
            max_force: 30.0,
            reach_time: 1.0,
            dwell: 0.5,
            tremor_amplitude: 0.0,
            tremor_frequency: 5.0,
            noise_std: 0.0,
            noise_bandwidth: 10.0,
        }
    }
}

/// Plant options that the device file does not give (SI). `Default` gives the values used
/// by the scenarios unless they override them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOptions {
    /// Smallest number of integrator substeps per control step (default 10). More are used
    /// automatically when the stiffest mode needs them (`λ·h ≤ 0.5`).
    pub substeps: u32,
    /// Planar: Coulomb friction coefficient μ of the end effector on the table
    /// (default 0.05); the normal force is `m g cos(tilt)`.
    pub coulomb_friction: f64,
    /// Planar: viscous friction of the end effector on the table (N·s/m, default 0.5).
    pub viscous_friction: f64,
    /// Planar: speed below which Coulomb friction is regularised, `μN v / √(v² + v_s²)`
    /// (m/s, default 1e-4; below it the handle creeps at most ~v_s under a sub-Coulomb force).
    pub stiction_velocity: f64,
    /// Shao and wrist: viscous damping at the joint (N·m·s/rad, default 0).
    pub joint_damping: f64,
    /// Shao: principal inertia of the arm about the shoulder centre in the arm frame
    /// (x along the arm); wrist: of the hand about the joint centre in the platform frame
    /// (z along the platform normal) (kg·m²). `None` derives it from the device's load
    /// (see each plant).
    pub body_inertia: Option<[f64; 3]>,
    /// Tension sensors, if fitted (default none).
    pub tension_sensor: Option<TensionSensor>,
    /// Cuts every cable (zero tension): for tests of the free body. Default false.
    pub detach_cables: bool,
    /// Seed of every random process of the plant (patient noise, sensor noise).
    pub seed: u64,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            substeps: 10,
            coulomb_friction: 0.05,
            viscous_friction: 0.5,
            stiction_velocity: 1e-4,
            joint_damping: 0.0,
            body_inertia: None,
            tension_sensor: None,
            detach_cables: false,
            seed: 0,
        }
    }
}

impl PlantOptions {
    /// Options without any friction or damping (for conservation tests).
    pub fn frictionless() -> Self {
        Self {
            coulomb_friction: 0.0,
            viscous_friction: 0.0,
            joint_damping: 0.0,
            ..Self::default()
        }
    }
}

/// Tension sensors on every cable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TensionSensor {
    /// Standard deviation of the white measurement noise (N).
    pub noise_std: f64,
    /// Constant offset added to every reading (N).
    pub bias: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default)]
    description: String,
    device: String,
    seed: i64,
    duration_s: f64,
    #[serde(default)]
    pretension_n: Option<f64>,
    patient: PatientFile,
    exercise: ExerciseFile,
    #[serde(default)]
    plant: Option<PlantFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PatientFile {
    impairment: f64,
    stiffness: f64,
    damping: f64,
    #[serde(default)]
    passive_damping: f64,
    #[serde(default)]
    spasticity: f64,
    max_force: f64,
    reach_time_s: f64,
    dwell_s: f64,
    #[serde(default)]
    tremor_amplitude: f64,
    #[serde(default)]
    tremor_frequency_hz: f64,
    #[serde(default)]
    noise_std: f64,
    #[serde(default = "default_bandwidth")]
    noise_bandwidth_hz: f64,
}

fn default_bandwidth() -> f64 {
    10.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExerciseFile {
    kind: String,
    centre_m: Option<Vec<f64>>,
    centre_deg: Option<Vec<f64>>,
    radius_m: Option<f64>,
    radius_deg: Option<f64>,
    count: Option<i64>,
    #[serde(default)]
    return_to_centre: Option<bool>,
    #[serde(default)]
    repetitions: Option<i64>,
    targets_m: Option<Vec<Vec<f64>>>,
    targets_deg: Option<Vec<Vec<f64>>>,
    start_m: Option<Vec<f64>>,
    start_deg: Option<Vec<f64>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PlantFile {
    substeps: Option<i64>,
    coulomb_friction: Option<f64>,
    viscous_friction_ns_per_m: Option<f64>,
    stiction_velocity_m_s: Option<f64>,
    joint_damping_nms_per_rad: Option<f64>,
    body_inertia_kgm2: Option<Vec<f64>>,
    tension_sensor: Option<SensorFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorFile {
    noise_std_n: f64,
    #[serde(default)]
    bias_n: f64,
}

impl Validator<'_> {
    fn patient(
        &self,
        p: &PatientFile,
        force: &'static str,
        stiff: &'static str,
        damp: &'static str,
    ) -> Result<PatientParams, FileError> {
        let (f, k, b) = (force, stiff, damp);
        Ok(PatientParams {
            impairment: self.num("patient.impairment", p.impairment, closed(0.0, 1.0))?,
            stiffness: self.num(
                "patient.stiffness",
                p.stiffness,
                closed(0.0, 1e5).with_unit(k),
            )?,
            damping: self.num("patient.damping", p.damping, closed(0.0, 1e4).with_unit(b))?,
            passive_damping: self.num(
                "patient.passive_damping",
                p.passive_damping,
                closed(0.0, 1e4).with_unit(b),
            )?,
            spasticity: self.num(
                "patient.spasticity",
                p.spasticity,
                closed(0.0, 1e4).with_unit(b),
            )?,
            max_force: self.num(
                "patient.max_force",
                p.max_force,
                closed(0.0, 1e4).with_unit(f),
            )?,
            reach_time: self.num(
                "patient.reach_time_s",
                p.reach_time_s,
                closed(0.001, 600.0).with_unit("s"),
            )?,
            dwell: self.num(
                "patient.dwell_s",
                p.dwell_s,
                closed(0.0, 600.0).with_unit("s"),
            )?,
            tremor_amplitude: self.num(
                "patient.tremor_amplitude",
                p.tremor_amplitude,
                closed(0.0, 1e3).with_unit(f),
            )?,
            tremor_frequency: self.num(
                "patient.tremor_frequency_hz",
                p.tremor_frequency_hz,
                closed(0.0, 100.0).with_unit("Hz"),
            )?,
            noise_std: self.num(
                "patient.noise_std",
                p.noise_std,
                closed(0.0, 1e3).with_unit(f),
            )?,
            noise_bandwidth: self.num(
                "patient.noise_bandwidth_hz",
                p.noise_bandwidth_hz,
                closed(0.001, 1e4).with_unit("Hz"),
            )?,
        })
    }

    fn plant(&self, p: &PlantFile, seed: u64) -> Result<PlantOptions, FileError> {
        let d = PlantOptions::default();
        let substeps = match p.substeps {
            Some(n) => self.int("plant.substeps", n, 1, 10_000)? as u32,
            None => d.substeps,
        };
        let body_inertia = match &p.body_inertia_kgm2 {
            Some(v) => {
                let i: [f64; 3] = v.as_slice().try_into().map_err(|_| {
                    self.range(
                        "plant.body_inertia_kgm2",
                        format!("{} numbers", v.len()),
                        "exactly 3 numbers (kg·m²)",
                    )
                })?;
                for (k, v) in i.iter().enumerate() {
                    self.num(
                        &format!("plant.body_inertia_kgm2[{k}]"),
                        *v,
                        closed(1e-9, 1e3).with_unit("kg·m²"),
                    )?;
                }
                Some(i)
            }
            None => None,
        };
        let tension_sensor = match &p.tension_sensor {
            Some(s) => Some(TensionSensor {
                noise_std: self.num(
                    "plant.tension_sensor.noise_std_n",
                    s.noise_std_n,
                    closed(0.0, 1e4).with_unit("N"),
                )?,
                bias: self.num(
                    "plant.tension_sensor.bias_n",
                    s.bias_n,
                    closed(-1e4, 1e4).with_unit("N"),
                )?,
            }),
            None => None,
        };
        Ok(PlantOptions {
            substeps,
            coulomb_friction: self.opt(
                "plant.coulomb_friction",
                p.coulomb_friction,
                d.coulomb_friction,
                closed(0.0, 2.0),
            )?,
            viscous_friction: self.opt(
                "plant.viscous_friction_ns_per_m",
                p.viscous_friction_ns_per_m,
                d.viscous_friction,
                closed(0.0, 1e4).with_unit("N·s/m"),
            )?,
            stiction_velocity: self.opt(
                "plant.stiction_velocity_m_s",
                p.stiction_velocity_m_s,
                d.stiction_velocity,
                closed(1e-6, 1.0).with_unit("m/s"),
            )?,
            joint_damping: self.opt(
                "plant.joint_damping_nms_per_rad",
                p.joint_damping_nms_per_rad,
                d.joint_damping,
                closed(0.0, 1e3).with_unit("N·m·s/rad"),
            )?,
            body_inertia,
            tension_sensor,
            detach_cables: false,
            seed,
        })
    }

    /// A pose in file units (`_m` or `_deg` by family) → SI, checked against the workspace.
    fn pose(
        &self,
        field: &str,
        v: &[f64],
        model: &Model,
        ws: &Workspace,
    ) -> Result<Vec<f64>, FileError> {
        let n = model.pose_coords().len();
        if v.len() != n {
            let names: Vec<&str> = model.pose_coords().iter().map(|c| c.name).collect();
            return Err(self.range(
                field,
                excerpt(&format!("{v:?}"), 80),
                format!("{n} values ({})", names.join(", ")),
            ));
        }
        let angular = !matches!(model, Model::Planar3(_) | Model::Planar4(_));
        let mut out = Vec::with_capacity(n);
        for (i, x) in v.iter().enumerate() {
            let r = if angular {
                closed(-180.0, 180.0).with_unit("deg")
            } else {
                closed(-100.0, 100.0).with_unit("m")
            };
            let x = self.num(&format!("{field}[{i}]"), *x, r)?;
            out.push(if angular { x.to_radians() } else { x });
        }
        let boxed = match ws {
            Workspace::Planar { x, y } => Some(([x[0], x[1]], [y[0], y[1]], 1.0, "m")),
            Workspace::Wrist { theta_x, theta_y } => Some((
                [theta_x[0], theta_x[1]],
                [theta_y[0], theta_y[1]],
                180.0 / core::f64::consts::PI,
                "deg",
            )),
            Workspace::Spherical { .. } | Workspace::PoseBox { .. } => None,
        };
        if let Some((bx, by, s, unit)) = boxed {
            for (i, b) in [bx, by].iter().enumerate() {
                let tol = 1e-9 * (b[1] - b[0]).abs();
                if out[i] < b[0] - tol || out[i] > b[1] + tol {
                    return Err(self.range(
                        &format!("{field}[{i}]"),
                        v[i],
                        format!(
                            "[{}, {}] {unit} (the device's workspace)",
                            b[0] * s,
                            b[1] * s
                        ),
                    ));
                }
            }
        }
        Ok(out)
    }

    fn exercise(
        &self,
        e: &ExerciseFile,
        device: &Device,
    ) -> Result<(Vec<f64>, Vec<Vec<f64>>), FileError> {
        let model = &device.model;
        let ws = &device.workspace;
        let angular = !matches!(model, Model::Planar3(_) | Model::Planar4(_));
        let (suffix, wrong) = if angular { ("deg", "m") } else { ("m", "deg") };
        let pick = |m: &Option<Vec<f64>>,
                    d: &Option<Vec<f64>>,
                    key: &str|
         -> Result<Option<Vec<f64>>, FileError> {
            let (right, other) = if angular { (d, m) } else { (m, d) };
            if other.is_some() {
                return Err(self.range(
                    &format!("exercise.{key}_{wrong}"),
                    "given",
                    format!(
                        "use `exercise.{key}_{suffix}` for a {} device",
                        model.family()
                    ),
                ));
            }
            Ok(right.clone())
        };
        let start = pick(&e.start_m, &e.start_deg, "start")?;
        match e.kind.as_str() {
            "centre_out" => {
                let centre = pick(&e.centre_m, &e.centre_deg, "centre")?.ok_or_else(|| {
                    self.range(
                        &format!("exercise.centre_{suffix}"),
                        "missing",
                        "a pose (required for centre_out)",
                    )
                })?;
                let c = self.pose(&format!("exercise.centre_{suffix}"), &centre, model, ws)?;
                let (rad, rfield) = if angular {
                    (e.radius_deg.map(f64::to_radians), "exercise.radius_deg")
                } else {
                    (e.radius_m, "exercise.radius_m")
                };
                let r = rad.ok_or_else(|| {
                    self.range(rfield, "missing", "a radius (required for centre_out)")
                })?;
                let r_file = if angular { r.to_degrees() } else { r };
                self.num(
                    rfield,
                    r_file,
                    if angular {
                        positive(180.0).with_unit("deg")
                    } else {
                        positive(10.0).with_unit("m")
                    },
                )?;
                let count = self.int("exercise.count", e.count.unwrap_or(8), 1, 64)? as usize;
                let back = e.return_to_centre.unwrap_or(true);
                let mut targets = Vec::new();
                for k in 0..count {
                    let a = core::f64::consts::TAU * k as f64 / count as f64;
                    let mut t = c.clone();
                    t[0] += r * a.cos();
                    t[1] += r * a.sin();
                    // Check in file units against the workspace.
                    let s = if angular {
                        180.0 / core::f64::consts::PI
                    } else {
                        1.0
                    };
                    let file: Vec<f64> = t.iter().map(|v| v * s).collect();
                    self.pose(
                        &format!("exercise (centre-out target {})", k + 1),
                        &file,
                        model,
                        ws,
                    )?;
                    targets.push(t);
                    if back {
                        targets.push(c.clone());
                    }
                }
                let start = match start {
                    Some(s) => self.pose(&format!("exercise.start_{suffix}"), &s, model, ws)?,
                    None => c,
                };
                Ok((start, targets))
            }
            "sequence" => {
                let list = if angular {
                    &e.targets_deg
                } else {
                    &e.targets_m
                };
                let list = list.as_ref().ok_or_else(|| {
                    self.range(
                        &format!("exercise.targets_{suffix}"),
                        "missing",
                        "a list of poses (required for sequence)",
                    )
                })?;
                if list.is_empty() || list.len() > 1000 {
                    return Err(self.range(
                        &format!("exercise.targets_{suffix}"),
                        format!("{} targets", list.len()),
                        "1 to 1000 targets",
                    ));
                }
                let mut targets = Vec::with_capacity(list.len());
                for (k, t) in list.iter().enumerate() {
                    targets.push(self.pose(
                        &format!("exercise.targets_{suffix}[{k}]"),
                        t,
                        model,
                        ws,
                    )?);
                }
                let start = match start {
                    Some(s) => self.pose(&format!("exercise.start_{suffix}"), &s, model, ws)?,
                    None => ws.centre(),
                };
                Ok((start, targets))
            }
            other => Err(self.range(
                "exercise.kind",
                format!("\"{}\"", excerpt(other, 40)),
                "\"centre_out\" or \"sequence\"",
            )),
        }
    }
}

impl Scenario {
    /// Reads and validates a scenario file and the device file it names (each a regular
    /// file of at most [`TOML_LIMIT`](crate::input::TOML_LIMIT) bytes).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, FileError> {
        let path = path.as_ref();
        let text = Self::read(path)?;
        let file: ScenarioFile = toml::from_str(&text).map_err(|e| Validator { path }.syntax(e))?;
        let device_path = path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join(&file.device);
        let device = Device::load(&device_path).map_err(|device| FileError::Device {
            path: path.to_path_buf(),
            device: Box::new(device),
        })?;
        Self::build(file, path, device_path, device)
    }

    /// Reads a scenario file's text (a regular file of at most [`TOML_LIMIT`](crate::input::TOML_LIMIT) bytes).
    pub fn read(path: &Path) -> Result<String, FileError> {
        crate::validate::read(path, "a scenario file")
    }

    /// Parses scenario text for an already loaded `device` (the `device` key is kept as
    /// written); `path` is only used in messages.
    pub fn parse(text: &str, path: &Path, device: Device) -> Result<Self, FileError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| Validator { path }.syntax(e))?;
        let device_path = PathBuf::from(&file.device);
        Self::build(file, path, device_path, device)
    }

    fn build(
        f: ScenarioFile,
        path: &Path,
        device_path: PathBuf,
        device: Device,
    ) -> Result<Self, FileError> {
        let v = Validator { path };
        if let Some(g) = device.model.general() {
            return Err(v.geometry(not_simulated(&device.name, g.family().name())));
        }
        let seed = v.int("seed", f.seed, 0, i64::MAX)? as u64;
        let duration = v.num(
            "duration_s",
            f.duration_s,
            positive(86_400.0).with_unit("s"),
        )?;
        let (fmin, fmax) = (device.tension.f_min, device.tension.f_max);
        let pretension = match f.pretension_n {
            Some(t) => v.num(
                "pretension_n",
                t,
                closed(0.0, fmax).with_unit("N (up to the device's f_max)"),
            )?,
            None if fmin > 0.0 => fmin,
            None => 0.02 * fmax,
        };
        let planar = matches!(device.model, Model::Planar3(_) | Model::Planar4(_));
        let patient = if planar {
            v.patient(&f.patient, "N", "N/m", "N·s/m")?
        } else {
            v.patient(&f.patient, "N·m", "N·m/rad", "N·m·s/rad")?
        };
        let (start, once) = v.exercise(&f.exercise, &device)?;
        let reps = v.int(
            "exercise.repetitions",
            f.exercise.repetitions.unwrap_or(1),
            1,
            1000,
        )? as usize;
        if once.len() * reps > 100_000 {
            return Err(v.range(
                "exercise.repetitions",
                reps,
                format!(
                    "at most {} for {} targets (100000 in all)",
                    100_000 / once.len().max(1),
                    once.len()
                ),
            ));
        }
        let targets: Vec<Vec<f64>> = (0..reps).flat_map(|_| once.iter().cloned()).collect();
        let options = v.plant(&f.plant.unwrap_or_default(), seed)?;
        Ok(Self {
            name: f.name,
            description: f.description,
            source: path.to_path_buf(),
            device_path,
            device,
            seed,
            duration,
            pretension,
            patient,
            start,
            targets,
            options,
        })
    }
}

/// The families a scenario (a simulated session) can use: those the simulator has plants
/// for.
pub const SIMULATED_FAMILIES: [&str; 3] = ["planar", "shao", "wrist"];

/// Why a device of a general family cannot be simulated.
pub fn not_simulated(device: &str, family: &str) -> String {
    format!(
        "device `{}` is a {family}: the simulator has no plant for this family yet; it simulates the {} families",
        crate::input::escape(device),
        SIMULATED_FAMILIES.join(", ")
    )
}
