//! Errors of the plants (construction and stepping). Device- and scenario-file errors are
//! `cdpr_device::FileError`.

use cdpr_core::ModelError;

/// Why a plant could not be built or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A plant parameter (option, initial condition, patient parameter) is out of range.
    #[error("plant parameter `{name}` = {value} is out of range; allowed: {allowed}")]
    Parameter {
        /// Name of the parameter.
        name: &'static str,
        /// The rejected value (SI).
        value: f64,
        /// The allowed range (SI).
        allowed: &'static str,
    },
    /// The device model rejected a pose or its geometry.
    #[error("device model: {0}")]
    Model(#[from] ModelError),
    /// The device is of another family than the plant.
    #[error("this plant needs a {expected} device, but the device is {found}")]
    WrongDevice {
        /// The family the plant simulates.
        expected: &'static str,
        /// What was given.
        found: String,
    },
    /// The device is of a family no plant simulates yet (the general families).
    #[error(
        "the simulator has no plant for a {family} device yet; it simulates the planar, shao and wrist families"
    )]
    NoPlant {
        /// The device's family.
        family: &'static str,
    },
    /// A vector has the wrong number of values.
    #[error("{what} has {got} values; this device needs {expected}")]
    Dimension {
        /// What the vector is.
        what: &'static str,
        /// Required count.
        expected: usize,
        /// Given count.
        got: usize,
    },
    /// The step size is not usable.
    #[error("step size dt = {dt} s is not allowed; allowed: (0, 0.1] s")]
    BadStep {
        /// The rejected step (s).
        dt: f64,
    },
    /// The state became non-finite (should not happen with sane inputs).
    #[error("the simulation diverged at t = {time} s: {what} is not finite")]
    Diverged {
        /// Simulated time (s).
        time: f64,
        /// Which part of the state.
        what: &'static str,
    },
}

/// Checks that `value` is finite and in `[min, max]`.
pub(crate) fn check(
    name: &'static str,
    value: f64,
    min: f64,
    max: f64,
    allowed: &'static str,
) -> Result<f64, SimError> {
    if value.is_finite() && value >= min && value <= max {
        Ok(value)
    } else {
        Err(SimError::Parameter {
            name,
            value,
            allowed,
        })
    }
}
