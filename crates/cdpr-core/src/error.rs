//! Error types of the device models.

use core::fmt;

use crate::math::Real;

/// Why a model or a pose was rejected. Small and `Copy` so that it can cross any loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModelError {
    /// A pose coordinate is NaN or infinite.
    NonFinitePose {
        /// Index of the offending coordinate in the pose vector.
        index: usize,
    },
    /// A design parameter is non-finite or outside its allowed range `[min, max]`.
    Parameter {
        /// Name of the parameter (as in the device file, without unit suffix).
        name: &'static str,
        /// The rejected value (SI units).
        value: f64,
        /// Smallest allowed value (SI units).
        min: f64,
        /// Largest allowed value (SI units).
        max: f64,
    },
    /// The geometry cannot work at all (for example, all cable exits on one line).
    Degenerate {
        /// What is degenerate.
        what: &'static str,
    },
    /// A cable has (numerically) zero length at this pose, so its direction is undefined.
    ZeroLengthCable {
        /// Index of the cable (0-based).
        cable: usize,
    },
    /// A per-cable design parameter (anchor, attachment, pulley) is non-finite or outside
    /// its allowed range `[min, max]`.
    CableParameter {
        /// Index of the cable (0-based).
        cable: usize,
        /// Name of the parameter (as in the device file, without unit suffix).
        name: &'static str,
        /// The rejected value (SI units).
        value: f64,
        /// Smallest allowed value (SI units).
        min: f64,
        /// Largest allowed value (SI units).
        max: f64,
    },
    /// At this pose the cable's attachment is on its pulley's swivel axis (the pulley plane
    /// is undefined) or inside the pulley's circle (the cable cannot leave it).
    PulleyGeometry {
        /// Index of the cable (0-based).
        cable: usize,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ModelError::NonFinitePose { index } => {
                write!(f, "pose coordinate {index} is not a finite number")
            }
            ModelError::Parameter {
                name,
                value,
                min,
                max,
            } => write!(
                f,
                "parameter `{name}` = {value} is outside the allowed range [{min}, {max}] (SI units)"
            ),
            ModelError::Degenerate { what } => write!(f, "degenerate geometry: {what}"),
            ModelError::ZeroLengthCable { cable } => {
                write!(f, "cable {} has zero length at this pose", cable + 1)
            }
            ModelError::CableParameter {
                cable,
                name,
                value,
                min,
                max,
            } => write!(
                f,
                "cable {}: parameter `{name}` = {value} is outside the allowed range [{min}, {max}] (SI units)",
                cable + 1
            ),
            ModelError::PulleyGeometry { cable } => write!(
                f,
                "cable {}: at this pose the attachment is on the pulley's swivel axis or inside the pulley",
                cable + 1
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ModelError {}

/// Checks that `value` is finite and within `[min, max]` (compared in `T`, reported in f64).
pub(crate) fn check_param<T: Real>(
    name: &'static str,
    value: T,
    min: f64,
    max: f64,
) -> Result<T, ModelError> {
    if value.is_finite() && value >= T::of(min) && value <= T::of(max) {
        Ok(value)
    } else {
        Err(ModelError::Parameter {
            name,
            value: value.to_f64(),
            min,
            max,
        })
    }
}

/// [`check_param`] for a parameter of cable `cable`.
pub(crate) fn check_cable_param<T: Real>(
    cable: usize,
    name: &'static str,
    value: T,
    min: f64,
    max: f64,
) -> Result<T, ModelError> {
    check_param(name, value, min, max).map_err(|_| ModelError::CableParameter {
        cable,
        name,
        value: value.to_f64(),
        min,
        max,
    })
}

/// Checks that every pose coordinate is finite.
pub(crate) fn check_pose<T: Real, const N: usize>(
    q: &nalgebra::SVector<T, N>,
) -> Result<(), ModelError> {
    match q.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ModelError::NonFinitePose { index }),
        None => Ok(()),
    }
}
