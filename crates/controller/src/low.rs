//! The low-level loop (1 kHz by default, up to 10 kHz): forward kinematics from the encoders,
//! force distribution with force scaling, conversion to motor torques, and surveillance with
//! a latched fault state machine.
//!
//! Safety rule: whatever happens, every commanded tension is inside `[f_min, f_max]`.
//!
//! Poses are moved and compared through the device's chart ([`CableRobot::retract`],
//! [`CableRobot::difference`]): the Gauss–Newton steps, the velocity estimate and every
//! error are twists in the frame W is dual to (for the shoulder, rotation vectors in the
//! global frame), so nothing here meets the coordinate singularity of a polar-like pose.
//! The high level's command is a wrench in the same frame.
//!
//! # The protective stop
//!
//! SafeHold and Fault are a protective stop in the sense of IEC 80601-2-78 (a stop that
//! brings the device to rest and holds it there), with the motors enabled:
//!
//! * **Sensing intact** ([`Hold::Brake`], then [`Hold::Pose`]): the cables hold the
//!   device's own load (gravity compensation) and brake the motion with the damping
//!   `stop.damping`; once the speed estimate is below `stop.rest_speed` (or after
//!   [`BRAKE_TIME`]) the pose reached is held with `stop.stiffness` and the same damping.
//!   The brake and hold wrench is capped at `stop.max_wrench` and rides on the held load
//!   with force scaling, so every tension stays within the bounds.
//! * **One encoder implausible** (a jump): that cable is left out of the fit from then on
//!   (every device has at least N + 1 cables, so the others still determine the pose) and the
//!   stop brakes as above. At rest it holds without feedback where the device's
//!   load-holding tensions hold it by themselves ([`LowLevel::open_hold_stable`]: the
//!   planar devices, the shoulder), since the fit on the remaining encoders has no
//!   redundancy left and may observe a direction poorly (on the shoulder the arm's axial
//!   rotation, whose estimate then shakes the pose hold); elsewhere (the wrist, whose hand
//!   falls over under constant tensions) it holds the pose on the remaining encoders.
//! * **Sensing failed** ([`Hold::Open`]: stale or inconsistent encoders, or a second
//!   encoder jumping): nothing measured can be trusted, so nothing is fed back. The cables hold the last tensions
//!   commanded with valid sensing and ramp them linearly, over `stop.ramp_time`, to the
//!   distribution that holds the device's own load at the last valid pose. The only force
//!   left on the patient is the load's own support: the stop never pushes.
//!
//! The policy per cause:
//!
//! | cause | state | stop |
//! |---|---|---|
//! | [`Fault::Watchdog`] (the high level went silent) | SafeHold | brake, then hold the pose; a fresh command resumes Running |
//! | [`Fault::EmergencyStop`] | Fault | brake, then hold the pose |
//! | [`Fault::NonFiniteCommand`] | Fault | brake, then hold the pose |
//! | [`Fault::Workspace`] | Fault | brake, then hold the pose (outside the box) |
//! | [`Fault::Overspeed`] | Fault | brake, then hold the pose |
//! | [`Fault::Distribution`] (the load cannot be held) | Fault | brake on the zero wrench if the load cannot be held, else as above |
//! | [`Fault::TensionBounds`] | Fault | brake, then hold the pose |
//! | [`Fault::StaleEncoders`] | Fault | open: last valid tensions, ramped to the load-holding ones |
//! | [`Fault::EncoderJump`] | Fault | brake on the other encoders, then the open hold where it is stable, else hold the pose on them; open if they fail too |
//! | [`Fault::Kinematics`] (the fit failed) | Fault | open |
//!
//! A stop that brakes switches to the open hold as soon as its own sensing fails (stale or
//! jumping encoders, a failed fit). Idle (after a reset or a disarm) holds every cable at
//! `f_min` with the motors disabled.

// `!(x > limit)` is meant: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use cdpr_core::CableRobot;
use cdpr_core::math::{Real, sqrt};
use cdpr_core::solve::{Bounds, Objective, SolveError, solve, solve_scaled, solve_scaled_on};
use cdpr_core::stiffness::holds_without_feedback;
use nalgebra::{SMatrix, SVector};

/// Longest time the stop brakes before it holds the pose reached, whatever the speed (s).
pub const BRAKE_TIME: f64 = 0.5;

/// Bisection steps of the axial-force limit (the scale is found to 2⁻²⁴ of its range).
const AXIAL_STEPS: u32 = 24;

/// The controller's states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum State {
    /// Motors disabled; waiting for an arm request.
    Idle,
    /// Encoders calibrated, cables pretensioned; waiting for the high level's first command.
    Armed,
    /// Distributing the high level's requested wrench.
    Running,
    /// The high level went silent: a protective stop until it speaks again.
    SafeHold,
    /// A latched fault, with a protective stop; only [`Request::Reset`] leaves it.
    Fault,
}

impl State {
    /// A short name for logs.
    pub fn name(self) -> &'static str {
        match self {
            State::Idle => "idle",
            State::Armed => "armed",
            State::Running => "running",
            State::SafeHold => "safe-hold",
            State::Fault => "fault",
        }
    }

    /// A stable numeric code for messages.
    pub fn code(self) -> u8 {
        match self {
            State::Idle => 0,
            State::Armed => 1,
            State::Running => 2,
            State::SafeHold => 3,
            State::Fault => 4,
        }
    }

    /// The state of a code ([`State::code`]), if it is one.
    pub fn from_code(code: u8) -> Option<State> {
        match code {
            0 => Some(State::Idle),
            1 => Some(State::Armed),
            2 => Some(State::Running),
            3 => Some(State::SafeHold),
            4 => Some(State::Fault),
            _ => None,
        }
    }
}

