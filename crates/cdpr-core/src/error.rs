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

/// Checks that every pose coordinate is finite.
pub(crate) fn check_pose<T: Real, const N: usize>(
    q: &nalgebra::SVector<T, N>,
) -> Result<(), ModelError> {
    match q.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ModelError::NonFinitePose { index }),
        None => Ok(()),
    }
}

/// Why a design of the general families (anchors, attachments, pulleys, mass, gravity)
/// was rejected. Separate from [`ModelError`], which every solver's result carries: its
/// layout stays that of the original families'.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DesignError {
    /// A parameter is non-finite or outside its allowed range `[min, max]`.
    Parameter {
        /// The cable (0-based) it belongs to, if it is a per-cable parameter.
        cable: Option<usize>,
        /// Name of the parameter (as in the device file, without unit suffix).
        name: &'static str,
        /// The rejected value (SI units).
        value: f64,
        /// Smallest allowed value (SI units).
        min: f64,
        /// Largest allowed value (SI units).
        max: f64,
    },
    /// The geometry cannot work at all (W would be rank deficient at every pose).
    Degenerate {
        /// What is degenerate.
        what: &'static str,
    },
}

impl fmt::Display for DesignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            DesignError::Parameter {
                cable,
                name,
                value,
                min,
                max,
            } => {
                if let Some(c) = cable {
                    write!(f, "cable {}: ", c + 1)?;
                }
                write!(
                    f,
                    "parameter `{name}` = {value} is outside the allowed range [{min}, {max}] (SI units)"
                )
            }
            DesignError::Degenerate { what } => write!(f, "degenerate geometry: {what}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for DesignError {}

/// Checks that `value` is finite and within `[min, max]`, for a design parameter (of cable
/// `cable`, if given).
pub(crate) fn check_design<T: Real>(
    cable: Option<usize>,
    name: &'static str,
    value: T,
    min: f64,
    max: f64,
) -> Result<T, DesignError> {
    if value.is_finite() && value >= T::of(min) && value <= T::of(max) {
        Ok(value)
    } else {
        Err(DesignError::Parameter {
            cable,
            name,
            value: value.to_f64(),
            min,
            max,
        })
    }
}
