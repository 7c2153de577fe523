//! The high-level loop: exercises of point-to-point reaches, each with a minimum-jerk
//! nominal trajectory, and the assistance that turns the patient's state into a requested
//! wrench (tunnel with help on stall, adaptive assist-as-needed, virtual wall).

pub mod adaptive;
pub mod assist;
pub mod trajectory;

use nalgebra::SVector;

pub use adaptive::{Adaptive, AdaptiveConfig, AdaptiveForce, Basis};
pub use assist::{Tunnel, TunnelConfig, TunnelForce, VirtualWall};
pub use trajectory::{MinJerk, Sample};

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
    /// An optional virtual wall, added to any assistance.
    pub wall: Option<VirtualWall<N>>,
    /// Largest magnitude of the requested wrench (N); larger requests are scaled down.
    pub max_wrench: f64,
}

/// The current reach.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Reach<const N: usize> {
    plan: MinJerk<N>,
    t: f64,
    movement: usize,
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
    /// Index of the current movement (target).
    pub movement: usize,
    /// Distance from the target.
    pub target_error: f64,
    /// Magnitude of the assistance part of the command.
    pub assistance: f64,
    /// Magnitude of the learned (adaptive) part.
    pub learned: f64,
    /// Help along the path (tunnel, on stall).
    pub help: f64,
}

/// The high-level controller with `K` basis functions and `P` parameter sets.
#[derive(Clone, Debug)]
pub struct HighLevel<const N: usize, const K: usize, const P: usize> {
    cfg: Config<N, K>,
    adaptive: Adaptive<N, K, P>,
    reach: Option<Reach<N>>,
    target: SVector<f64, N>,
    seq: u32,
}

impl<const N: usize, const K: usize, const P: usize> HighLevel<N, K, P> {
    /// A high level with no reach planned.
    pub fn new(cfg: Config<N, K>) -> Self {
        Self {
            cfg,
            adaptive: Adaptive::new(cfg.adaptive),
            reach: None,
            target: SVector::zeros(),
            seq: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &Config<N, K> {
        &self.cfg
    }

    /// The adaptive model (for inspection and logging).
    pub fn adaptive(&self) -> &Adaptive<N, K, P> {
        &self.adaptive
    }

    /// Starts reach `movement` from the current position `from` to `target`.
    pub fn set_target(&mut self, movement: usize, from: SVector<f64, N>, target: SVector<f64, N>) {
        let plan = MinJerk::new(from, target, self.cfg.move_duration);
        self.target = target;
        self.reach = Some(Reach {
            plan,
            t: 0.0,
            movement,
            tunnel: Tunnel::new(self.cfg.tunnel, from, target),
        });
    }

    /// One period, from the low level's pose and velocity estimates.
    pub fn step(
        &mut self,
        pose: &SVector<f64, N>,
        velocity: &SVector<f64, N>,
        dt: f64,
    ) -> Output<N> {
        self.seq = self.seq.wrapping_add(1);
        let mut wrench = SVector::<f64, N>::zeros();
        let (mut learned, mut help, mut phase, mut movement, mut desired) =
            (0.0, 0.0, 1.0, 0, *pose);
        if let Some(r) = self.reach.as_mut() {
            r.t += dt;
            let s = r.plan.sample(r.t);
            phase = s.phase;
            movement = r.movement;
            desired = s.pos;
            match self.cfg.assistance {
                Assistance::None => {}
                Assistance::Tunnel => {
                    let f = r.tunnel.step(pose, velocity, dt);
                    wrench += f.force;
                    help = f.help;
                }
                Assistance::Adaptive => {
                    let f = self
                        .adaptive
                        .step(pose, velocity, &s.pos, &s.vel, s.phase, r.movement, dt);
                    wrench += f.force;
                    learned = f.learned.norm();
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
            movement,
            target_error: (pose - self.target).norm(),
            assistance,
            learned,
            help,
        }
    }
}