/// Why the controller faulted (latched) or entered SafeHold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// The emergency-stop input is active.
    EmergencyStop,
    /// The encoder reading has not been refreshed for the configured number of periods.
    StaleEncoders,
    /// An encoder jumped by more than the configured number of counts in one period.
    EncoderJump {
        /// The cable (0-based).
        cable: usize,
    },
    /// The requested wrench contains NaN or infinity.
    NonFiniteCommand,
    /// Forward kinematics did not converge (residual in m).
    Kinematics {
        /// RMS length residual after the last iteration (m).
        residual: f64,
    },
    /// The pose estimate left the workspace box plus its margin.
    Workspace {
        /// The pose coordinate (0-based) that is outside.
        coordinate: usize,
    },
    /// The velocity estimate exceeds the limit.
    Overspeed,
    /// Even the zero wrench cannot be held within the bounds at this pose.
    Distribution(SolveError),
    /// A computed tension was outside the bounds (never expected; checked anyway).
    TensionBounds {
        /// The cable (0-based).
        cable: usize,
    },
    /// The high level's heartbeat stopped (SafeHold, not latched).
    Watchdog,
}

impl Fault {
    /// Whether the fault says the sensing as a whole has failed (the stop then feeds
    /// nothing back: [`Hold::Open`]). A single jumping encoder is not: the others still
    /// determine the pose.
    pub fn is_sensing(&self) -> bool {
        matches!(self, Fault::StaleEncoders | Fault::Kinematics { .. })
    }

    /// The fault's code in status messages and logs (1–10; 0 is "no fault").
    pub fn code(&self) -> u8 {
        match self {
            Fault::EmergencyStop => 1,
            Fault::StaleEncoders => 2,
            Fault::EncoderJump { .. } => 3,
            Fault::NonFiniteCommand => 4,
            Fault::Kinematics { .. } => 5,
            Fault::Workspace { .. } => 6,
            Fault::Overspeed => 7,
            Fault::Distribution(_) => 8,
            Fault::TensionBounds { .. } => 9,
            Fault::Watchdog => 10,
        }
    }

    /// The name of a fault code ([`Fault::code`]; 0 is `none`, any other `unknown`).
    pub fn code_name(code: u8) -> &'static str {
        match code {
            0 => "none",
            1 => "emergency-stop",
            2 => "stale-encoders",
            3 => "encoder-jump",
            4 => "non-finite-command",
            5 => "kinematics",
            6 => "workspace",
            7 => "overspeed",
            8 => "distribution",
            9 => "tension-bounds",
            10 => "watchdog",
            _ => "unknown",
        }
    }
}

/// What the protective stop is doing (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Hold {
    /// No stop (Idle, Armed, Running).
    None,
    /// Braking the motion, holding the load.
    Brake,
    /// At rest: holding the pose reached and the load.
    Pose,
    /// Sensing has failed: the last valid tensions, ramped to the load-holding ones.
    Open,
}

impl Hold {
    /// A short name for logs.
    pub fn name(self) -> &'static str {
        match self {
            Hold::None => "none",
            Hold::Brake => "brake",
            Hold::Pose => "pose",
            Hold::Open => "open",
        }
    }

    /// A stable numeric code for messages.
    pub fn code(self) -> u8 {
        match self {
            Hold::None => 0,
            Hold::Brake => 1,
            Hold::Pose => 2,
            Hold::Open => 3,
        }
    }

    /// The phase of a code ([`Hold::code`]), if it is one.
    pub fn from_code(code: u8) -> Option<Hold> {
        match code {
            0 => Some(Hold::None),
            1 => Some(Hold::Brake),
            2 => Some(Hold::Pose),
            3 => Some(Hold::Open),
            _ => None,
        }
    }
}

/// What the low level does when the cables cannot exert the whole request within `f_max`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Saturation {
    /// The device's own load held in full and the largest feasible multiple `s ∈ [0, 1]`
    /// of the assistance on top, with `f_min ≤ f ≤ f_max` in the distribution itself: the
    /// default. The assistance keeps its direction and the load stays held.
    ScaleAssistance,
    /// The Sophia paper's force scaling: the distribution without upper bound, the whole
    /// tension vector multiplied by `s = f_max / max f` when it exceeds `f_max` (load
    /// included); cables that would fall below `f_min` are held at `f_min`.
    ScaleAll,
    /// No scaling (the paper's fig. 7): the distribution without upper bound, each cable
    /// clamped at `f_max` on its own. The exerted wrench then changes direction.
    Clamp,
}

/// The protective stop's gains (see the module documentation). Units: N·s/m and N/m on
/// a planar device, N·m·s/rad and N·m/rad on an angular one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopConfig<T: Real = f64> {
    /// Brake damping.
    pub damping: T,
    /// Stiffness of the pose hold.
    pub stiffness: T,
    /// Speed below which the device is at rest and its pose is held (m/s or rad/s).
    pub rest_speed: T,
    /// With failed sensing, the time to ramp to the load-holding tensions (s).
    pub ramp_time: T,
    /// Largest brake or hold wrench (N or N·m).
    pub max_wrench: T,
}

/// A state change, reported in the status output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// State before.
    pub from: State,
    /// State after.
    pub to: State,
    /// The cause, if a fault or the watchdog caused it.
    pub reason: Option<Fault>,
}

/// An operator request to the state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Request {
    /// Nothing.
    #[default]
    None,
    /// Idle → Armed: calibrate the encoders at the home pose and pretension.
    Arm,
    /// Any non-fault state → Idle.
    Disarm,
    /// Fault → Idle: clears the latched fault.
    Reset,
}

/// What the high level sends each of its periods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command<const N: usize, T: Real = f64> {
    /// Sequence number; a command counts as fresh when it differs from the last one seen.
    pub seq: u32,
    /// The requested assistance wrench (W's units: N, or N·m).
    pub wrench: SVector<T, N>,
}

/// One period's inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Input<const N: usize, const M: usize, T: Real = f64> {
    /// Encoder counts of each winch (positive = cable paid out).
    pub encoder_counts: [i64; M],
    /// Sequence number of the encoder reading; unchanged means stale.
    pub encoder_seq: u32,
    /// The latest command from the high level.
    pub command: Command<N, T>,
    /// The emergency-stop input.
    pub estop: bool,
    /// An operator request.
    pub request: Request,
}

