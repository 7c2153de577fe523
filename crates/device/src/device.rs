//! Device files (`devices/*.toml`): parsing, validation and a family-independent view of a
//! device (kinematics with run-time dimensions, pose and wrench parsing).
//!
//! Units in device files are SI with the unit in the key (`_m`, `_n`, `_nm`, `_kg`,
//! `_kgm2`, `_s`); angles are the only exception and are marked `_deg`. Everything is
//! converted to SI radians on load. Unknown keys are errors, and every range error names
//! the file, the field, the value and the allowed range (a [`FileError`]).
//! Beyond the ranges, a device is checked for consistency (the winch reaches `f_max`, the
//! sections fit the family) and for a structure matrix W of full rank somewhere in its
//! workspace; no tension solver is run.

use std::path::{Path, PathBuf};

use cdpr_core::fk::{FkError, FkSettings};
use cdpr_core::nalgebra::{SVector, Vector3};
use cdpr_core::planar::{Exit, MAX_TILT, PlanarRobot, Sophia3, Sophia4};
use cdpr_core::pose::Convention;
use cdpr_core::pulley::{Anchor, Pulley};
use cdpr_core::shao::{ShaoExo, ShaoParams};
use cdpr_core::wrist::{Wrist, WristParams};
use cdpr_core::{CableRobot, DesignError, Kinematics, ModelError};
use serde::{Deserialize, Serialize};

use crate::error::FileError;
use crate::input::{Num, excerpt};
use crate::sampling::{SampleGrid, ShaoReading};
use crate::validate::{Range, Validator, closed, positive};

mod control;
mod general;

pub use control::{AdaptiveGains, Control, Saturation, StopGains, TunnelGains};
pub use general::{Family, General};

/// Lower and upper cable tension bounds (N).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TensionBounds {
    /// Smallest tension the controller may command (keeps cables taut) (N).
    pub f_min: f64,
    /// Largest tension the controller may command (N).
    pub f_max: f64,
}

/// The winch on every cable (all cables of a device are identical).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Winch {
    /// Free text: the motor type.
    pub motor: String,
    /// Rated continuous torque at the drum (N·m).
    pub rated_torque: f64,
    /// Drum (pulley) radius (m).
    pub drum_radius: f64,
    /// Encoder pulses per revolution of the drum.
    pub encoder_ppr: u32,
    /// Rotor plus drum inertia about the drum axis (kg·m²).
    pub inertia: f64,
    /// Time constant of the motor's current loop (s).
    pub current_loop_tau: f64,
    /// Viscous friction at the drum (N·m·s/rad).
    pub viscous_friction: f64,
}

impl Winch {
    /// Largest tension the winch can hold at rated torque (N).
    pub fn max_tension(&self) -> f64 {
        self.rated_torque / self.drum_radius
    }

    /// Cable length per encoder count (m).
    pub fn length_per_count(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.drum_radius / f64::from(self.encoder_ppr)
    }
}

/// The cable itself.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cable {
    /// Free text: the material.
    pub material: String,
    /// Diameter (m).
    pub diameter: f64,
    /// Axial rigidity E·A (N): a cable of length L has stiffness E·A / L.
    pub axial_stiffness: f64,
    /// Damping ratio of each cable's longitudinal mode (dimensionless).
    pub damping_ratio: f64,
}

/// The gearmotor and ball screw that move Sophia-3's lower pulley block.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SliderDrive {
    /// Free text: the motor type.
    pub motor: String,
    /// Rated output torque of the gearmotor (N·m).
    pub rated_torque: f64,
    /// Ball-screw lead (m per revolution).
    pub screw_lead: f64,
    /// Largest speed of the gearmotor output (rad/s).
    pub max_speed: f64,
    /// Mass of the moving block (kg).
    pub block_mass: f64,
}

/// The device's working region, in SI.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Workspace {
    /// A rectangle on the table (m).
    Planar {
        /// x range (m).
        x: [f64; 2],
        /// y range (m).
        y: [f64; 2],
    },
    /// Shao's main workspace: a spherical surface whose horizontal and side projections
    /// have the given central angles (rad).
    Spherical {
        /// Central angle of the horizontal projection (rad).
        horizontal: f64,
        /// Central angle of the side projection (rad).
        side: f64,
    },
    /// A box of the two wrist angles (rad).
    Wrist {
        /// θx range (rad).
        theta_x: [f64; 2],
        /// θy range (rad).
        theta_y: [f64; 2],
    },
    /// A box of every pose coordinate (the general families), in SI: m for positions, rad
    /// for angles, in the pose's order.
    PoseBox {
        /// Lower end of each coordinate's range.
        lower: Vec<f64>,
        /// Upper end of each coordinate's range.
        upper: Vec<f64>,
    },
}

/// The kinematic model of a device: the papers' families, or one of the general families.
#[derive(Clone, Copy, Debug, PartialEq)]
// The general models hold up to 12 anchors with pulleys; a `Model` is copied rarely (once
// per loaded device and role), never in a loop.
#[allow(clippy::large_enum_variant)]
pub enum Model {
    /// Planar point mass with 3 cables (Sophia-3).
    Planar3(Sophia3),
    /// Planar point mass with 4 cables (Sophia-4).
    Planar4(Sophia4),
    /// The Shao shoulder exoskeleton.
    Shao(ShaoExo),
    /// The Sanjuan wrist.
    Wrist(Wrist),
    /// A spatial point mass, a planar rigid body or a spatial rigid body, with 4 to 12
    /// cables (`family = "point-mass" | "planar-body" | "spatial-body"`).
    General(General),
}

/// A device: its model plus everything a controller and a plant need to know.
#[derive(Clone, Debug, PartialEq)]
pub struct Device {
    /// Display name.
    pub name: String,
    /// Free-text description, including where the numbers come from.
    pub description: String,
    /// The file it was read from, if any.
    pub source: Option<PathBuf>,
    /// The kinematic model.
    pub model: Model,
    /// Tension bounds.
    pub tension: TensionBounds,
    /// Winch data (every cable).
    pub winch: Winch,
    /// Cable data.
    pub cable: Cable,
    /// Sophia-3's moving block drive, if the device has one.
    pub slider_drive: Option<SliderDrive>,
    /// The working region.
    pub workspace: Workspace,
    /// How the controller drives the device (the `[control]` section, with the family's
    /// defaults for what it leaves out).
    pub control: Control,
}

