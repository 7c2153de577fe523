//! Impedance assistance: the tunnel around the nominal path with help on lack of progress,
//! and a flat elastic virtual wall.

use nalgebra::SVector;

use super::geometry::{Flat, Geometry};

/// The fraction of the path, at its end, over which the help fades out.
pub const HELP_TAPER: f64 = 0.3;

/// Parameters of the tunnel-like force field (Rosati et al., III.B).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TunnelConfig {
    /// Half-width of the tunnel around the nominal segment (m or rad). No force inside.
    pub half_width: f64,
    /// Stiffness of the elastic tunnel walls (N/m, or N·m/rad).
    pub stiffness: f64,
    /// Damping applied to the lateral velocity while outside the tunnel (N·s/m, or
    /// N·m·s/rad).
    pub damping: f64,
    /// Progress along the path (fraction of the segment) that counts as progress within
    /// `stall_time`: less is a lack of progress.
    pub progress_eps: f64,
    /// Time without progress after which the controller helps along the path (s).
    pub stall_time: f64,
    /// How fast the help force grows once stalled (N/s, or N·m/s).
    pub help_rate: f64,
    /// Largest help force (N, or N·m).
    pub help_max: f64,
}

/// The planar defaults (N, m); angular devices need their own (see `cdpr_device::device::Control`).
impl Default for TunnelConfig {
    fn default() -> Self {
        Self {
            half_width: 0.01,
            stiffness: 500.0,
            damping: 5.0,
            progress_eps: 0.01,
            stall_time: 0.5,
            help_rate: 20.0,
            help_max: 15.0,
        }
    }
}

/// The tunnel around the segment from `start` to `end`, with its lack-of-progress timer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tunnel<const N: usize> {
    cfg: TunnelConfig,
    start: SVector<f64, N>,
    end: SVector<f64, N>,
    best: f64,
    stalled_for: f64,
    help: f64,
}

/// What the tunnel did this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TunnelForce<const N: usize> {
    /// Total force (walls plus help).
    pub force: SVector<f64, N>,
    /// Distance from the nominal segment.
    pub lateral: f64,
    /// Progress along the segment, 0 at the start and 1 at the target.
    pub progress: f64,
    /// Magnitude of the help along the path (it fades within the half-width of the end).
    pub help: f64,
}

impl<const N: usize> Tunnel<N> {
    /// A tunnel for one reach.
    pub fn new(cfg: TunnelConfig, start: SVector<f64, N>, end: SVector<f64, N>) -> Self {
        Self {
            cfg,
            start,
            end,
            best: 0.0,
            stalled_for: 0.0,
            help: 0.0,
        }
    }

    /// Force at position `x`, velocity `v`, after `dt` seconds (vector poses).
    pub fn step(&mut self, x: &SVector<f64, N>, v: &SVector<f64, N>, dt: f64) -> TunnelForce<N> {
        self.step_on(&Flat, x, v, dt)
    }

    /// Force in the pose space `g`, with `v` a twist: the nominal path is the geodesic from
    /// the start to the end, progress is read in the chart about the start (where that
    /// geodesic is a straight line), and the lateral offset is the twist from the nearest
    /// path point to `x`, so the walls push along it.
    pub fn step_on<G: Geometry<N>>(
        &mut self,
        g: &G,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        dt: f64,
    ) -> TunnelForce<N> {
        let d = g.difference(&self.start, &self.end);
        let len2 = d.norm_squared();
        let (progress, dir) = if len2 > 1e-18 {
            (
                (g.difference(&self.start, x).dot(&d) / len2).clamp(0.0, 1.0),
                d / crate::sqrt(len2),
            )
        } else {
            (1.0, SVector::zeros())
        };
        let closest = g.retract(&self.start, &(d * progress));
        let off = g.difference(&closest, x);
        let lateral = off.norm();
        let mut force = SVector::zeros();
        if lateral > self.cfg.half_width && lateral > 0.0 {
            let n = off / lateral;
            force -= n
                * (self.cfg.stiffness * (lateral - self.cfg.half_width)
                    + self.cfg.damping * v.dot(&n));
        }
        if progress > self.best + self.cfg.progress_eps {
            self.best = progress;
            self.stalled_for = 0.0;
        } else {
            self.stalled_for += dt;
        }
        // The help grows while the patient is stalled, is kept while they progress with it
        // (so that a patient who needs it keeps it: the least help that keeps them moving),
        // and fades out once the end of the path is reached.
        let step = self.cfg.help_rate * dt;
        self.help = if progress >= 1.0 {
            (self.help - step).max(0.0)
        } else if self.stalled_for > self.cfg.stall_time {
            (self.help + step).min(self.cfg.help_max)
        } else {
            self.help
        };
        // Over the last `HELP_TAPER` of the path (at least the tunnel's half-width) the help
        // fades to nothing, so that it brings the patient to the end of the tunnel without
        // throwing them past it.
        let len = crate::sqrt(len2);
        let fade = (HELP_TAPER * len).max(self.cfg.half_width);
        let taper = if fade > 0.0 {
            ((1.0 - progress) * len / fade).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let help = self.help * taper;
        force += dir * help;
        TunnelForce {
            force,
            lateral,
            progress,
            help,
        }
    }
}

/// A flat elastic wall: the half-space `normal · x > offset` pushes back with stiffness `k`.
/// The paper's test scene is `normal = (0, 1)`, `offset = 0.150 m`, `k = 3000 N/m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VirtualWall<const N: usize> {
    /// Unit normal pointing into the wall.
    pub normal: SVector<f64, N>,
    /// Position of the wall surface along the normal (m).
    pub offset: f64,
    /// Stiffness (N/m).
    pub stiffness: f64,
}

impl<const N: usize> VirtualWall<N> {
    /// A wall; the normal is normalised (a zero normal gives a wall that never acts).
    pub fn new(normal: SVector<f64, N>, offset: f64, stiffness: f64) -> Self {
        let n = normal.norm();
        let normal = if n > 0.0 && n.is_finite() {
            normal / n
        } else {
            SVector::zeros()
        };
        Self {
            normal,
            offset,
            stiffness,
        }
    }

    /// Reaction force at `x`: zero outside the wall.
    pub fn force(&self, x: &SVector<f64, N>) -> SVector<f64, N> {
        let pen = self.normal.dot(x) - self.offset;
        if pen > 0.0 {
            -self.normal * (self.stiffness * pen)
        } else {
            SVector::zeros()
        }
    }
}
