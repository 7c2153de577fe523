//! Minimum-jerk point-to-point trajectories (Flash & Hogan), the nominal path of a reach.

use nalgebra::SVector;

use super::geometry::{Flat, Geometry};

/// The minimum-jerk progress along a move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Profile {
    /// Progress, 0 at the start and 1 at the end.
    pub s: f64,
    /// ṡ (1/s).
    pub rate: f64,
    /// s̈ (1/s²).
    pub accel: f64,
    /// t / T, clamped to [0, 1].
    pub phase: f64,
}

/// A minimum-jerk move from `start` to `end` in `duration` seconds, with zero velocity and
/// acceleration at both ends. The path is the geodesic between them: the straight segment
/// for vector poses ([`MinJerk::sample`]), a rotation about one fixed axis for the shoulder
/// ([`MinJerk::sample_on`] its chart).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MinJerk<const N: usize> {
    /// Where the move starts.
    pub start: SVector<f64, N>,
    /// Where it ends (the target).
    pub end: SVector<f64, N>,
    /// Duration (s), > 0.
    pub duration: f64,
}

/// Position, velocity and acceleration on the nominal trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<const N: usize> {
    /// Position.
    pub pos: SVector<f64, N>,
    /// Velocity (per second; a twist on a curved pose space).
    pub vel: SVector<f64, N>,
    /// Acceleration (per second squared).
    pub acc: SVector<f64, N>,
    /// Normalised time t / T, clamped to [0, 1].
    pub phase: f64,
}

impl<const N: usize> MinJerk<N> {
    /// A move; a non-positive or non-finite duration is raised to 1 ms so that the
    /// trajectory is always defined.
    pub fn new(start: SVector<f64, N>, end: SVector<f64, N>, duration: f64) -> Self {
        let duration = if duration.is_finite() && duration > 1e-3 {
            duration
        } else {
            1e-3
        };
        Self {
            start,
            end,
            duration,
        }
    }

    /// The progress along the move at time `t` (s) since the start: `s ∈ [0, 1]`, its
    /// first and second derivatives (1/s, 1/s²) and the phase `t/T` clamped to [0, 1].
    pub fn profile(&self, t: f64) -> Profile {
        let tau = (t / self.duration).clamp(0.0, 1.0);
        let (t2, t3) = (tau * tau, tau * tau * tau);
        Profile {
            s: t3 * (10.0 - 15.0 * tau + 6.0 * t2),
            rate: 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / self.duration,
            accel: 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (self.duration * self.duration),
            phase: tau,
        }
    }

    /// The trajectory at time `t` (s) since the start; constant at `end` after `duration`.
    pub fn sample(&self, t: f64) -> Sample<N> {
        self.sample_on(&Flat, t)
    }

    /// The trajectory in the pose space `g`: the geodesic `retract(start, s·d)` with
    /// `d = difference(start, end)`, its twist `ṡ·d` and `s̈·d`.
    pub fn sample_on<G: Geometry<N>>(&self, g: &G, t: f64) -> Sample<N> {
        let p = self.profile(t);
        let d = g.difference(&self.start, &self.end);
        Sample {
            pos: g.retract(&self.start, &(d * p.s)),
            vel: d * p.rate,
            acc: d * p.accel,
            phase: p.phase,
        }
    }
}
