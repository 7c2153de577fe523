//! Minimum-jerk point-to-point trajectories (Flash & Hogan), the nominal path of a reach.

use nalgebra::SVector;

/// A minimum-jerk move from `start` to `end` in `duration` seconds, with zero velocity and
/// acceleration at both ends. The path is the straight segment between them.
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
    /// Velocity (per second).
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

    /// The trajectory at time `t` (s) since the start; constant at `end` after `duration`.
    pub fn sample(&self, t: f64) -> Sample<N> {
        let tau = (t / self.duration).clamp(0.0, 1.0);
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
        let ds = 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / self.duration;
        let dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (self.duration * self.duration);
        let d = self.end - self.start;
        Sample {
            pos: self.start + d * s,
            vel: d * ds,
            acc: d * dds,
            phase: tau,
        }
    }
}
