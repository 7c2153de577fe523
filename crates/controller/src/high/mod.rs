//! The high-level loop: exercises of point-to-point reaches, each with a minimum-jerk
//! nominal trajectory along the geodesic of the device's pose space, and the assistance that
//! turns the patient's state into a requested wrench (tunnel with help on stall, adaptive
//! assist-as-needed, virtual wall).
//!
//! Poses, errors and velocities go through a [`Geometry`] (the device's chart), so the same
//! code serves the planar robots, the wrist and the shoulder; the requested wrench is in the
//! frame the device's W is dual to (N, or N·m about the joint).

pub mod adaptive;
pub mod assist;
pub mod geometry;
pub mod trajectory;

use nalgebra::SVector;

pub use adaptive::{Adaptive, AdaptiveConfig, AdaptiveForce, Basis};
pub use assist::{Tunnel, TunnelConfig, TunnelForce, VirtualWall};
pub use geometry::{Chart, Flat, Geometry};
pub use trajectory::{MinJerk, Profile, Sample};

use crate::low::Command;

/// Which assistance the high level gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Assistance {
    /// No force (transparent), apart from a virtual wall if one is set.
    None,
    /// The impedance tunnel around the nominal path, with help on lack of progress.
    Tunnel,
    /// Adaptive assist-as-needed.
    Adaptive,
}

/// How the adaptive models are shared between movements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Models {
    /// One model for every movement (Wolbrecht et al.).
    Shared,
    /// One model per movement, a movement being its start and end targets, so that every
    /// repetition of a movement uses (and refines) the same model (Rosati, Bobrow and
    /// Reinkensmeyer 2008). When every slot is taken, the least recently used one is
    /// cleared for the new movement.
    PerMovement,
}

/// Configuration of the high level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<const N: usize, const K: usize> {
    /// Which assistance.
    pub assistance: Assistance,
    /// Duration of each planned reach (s).
    pub move_duration: f64,
    /// Tunnel parameters.
    pub tunnel: TunnelConfig,
    /// Adaptive-controller parameters.
    pub adaptive: AdaptiveConfig<N, K>,
    /// How the adaptive models are shared.
    pub models: Models,
    /// Two targets closer than this are the same for the movement key (m or rad).
    pub same_target: f64,
    /// An optional virtual wall, added to any assistance.
    pub wall: Option<VirtualWall<N>>,
    /// Largest magnitude of the requested wrench (N or N·m); larger requests are scaled down.
    pub max_wrench: f64,
}

/// The current reach.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Reach<const N: usize> {
    plan: MinJerk<N>,
    /// The twist from the plan's start to its end.
    delta: SVector<f64, N>,
    t: f64,
    slot: usize,
    tunnel: Tunnel<N>,
}

/// One period's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output<const N: usize> {
    /// The command for the low level (fresh sequence number every period).
    pub command: Command<N>,
    /// The nominal position now.
    pub desired: SVector<f64, N>,
    /// Phase of the reach, t/T in [0, 1] (1 when idle).
    pub phase: f64,
    /// The adaptive model (slot) the current movement uses.
    pub model: usize,
    /// Distance from the target (m or rad; the geodesic angle on the shoulder).
    pub target_error: f64,
    /// Distance from the nominal position now (same units).
    pub tracking_error: f64,
    /// Magnitude of the assistance part of the command.
    pub assistance: f64,
    /// The learned (adaptive) part.
    pub learned: SVector<f64, N>,
    /// Help along the path (tunnel, on stall).
    pub help: f64,
}

/// The high-level controller with `K` basis functions and `P` parameter sets, in the pose
/// space `G`.
#[derive(Clone, Debug)]
pub struct HighLevel<const N: usize, const K: usize, const P: usize, G = Flat> {
    cfg: Config<N, K>,
    geometry: G,
    adaptive: Adaptive<N, K, P>,
    reach: Option<Reach<N>>,
    target: SVector<f64, N>,
    /// The movement (start target, end target) each slot's model belongs to.
    keys: [Option<(SVector<f64, N>, SVector<f64, N>)>; P],
    /// When each slot was last given a movement (for the least-recently-used choice).
    used: [u64; P],
    reaches: u64,
    seq: u32,
}

impl<const N: usize, const K: usize, const P: usize> HighLevel<N, K, P, Flat> {
    /// A high level for vector poses, with no reach planned.
    pub fn new(cfg: Config<N, K>) -> Self {
        Self::with_geometry(cfg, Flat)
    }
}