/// Family-independent kinematics (run-time dimensions), for printing and tools.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DynKinematics {
    /// Pose in SI units.
    pub pose: Vec<f64>,
    /// Cable lengths (m).
    pub lengths: Vec<f64>,
    /// Unit directions from the end effector toward the frame.
    pub directions: Vec<[f64; 3]>,
    /// Frame-side exits, world frame (m).
    pub base_points: Vec<[f64; 3]>,
    /// End-effector attachment points, world frame (m).
    pub platform_points: Vec<[f64; 3]>,
    /// Structure matrix W, row by row (DOF rows, one column per cable).
    pub structure: Vec<Vec<f64>>,
    /// Gravity (nominal load) wrench acting on the end effector, in W's units.
    pub gravity_wrench: Vec<f64>,
}

fn to_dyn<const N: usize, const M: usize>(
    q: &SVector<f64, N>,
    k: &Kinematics<N, M>,
    g: &SVector<f64, N>,
) -> DynKinematics {
    let pt = |v: &Vector3<f64>| [v.x, v.y, v.z];
    DynKinematics {
        pose: q.iter().copied().collect(),
        lengths: k.lengths.iter().copied().collect(),
        directions: k.directions.iter().map(pt).collect(),
        base_points: k.base_points.iter().map(pt).collect(),
        platform_points: k.platform_points.iter().map(pt).collect(),
        structure: k
            .structure
            .row_iter()
            .map(|r| r.iter().copied().collect())
            .collect(),
        gravity_wrench: g.iter().copied().collect(),
    }
}

fn dyn_of<const N: usize, const M: usize, R: CableRobot<N, M>>(
    r: &R,
    q: &[f64],
) -> Result<DynKinematics, ModelError> {
    let q = SVector::<f64, N>::from_iterator(q.iter().copied());
    let k = r.kinematics(&q)?;
    let g = r.gravity_wrench(&q)?;
    Ok(to_dyn(&q, &k, &g))
}

/// One coordinate of a family's pose or wrench: its name, SI unit and CLI unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coord {
    /// Name without unit (`x`, `alpha`, `tx`).
    pub name: &'static str,
    /// Whether the SI value is an angle (rad; given in degrees on the command line).
    pub angle: bool,
    /// SI unit of the value (`m`, `rad`, `N`, `N·m`).
    pub unit: &'static str,
    /// Whether the coordinate may be left out (it is then 0).
    pub optional: bool,
    /// Largest magnitude accepted, in CLI units (∞: any finite value).
    pub limit: f64,
}

const fn c(name: &'static str, angle: bool, unit: &'static str, optional: bool) -> Coord {
    Coord {
        name,
        angle,
        unit,
        optional,
        limit: f64::INFINITY,
    }
}

/// A planar position: within the frame's coordinate range (the exits' range, 100 m), so
/// that cable lengths and their squares stay far from overflow.
const fn planar(name: &'static str) -> Coord {
    Coord {
        limit: cdpr_core::planar::MAX_COORD,
        ..c(name, false, "m", false)
    }
}

const PLANAR_POSE: [Coord; 2] = [planar("x"), planar("y")];
const SHAO_POSE: [Coord; 3] = [
    c("alpha", true, "rad", false),
    c("beta", true, "rad", false),
    c("gamma", true, "rad", true),
];
const WRIST_POSE: [Coord; 2] = [
    c("theta_x", true, "rad", false),
    c("theta_y", true, "rad", false),
];
/// A spatial position: within the anchors' coordinate range (±100 m).
const fn spatial(name: &'static str) -> Coord {
    Coord {
        limit: cdpr_core::pulley::MAX_COORD,
        ..c(name, false, "m", false)
    }
}

const POINT_MASS_POSE: [Coord; 3] = [spatial("x"), spatial("y"), spatial("z")];
const PLANAR_BODY_POSE: [Coord; 3] = [spatial("x"), spatial("y"), c("phi", true, "rad", false)];
const SPATIAL_BODY_POSE: [Coord; 6] = [
    spatial("x"),
    spatial("y"),
    spatial("z"),
    c("rx", true, "rad", false),
    c("ry", true, "rad", false),
    c("rz", true, "rad", false),
];
const POINT_MASS_WRENCH: [Coord; 3] = [
    c("fx", false, "N", false),
    c("fy", false, "N", false),
    c("fz", false, "N", false),
];
const PLANAR_BODY_WRENCH: [Coord; 3] = [
    c("fx", false, "N", false),
    c("fy", false, "N", false),
    c("mz", false, "N·m", false),
];
const SPATIAL_BODY_WRENCH: [Coord; 6] = [
    c("fx", false, "N", false),
    c("fy", false, "N", false),
    c("fz", false, "N", false),
    c("mx", false, "N·m", false),
    c("my", false, "N·m", false),
    c("mz", false, "N·m", false),
];
const PLANAR_WRENCH: [Coord; 2] = [c("fx", false, "N", false), c("fy", false, "N", false)];
const SHAO_WRENCH: [Coord; 3] = [
    c("tx", false, "N·m", false),
    c("ty", false, "N·m", false),
    c("tz", false, "N·m", false),
];
const WRIST_WRENCH: [Coord; 2] = [c("tx", false, "N·m", false), c("ty", false, "N·m", false)];

/// Longest excerpt of an input quoted in a [`VectorParseError`] (characters).
const QUOTE: usize = 80;

/// Why a pose or wrench string was rejected. Inputs are quoted as short, escaped excerpts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VectorParseError {
    /// A value is not a number.
    #[error("`{text}` is not a number (in {what} `{input}`)")]
    NotANumber {
        /// pose or wrench.
        what: &'static str,
        /// The whole input (an excerpt).
        input: String,
        /// The offending token (an excerpt).
        text: String,
    },
    /// A value is NaN or infinite.
    #[error("{what} coordinate `{name}` = {text} is not finite; allowed: any finite number")]
    NotFinite {
        /// pose or wrench.
        what: &'static str,
        /// Coordinate name.
        name: String,
        /// The offending token (an excerpt).
        text: String,
    },
    /// A value is finite but beyond the coordinate's range.
    #[error("{what} coordinate `{name}` = {value} {unit} is out of range; allowed: [{}, {}] {unit}", Num(-*.limit), Num(*.limit))]
    Range {
        /// pose or wrench.
        what: &'static str,
        /// Coordinate name.
        name: &'static str,
        /// The value, in CLI units.
        value: Num,
        /// The largest magnitude allowed, in CLI units.
        limit: f64,
        /// The CLI unit.
        unit: &'static str,
    },
    /// A field between separators is empty (`10,,5`).
    #[error("{what} `{input}`: value {position} is empty; give one number per field")]
    Empty {
        /// pose or wrench.
        what: &'static str,
        /// The whole input (an excerpt).
        input: String,
        /// Which field (from 1).
        position: usize,
    },
    /// Wrong number of values.
    #[error("{what} `{input}` has {got} values; this device needs {expected}: {names}")]
    Count {
        /// pose or wrench.
        what: &'static str,
        /// The whole input (an excerpt).
        input: String,
        /// Number of values given.
        got: usize,
        /// Allowed count, e.g. `2` or `2 or 3`.
        expected: String,
        /// The coordinates with their units.
        names: String,
    },
    /// A `key=value` key is not a coordinate of this device.
    #[error("unknown {what} key `{key}`; allowed keys: {allowed}")]
    UnknownKey {
        /// pose or wrench.
        what: &'static str,
        /// The offending key (an excerpt).
        key: String,
        /// The allowed keys.
        allowed: String,
    },
    /// A required coordinate is missing, or one is given twice.
    #[error("{what} `{input}`: {problem}")]
    Keys {
        /// pose or wrench.
        what: &'static str,
        /// The whole input (an excerpt).
        input: String,
        /// What is wrong.
        problem: String,
    },
}