/// Configuration of the low level, all SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<const N: usize, const M: usize, T: Real = f64> {
    /// Control period (s): 1e-3 for 1 kHz.
    pub dt: T,
    /// Tension bounds.
    pub bounds: Bounds<M, T>,
    /// Drum radius of each winch (m): torque = tension · radius.
    pub drum_radius: T,
    /// Cable length per encoder count (m).
    pub length_per_count: T,
    /// Cable compliance `1 / (E·A)` (1/N): the encoders measure the unstretched length paid
    /// out, and a cable under tension `f` is `(1 + f / E·A)` times longer. 0 for rigid cables.
    pub cable_compliance: T,
    /// Pose at which the device is when it is armed (encoder calibration).
    pub home: SVector<T, N>,
    /// Periods without a fresh command before SafeHold.
    pub watchdog_periods: u32,
    /// Periods without a fresh encoder reading before a StaleEncoders fault.
    pub stale_encoder_periods: u32,
    /// Largest plausible change of one encoder in one period (counts).
    pub max_encoder_step: i64,
    /// Lower corner of the workspace box (pose units).
    pub workspace_min: SVector<T, N>,
    /// Upper corner of the workspace box (pose units).
    pub workspace_max: SVector<T, N>,
    /// Tolerance beyond the box before a Workspace fault (pose units).
    pub workspace_margin: T,
    /// Largest allowed norm of the velocity estimate (pose units per second).
    pub max_speed: T,
    /// Cut-off of the first-order velocity filter (Hz).
    pub velocity_cutoff_hz: T,
    /// Gauss–Newton iterations per period (bounded).
    pub fk_iterations: u32,
    /// Largest acceptable RMS length residual of the forward kinematics (m).
    pub fk_tolerance: T,
    /// Add the device's holding wrench (gravity compensation) to every request.
    pub gravity_compensation: bool,
    /// What to do when `f_max` is not enough for the request.
    pub saturation: Saturation,
    /// Objective of the distribution.
    pub objective: Objective,
    /// Largest force the cables may press along the limb ([`CableRobot::axial_force_coefficients`]:
    /// Shao's LAFI, N): the assistance is scaled down to respect it (`INFINITY`: no limit;
    /// ignored on devices without the index).
    pub axial_force_limit: T,
    /// The protective stop.
    pub stop: StopConfig<T>,
}

/// One period's outputs: commands and status.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output<const N: usize, const M: usize, T: Real = f64> {
    /// Motor torque commands at the drums (N·m).
    pub motor_torques: SVector<T, M>,
    /// The commanded tensions (N), always within the bounds.
    pub tensions: SVector<T, M>,
    /// Whether the motors are enabled (false in Idle).
    pub motors_enabled: bool,
    /// The wrench the commanded tensions exert at the estimated pose.
    pub exerted: SVector<T, N>,
    /// The wrench that was requested (assistance plus gravity compensation).
    pub requested: SVector<T, N>,
    /// Force-scaling factor of this period (1 when nothing was scaled): the fraction of
    /// the assistance (or, under [`Saturation::ScaleAll`], of the whole wrench) exerted.
    pub scale: T,
    /// The force the tensions press along the limb (Shao's LAFI, N), on devices that have
    /// the index.
    pub axial_force: Option<T>,
    /// Whether the assistance was scaled down this period to keep the axial force within
    /// its limit.
    pub axial_limited: bool,
    /// What the protective stop is doing.
    pub hold: Hold,
    /// Pose estimate.
    pub pose: SVector<T, N>,
    /// Filtered velocity estimate: the twist W is dual to (zero once sensing has failed).
    pub velocity: SVector<T, N>,
    /// RMS cable-length residual of the forward kinematics (m).
    pub fk_residual: T,
    /// State after this period.
    pub state: State,
    /// The latched fault, if any (or the watchdog cause while in SafeHold).
    pub fault: Option<Fault>,
    /// The transition that happened in this period, if any.
    pub transition: Option<Transition>,
    /// Number of transitions since start.
    pub transitions: u32,
}

/// The stages of one period, in the order [`LowLevel::step_timed`] completes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Operator requests, encoder freshness and plausibility, arming.
    Inputs,
    /// The Gauss–Newton iterations of the forward kinematics.
    GaussNewton,
    /// The kinematics at the final estimate: residual and structure matrix W.
    Structure,
    /// Velocity filter, workspace and speed limits, heartbeat and watchdog.
    Surveillance,
    /// Force distribution (gravity compensation, force scaling) or the protective stop.
    Distribution,
    /// The last line of defence on the tensions, exerted wrench, torques.
    Output,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 6] = [
        Stage::Inputs,
        Stage::GaussNewton,
        Stage::Structure,
        Stage::Surveillance,
        Stage::Distribution,
        Stage::Output,
    ];

    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Inputs => "inputs",
            Stage::GaussNewton => "gauss-newton",
            Stage::Structure => "structure",
            Stage::Surveillance => "surveillance",
            Stage::Distribution => "distribution",
            Stage::Output => "output",
        }
    }
}

/// Told when each [`Stage`] of a period ends (a cycle counter on a motor board); `()` does
/// nothing and compiles away.
pub trait StageClock {
    /// `stage` has just ended.
    fn mark(&mut self, stage: Stage);
}

impl StageClock for () {
    #[inline(always)]
    fn mark(&mut self, _: Stage) {}
}

/// The cable lengths and W at a pose.
type AtPose<T, const N: usize, const M: usize> = (SVector<T, M>, SMatrix<T, N, M>);

/// A forward-kinematics result: pose, RMS residual, and the lengths and W at the pose.
type Fit<T, const N: usize, const M: usize> = (SVector<T, N>, T, AtPose<T, N, M>);