impl<const N: usize, const K: usize, const P: usize, G: Geometry<N>> HighLevel<N, K, P, G> {
    /// A high level in the pose space `geometry`, with no reach planned.
    pub fn with_geometry(cfg: Config<N, K>, geometry: G) -> Self {
        Self {
            cfg,
            geometry,
            adaptive: Adaptive::new(cfg.adaptive),
            reach: None,
            target: SVector::zeros(),
            keys: [None; P],
            used: [0; P],
            reaches: 0,
            seq: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &Config<N, K> {
        &self.cfg
    }

    /// The pose space.
    pub fn geometry(&self) -> &G {
        &self.geometry
    }

    /// The adaptive model (for inspection and logging).
    pub fn adaptive(&self) -> &Adaptive<N, K, P> {
        &self.adaptive
    }

    /// The slot of the current movement's model (0 with no reach planned).
    pub fn model(&self) -> usize {
        self.reach.map_or(0, |r| r.slot)
    }

    fn same(&self, a: &SVector<f64, N>, b: &SVector<f64, N>) -> bool {
        self.geometry.difference(a, b).norm() <= self.cfg.same_target
    }

    /// The model slot of the movement from target `start` to target `end`: the one that
    /// served it before, else a free one, else the least recently used one (cleared).
    fn slot_for(&mut self, start: &SVector<f64, N>, end: &SVector<f64, N>) -> usize {
        if self.cfg.models == Models::Shared || P <= 1 {
            return 0;
        }
        self.reaches += 1;
        let found = self
            .keys
            .iter()
            .position(|k| k.is_some_and(|(s, e)| self.same(&s, start) && self.same(&e, end)));
        let slot = match found {
            Some(i) => i,
            None => {
                let i = self
                    .keys
                    .iter()
                    .position(Option::is_none)
                    .unwrap_or_else(|| {
                        (0..P)
                            .min_by_key(|&i| self.used.get(i).copied().unwrap_or(0))
                            .unwrap_or(0)
                    });
                self.adaptive.reset_slot(i);
                if let Some(k) = self.keys.get_mut(i) {
                    *k = Some((*start, *end));
                }
                i
            }
        };
        if let Some(u) = self.used.get_mut(slot) {
            *u = self.reaches;
        }
        slot
    }

    /// Starts a reach from the current position `from` to `target`. The movement is the
    /// previous target to this one (the first reach starts from `from`); re-planning toward
    /// the current target (after a hold) keeps the current movement and model.
    pub fn set_target(&mut self, from: SVector<f64, N>, target: SVector<f64, N>) {
        let slot = match self.reach {
            Some(r) if self.same(&self.target, &target) => r.slot,
            Some(_) => {
                let start = self.target;
                self.slot_for(&start, &target)
            }
            None => self.slot_for(&from, &target),
        };
        let plan = MinJerk::new(from, target, self.cfg.move_duration);
        self.target = target;
        self.reach = Some(Reach {
            plan,
            delta: self.geometry.difference(&from, &target),
            t: 0.0,
            slot,
            tunnel: Tunnel::new(self.cfg.tunnel, from, target),
        });
    }

    /// One period, from the low level's pose and velocity (twist) estimates.
    pub fn step(
        &mut self,
        pose: &SVector<f64, N>,
        velocity: &SVector<f64, N>,
        dt: f64,
    ) -> Output<N> {
        self.seq = self.seq.wrapping_add(1);
        let mut wrench = SVector::<f64, N>::zeros();
        let (mut learned, mut help, mut phase, mut model, mut desired) =
            (SVector::zeros(), 0.0, 1.0, 0, *pose);
        let g = &self.geometry;
        if let Some(r) = self.reach.as_mut() {
            r.t += dt;
            let p = r.plan.profile(r.t);
            phase = p.phase;
            model = r.slot;
            desired = g.retract(&r.plan.start, &(r.delta * p.s));
            match self.cfg.assistance {
                Assistance::None => {}
                Assistance::Tunnel => {
                    let f = r.tunnel.step_on(g, pose, velocity, dt);
                    wrench += f.force;
                    help = f.help;
                }
                Assistance::Adaptive => {
                    let e = g.difference(&desired, pose);
                    let ed = velocity - r.delta * p.rate;
                    let at = g.difference(&self.cfg.adaptive.origin, pose);
                    let f = self.adaptive.step_error(&at, &e, &ed, p.phase, r.slot, dt);
                    wrench += f.force;
                    learned = f.learned;
                }
            }
        }
        let assistance = wrench.norm();
        if let Some(w) = &self.cfg.wall {
            wrench += w.force(pose);
        }
        let n = wrench.norm();
        if n > self.cfg.max_wrench && n > 0.0 {
            wrench *= self.cfg.max_wrench / n;
        }
        Output {
            command: Command {
                seq: self.seq,
                wrench,
            },
            desired,
            phase,
            model,
            target_error: g.difference(&self.target, pose).norm(),
            tracking_error: g.difference(&desired, pose).norm(),
            assistance,
            learned,
            help,
        }
    }
}
