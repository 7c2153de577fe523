//! The low-level loop (1 kHz by default, up to 10 kHz): forward kinematics from the encoders,
//! force distribution with force scaling, conversion to motor torques, and surveillance with
//! a latched fault state machine.
//!
//! Safety rule: whatever happens, every commanded tension is inside `[f_min, f_max]`. In
//! SafeHold the cables hold the zero-wrench minimum-norm distribution (cables taut, no
//! assistance force); in Fault and Idle every cable holds `f_min`.

use cdpr_core::CableRobot;
use cdpr_core::math::{Real, sqrt};
use cdpr_core::solve::{Bounds, Objective, SolveError, solve, solve_scaled, solve_scaled_on};
use nalgebra::{SMatrix, SVector};

/// The controller's states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum State {
    /// Motors disabled; waiting for an arm request.
    Idle,
    /// Encoders calibrated, cables pretensioned; waiting for the high level's first command.
    Armed,
    /// Distributing the high level's requested wrench.
    Running,
    /// The high level went silent: zero-wrench pretension until it speaks again.
    SafeHold,
    /// A latched fault; only [`Request::Reset`] leaves it.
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
    /// When `f_max` is not enough: scale the assistance down, keeping its direction (true),
    /// or saturate each cable at `f_max` on its own (false, the paper's fig. 7 behaviour).
    pub force_scaling: bool,
    /// Objective of the distribution.
    pub objective: Objective,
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
    /// Force-scaling factor of this period (1 when nothing was scaled).
    pub scale: T,
    /// Pose estimate.
    pub pose: SVector<T, N>,
    /// Filtered velocity estimate.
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
    /// Force distribution (gravity compensation, force scaling) or pretension.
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