fn cli_unit(c: &Coord) -> &'static str {
    if c.angle { "deg" } else { c.unit }
}

fn key_names(coords: &[Coord]) -> String {
    coords
        .iter()
        .map(|c| {
            let k = if c.angle {
                format!("{0}_deg|{0}_rad", c.name)
            } else {
                format!("{}_{}", c.name, key_unit(c.unit))
            };
            if c.optional { format!("[{k}]") } else { k }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn key_unit(u: &str) -> &str {
    match u {
        "N·m" => "nm",
        "N" => "n",
        other => other,
    }
}

/// Parses `"a,b[,c]"` (CLI units: m, N, N·m, and degrees for angles) or
/// `"name_unit=value,..."` into SI values.
///
/// Fields are separated by `,` or `;` (an empty field is an error), or, when neither
/// appears, by white space.
pub fn parse_vector(
    what: &'static str,
    coords: &[Coord],
    input: &str,
) -> Result<Vec<f64>, VectorParseError> {
    let quoted = || excerpt(input, QUOTE);
    let tokens: Vec<&str> = if input.contains([',', ';']) {
        input.split([',', ';']).map(str::trim).collect()
    } else {
        input.split_whitespace().collect()
    };
    if let Some(k) = tokens.iter().position(|t| t.is_empty()) {
        return Err(VectorParseError::Empty {
            what,
            input: quoted(),
            position: k + 1,
        });
    }
    // `v` in CLI units; the range is checked in those units too.
    let number = |c: &Coord, name: &str, t: &str| -> Result<f64, VectorParseError> {
        let v: f64 = t.parse().map_err(|_| VectorParseError::NotANumber {
            what,
            input: quoted(),
            text: excerpt(t, QUOTE),
        })?;
        if !v.is_finite() {
            return Err(VectorParseError::NotFinite {
                what,
                name: excerpt(name, QUOTE),
                text: excerpt(t, QUOTE),
            });
        }
        if v.abs() > c.limit {
            return Err(VectorParseError::Range {
                what,
                name: c.name,
                value: Num(v),
                limit: c.limit,
                unit: cli_unit(c),
            });
        }
        Ok(v)
    };
    let required = coords.iter().filter(|c| !c.optional).count();
    let keyed = tokens.iter().any(|t| t.contains('='));
    let mut out = vec![0.0; coords.len()];
    if !keyed {
        if tokens.len() < required || tokens.len() > coords.len() {
            return Err(VectorParseError::Count {
                what,
                input: quoted(),
                got: tokens.len(),
                expected: if required == coords.len() {
                    required.to_string()
                } else {
                    format!("{required} or {}", coords.len())
                },
                names: coords
                    .iter()
                    .map(|c| format!("{} ({})", c.name, cli_unit(c)))
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        for ((t, c), o) in tokens.iter().zip(coords).zip(out.iter_mut()) {
            let v = number(c, c.name, t)?;
            *o = if c.angle { v.to_radians() } else { v };
        }
        return Ok(out);
    }
    let mut seen = vec![false; coords.len()];
    for t in &tokens {
        let Some((k, v)) = t.split_once('=') else {
            return Err(VectorParseError::Keys {
                what,
                input: quoted(),
                problem: format!(
                    "`{}` has no `=`; use all `key=value` or all plain numbers",
                    excerpt(t, QUOTE)
                ),
            });
        };
        let k = k.trim();
        let found = coords.iter().enumerate().find_map(|(i, c)| {
            if c.angle {
                if k == format!("{}_deg", c.name) {
                    Some((i, true))
                } else if k == format!("{}_rad", c.name) {
                    Some((i, false))
                } else {
                    None
                }
            } else if k == format!("{}_{}", c.name, key_unit(c.unit)) {
                Some((i, false))
            } else {
                None
            }
        });
        let Some((i, deg)) = found else {
            return Err(VectorParseError::UnknownKey {
                what,
                key: excerpt(k, QUOTE),
                allowed: key_names(coords),
            });
        };
        if seen[i] {
            return Err(VectorParseError::Keys {
                what,
                input: quoted(),
                problem: format!("`{k}` is given twice"),
            });
        }
        seen[i] = true;
        let x = number(&coords[i], k, v.trim())?;
        out[i] = if deg { x.to_radians() } else { x };
    }
    if let Some(c) = coords.iter().zip(&seen).find(|(c, s)| !c.optional && !**s) {
        return Err(VectorParseError::Keys {
            what,
            input: quoted(),
            problem: format!(
                "`{}` is missing (allowed keys: {})",
                c.0.name,
                key_names(coords)
            ),
        });
    }
    Ok(out)
}

impl Model {
    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        self.wrench_coords().len()
    }

    /// Number of cables.
    pub fn cables(&self) -> usize {
        match self {
            Model::Planar3(_) | Model::Wrist(_) => 3,
            Model::Planar4(_) | Model::Shao(_) => 4,
            Model::General(g) => g.cables(),
        }
    }

    /// Family name as written in device files.
    pub fn family(&self) -> &'static str {
        match self {
            Model::Planar3(_) | Model::Planar4(_) => "planar",
            Model::Shao(_) => "shao",
            Model::Wrist(_) => "wrist",
            Model::General(g) => g.family().name(),
        }
    }

    /// Whether the model is one of the general families.
    pub fn general(&self) -> Option<&General> {
        match self {
            Model::General(g) => Some(g),
            _ => None,
        }
    }

    /// The pose coordinates, in order.
    pub fn pose_coords(&self) -> &'static [Coord] {
        match self {
            Model::Planar3(_) | Model::Planar4(_) => &PLANAR_POSE,
            Model::Shao(_) => &SHAO_POSE,
            Model::Wrist(_) => &WRIST_POSE,
            Model::General(g) => match g.family() {
                Family::PointMass => &POINT_MASS_POSE,
                Family::PlanarBody => &PLANAR_BODY_POSE,
                Family::SpatialBody => &SPATIAL_BODY_POSE,
            },
        }
    }

    /// The wrench coordinates, in order (rows of W).
    pub fn wrench_coords(&self) -> &'static [Coord] {
        match self {
            Model::Planar3(_) | Model::Planar4(_) => &PLANAR_WRENCH,
            Model::Shao(_) => &SHAO_WRENCH,
            Model::Wrist(_) => &WRIST_WRENCH,
            Model::General(g) => match g.family() {
                Family::PointMass => &POINT_MASS_WRENCH,
                Family::PlanarBody => &PLANAR_BODY_WRENCH,
                Family::SpatialBody => &SPATIAL_BODY_WRENCH,
            },
        }
    }

    /// Parses a pose given on the command line (see [`parse_vector`]) into SI.
    pub fn parse_pose(&self, input: &str) -> Result<Vec<f64>, VectorParseError> {
        parse_vector("pose", self.pose_coords(), input)
    }

    /// Parses a wrench given on the command line (see [`parse_vector`]) into SI.
    pub fn parse_wrench(&self, input: &str) -> Result<Vec<f64>, VectorParseError> {
        parse_vector("wrench", self.wrench_coords(), input)
    }

    /// Kinematics at an SI pose of run-time length.
    pub fn kinematics(&self, q: &[f64]) -> Result<DynKinematics, ModelError> {
        if q.len() != self.pose_coords().len() {
            return Err(ModelError::Degenerate {
                what: "pose has the wrong number of coordinates for this device",
            });
        }
        match self {
            Model::Planar3(r) => dyn_of(r, q),
            Model::Planar4(r) => dyn_of(r, q),
            Model::Shao(r) => dyn_of(r, q),
            Model::Wrist(r) => dyn_of(r, q),
            Model::General(g) => crate::with_general!(g, r => dyn_of(r, q)),
        }
    }

    /// Forward kinematics: the pose (SI) whose cable lengths best fit `lengths` (m), from
    /// `start` (SI), with `settings` (Levenberg–Marquardt, [`cdpr_core::fk`]).
    pub fn forward_kinematics(
        &self,
        lengths: &[f64],
        start: &[f64],
        settings: &FkSettings,
    ) -> Result<DynFk, FkError> {
        if start.len() != self.pose_coords().len() || lengths.len() != self.cables() {
            return Err(FkError::Start(ModelError::Degenerate {
                what: "the start pose or the lengths have the wrong number of values for this device",
            }));
        }
        match self {
            Model::Planar3(r) => fk_of(r, lengths, start, settings),
            Model::Planar4(r) => fk_of(r, lengths, start, settings),
            Model::Shao(r) => fk_of(r, lengths, start, settings),
            Model::Wrist(r) => fk_of(r, lengths, start, settings),
            Model::General(g) => crate::with_general!(g, r => fk_of(r, lengths, start, settings)),
        }
    }
}

/// The result of [`Model::forward_kinematics`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DynFk {
    /// The fitted pose (SI).
    pub pose: Vec<f64>,
    /// RMS of the length residual (m).
    pub residual: f64,
    /// Iterations used.
    pub iterations: u32,
    /// Whether the residual is within the tolerance.
    pub converged: bool,
}

fn fk_of<const N: usize, const M: usize, R: CableRobot<N, M>>(
    r: &R,
    lengths: &[f64],
    start: &[f64],
    settings: &FkSettings,
) -> Result<DynFk, FkError> {
    let l = SVector::<f64, M>::from_iterator(lengths.iter().copied());
    let q0 = SVector::<f64, N>::from_iterator(start.iter().copied());
    let s = cdpr_core::fk::forward_kinematics(r, &l, &q0, settings)?;
    Ok(DynFk {
        pose: s.pose.iter().copied().collect(),
        residual: s.residual,
        iterations: s.iterations,
        converged: s.converged,
    })
}

impl Device {
    /// Reads and validates a device file (a regular file of at most
    /// [`TOML_LIMIT`](crate::input::TOML_LIMIT) bytes).
    ///
    /// ```
    /// use cdpr_device::FileError;
    /// use cdpr_device::device::{Device, Model};
    ///
    /// # fn main() -> Result<(), Box<dyn std::error::Error>> {
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../devices/sophia4.toml");
    /// let device = Device::load(path)?;
    /// assert_eq!(device.name, "Sophia-4");
    /// assert!(matches!(device.model, Model::Planar4(_)));
    /// assert_eq!((device.model.dof(), device.model.cables()), (2, 4));
    /// assert_eq!((device.tension.f_min, device.tension.f_max), (5.0, 87.0));
    ///
    /// // Poses are given in the file's units (here m) and come back in SI.
    /// let q = device.model.parse_pose("x_m=0.1,y_m=-0.05")?;
    /// assert_eq!(q, [0.1, -0.05]);
    /// let k = device.model.kinematics(&q)?;
    /// assert_eq!(k.lengths.len(), 4);
    ///
    /// // A missing file is an error that names the path.
    /// let err = Device::load("no/such/device.toml").unwrap_err();
    /// assert!(matches!(err, FileError::Read { .. }));
    /// assert!(err.to_string().contains("no/such/device.toml"));
    /// # Ok(())
    /// # }
    /// ```
    pub fn load(path: impl AsRef<Path>) -> Result<Self, FileError> {
        let path = path.as_ref();
        let text = crate::validate::read(path, "a device file")?;
        let mut d = Self::parse(&text, path)?;
        d.source = Some(path.to_path_buf());
        Ok(d)
    }

    /// Parses and validates device-file text; `path` is only used in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Self, FileError> {
        let v = Validator { path };
        let syntax = |e| v.syntax(e);
        let head: Head = toml::from_str(text).map_err(syntax)?;
        let d = match head.family.as_str() {
            "planar" => v.planar(toml::from_str(text).map_err(syntax)?),
            "shao" => v.shao(toml::from_str(text).map_err(syntax)?),
            "wrist" => v.wrist(toml::from_str(text).map_err(syntax)?),
            other => match Family::from_name(other) {
                Some(family) => v.general(family, toml::from_str(text).map_err(syntax)?),
                None => Err(v.range(
                    "family",
                    format!("\"{}\"", excerpt(other, 40)),
                    "\"planar\", \"shao\", \"wrist\", \"point-mass\", \"planar-body\" or \"spatial-body\"",
                )),
            },
        }?;
        v.controllable(&d)?;
        Ok(d)
    }
}

