//! Forward kinematics: the pose whose cable lengths best match measured ones, for any
//! [`CableRobot`] (every family of this crate).
//!
//! Damped Gauss–Newton (Levenberg–Marquardt, with Marquardt's scaling and Nielsen's damping
//! update) on `F(q) = ½‖L(q) − L_meas‖²`, with the analytic Jacobian
//! `∂L/∂q = −Wᵀ E` ([`CableRobot::length_jacobian`]):
//!
//! * each iteration solves `(JᵀJ + μ D) h = −Jᵀ r` (Cholesky, N × N, fixed size), with `D`
//!   the diagonal of `JᵀJ` floored at 1e-9 of its largest entry (so a coordinate the
//!   lengths do not determine, Shao's β at α = 0 say, gets a bounded step), and evaluates
//!   the kinematics once at `q + h`;
//! * the step is taken if it lowers `F` (gain ratio ρ > 0, then `μ ← μ·max(1/3,
//!   1 − (2ρ − 1)³)`), otherwise `μ` grows (×2, ×4, …) and the pose stays; a trial pose the
//!   model rejects (a zero-length cable, a pulley singularity) counts as a failed step;
//! * it stops after a step below `Real::STEP_TOL` (1e-9 m or rad in f64, 1e-6 in f32; that
//!   last step is still tried), when the gradient vanishes, when the residual is exactly
//!   zero, or after `max_iterations` iterations (at most [`MAX_ITERATIONS`]).
//!
//! Nothing allocates; the cost is at most `max_iterations + 1` kinematics evaluations and
//! N × N Cholesky solves. The result carries the RMS residual and whether it is within
//! the tolerance: inconsistent lengths (no pose produces them) or a start outside the
//! basin give `converged = false` and the best pose found, never an error. Accuracy and
//! basin measured on every family: docs/GENERAL_ROBOTS.md.

// `!(x > t)` is deliberate: a NaN must fail every "large enough" test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
use core::fmt;

use nalgebra::{SMatrix, SVector};

use crate::error::ModelError;
use crate::math::{Real, sqrt};
use crate::model::CableRobot;

/// Largest accepted iteration bound.
pub const MAX_ITERATIONS: u32 = 1000;

/// Settings of the forward kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkSettings<T: Real = f64> {
    /// Iteration bound, 1 to [`MAX_ITERATIONS`]; each iteration evaluates the kinematics
    /// once.
    pub max_iterations: u32,
    /// The fit has converged when the RMS length residual is at most this (m, > 0).
    pub tolerance: T,
}

impl<T: Real> Default for FkSettings<T> {
    /// 50 iterations, 1 µm RMS.
    fn default() -> Self {
        Self {
            max_iterations: 50,
            tolerance: T::of(1e-6),
        }
    }
}

/// The fitted pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkSolution<const N: usize, T: Real = f64> {
    /// The pose with the smallest residual found.
    pub pose: SVector<T, N>,
    /// RMS of `L(pose) − L_meas` (m).
    pub residual: T,
    /// Iterations used (steps taken or refused; each evaluated the kinematics once).
    pub iterations: u32,
    /// Whether `residual ≤ tolerance`.
    pub converged: bool,
}

/// Why the forward kinematics could not start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FkError {
    /// A measured length is NaN, infinite or negative.
    Length {
        /// The cable (0-based).
        cable: usize,
    },
    /// A setting is outside its range.
    Setting {
        /// Its name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// The model rejected the starting pose.
    Start(ModelError),
}

impl fmt::Display for FkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FkError::Length { cable } => write!(
                f,
                "measured length of cable {} is not a finite non-negative number",
                cable + 1
            ),
            FkError::Setting {
                name,
                value,
                min,
                max,
            } => write!(f, "setting `{name}` = {value} is outside [{min}, {max}]"),
            FkError::Start(e) => write!(f, "starting pose: {e}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for FkError {}

/// What one [`Lm::step`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// The step lowered the residual and was taken.
    Taken,
    /// The step was refused (the residual grew, the model rejected the pose, or the damped
    /// system was singular); the damping grew.
    Refused,
    /// Nothing left to do: the step (after trying it), the gradient or the residual is
    /// (numerically) zero.
    Done,
}

/// The state of one Levenberg–Marquardt fit (the algorithm as a plain struct with `step`;
/// [`forward_kinematics`] runs it).
#[derive(Clone, Copy, Debug)]
pub struct Lm<const N: usize, const M: usize, T: Real = f64> {
    measured: SVector<T, M>,
    pose: SVector<T, N>,
    /// `L(pose) − L_meas`.
    residual: SVector<T, M>,
    cost: T,
    jtj: SMatrix<T, N, N>,
    gradient: SVector<T, N>,
    mu: T,
    nu: T,
}

impl<const N: usize, const M: usize, T: Real> Lm<N, M, T> {
    /// Starts a fit of `measured` (m) from `start`.
    pub fn new<R: CableRobot<N, M, T> + ?Sized>(
        robot: &R,
        measured: &SVector<T, M>,
        start: &SVector<T, N>,
    ) -> Result<Self, FkError> {
        if let Some(cable) = measured
            .iter()
            .position(|l| !(l.is_finite() && *l >= T::zero()))
        {
            return Err(FkError::Length { cable });
        }
        let (residual, jtj, gradient) =
            Self::linearise(robot, measured, start).map_err(FkError::Start)?;
        let largest = (0..N).fold(T::zero(), |a, i| a.fmax(jtj[(i, i)]));
        Ok(Self {
            measured: *measured,
            pose: *start,
            residual,
            cost: residual.norm_squared() * T::of(0.5),
            jtj,
            gradient,
            mu: T::of(1e-3) * largest,
            nu: T::of(2.0),
        })
    }