/// The open hold's ramp: from the last valid tensions to the load-holding ones.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Ramp<T: Real, const M: usize> {
    from: SVector<T, M>,
    to: SVector<T, M>,
    elapsed: T,
}

/// The low-level loop for device `R`, computing in `T` (`f64` unless said otherwise; `f32`
/// on a motor board with a single-precision FPU).
#[derive(Clone, Debug)]
pub struct LowLevel<R, const N: usize, const M: usize, T: Real = f64> {
    robot: R,
    cfg: Config<N, M, T>,
    state: State,
    fault: Option<Fault>,
    transitions: u32,
    length_offset: SVector<T, M>,
    calibrated: bool,
    pose: SVector<T, N>,
    velocity: SVector<T, N>,
    last_counts: Option<[i64; M]>,
    last_encoder_seq: Option<u32>,
    encoder_silent: u32,
    last_command_seq: Option<u32>,
    command_silent: u32,
    last_tensions: SVector<T, M>,
    /// The cable lengths and W at the pose estimate (computed once per period, used by
    /// every stage, and by the next period's first Gauss–Newton iteration, which starts
    /// from this pose). Kept at the last valid pose once sensing has failed.
    at_pose: Option<AtPose<T, N, M>>,
    hold: Hold,
    /// The cable whose encoder jumped: left out of the fit until a reset.
    excluded: Option<usize>,
    /// The pose held in [`Hold::Pose`].
    hold_pose: SVector<T, N>,
    /// Time since the stop began (s).
    stop_elapsed: T,
    ramp: Ramp<T, M>,
}