// ---------------------------------------------------------------------------------------
// File schema (what serde reads). Kept apart from the validated types above.

#[derive(Deserialize)]
struct Head {
    family: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TensionFile {
    f_min_n: f64,
    f_max_n: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WinchFile {
    motor: String,
    rated_torque_nm: f64,
    drum_radius_m: f64,
    encoder_ppr: i64,
    inertia_kgm2: f64,
    current_loop_tau_s: f64,
    #[serde(default)]
    viscous_friction_nms: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CableFile {
    material: String,
    diameter_m: f64,
    axial_stiffness_n: f64,
    damping_ratio: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SliderDriveFile {
    motor: String,
    rated_torque_nm: f64,
    screw_lead_m: f64,
    max_speed_rad_s: f64,
    block_mass_kg: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Common<G, W> {
    #[allow(dead_code)]
    family: String,
    name: String,
    #[serde(default)]
    description: String,
    geometry: G,
    tension: TensionFile,
    winch: WinchFile,
    cable: CableFile,
    workspace: W,
    #[serde(default)]
    slider_drive: Option<SliderDriveFile>,
    #[serde(default)]
    control: Option<control::ControlFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExitFile {
    #[serde(default)]
    name: Option<String>,
    /// Fixed exit.
    x_m: Option<f64>,
    y_m: f64,
    /// Slider exit.
    x_min_m: Option<f64>,
    x_max_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanarGeometry {
    mass_kg: f64,
    tilt_deg: f64,
    exits: Vec<ExitFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanarWs {
    x_m: Vec<f64>,
    y_m: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ShaoGeometry {
    base_radius_m: f64,
    cuff_radius_m: f64,
    cuff_distance_m: f64,
    e1_deg: f64,
    e2_deg: f64,
    e3_deg: f64,
    e4_deg: f64,
    base_theta_deg: f64,
    base_phi_deg: f64,
    load_n: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ShaoWs {
    horizontal_deg: f64,
    side_deg: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WristGeometry {
    ra_m: f64,
    rb_m: f64,
    h_m: f64,
    hb_m: f64,
    load_mass_kg: f64,
    load_com_m: f64,
    gravity_dir: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WristWs {
    theta_x_deg: Vec<f64>,
    theta_y_deg: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PulleyFile {
    radius_m: f64,
    axis: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GeneralCableFile {
    #[serde(default)]
    name: Option<String>,
    /// The anchor on the frame (world frame).
    a_m: Vec<f64>,
    /// The attachment on the platform (body frame); rigid bodies only.
    #[serde(default)]
    b_m: Option<Vec<f64>>,
    #[serde(default)]
    pulley: Option<PulleyFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GeneralGeometry {
    mass_kg: f64,
    gravity_m_s2: Vec<f64>,
    #[serde(default)]
    com_m: Option<Vec<f64>>,
    #[serde(default)]
    convention: Option<String>,
    cables: Vec<GeneralCableFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GeneralWs {
    #[serde(default)]
    x_m: Option<Vec<f64>>,
    #[serde(default)]
    y_m: Option<Vec<f64>>,
    #[serde(default)]
    z_m: Option<Vec<f64>>,
    #[serde(default)]
    phi_deg: Option<Vec<f64>>,
    #[serde(default)]
    rx_deg: Option<Vec<f64>>,
    #[serde(default)]
    ry_deg: Option<Vec<f64>>,
    #[serde(default)]
    rz_deg: Option<Vec<f64>>,
}

impl Validator<'_> {
    /// Refuses a device whose cables cannot exert every wrench anywhere in its workspace:
    /// W rank-deficient (σmin(W) ≤ 1e-9 σmax(W)) at every pose of a 5 × 5 grid of it
    /// (Shao with e1 = e3 = e4 = 0 puts every cable in one plane through the joint).
    fn controllable(&self, d: &Device) -> Result<(), FileError> {
        const GRID: usize = 5;
        const RANK_TOL: f64 = 1e-9;
        let poses = d.workspace.grid(GRID);
        let mut best: Option<f64> = None;
        for q in &poses {
            let Ok(k) = d.model.kinematics(q) else {
                continue;
            };
            let (n, m) = (k.structure.len(), k.lengths.len());
            let w = nalgebra::DMatrix::from_fn(n, m, |i, j| k.structure[i][j]);
            let sv = w.singular_values();
            let (lo, hi) = (sv.min(), sv.max());
            let ratio = if hi > 0.0 { lo / hi } else { 0.0 };
            best = Some(best.map_or(ratio, |b: f64| b.max(ratio)));
        }
        match best {
            Some(r) if r.is_nan() || r <= RANK_TOL => Err(self.geometry(format!(
                "the cables cannot exert every {} wrench: the structure matrix W is rank-deficient \
                 (smallest singular value {} of the largest) at every one of the {} poses of a \
                 {GRID} × {GRID} grid of the workspace; check the geometry",
                d.model.family(),
                Num(r),
                poses.len()
            ))),
            _ => Ok(()),
        }
    }

    fn model(&self, e: ModelError) -> FileError {
        self.geometry(e)
    }

    fn design(&self, e: DesignError) -> FileError {
        self.geometry(e)
    }

    /// `v` with exactly `n` (2 or 3) numbers, each in `r`, as a 3-vector (z = 0 for 2).
    fn point(&self, field: &str, v: &[f64], n: usize, r: Range) -> Result<Vector3<f64>, FileError> {
        let p = if n == 2 {
            let [x, y]: [f64; 2] = self.array(field, v)?;
            Vector3::new(x, y, 0.0)
        } else {
            let [x, y, z]: [f64; 3] = self.array(field, v)?;
            Vector3::new(x, y, z)
        };
        for (i, c) in p.iter().take(n).enumerate() {
            self.num(&format!("{field}[{i}]"), *c, r)?;
        }
        Ok(p)
    }

    fn general(
        &self,
        family: Family,
        f: Common<GeneralGeometry, GeneralWs>,
    ) -> Result<Device, FileError> {
        use cdpr_core::pulley::{MAX_COORD, MAX_RADIUS};
        let fam = family.name();
        if f.slider_drive.is_some() {
            return Err(self.geometry("[slider_drive] is only for planar devices"));
        }
        if f.control.is_some() {
            return Err(self.geometry(format!(
                "[control] is not used for a {fam} device: no controller or simulated plant drives \
                 this family yet (its kinematics, forward kinematics and tensions are available)"
            )));
        }
        let (tension, winch, cable, _) = self.common(&f.tension, &f.winch, &f.cable, None)?;
        let g = &f.geometry;
        let dim = if family == Family::PlanarBody { 2 } else { 3 };
        let coord = closed(-MAX_COORD, MAX_COORD).with_unit("m");
        let mass = self.num(
            "geometry.mass_kg",
            g.mass_kg,
            closed(0.0, cdpr_core::point_mass::MAX_MASS).with_unit("kg"),
        )?;
        let gmax = cdpr_core::point_mass::MAX_GRAVITY;
        let gravity = self.point(
            "geometry.gravity_m_s2",
            &g.gravity_m_s2,
            dim,
            closed(-gmax, gmax).with_unit("m/s²"),
        )?;
        let com = match (&g.com_m, family) {
            (Some(_), Family::PointMass) => {
                return Err(self.geometry(
                    "geometry.com_m is only for rigid bodies: a point mass's centre of mass is its one attachment point",
                ));
            }
            (Some(c), _) => self.point("geometry.com_m", c, dim, coord)?,
            (None, _) => Vector3::zeros(),
        };
        let convention = match (&g.convention, family) {
            (None, _) => Convention::default(),
            (Some(c), Family::SpatialBody) => Convention::from_name(c).ok_or_else(|| {
                self.range(
                    "geometry.convention",
                    format!("\"{}\"", excerpt(c, 40)),
                    "\"fixed-xyz\" (R = Rz(rz)·Ry(ry)·Rx(rx)) or \"euler-xyz\" (CASPR's SPATIAL_EULER_XYZ, R = Rx(rx)·Ry(ry)·Rz(rz))",
                )
            })?,
            (Some(_), _) => {
                return Err(self.geometry(format!(
                    "geometry.convention is only for a spatial-body: a {fam} has no orientation in three dimensions"
                )));
            }
        };
        let (lo, hi) = family.cable_range();
        if !(lo..=hi).contains(&g.cables.len()) {
            return Err(self.range(
                "geometry.cables",
                format!("{} cables", g.cables.len()),
                format!("{lo} to {hi} cables for a {fam}"),
            ));
        }
        let mut anchors = Vec::with_capacity(g.cables.len());
        let mut attachments = Vec::with_capacity(g.cables.len());
        for (i, c) in g.cables.iter().enumerate() {
            let field = |k: &str| format!("geometry.cables[{i}].{k}");
            let _ = &c.name;
            let a = self.point(&field("a_m"), &c.a_m, dim, coord)?;
            let b = match (&c.b_m, family) {
                (Some(_), Family::PointMass) => {
                    return Err(self.geometry(format!(
                        "{} is only for rigid bodies: every cable of a point mass is tied to its one point",
                        field("b_m")
                    )));
                }
                (Some(b), _) => self.point(&field("b_m"), b, dim, coord)?,
                (None, Family::PointMass) => Vector3::zeros(),
                (None, _) => {
                    return Err(self.geometry(format!(
                        "{} is missing: each cable of a {fam} needs its attachment on the platform (body frame)",
                        field("b_m")
                    )));
                }
            };
            let anchor = match &c.pulley {
                None => Anchor::point(a),
                Some(p) => {
                    let radius = self.num(
                        &field("pulley.radius_m"),
                        p.radius_m,
                        closed(0.0, MAX_RADIUS).with_unit("m"),
                    )?;
                    let axis =
                        self.point(&field("pulley.axis"), &p.axis, dim, closed(-1e6, 1e6))?;
                    if axis.iter().all(|v| *v == 0.0) {
                        return Err(self.range(
                            &field("pulley.axis"),
                            format!("{:?}", &p.axis),
                            "any non-zero vector (the swivel axis)",
                        ));
                    }
                    Anchor::with_pulley(
                        a,
                        Pulley::new(i, radius, axis).map_err(|e| self.design(e))?,
                    )
                }
            };
            anchors.push(anchor);
            attachments.push(b);
        }
        // Two cables from one anchor: a typing error, and for a point mass one cable twice.
        for (i, a) in anchors.iter().enumerate() {
            for (j, b) in anchors.iter().enumerate().skip(i + 1) {
                if (a.point - b.point).norm() <= 1e-9 * (1.0 + a.point.norm()) {
                    return Err(self.geometry(format!(
                        "geometry.cables[{i}].a_m and geometry.cables[{j}].a_m are the same point \
                         ({}, {}, {}) m: every cable needs its own anchor",
                        Num(a.point.x),
                        Num(a.point.y),
                        Num(a.point.z)
                    )));
                }
            }
        }
        let general = General::build(&general::GeneralParts {
            family,
            anchors,
            attachments,
            mass,
            com,
            gravity,
            convention,
        })
        .map_err(|e| self.design(e))?;
        let model = Model::General(general);
        let ws = self.pose_box(family, &f.workspace)?;
        let control = Control::defaults(&model);
        Ok(Device {
            name: f.name,
            description: f.description,
            source: None,
            model,
            tension,
            winch,
            cable,
            slider_drive: None,
            workspace: ws,
            control,
        })
    }

    /// The `[workspace]` of a general family: one `[lo, hi]` per pose coordinate.
    fn pose_box(&self, family: Family, w: &GeneralWs) -> Result<Workspace, FileError> {
        let pos = closed(-cdpr_core::pulley::MAX_COORD, cdpr_core::pulley::MAX_COORD);
        let ang = closed(-180.0, 180.0);
        let all: [(&str, &Option<Vec<f64>>, bool); 7] = [
            ("x_m", &w.x_m, false),
            ("y_m", &w.y_m, false),
            ("z_m", &w.z_m, false),
            ("phi_deg", &w.phi_deg, true),
            ("rx_deg", &w.rx_deg, true),
            ("ry_deg", &w.ry_deg, true),
            ("rz_deg", &w.rz_deg, true),
        ];
        let wanted: &[&str] = match family {
            Family::PointMass => &["x_m", "y_m", "z_m"],
            Family::PlanarBody => &["x_m", "y_m", "phi_deg"],
            Family::SpatialBody => &["x_m", "y_m", "z_m", "rx_deg", "ry_deg", "rz_deg"],
        };
        let (mut lower, mut upper) = (Vec::new(), Vec::new());
        for key in wanted {
            let Some((_, v, angle)) = all.iter().find(|(k, _, _)| k == key) else {
                continue;
            };
            let Some(v) = v else {
                return Err(self.geometry(format!(
                    "workspace.{key} is missing: a {} needs {}",
                    family.name(),
                    wanted.join(", ")
                )));
            };
            let field = format!("workspace.{key}");
            let [lo, hi] = if *angle {
                self.interval(&field, v, ang)?.map(f64::to_radians)
            } else {
                self.interval(&field, v, pos)?
            };
            lower.push(lo);
            upper.push(hi);
        }
        if let Some((key, _, _)) = all
            .iter()
            .find(|(k, v, _)| v.is_some() && !wanted.contains(k))
        {
            return Err(self.geometry(format!(
                "workspace.{key} is not a coordinate of a {}; its workspace is {}",
                family.name(),
                wanted.join(", ")
            )));
        }
        Ok(Workspace::PoseBox { lower, upper })
    }

    fn common(
        &self,
        tension: &TensionFile,
        winch: &WinchFile,
        cable: &CableFile,
        slider: Option<&SliderDriveFile>,
    ) -> Result<(TensionBounds, Winch, Cable, Option<SliderDrive>), FileError> {
        let f_min = self.num("tension.f_min_n", tension.f_min_n, closed(0.0, 1e5))?;
        // f_max = f_min would leave no tension to distribute: every cable pinned at one value.
        let f_max = self.num(
            "tension.f_max_n",
            tension.f_max_n,
            Range {
                min: f_min,
                max: 1e5,
                min_open: true,
                unit: "",
            },
        )?;
        let ppr = u32::try_from(winch.encoder_ppr)
            .ok()
            .filter(|p| (1..=1 << 24).contains(p))
            .ok_or_else(|| self.range("winch.encoder_ppr", winch.encoder_ppr, "[1, 16777216]"))?;
        let w = Winch {
            motor: winch.motor.clone(),
            rated_torque: self.num(
                "winch.rated_torque_nm",
                winch.rated_torque_nm,
                positive(1e4),
            )?,
            drum_radius: self.num("winch.drum_radius_m", winch.drum_radius_m, positive(1.0))?,
            encoder_ppr: ppr,
            inertia: self.num("winch.inertia_kgm2", winch.inertia_kgm2, positive(10.0))?,
            current_loop_tau: self.num(
                "winch.current_loop_tau_s",
                winch.current_loop_tau_s,
                positive(1.0),
            )?,
            viscous_friction: self.num(
                "winch.viscous_friction_nms",
                winch.viscous_friction_nms,
                closed(0.0, 100.0),
            )?,
        };
        if w.max_tension() < f_max {
            return Err(self.geometry(format!(
                "tension.f_max_n = {f_max} N cannot be reached: winch.rated_torque_nm / winch.drum_radius_m = {:.3} N",
                w.max_tension()
            )));
        }
        let c = Cable {
            material: cable.material.clone(),
            diameter: self.num("cable.diameter_m", cable.diameter_m, positive(0.1))?,
            axial_stiffness: self.num(
                "cable.axial_stiffness_n",
                cable.axial_stiffness_n,
                positive(1e9),
            )?,
            damping_ratio: self.num(
                "cable.damping_ratio",
                cable.damping_ratio,
                closed(0.0, 10.0),
            )?,
        };
        let s = match slider {
            None => None,
            Some(s) => Some(SliderDrive {
                motor: s.motor.clone(),
                rated_torque: self.num(
                    "slider_drive.rated_torque_nm",
                    s.rated_torque_nm,
                    positive(1e4),
                )?,
                screw_lead: self.num("slider_drive.screw_lead_m", s.screw_lead_m, positive(1.0))?,
                max_speed: self.num(
                    "slider_drive.max_speed_rad_s",
                    s.max_speed_rad_s,
                    positive(1e4),
                )?,
                block_mass: self.num(
                    "slider_drive.block_mass_kg",
                    s.block_mass_kg,
                    positive(100.0),
                )?,
            }),
        };
        Ok((TensionBounds { f_min, f_max }, w, c, s))
    }

    fn planar(&self, f: Common<PlanarGeometry, PlanarWs>) -> Result<Device, FileError> {
        let (tension, winch, cable, slider_drive) =
            self.common(&f.tension, &f.winch, &f.cable, f.slider_drive.as_ref())?;
        let g = &f.geometry;
        let mass = self.num("geometry.mass_kg", g.mass_kg, positive(100.0))?;
        let tilt = self
            .num(
                "geometry.tilt_deg",
                g.tilt_deg,
                closed(0.0, MAX_TILT.to_degrees().round()),
            )?
            .to_radians()
            .min(MAX_TILT);
        let coord = closed(-cdpr_core::planar::MAX_COORD, cdpr_core::planar::MAX_COORD);
        let mut exits = Vec::with_capacity(g.exits.len());
        let mut sliders = 0;
        for (i, e) in g.exits.iter().enumerate() {
            let field = |k: &str| format!("geometry.exits[{i}].{k}");
            let y = self.num(&field("y_m"), e.y_m, coord)?;
            let _ = &e.name;
            exits.push(match (e.x_m, e.x_min_m, e.x_max_m) {
                (Some(x), None, None) => Exit::Fixed {
                    x: self.num(&field("x_m"), x, coord)?,
                    y,
                },
                (None, Some(lo), Some(hi)) => {
                    sliders += 1;
                    let lo = self.num(&field("x_min_m"), lo, coord)?;
                    let hi = self.num(&field("x_max_m"), hi, closed(lo, coord.max))?;
                    Exit::Slider { y, x_min: lo, x_max: hi }
                }
                _ => {
                    return Err(self.geometry(format!(
                        "geometry.exits[{i}] must have either `x_m` (a fixed exit) or both `x_min_m` and `x_max_m` (an exit on a linear guide), not a mix"
                    )));
                }
            });
        }
        if sliders > 0 && slider_drive.is_none() {
            return Err(self.geometry("an exit on a linear guide needs a [slider_drive] section"));
        }
        if sliders == 0 && slider_drive.is_some() {
            return Err(self.geometry("[slider_drive] is given but no exit has x_min_m/x_max_m"));
        }
        let model = match exits.len() {
            3 => Model::Planar3(
                PlanarRobot::new([exits[0], exits[1], exits[2]], mass, tilt)
                    .map_err(|e| self.model(e))?,
            ),
            4 => Model::Planar4(
                PlanarRobot::new([exits[0], exits[1], exits[2], exits[3]], mass, tilt)
                    .map_err(|e| self.model(e))?,
            ),
            n => return Err(self.range("geometry.exits", format!("{n} exits"), "3 or 4 exits")),
        };
        let ws = Workspace::Planar {
            x: self.interval("workspace.x_m", &f.workspace.x_m, coord)?,
            y: self.interval("workspace.y_m", &f.workspace.y_m, coord)?,
        };
        let control = self.control(f.control.as_ref(), &model)?;
        Ok(Device {
            name: f.name,
            description: f.description,
            source: None,
            model,
            tension,
            winch,
            cable,
            slider_drive,
            workspace: ws,
            control,
        })
    }

    fn shao(&self, f: Common<ShaoGeometry, ShaoWs>) -> Result<Device, FileError> {
        if f.slider_drive.is_some() {
            return Err(self.geometry("[slider_drive] is only for planar devices"));
        }
        let (tension, winch, cable, _) = self.common(&f.tension, &f.winch, &f.cable, None)?;
        let g = &f.geometry;
        let len = positive(10.0);
        let ang = closed(0.0, 180.0);
        let base = closed(-180.0, 180.0);
        let params = ShaoParams {
            base_radius: self.num("geometry.base_radius_m", g.base_radius_m, len)?,
            cuff_radius: self.num("geometry.cuff_radius_m", g.cuff_radius_m, len)?,
            cuff_distance: self.num("geometry.cuff_distance_m", g.cuff_distance_m, len)?,
            e1: self.num("geometry.e1_deg", g.e1_deg, ang)?.to_radians(),
            e2: self.num("geometry.e2_deg", g.e2_deg, ang)?.to_radians(),
            e3: self.num("geometry.e3_deg", g.e3_deg, ang)?.to_radians(),
            e4: self.num("geometry.e4_deg", g.e4_deg, ang)?.to_radians(),
            theta: self
                .num("geometry.base_theta_deg", g.base_theta_deg, base)?
                .to_radians(),
            phi: self
                .num("geometry.base_phi_deg", g.base_phi_deg, base)?
                .to_radians(),
            load: self.num("geometry.load_n", g.load_n, closed(0.0, 1e4))?,
        };
        let model = Model::Shao(ShaoExo::new(params).map_err(|e| self.model(e))?);
        let ws = Workspace::Spherical {
            horizontal: self
                .num(
                    "workspace.horizontal_deg",
                    f.workspace.horizontal_deg,
                    Range {
                        min: 0.0,
                        max: 180.0,
                        min_open: true,
                        unit: "",
                    },
                )?
                .to_radians(),
            side: self
                .num(
                    "workspace.side_deg",
                    f.workspace.side_deg,
                    Range {
                        min: 0.0,
                        max: 180.0,
                        min_open: true,
                        unit: "",
                    },
                )?
                .to_radians(),
        };
        let control = self.control(f.control.as_ref(), &model)?;
        Ok(Device {
            name: f.name,
            description: f.description,
            source: None,
            model,
            tension,
            winch,
            cable,
            slider_drive: None,
            workspace: ws,
            control,
        })
    }

    fn wrist(&self, f: Common<WristGeometry, WristWs>) -> Result<Device, FileError> {
        if f.slider_drive.is_some() {
            return Err(self.geometry("[slider_drive] is only for planar devices"));
        }
        let (tension, winch, cable, _) = self.common(&f.tension, &f.winch, &f.cable, None)?;
        let g = &f.geometry;
        let len = positive(1.0);
        let gravity_dir: [f64; 3] = self.array("geometry.gravity_dir", &g.gravity_dir)?;
        for (i, v) in gravity_dir.iter().enumerate() {
            self.num(&format!("geometry.gravity_dir[{i}]"), *v, closed(-1e6, 1e6))?;
        }
        if gravity_dir.iter().all(|v| *v == 0.0) {
            return Err(self.range("geometry.gravity_dir", "[0, 0, 0]", "any non-zero vector"));
        }
        let params = WristParams {
            ra: self.num("geometry.ra_m", g.ra_m, len)?,
            rb: self.num("geometry.rb_m", g.rb_m, len)?,
            h: self.num("geometry.h_m", g.h_m, len)?,
            hb: self.num("geometry.hb_m", g.hb_m, closed(0.0, 1.0))?,
            load_mass: self.num("geometry.load_mass_kg", g.load_mass_kg, closed(0.0, 20.0))?,
            load_com: self.num("geometry.load_com_m", g.load_com_m, closed(0.0, 1.0))?,
            gravity_dir,
        };
        let model = Model::Wrist(Wrist::new(params).map_err(|e| self.model(e))?);
        let ang = closed(-90.0, 90.0);
        let ws = Workspace::Wrist {
            theta_x: self
                .interval("workspace.theta_x_deg", &f.workspace.theta_x_deg, ang)?
                .map(f64::to_radians),
            theta_y: self
                .interval("workspace.theta_y_deg", &f.workspace.theta_y_deg, ang)?
                .map(f64::to_radians),
        };
        let control = self.control(f.control.as_ref(), &model)?;
        Ok(Device {
            name: f.name,
            description: f.description,
            source: None,
            model,
            tension,
            winch,
            cable,
            slider_drive: None,
            workspace: ws,
            control,
        })
    }
}

impl Workspace {
    /// A representative pose inside the workspace (its centre), SI.
    pub fn centre(&self) -> Vec<f64> {
        match self {
            Workspace::Planar { x, y } => vec![0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1])],
            Workspace::Spherical { .. } => vec![0.0, 0.0, 0.0],
            Workspace::Wrist { theta_x, theta_y } => {
                vec![
                    0.5 * (theta_x[0] + theta_x[1]),
                    0.5 * (theta_y[0] + theta_y[1]),
                ]
            }
            Workspace::PoseBox { lower, upper } => lower
                .iter()
                .zip(upper)
                .map(|(lo, hi)| 0.5 * (lo + hi))
                .collect(),
        }
    }

    /// A grid of `n` × `n` poses covering the workspace (for checks and plots), SI.
    /// For a [`Workspace::PoseBox`] the n² poses are the box's centre, its corners while
    /// they fit and then a Halton sequence over the box (see [`SampleGrid`]).
    /// For Shao's spherical workspace these are the nodes of the default reading of the
    /// main workspace (the spherical cap, see `docs/SHAO_WORKSPACE.md`), as zero-twist poses
    /// (α, β, 0).
    pub fn grid(&self, n: usize) -> Vec<Vec<f64>> {
        self.samples(n, ShaoReading::default())
            .samples
            .into_iter()
            .map(|s| s.pose)
            .collect()
    }

    /// The `n` × `n` sampling of the workspace with integration weights and plot
    /// coordinates; `reading` chooses the reading of Shao's main workspace.
    pub fn samples(&self, n: usize, reading: ShaoReading) -> SampleGrid {
        SampleGrid::for_workspace(self, n, reading)
    }
}
