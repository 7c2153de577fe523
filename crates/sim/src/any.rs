//! A plant of any family, built from a scenario.

use cdpr_device::device::Model;
use cdpr_device::scenario::Scenario;

use crate::error::SimError;
use crate::patient::Patient;
use crate::planar::{Sophia3Plant, Sophia4Plant};
use crate::shao::ShaoPlant;
use crate::types::Initial;
use crate::wrist::WristPlant;

/// One plant of any of the device families.
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum AnyPlant {
    /// Sophia-3 (planar, 3 cables, moving block).
    Sophia3(Sophia3Plant),
    /// Sophia-4 (planar, 4 cables).
    Sophia4(Sophia4Plant),
    /// Shao's shoulder exoskeleton.
    Shao(ShaoPlant),
    /// The wrist.
    Wrist(WristPlant),
}

/// `v` as a fixed-size array.
pub fn to_array<const N: usize>(what: &'static str, v: &[f64]) -> Result<[f64; N], SimError> {
    <[f64; N]>::try_from(v).map_err(|_| SimError::Dimension {
        what,
        expected: N,
        got: v.len(),
    })
}

fn patient<const N: usize>(s: &Scenario) -> Result<Patient<N>, SimError> {
    let targets = s
        .targets
        .iter()
        .map(|t| to_array::<N>("scenario target", t))
        .collect::<Result<Vec<_>, _>>()?;
    Patient::new(s.patient, targets, s.seed)
}

impl AnyPlant {
    /// The scenario's device at its start pose, at rest, every cable at the scenario's
    /// pretension, with its patient.
    pub fn from_scenario(s: &Scenario) -> Result<Self, SimError> {
        let d = &s.device;
        let o = s.options;
        Ok(match d.model {
            Model::Planar3(_) => Self::Sophia3(Sophia3Plant::from_device(
                d,
                &Initial::at_rest(to_array("start pose", &s.start)?, s.pretension),
                o,
                Some(patient(s)?),
            )?),
            Model::Planar4(_) => Self::Sophia4(Sophia4Plant::from_device(
                d,
                &Initial::at_rest(to_array("start pose", &s.start)?, s.pretension),
                o,
                Some(patient(s)?),
            )?),
            Model::Shao(_) => Self::Shao(ShaoPlant::from_device(
                d,
                &Initial::at_rest(to_array("start pose", &s.start)?, s.pretension),
                o,
                Some(patient(s)?),
            )?),
            Model::Wrist(_) => Self::Wrist(WristPlant::from_device(
                d,
                &Initial::at_rest(to_array("start pose", &s.start)?, s.pretension),
                o,
                Some(patient(s)?),
            )?),
            Model::General(_) => {
                return Err(SimError::NoPlant {
                    family: d.model.family(),
                });
            }
        })
    }

    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        match self {
            Self::Sophia3(_) | Self::Sophia4(_) | Self::Wrist(_) => 2,
            Self::Shao(_) => 3,
        }
    }

    /// Number of cables.
    pub fn cables(&self) -> usize {
        match self {
            Self::Sophia3(_) | Self::Wrist(_) => 3,
            Self::Sophia4(_) | Self::Shao(_) => 4,
        }
    }
}
