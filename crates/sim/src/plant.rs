//! What every plant shares: options, the [`Plant`] trait and fixed plant information.

use crate::actuator::TensionSensor;
use crate::error::{SimError, check};
use crate::patient::Patient;
use crate::types::{Command, Sensors, TrueState};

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

    pub(crate) fn validate(&self) -> Result<(), SimError> {
        check(
            "options.substeps",
            f64::from(self.substeps),
            1.0,
            10_000.0,
            "[1, 10000]",
        )?;
        check(
            "options.coulomb_friction",
            self.coulomb_friction,
            0.0,
            2.0,
            "[0, 2]",
        )?;
        check(
            "options.viscous_friction",
            self.viscous_friction,
            0.0,
            1e4,
            "[0, 1e4] N·s/m",
        )?;
        check(
            "options.stiction_velocity",
            self.stiction_velocity,
            1e-6,
            1.0,
            "[1e-6, 1] m/s",
        )?;
        check(
            "options.joint_damping",
            self.joint_damping,
            0.0,
            1e3,
            "[0, 1e3] N·m·s/rad",
        )?;
        if let Some(i) = self.body_inertia {
            for v in i {
                check(
                    "options.body_inertia",
                    v,
                    1e-9,
                    1e3,
                    "each in [1e-9, 1e3] kg·m²",
                )?;
            }
        }
        Ok(())
    }
}

/// Fixed facts about a built plant that a controller needs to use its sensors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantInfo<const M: usize> {
    /// Paid-out cable length at encoder count 0, per winch (m). With the pretension of the
    /// initial condition this is shorter than the geometric length by the stretch.
    pub encoder_zero_lengths: [f64; M],
    /// Cable length per encoder count (m).
    pub length_per_count: f64,
    /// Sophia-3: block travel per slider encoder count (m); NaN for other plants.
    pub slider_length_per_count: f64,
    /// Rated (saturation) torque of each motor (N·m).
    pub rated_torque: f64,
    /// Drum radius (m).
    pub drum_radius: f64,
}

/// A simulated device with `N` degrees of freedom and `M` cables.
pub trait Plant<const N: usize, const M: usize> {
    /// Advances the plant by `dt` seconds with `cmd` held constant and returns the sensor
    /// readings at the end of the step.
    fn step(&mut self, cmd: &Command<M>, dt: f64) -> Result<Sensors<M>, SimError>;

    /// The true state (for logging and tests).
    fn true_state(&self) -> TrueState<N, M>;

    /// Fixed plant information (encoder zero lengths and resolution).
    fn info(&self) -> PlantInfo<M>;

    /// Simulated time (s).
    fn time(&self) -> f64;

    /// The patient, if any (to change targets or strength at run time).
    fn patient_mut(&mut self) -> Option<&mut Patient<N>>;

    /// Shows the patient a new target now, reaching from the current pose.
    fn set_patient_target(&mut self, target: [f64; N]) {
        let (t, pose) = (self.time(), self.true_state().pose);
        if let Some(p) = self.patient_mut() {
            p.set_target(target, t, pose);
        }
    }
}
