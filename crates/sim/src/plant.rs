//! What every plant shares: the check of its options, the [`Plant`] trait and fixed plant
//! information.

use cdpr_device::scenario::PlantOptions;

use crate::error::{SimError, check};
use crate::patient::Patient;
use crate::types::{Command, Sensors, TrueState};

/// Checks every range of `o` (the scenario parser gives file-level messages; this is for
/// values built in code).
pub(crate) fn validate_options(o: &PlantOptions) -> Result<(), SimError> {
    check(
        "options.substeps",
        f64::from(o.substeps),
        1.0,
        10_000.0,
        "[1, 10000]",
    )?;
    check(
        "options.coulomb_friction",
        o.coulomb_friction,
        0.0,
        2.0,
        "[0, 2]",
    )?;
    check(
        "options.viscous_friction",
        o.viscous_friction,
        0.0,
        1e4,
        "[0, 1e4] N·s/m",
    )?;
    check(
        "options.stiction_velocity",
        o.stiction_velocity,
        1e-6,
        1.0,
        "[1e-6, 1] m/s",
    )?;
    check(
        "options.joint_damping",
        o.joint_damping,
        0.0,
        1e3,
        "[0, 1e3] N·m·s/rad",
    )?;
    if let Some(i) = o.body_inertia {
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