    /// Residual, `JᵀJ` and `Jᵀr` at `q`.
    #[allow(clippy::type_complexity)]
    fn linearise<R: CableRobot<N, M, T> + ?Sized>(
        robot: &R,
        measured: &SVector<T, M>,
        q: &SVector<T, N>,
    ) -> Result<(SVector<T, M>, SMatrix<T, N, N>, SVector<T, N>), ModelError> {
        let k = robot.kinematics(q)?;
        let e = robot.rate_map(q)?;
        let j: SMatrix<T, M, N> = -(k.structure.transpose() * e);
        let r = k.lengths - measured;
        Ok((r, j.transpose() * j, j.transpose() * r))
    }

    /// One iteration (one kinematics evaluation at the trial pose).
    pub fn step<R: CableRobot<N, M, T> + ?Sized>(&mut self, robot: &R) -> Step {
        let zero = T::zero();
        let grad_max = self.gradient.iter().fold(zero, |a, g| a.fmax(g.abs()));
        if self.cost == zero || !(grad_max > T::default_epsilon() * T::default_epsilon()) {
            return Step::Done;
        }
        let largest = (0..N).fold(zero, |a, i| a.fmax(self.jtj[(i, i)]));
        let floor = T::of(1e-9) * largest + T::MIN_POSITIVE;
        let mut a = self.jtj;
        for i in 0..N {
            let d = self.jtj[(i, i)].fmax(floor);
            a[(i, i)] += self.mu * d;
        }
        let Some(ch) = a.cholesky() else {
            self.refuse();
            return Step::Refused;
        };
        let h = ch.solve(&(-self.gradient));
        // A step below the tolerance is still tried (it is the last, quadratic-convergence
        // one), and then the fit is done either way.
        let last = !(sqrt(h.norm_squared()) > T::STEP_TOL);
        let trial = self.pose + h;
        let Ok((residual, jtj, gradient)) = Self::linearise(robot, &self.measured, &trial) else {
            if last {
                return Step::Done;
            }
            self.refuse();
            return Step::Refused;
        };
        let cost = residual.norm_squared() * T::of(0.5);
        // Predicted decrease of the linear model: −(gᵀh + ½ hᵀ JᵀJ h) > 0.
        let predicted = -(self.gradient.dot(&h) + h.dot(&(self.jtj * h)) * T::of(0.5));
        let rho = (self.cost - cost) / predicted;
        if cost < self.cost && rho > zero && cost.is_finite() {
            let t = T::of(2.0) * rho - T::one();
            self.mu *= (T::one() - t * t * t).fmax(T::one() / T::of(3.0));
            self.nu = T::of(2.0);
            self.pose = trial;
            self.residual = residual;
            self.cost = cost;
            self.jtj = jtj;
            self.gradient = gradient;
            if last { Step::Done } else { Step::Taken }
        } else if last {
            Step::Done
        } else {
            self.refuse();
            Step::Refused
        }
    }

    fn refuse(&mut self) {
        // A zero μ (a start where JᵀJ = 0) must still grow.
        self.mu = (self.mu * self.nu).fmax(T::MIN_POSITIVE);
        self.nu *= T::of(2.0);
    }

    /// The current pose.
    pub fn pose(&self) -> SVector<T, N> {
        self.pose
    }

    /// RMS length residual at the current pose (m).
    pub fn residual(&self) -> T {
        sqrt(self.residual.norm_squared() / T::of_int(M as i64))
    }
}

/// Fits the pose to the measured lengths `measured` (m), from `start`.
pub fn forward_kinematics<R, T: Real, const N: usize, const M: usize>(
    robot: &R,
    measured: &SVector<T, M>,
    start: &SVector<T, N>,
    settings: &FkSettings<T>,
) -> Result<FkSolution<N, T>, FkError>
where
    R: CableRobot<N, M, T> + ?Sized,
{
    if !(1..=MAX_ITERATIONS).contains(&settings.max_iterations) {
        return Err(FkError::Setting {
            name: "max_iterations",
            value: f64::from(settings.max_iterations),
            min: 1.0,
            max: f64::from(MAX_ITERATIONS),
        });
    }
    if !(settings.tolerance > T::zero() && settings.tolerance.is_finite()) {
        return Err(FkError::Setting {
            name: "tolerance",
            value: settings.tolerance.to_f64(),
            min: 0.0,
            max: f64::INFINITY,
        });
    }
    let mut lm = Lm::new(robot, measured, start)?;
    let mut iterations = 0;
    while iterations < settings.max_iterations && lm.step(robot) != Step::Done {
        iterations += 1;
    }
    let residual = lm.residual();
    Ok(FkSolution {
        pose: lm.pose(),
        residual,
        iterations,
        converged: residual <= settings.tolerance,
    })
}
