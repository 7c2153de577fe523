//! Where the high level's poses live: how it moves along a path and measures an error.
//!
//! Every error, velocity and force of the high level is a twist (or its dual wrench) in the
//! frame the device's W is dual to, obtained through the device's chart
//! ([`CableRobot::difference`], [`CableRobot::retract`]). On the planar robots and the wrist
//! that is plain vector arithmetic ([`Flat`]); on the shoulder it is the rotation vector of
//! `R Rᵈᵀ` in the global frame, so the gains act in N·m/rad on the angle itself and the
//! requested torque needs no `E⁻ᵀ`, whatever (α, β, γ) does at α = 0.

use cdpr_core::CableRobot;
use nalgebra::SVector;

/// A pose space: the difference of two poses as a twist, and the pose a twist away.
pub trait Geometry<const N: usize> {
    /// The twist that takes `from` to `to` (`retract(from, difference(from, to)) = to`).
    fn difference(&self, from: &SVector<f64, N>, to: &SVector<f64, N>) -> SVector<f64, N>;
    /// The pose reached from `at` by the twist `delta`.
    fn retract(&self, at: &SVector<f64, N>, delta: &SVector<f64, N>) -> SVector<f64, N>;
}

/// Poses that are vectors: `to − from` and `at + delta`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Flat;

impl<const N: usize> Geometry<N> for Flat {
    #[inline]
    fn difference(&self, from: &SVector<f64, N>, to: &SVector<f64, N>) -> SVector<f64, N> {
        to - from
    }
    #[inline]
    fn retract(&self, at: &SVector<f64, N>, delta: &SVector<f64, N>) -> SVector<f64, N> {
        at + delta
    }
}

/// A device's own chart (`R` with `M` cables). A pose the device rejects (not finite)
/// gives a zero difference and stays where it is, so that no force comes from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chart<R, const M: usize> {
    /// The device.
    pub robot: R,
}

impl<R, const M: usize> Chart<R, M> {
    /// The chart of `robot`.
    pub fn new(robot: R) -> Self {
        Self { robot }
    }
}

impl<R: CableRobot<N, M>, const N: usize, const M: usize> Geometry<N> for Chart<R, M> {
    fn difference(&self, from: &SVector<f64, N>, to: &SVector<f64, N>) -> SVector<f64, N> {
        self.robot
            .difference(from, to)
            .unwrap_or_else(|_| SVector::zeros())
    }
    fn retract(&self, at: &SVector<f64, N>, delta: &SVector<f64, N>) -> SVector<f64, N> {
        self.robot.retract(at, delta).unwrap_or(*at)
    }
}