/// A forward-kinematics result: pose, RMS residual, and the lengths and W at the pose.
type Fit<T, const N: usize, const M: usize> = (SVector<T, N>, T, SVector<T, M>, SMatrix<T, N, M>);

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
    /// from this pose).
    at_pose: Option<(SVector<T, M>, SMatrix<T, N, M>)>,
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

    /// Bounded Gauss–Newton fit of the pose to the measured lengths, from the last estimate.
    /// Returns the pose, the RMS residual, and the lengths and W there.
    fn forward_kinematics(
        &self,
        measured: &SVector<T, M>,
        clock: &mut impl StageClock,
    ) -> Result<Fit<T, N, M>, Fault> {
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
            let e = self.robot.rate_map(&q).map_err(|_| fault(rms))?;
            let r = lengths - measured;
            rms = sqrt(r.norm_squared() / m);
            let j: SMatrix<T, M, N> = -(structure.transpose() * e);
            // Levenberg–Marquardt damping: keeps the step bounded where a pose coordinate is
            // ill-determined (Shao's β at α = 0) at a negligible cost elsewhere (at least
            // one ulp of the trace, so that it acts in f32 too).
            let mut jtj = j.transpose() * j;
            let damping = T::of(1e-10).fmax(T::default_epsilon()) * (jtj.trace() + T::of(1e-12));
            for i in 0..N {
                jtj[(i, i)] += damping;
            }
            let Some(ch) = jtj.cholesky() else {
                return Err(fault(rms));
            };
            let delta = ch.solve(&(-(j.transpose() * r)));
            q += delta;
            // Far below any encoder's resolution (1e-9 m or rad in f64, 1e-6 in f32).
            if delta.norm() < T::STEP_TOL {
                break;
            }
        }
        clock.mark(Stage::GaussNewton);
        // Residual at the final estimate.
        let k = self.robot.kinematics(&q).map_err(|_| fault(rms))?;
        rms = sqrt((k.lengths - measured).norm_squared() / m);
        if !rms.is_finite() || rms > self.cfg.fk_tolerance || q.iter().any(|v| !v.is_finite()) {
            return Err(fault(rms));
        }
        Ok((q, rms, k.lengths, k.structure))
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

    /// The high level speaks generalized forces `Q` (dual to the pose rates); W is dual to
    /// the twist `E q̇`, so the wrench is `w = E⁻ᵀ Q`. `E` is the identity for the planar
    /// robots and the wrist; where it is singular (Shao at α = 0) the assistance is dropped
    /// for that period rather than guessed.
    fn to_structure_frame(&self, q_force: &SVector<T, N>) -> SVector<T, N> {
        match self.robot.rate_map(&self.pose) {
            Ok(e) if e == SMatrix::<T, N, N>::identity() => *q_force,
            Ok(e) => {
                // Eᵀ w = Q  ⇔  (E Eᵀ) w = E Q, solved by Cholesky (fixed size, no allocation).
                let Some(ch) = (e * e.transpose()).cholesky() else {
                    return SVector::zeros();
                };
                let w = ch.solve(&(e * q_force));
                let ok = w.iter().all(|v| v.is_finite())
                    && (e.transpose() * w - q_force).norm()
                        <= T::of(1e-6) * (T::one() + q_force.norm());
                if ok { w } else { SVector::zeros() }
            }
            Err(_) => SVector::zeros(),
        }
    }

    /// The holding distribution (Armed, SafeHold): the base wrench and no assistance; the
    /// zero wrench if the base cannot be held; `f_min` everywhere if neither can.
    fn pretension(&self) -> SVector<T, M> {
        let Some(w) = self.structure() else {
            return self.cfg.bounds.min;
        };
        solve(w, &self.base_wrench(), &self.cfg.bounds, Objective::MinNorm)
            .or_else(|_| solve(w, &SVector::zeros(), &self.cfg.bounds, Objective::MinNorm))
            .map_or(self.cfg.bounds.min, |s| s.tensions)
    }

    /// Tensions for `base + s·assist` with the largest `s ∈ [0, 1]` that the bounds allow
    /// (force scaling acts on the assistance only, so the load stays held and the
    /// assistance keeps its direction), exact in both cases (no bisection). Without force
    /// scaling, `s` is 1 or 0.
    fn distribute(
        &self,
        base: &SVector<T, N>,
        assist: &SVector<T, N>,
    ) -> Result<(SVector<T, M>, T), SolveError> {
        let Some(w) = self.structure() else {
            return Err(SolveError::RankDeficient);
        };
        let obj = self.cfg.objective;
        let b = &self.cfg.bounds;
        let zero = T::zero();
        if !self.cfg.force_scaling {
            if let Ok(s) = solve(w, &(base + assist), b, obj) {
                return Ok((s.tensions, T::one()));
            }
            // The naive alternative the Sophia paper shows in its fig. 7: drop the upper bound,
            // then saturate each cable at f_max on its own. The exerted wrench then changes
            // direction; kept for comparison.
            let open = Bounds {
                min: b.min,
                max: SVector::repeat(T::INFINITY),
            };
            let s = solve(w, &(base + assist), &open, obj)?;
            return Ok((s.tensions.zip_map(&b.max, |t, m| t.fmin(m)), T::one()));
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

        // Encoder freshness and plausibility.
        let fresh_enc = self.last_encoder_seq != Some(input.encoder_seq);
        self.encoder_silent = if fresh_enc {
            0
        } else {
            self.encoder_silent.saturating_add(1)
        };
        self.last_encoder_seq = Some(input.encoder_seq);
        if self.encoder_silent >= self.cfg.stale_encoder_periods
            && matches!(self.state, State::Armed | State::Running | State::SafeHold)
        {
            note(self.latch(Fault::StaleEncoders), &mut transition);
        }
        if let Some(prev) = self.last_counts
            && self.state != State::Fault
            && self.state != State::Idle
        {
            let limit = self.cfg.max_encoder_step.unsigned_abs();
            if let Some(cable) = prev
                .iter()
                .zip(input.encoder_counts.iter())
                .position(|(a, b)| a.abs_diff(*b) > limit)
            {
                note(self.latch(Fault::EncoderJump { cable }), &mut transition);
            }
        }
        self.last_counts = Some(input.encoder_counts);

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
                    note(self.go(State::Armed, None), &mut transition);
                }
                Err(_) => note(
                    self.latch(Fault::Kinematics { residual: f64::NAN }),
                    &mut transition,
                ),
            }
        }

        clock.mark(Stage::Inputs);

        // Pose and velocity.
        let mut fk_residual = T::zero();
        if self.calibrated && self.state != State::Idle {
            let measured = self.lengths(&input.encoder_counts);
            match self.forward_kinematics(&measured, clock) {
                Ok((q, res, lengths, w)) => {
                    self.at_pose = Some((lengths, w));
                    let raw = (q - self.pose) / self.cfg.dt;
                    // 2π is exact in either precision (π doubled).
                    let tc =
                        T::one() / (T::of(core::f64::consts::TAU) * self.cfg.velocity_cutoff_hz);
                    let a = self.cfg.dt / (self.cfg.dt + tc);
                    self.velocity += (raw - self.velocity) * a;
                    self.pose = q;
                    fk_residual = res;
                }
                Err(f) => {
                    self.at_pose = None;
                    if self.state != State::Fault {
                        note(self.latch(f), &mut transition);
                    }
                    fk_residual = T::NAN;
                }
            }
            clock.mark(Stage::Structure);
            if self.state != State::Fault {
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

        clock.mark(Stage::Surveillance);

        // Distribution.
        let mut requested = SVector::zeros();
        let mut scale = T::one();
        let mut tensions = self.cfg.bounds.min;
        match self.state {
            State::Idle | State::Fault => {}
            State::Armed | State::SafeHold => tensions = self.pretension(),
            State::Running => {
                let base = self.base_wrench();
                let assist = self.to_structure_frame(&input.command.wrench);
                requested = assist + base;
                match self.distribute(&base, &assist) {
                    Ok((t, s)) => {
                        tensions = t;
                        scale = s;
                    }
                    Err(e) => {
                        // Even the holding wrench is out of reach here.
                        note(self.latch(Fault::Distribution(e)), &mut transition);
                    }
                }
            }
        }
        if self.state == State::Fault || self.state == State::Idle {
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
        }
        if self.state == State::Fault {
            tensions = self.cfg.bounds.min;
        }

        self.last_tensions = tensions;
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