impl<R: CableRobot<N, M, T>, T: Real, const N: usize, const M: usize> LowLevel<R, N, M, T> {
    /// A controller in Idle.
    pub fn new(robot: R, cfg: Config<N, M, T>) -> Self {
        Self {
            robot,
            cfg,
            state: State::Idle,
            fault: None,
            transitions: 0,
            length_offset: SVector::zeros(),
            calibrated: false,
            pose: cfg.home,
            velocity: SVector::zeros(),
            last_counts: None,
            last_encoder_seq: None,
            encoder_silent: 0,
            last_command_seq: None,
            command_silent: 0,
            last_tensions: cfg.bounds.min,
            at_pose: None,
            hold: Hold::None,
            excluded: None,
            hold_pose: cfg.home,
            stop_elapsed: T::zero(),
            ramp: Ramp {
                from: cfg.bounds.min,
                to: cfg.bounds.min,
                elapsed: T::zero(),
            },
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The configuration.
    pub fn config(&self) -> &Config<N, M, T> {
        &self.cfg
    }

    /// The device model.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The latest pose estimate (the home pose before arming).
    pub fn pose(&self) -> SVector<T, N> {
        self.pose
    }

    /// The latest filtered velocity estimate.
    pub fn velocity(&self) -> SVector<T, N> {
        self.velocity
    }

    /// What the protective stop is doing.
    pub fn hold(&self) -> Hold {
        self.hold
    }

    /// W at the pose estimate of this period.
    fn structure(&self) -> Option<&SMatrix<T, N, M>> {
        self.at_pose.as_ref().map(|(_, w)| w)
    }

    fn go(&mut self, to: State, reason: Option<Fault>) -> Option<Transition> {
        if self.state == to {
            return None;
        }
        let t = Transition {
            from: self.state,
            to,
            reason,
        };
        self.state = to;
        self.transitions = self.transitions.wrapping_add(1);
        Some(t)
    }

    fn latch(&mut self, f: Fault) -> Option<Transition> {
        self.fault = Some(f);
        self.go(State::Fault, Some(f))
    }

    /// Geometric cable lengths from encoder counts: paid-out length stretched by the
    /// tension commanded in the last period.
    fn lengths(&self, counts: &[i64; M]) -> SVector<T, M> {
        (self.length_offset + counts_to_lengths(counts, self.cfg.length_per_count))
            .component_mul(&self.stretch())
    }

    /// `1 + f·c` per cable, with the last commanded tensions.
    fn stretch(&self) -> SVector<T, M> {
        self.last_tensions
            .map(|f| T::one() + f * self.cfg.cable_compliance)
    }

    /// Bounded Gauss–Newton fit of the pose to the measured lengths, from the last estimate,
    /// in twist steps (`∂L/∂δ = −Wᵀ`, then [`CableRobot::retract`]), so that it is as well
    /// conditioned as W itself whatever the pose coordinates. Returns the pose and the RMS
    /// residual of the last iteration.
    /// (Not generic over the clock, so that a board build keeps one copy of it.)
    #[cfg_attr(target_os = "none", inline(never))]
    fn gauss_newton(&self, measured: &SVector<T, M>) -> Result<(SVector<T, N>, T), Fault> {
        let fault = |rms: T| Fault::Kinematics {
            residual: rms.to_f64(),
        };
        let m = T::of(M as f64);
        let mut q = self.pose;
        let mut rms = T::INFINITY;
        // The kinematics at the starting pose is the last period's final one.
        let mut at_q = self.at_pose;
        for _ in 0..self.cfg.fk_iterations.max(1) {
            let (lengths, structure) = match at_q.take() {
                Some(k) => k,
                None => {
                    let k = self.robot.kinematics(&q).map_err(|_| fault(rms))?;
                    (k.lengths, k.structure)
                }
            };
            let r = self.masked(lengths - measured);
            rms = sqrt(r.norm_squared() / m);
            // JᵀJ = W Wᵀ with J = −Wᵀ. Levenberg–Marquardt damping of at least one ulp of
            // the trace (so that it acts in f32 too) keeps the step bounded near a singular W.
            let mut structure = structure;
            if let Some(c) = self.excluded {
                for (j, mut col) in structure.column_iter_mut().enumerate() {
                    if j == c {
                        col.fill(T::zero());
                    }
                }
            }
            let mut jtj = structure * structure.transpose();
            let damping = T::of(1e-10).fmax(T::default_epsilon()) * (jtj.trace() + T::of(1e-12));
            for i in 0..N {
                jtj[(i, i)] += damping;
            }
            let Some(ch) = jtj.cholesky() else {
                return Err(fault(rms));
            };
            let delta = ch.solve(&(structure * r));
            q = self.robot.retract(&q, &delta).map_err(|_| fault(rms))?;
            // Far below any encoder's resolution (1e-9 m or rad in f64, 1e-6 in f32).
            if delta.norm() < T::STEP_TOL {
                break;
            }
        }
        Ok((q, rms))
    }

    /// The kinematics at the fitted pose `q` (`rms` the fit's last residual): the residual
    /// there, checked against the tolerance, and the lengths and W.
    #[cfg_attr(target_os = "none", inline(never))]
    fn fit_at(
        &self,
        q: SVector<T, N>,
        rms: T,
        measured: &SVector<T, M>,
    ) -> Result<Fit<T, N, M>, Fault> {
        let fault = |rms: T| Fault::Kinematics {
            residual: rms.to_f64(),
        };
        let m = T::of(M as f64);
        let k = self.robot.kinematics(&q).map_err(|_| fault(rms))?;
        let rms = sqrt(self.masked(k.lengths - measured).norm_squared() / m);
        if !rms.is_finite() || rms > self.cfg.fk_tolerance || q.iter().any(|v| !v.is_finite()) {
            return Err(fault(rms));
        }
        Ok((q, rms, (k.lengths, k.structure)))
    }

    /// `r` with the excluded cable's entry zeroed.
    fn masked(&self, mut r: SVector<T, M>) -> SVector<T, M> {
        if let Some(v) = self.excluded.and_then(|c| r.get_mut(c)) {
            *v = T::zero();
        }
        r
    }

    /// The wrench the cables hold without any assistance: the device's own load when
    /// gravity compensation is on, else zero.
    fn base_wrench(&self) -> SVector<T, N> {
        if self.cfg.gravity_compensation {
            self.robot
                .holding_wrench(&self.pose)
                .unwrap_or(SVector::zeros())
        } else {
            SVector::zeros()
        }
    }

    /// [`LowLevel::base_wrench`] at the pose `q` (which keeps its own copy of this: calling
    /// it would cost the motor board 32 B of flash it does not have).
    fn base_wrench_at(&self, q: &SVector<T, N>) -> SVector<T, N> {
        if self.cfg.gravity_compensation {
            self.robot.holding_wrench(q).unwrap_or(SVector::zeros())
        } else {
            SVector::zeros()
        }
    }

    /// Whether the open hold's tensions at `q` (those that hold the device's load there, or
    /// the zero wrench's) hold the device near `q` without feedback
    /// ([`holds_without_feedback`]); false where they cannot be computed. The stop decides
    /// the same at its pose estimate, on the W of the period ([`LowLevel::holding`]).
    pub fn open_hold_stable(&self, q: &SVector<T, N>) -> bool {
        self.robot.kinematics(q).is_ok_and(|kin| {
            Self::hold_on(&kin.structure, &self.base_wrench_at(q), &self.cfg)
                .is_some_and(|t| self.holds_open(q, &t))
        })
    }

    /// Whether constant tensions `t` hold the device near `q` ([`holds_without_feedback`]).
    fn holds_open(&self, q: &SVector<T, N>, t: &SVector<T, M>) -> bool {
        holds_without_feedback(&self.robot, q, t).unwrap_or(false)
    }

    /// The distribution that holds `base` alone (zero assistance); the zero wrench's if
    /// the base cannot be held; `None` if neither can or W is unknown.
    #[cfg_attr(target_os = "none", inline(never))]
    fn holding(&self, base: &SVector<T, N>) -> Option<SVector<T, M>> {
        Self::hold_on(self.structure()?, base, &self.cfg)
    }

    /// [`LowLevel::holding`] on the structure matrix `w`.
    #[inline(always)]
    fn hold_on(
        w: &SMatrix<T, N, M>,
        base: &SVector<T, N>,
        cfg: &Config<N, M, T>,
    ) -> Option<SVector<T, M>> {
        let (b, obj) = (&cfg.bounds, cfg.objective);
        solve(w, base, b, obj)
            .or_else(|_| solve(w, &SVector::zeros(), b, obj))
            .ok()
            .map(|s| s.tensions)
    }

    /// Tensions for `base + assist` under `saturation`, with the factor `s` of what was
    /// scaled (see [`Saturation`]); exact in every case (no bisection).
    #[cfg_attr(target_os = "none", inline(never))]
    fn distribute(
        &self,
        base: &SVector<T, N>,
        assist: &SVector<T, N>,
        saturation: Saturation,
    ) -> Result<(SVector<T, M>, T), SolveError> {
        let Some(w) = self.structure() else {
            return Err(SolveError::RankDeficient);
        };
        let obj = self.cfg.objective;
        let b = &self.cfg.bounds;
        let zero = T::zero();
        if saturation != Saturation::ScaleAssistance {
            let total = base + assist;
            // The paper's distribution: without the upper bound (eq 2 without f_max), then
            // either each cable clamped at f_max (fig. 7), or the whole vector scaled until the
            // most loaded cable is at f_max (fig. 8), holding f_min. Where no cable exceeds
            // f_max this is the bounded optimum; beyond, it is not redistributed.
            let open = Bounds {
                min: b.min,
                max: SVector::repeat(T::INFINITY),
            };
            let f = solve(w, &total, &open, obj)?.tensions;
            if saturation == Saturation::Clamp {
                return Ok((f.zip_map(&b.max, |t, m| t.fmin(m)), T::one()));
            }
            let k = f.iter().zip(b.max.iter()).fold(T::one(), |k, (t, m)| {
                if *t > *m { k.fmin(*m / *t) } else { k }
            });
            let scaled = f.zip_map(&b.min, |t, lo| (t * k).fmax(lo));
            return Ok((scaled.zip_map(&b.max, |t, m| t.fmin(m)), k));
        }
        // Each tries the full request first, as `solve` does.
        let scaled = if base.iter().all(|v| *v == zero) {
            // The largest feasible multiple of the request.
            solve_scaled(w, &(base + assist), b, obj)
        } else {
            // The base held in full, the largest feasible part of the request on top (an
            // error if the base alone cannot be held).
            solve_scaled_on(w, base, assist, b, obj)
        };
        scaled.map(|s| (s.tensions, s.scale))
    }

    /// Keeps the axial force `c · f` (Shao's LAFI) of the tensions `f` for `base + s·assist`
    /// at most `cfg.axial_force_limit` by lowering `s` (bisection on the feasible side: the
    /// limit holds exactly); the base is never scaled. Returns the tensions, the scale, the
    /// axial force and whether the limit bound.
    fn limit_axial(
        &self,
        base: &SVector<T, N>,
        assist: &SVector<T, N>,
        f: SVector<T, M>,
        s: T,
    ) -> (SVector<T, M>, T, Option<T>, bool) {
        let Some(c) = self.robot.axial_force_coefficients(&self.pose) else {
            return (f, s, None, false);
        };
        let limit = self.cfg.axial_force_limit;
        let af = c.dot(&f);
        let Some(w) = self.structure() else {
            return (f, s, Some(af), false);
        };
        if !(af > limit) || !(s > T::zero()) {
            return (f, s, Some(af), false);
        }
        let (b, obj) = (&self.cfg.bounds, self.cfg.objective);
        // Every s' in [0, s] is feasible (the feasible set is convex); s' = 0 is the base alone.
        let Ok(at0) = solve(w, base, b, obj) else {
            return (f, s, Some(af), false);
        };
        let (mut lo, mut hi, mut best) = (T::zero(), s, at0.tensions);
        let half = T::of(0.5);
        for _ in 0..AXIAL_STEPS {
            let mid = (lo + hi) * half;
            match solve(w, &(base + assist * mid), b, obj) {
                Ok(x) if !(c.dot(&x.tensions) > limit) => {
                    lo = mid;
                    best = x.tensions;
                }
                _ => hi = mid,
            }
        }
        (best, lo, Some(c.dot(&best)), true)
    }

    /// Starts the protective stop: braking if the sensing is intact, else the open hold
    /// from the last valid tensions to the load-holding ones at the last valid pose.
    #[cfg_attr(target_os = "none", inline(never))]
    fn begin_stop(&mut self, sensing_ok: bool) {
        self.stop_elapsed = T::zero();
        if sensing_ok {
            self.hold = Hold::Brake;
            self.hold_pose = self.pose;
        } else {
            self.begin_open();
        }
    }

    #[cfg_attr(target_os = "none", inline(never))]
    fn begin_open(&mut self) {
        let from = self.last_tensions;
        let to = self.holding(&self.base_wrench()).unwrap_or(from);
        self.ramp = Ramp {
            from,
            to,
            elapsed: T::zero(),
        };
        self.hold = Hold::Open;
        self.velocity = SVector::zeros();
    }

    /// The brake and hold wrench of this period (advances Brake to Pose).
    #[cfg_attr(target_os = "none", inline(never))]
    fn stop_wrench(&mut self) -> SVector<T, N> {
        let c = self.cfg.stop;
        let mut w = -(self.velocity * c.damping);
        if self.hold == Hold::Pose
            && let Ok(e) = self.robot.difference(&self.hold_pose, &self.pose)
        {
            w -= e * c.stiffness;
        }
        let n = w.norm();
        if n > c.max_wrench {
            w *= c.max_wrench / n;
        }
        if w.iter().all(|v| v.is_finite()) {
            w
        } else {
            SVector::zeros()
        }
    }

    /// Freshness and plausibility of this period's encoder reading: latches StaleEncoders
    /// or EncoderJump (leaving one jumping cable out of the fit); whether the sensing can
    /// still be trusted.
    #[cfg_attr(target_os = "none", inline(never))]
    fn check_encoders(
        &mut self,
        input: &Input<N, M, T>,
        transition: &mut Option<Transition>,
    ) -> bool {
        let mut sensing_ok = true;
        let fresh_enc = self.last_encoder_seq != Some(input.encoder_seq);
        self.encoder_silent = if fresh_enc {
            0
        } else {
            self.encoder_silent.saturating_add(1)
        };
        self.last_encoder_seq = Some(input.encoder_seq);
        let live = matches!(
            self.state,
            State::Armed | State::Running | State::SafeHold | State::Fault
        );
        if self.encoder_silent >= self.cfg.stale_encoder_periods && live {
            sensing_ok = false;
            if self.state != State::Fault {
                note(self.latch(Fault::StaleEncoders), transition);
            }
        }
        if let Some(prev) = self.last_counts
            && live
        {
            let limit = self.cfg.max_encoder_step.unsigned_abs();
            let skip = self.excluded.unwrap_or(M);
            let (mut first, mut jumps) = (M, 0u32);
            for (i, (a, b)) in prev.iter().zip(input.encoder_counts.iter()).enumerate() {
                if i != skip && a.abs_diff(*b) > limit {
                    first = first.min(i);
                    jumps += 1;
                }
            }
            if jumps > 0 {
                let cable = first;
                if jumps == 1 && self.excluded.is_none() && M > N {
                    // One encoder: leave its cable out; the others still give the pose.
                    self.excluded = Some(cable);
                } else {
                    sensing_ok = false;
                }
                if self.state != State::Fault {
                    note(self.latch(Fault::EncoderJump { cable }), transition);
                }
            }
        }
        self.last_counts = Some(input.encoder_counts);
        sensing_ok
    }

    /// Begins the protective stop on entering SafeHold or Fault, and opens it when the
    /// sensing fails; no stop elsewhere.
    #[cfg_attr(target_os = "none", inline(never))]
    fn update_stop(&mut self, sensing_ok: bool) {
        if matches!(self.state, State::SafeHold | State::Fault) {
            let sensing = sensing_ok && !self.fault.is_some_and(|f| f.is_sensing());
            match self.hold {
                Hold::None => {
                    self.begin_stop(sensing && self.calibrated);
                    if self.hold == Hold::Brake {
                        self.end_braking();
                    }
                }
                Hold::Brake | Hold::Pose if !sensing => self.begin_open(),
                Hold::Brake => self.end_braking(),
                _ => {}
            }
        } else {
            self.hold = Hold::None;
        }
    }

    /// Brake → hold once at rest (or after [`BRAKE_TIME`]). On the encoders left after a jump,
    /// where the device's load-holding tensions hold it without feedback
    /// ([`LowLevel::open_hold_stable`]), the hold is the open one: the pose hold would feed
    /// back a fit with no redundancy left, which may observe a direction poorly (on the
    /// shoulder the arm's axial rotation) and keep the held device shaking.
    #[cfg_attr(target_os = "none", inline(never))]
    fn end_braking(&mut self) {
        let c = self.cfg.stop;
        if !(self.velocity.norm() < c.rest_speed || self.stop_elapsed >= T::of(BRAKE_TIME)) {
            return;
        }
        if self.excluded.is_some()
            && let Some(t) = self.holding(&self.base_wrench())
            && self.holds_open(&self.pose, &t)
        {
            self.begin_open();
            return;
        }
        self.hold = Hold::Pose;
        self.hold_pose = self.pose;
    }

    /// The protective stop's tensions of this period, with the scale, the requested
    /// wrench, the axial force and whether its limit bound.
    #[cfg_attr(target_os = "none", inline(never))]
    fn stop_distribution(&mut self) -> (SVector<T, M>, T, SVector<T, N>, Option<T>, bool) {
        if self.hold == Hold::Open {
            let r = &mut self.ramp;
            let ramp = self.cfg.stop.ramp_time;
            let k = if ramp > T::zero() {
                (r.elapsed / ramp).fmin(T::one())
            } else {
                T::one()
            };
            let tensions = r.from + (r.to - r.from) * k;
            r.elapsed += self.cfg.dt;
            return (tensions, T::one(), self.base_wrench(), None, false);
        }
        let extra = self.stop_wrench();
        let base = self.base_wrench();
        let zero = SVector::zeros();
        self.stop_elapsed += self.cfg.dt;
        // The load held and the brake on top; if the load cannot be held, the brake alone;
        // if not even that, the last tensions (they held a moment ago).
        match self
            .distribute(&base, &extra, Saturation::ScaleAssistance)
            .map(|(t, s)| (base, t, s))
            .or_else(|_| {
                self.distribute(&zero, &extra, Saturation::ScaleAssistance)
                    .map(|(t, s)| (zero, t, s))
            }) {
            Ok((held, t, s)) => {
                let (t, s, a, l) = self.limit_axial(&held, &extra, t, s);
                (t, s, held + extra, a, l)
            }
            Err(_) => (self.last_tensions, T::one(), base + extra, None, false),
        }
    }

    /// One period.
    pub fn step(&mut self, input: &Input<N, M, T>) -> Output<N, M, T> {
        self.step_timed(input, &mut ())
    }

    /// One period, telling `clock` when each [`Stage`] ends. A stage cut short by a fault
    /// may go unmarked; its time then counts in the next stage marked.
    pub fn step_timed(
        &mut self,
        input: &Input<N, M, T>,
        clock: &mut impl StageClock,
    ) -> Output<N, M, T> {
        let mut transition = None;

        // Operator requests.
        match input.request {
            Request::Reset if self.state == State::Fault => {
                self.fault = None;
                self.calibrated = false;
                self.excluded = None;
                note(self.go(State::Idle, None), &mut transition);
            }
            Request::Disarm if self.state != State::Fault => {
                note(self.go(State::Idle, None), &mut transition);
            }
            _ => {}
        }
        if input.estop && self.state != State::Fault {
            note(self.latch(Fault::EmergencyStop), &mut transition);
        }

        // Encoder freshness and plausibility. A failure latches a fault, or, in Fault,
        // turns a braking stop into the open hold (`sensing_ok` below).
        let mut sensing_ok = self.check_encoders(input, &mut transition);

        // Arming calibrates the encoders at the home pose.
        if input.request == Request::Arm && self.state == State::Idle {
            match self.robot.kinematics(&self.cfg.home) {
                Ok(k) => {
                    // The encoders read paid-out (unstretched) length; the geometry at home
                    // is stretched by the tension the cables hold now.
                    self.length_offset = k.lengths.component_div(&self.stretch())
                        - counts_to_lengths(&input.encoder_counts, self.cfg.length_per_count);
                    self.at_pose = Some((k.lengths, k.structure));
                    self.calibrated = true;
                    self.pose = self.cfg.home;
                    self.velocity = SVector::zeros();
                    self.last_command_seq = Some(input.command.seq);
                    self.command_silent = 0;
                    sensing_ok = true;
                    note(self.go(State::Armed, None), &mut transition);
                }
                Err(_) => note(
                    self.latch(Fault::Kinematics { residual: f64::NAN }),
                    &mut transition,
                ),
            }
        }

        clock.mark(Stage::Inputs);

        // Pose and velocity: not once sensing has failed (the last valid ones are kept).
        let mut fk_residual = T::zero();
        if self.calibrated && self.state != State::Idle && sensing_ok && self.hold != Hold::Open {
            let measured = self.lengths(&input.encoder_counts);
            let fit = self.gauss_newton(&measured);
            clock.mark(Stage::GaussNewton);
            match fit.and_then(|(q, rms)| self.fit_at(q, rms, &measured)) {
                Ok((q, res, at)) => {
                    self.at_pose = Some(at);
                    let raw = self
                        .robot
                        .difference(&self.pose, &q)
                        .map_or(SVector::zeros(), |d| d / self.cfg.dt);
                    // 2π is exact in either precision (π doubled).
                    let tc =
                        T::one() / (T::of(core::f64::consts::TAU) * self.cfg.velocity_cutoff_hz);
                    let a = self.cfg.dt / (self.cfg.dt + tc);
                    self.velocity += (raw - self.velocity) * a;
                    self.pose = q;
                    fk_residual = res;
                }
                Err(f) => {
                    sensing_ok = false;
                    if self.state != State::Fault {
                        note(self.latch(f), &mut transition);
                    }
                    fk_residual = T::NAN;
                }
            }
            clock.mark(Stage::Structure);
            if self.state != State::Fault && sensing_ok {
                let lo = self
                    .cfg
                    .workspace_min
                    .add_scalar(-self.cfg.workspace_margin);
                let hi = self.cfg.workspace_max.add_scalar(self.cfg.workspace_margin);
                if let Some(c) = (0..N).find(|&i| self.pose[i] < lo[i] || self.pose[i] > hi[i]) {
                    note(
                        self.latch(Fault::Workspace { coordinate: c }),
                        &mut transition,
                    );
                } else if self.velocity.norm() > self.cfg.max_speed {
                    note(self.latch(Fault::Overspeed), &mut transition);
                }
            }
        } else {
            clock.mark(Stage::GaussNewton);
            clock.mark(Stage::Structure);
        }

        // Heartbeat of the high level.
        let fresh_cmd = self.last_command_seq != Some(input.command.seq);
        self.last_command_seq = Some(input.command.seq);
        self.command_silent = if fresh_cmd {
            0
        } else {
            self.command_silent.saturating_add(1)
        };
        if input.command.wrench.iter().any(|v| !v.is_finite()) && self.state != State::Fault {
            note(self.latch(Fault::NonFiniteCommand), &mut transition);
        }
        match self.state {
            State::Armed | State::SafeHold if fresh_cmd => {
                note(self.go(State::Running, None), &mut transition)
            }
            State::Running if self.command_silent >= self.cfg.watchdog_periods => note(
                self.go(State::SafeHold, Some(Fault::Watchdog)),
                &mut transition,
            ),
            _ => {}
        }

        // The protective stop: begins on entering SafeHold or Fault, opens when sensing fails.
        self.update_stop(sensing_ok);

        clock.mark(Stage::Surveillance);

        // Distribution.
        let mut requested = SVector::zeros();
        let mut scale = T::one();
        let mut tensions = self.cfg.bounds.min;
        let mut axial_force = None;
        let mut axial_limited = false;
        match (self.state, self.hold) {
            (State::Idle, _) => {}
            (State::Armed, _) => {
                let base = self.base_wrench();
                requested = base;
                if let Some(t) = self.holding(&base) {
                    tensions = t;
                }
            }
            (State::Running, _) => {
                let base = self.base_wrench();
                let assist = input.command.wrench;
                requested = assist + base;
                match self.distribute(&base, &assist, self.cfg.saturation) {
                    Ok((t, s)) => {
                        (tensions, scale, axial_force, axial_limited) =
                            self.limit_axial(&base, &assist, t, s);
                    }
                    Err(e) => {
                        // Even the holding wrench is out of reach here: the stop takes over
                        // from the next period, braking on the zero wrench if it must.
                        note(self.latch(Fault::Distribution(e)), &mut transition);
                        self.begin_stop(true);
                        tensions = self.last_tensions;
                    }
                }
            }
            (_, _) => {
                (tensions, scale, requested, axial_force, axial_limited) = self.stop_distribution();
            }
        }
        if self.state == State::Idle {
            tensions = self.cfg.bounds.min;
        }
        clock.mark(Stage::Distribution);

        // Last line of defence: every output inside the bounds.
        let tol = T::DEFENCE_TOL;
        let one = T::one();
        let mut bad = None;
        for (i, ((t, lo), hi)) in tensions
            .iter_mut()
            .zip(self.cfg.bounds.min.iter())
            .zip(self.cfg.bounds.max.iter())
            .enumerate()
        {
            if !(t.is_finite()
                && *t >= *lo - tol * lo.abs().fmax(one)
                && *t <= *hi + tol * hi.abs().fmax(one))
            {
                if self.state != State::Fault {
                    bad = Some(i);
                }
                *t = *lo;
            }
            // max/min, not clamp: clamp carries a panic path (and its formatting code).
            *t = t.fmax(*lo).fmin(*hi);
        }
        if let Some(cable) = bad {
            note(self.latch(Fault::TensionBounds { cable }), &mut transition);
            self.begin_stop(sensing_ok);
        }

        self.last_tensions = tensions;
        if axial_force.is_none() && self.state != State::Idle {
            axial_force = self
                .robot
                .axial_force_coefficients(&self.pose)
                .map(|c| c.dot(&tensions));
        }
        let exerted = self.structure().map_or(SVector::zeros(), |w| w * tensions);
        let fault = match self.state {
            State::Fault => self.fault,
            State::SafeHold => Some(Fault::Watchdog),
            _ => None,
        };
        clock.mark(Stage::Output);
        Output {
            motor_torques: tensions * self.cfg.drum_radius,
            tensions,
            motors_enabled: self.state != State::Idle,
            exerted,
            requested,
            scale,
            axial_force,
            axial_limited,
            hold: self.hold,
            pose: self.pose,
            velocity: self.velocity,
            fk_residual,
            state: self.state,
            fault,
            transition,
            transitions: self.transitions,
        }
    }
}

/// Keeps the latest transition of a period.
fn note(t: Option<Transition>, slot: &mut Option<Transition>) {
    if t.is_some() {
        *slot = t;
    }
}

/// Paid-out length of each cable for its encoder count (m).
fn counts_to_lengths<T: Real, const M: usize>(counts: &[i64; M], per_count: T) -> SVector<T, M> {
    let mut l = SVector::<T, M>::zeros();
    for (li, c) in l.iter_mut().zip(counts.iter()) {
        *li = T::of_int(*c) * per_count;
    }
    l
}
