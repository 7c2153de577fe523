//! One entry point for every tension method, core or reference: what `cdpr solve` calls.
//!
//! [`Dispatcher::solve_model`] takes a device [`Model`], a pose and an optional wrench (run-
//! time slices, SI), the tension bounds and a [`Method`], and returns a [`Report`] whose
//! fields match the CLI's JSON (`feasible`, `tensions`, `method`, `residual`, `scale`, or
//! `feasible: false` with a `reason`). The Clarabel solvers are built on first use per
//! problem shape and reused for every later call.

use std::fmt;
use std::str::FromStr;

use cdpr_core::solve::{self, Bounds, Objective, Scaling, SolveError};
use cdpr_core::{CableRobot, ModelError};
use cdpr_device::Model;
use cdpr_device::input::Num;
use nalgebra::{SMatrix, SVector};

use crate::reference::{Outcome, Problem, ReferenceError, ReferenceSolver};

/// A tension method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// Core minimum norm (eq 2): kernel line or kernel polygon.
    MinNorm,
    /// Core minimum sum (Shao eq 14).
    MinSum,
    /// Clarabel QP of eq 2 (reference).
    Qp,
    /// Clarabel LP `min Σ f` (reference).
    Lp,
}

impl Method {
    /// The CLI spelling: `min-norm`, `min-sum`, `qp`, `lp`.
    pub fn name(self) -> &'static str {
        match self {
            Method::MinNorm => "min-norm",
            Method::MinSum => "min-sum",
            Method::Qp => "qp",
            Method::Lp => "lp",
        }
    }

    /// Every method, in CLI order.
    pub const ALL: [Method; 4] = [Method::MinNorm, Method::MinSum, Method::Qp, Method::Lp];
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown method name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown tension method `{0}` (expected min-norm, min-sum, qp or lp)")]
pub struct UnknownMethod(pub String);

impl FromStr for Method {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethod(s.to_string()))
    }
}

/// The result of one solve, shaped like the CLI's JSON.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Whether tensions were found.
    pub feasible: bool,
    /// Cable tensions (N); empty when infeasible.
    pub tensions: Vec<f64>,
    /// The method used.
    pub method: Method,
    /// `‖W f − s·w‖₂` (NaN when infeasible).
    pub residual: f64,
    /// The force-scaling factor s (NaN when infeasible).
    pub scale: f64,
    /// Why it is infeasible (`None` when feasible).
    pub reason: Option<String>,
}

impl Report {
    /// A report for a problem without a solution.
    pub fn infeasible(method: Method, reason: String) -> Self {
        Self {
            feasible: false,
            tensions: Vec::new(),
            method,
            residual: f64::NAN,
            scale: f64::NAN,
            reason: Some(reason),
        }
    }
}

/// `‖v‖₂` without overflow: the plain sum of squares overflows beyond ~1e154 (a residual of
/// 1e300 printed as `inf`, FUZZING.md finding 8).
fn scaled_norm<const N: usize>(v: &SVector<f64, N>) -> f64 {
    let m = v.amax();
    if m > 0.0 && m.is_finite() {
        m * (v / m).norm()
    } else if v.iter().any(|x| x.is_nan()) {
        f64::NAN
    } else {
        m
    }
}

/// An upper bound of `‖W f‖∞` over every `f` within `bounds`: `Σ_j ‖W_j‖∞ ·
/// max(|f_min,j|, |f_max,j|)` (∞ without upper bounds). No wrench larger than this in any
/// component is feasible.
pub fn reach<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    bounds: &Bounds<M>,
) -> f64 {
    structure
        .column_iter()
        .zip(bounds.min.iter().zip(bounds.max.iter()))
        .map(|(col, (lo, hi))| col.amax() * lo.abs().max(hi.abs()))
        .sum()
}

/// Errors that are not "outside the workspace".
#[derive(Debug, thiserror::Error)]
pub enum DispatchError {
    /// The model rejected the pose.
    #[error("the device model rejected the pose")]
    Model(#[from] ModelError),
    /// The core solver rejected the input.
    #[error("tension solver: {0}")]
    Solve(SolveError),
    /// The reference solver failed.
    #[error("reference solver: {0}")]
    Reference(#[from] ReferenceError),
    /// A pose or wrench of the wrong length.
    #[error("{what} has {got} components, the device needs {expected}")]
    Dimension {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
}

/// Solves tension problems with any method, caching one Clarabel solver per shape.
#[derive(Debug, Default)]
pub struct Dispatcher {
    reference: Vec<(usize, usize, Problem, bool, ReferenceSolver)>,
}

impl Dispatcher {
    /// An empty dispatcher (Clarabel solvers are built on first use).
    pub fn new() -> Self {
        Self::default()
    }

    fn reference(
        &mut self,
        n: usize,
        m: usize,
        problem: Problem,
        upper: bool,
    ) -> Result<&mut ReferenceSolver, ReferenceError> {
        let pos = self
            .reference
            .iter()
            .position(|(a, b, p, u, _)| (*a, *b, *p, *u) == (n, m, problem, upper));
        let idx = match pos {
            Some(i) => i,
            None => {
                let s = ReferenceSolver::new(n, m, problem, upper)?;
                self.reference.push((n, m, problem, upper, s));
                self.reference.len() - 1
            }
        };
        match self.reference.get_mut(idx) {
            Some((.., s)) => Ok(s),
            None => Err(ReferenceError::Empty { dof: n, cables: m }),
        }
    }

    /// Solves for W and w directly.
    ///
    /// A wrench beyond what the cables can exert at all (`‖w‖∞ > reach`, see [`reach`]) is
    /// infeasible without a solve. With force scaling, such a wrench is first shrunk to
    /// `‖w‖∞ = reach` (same direction) and the factor found for it scaled back: the solvers
    /// then see data of the device's own size. (Clarabel, given `w = 1e9 N`, stops at its
    /// relative tolerance with s = 2.9e-9 where the exact factor is 9.67e-8.)
    pub fn solve_structure<const N: usize, const M: usize>(
        &mut self,
        structure: &SMatrix<f64, N, M>,
        wrench: &SVector<f64, N>,
        bounds: &Bounds<M>,
        method: Method,
        scaling: Scaling,
    ) -> Result<Report, DispatchError> {
        let size = wrench.amax();
        let most = reach(structure, bounds);
        if size.is_finite() && most.is_finite() && size > most {
            if scaling == Scaling::Off {
                return Ok(Report::infeasible(
                    method,
                    format!(
                        "the wrench ({} in its largest component) exceeds what the cables can exert at this pose (at most {most:.3}: Σ |W column| · max(|f_min|, |f_max|))",
                        Num(size)
                    ),
                ));
            }
            if most > 0.0 {
                let k = most / size;
                let shrunk = wrench * k;
                let mut r =
                    self.solve_structure_as_given(structure, &shrunk, bounds, method, scaling)?;
                if r.feasible {
                    r.scale *= k;
                    r.residual = scaled_norm(
                        &(structure * SVector::from_column_slice(&r.tensions) - wrench * r.scale),
                    );
                }
                return Ok(r);
            }
        }
        self.solve_structure_as_given(structure, wrench, bounds, method, scaling)
    }

    fn solve_structure_as_given<const N: usize, const M: usize>(
        &mut self,
        structure: &SMatrix<f64, N, M>,
        wrench: &SVector<f64, N>,
        bounds: &Bounds<M>,
        method: Method,
        scaling: Scaling,
    ) -> Result<Report, DispatchError> {
        let (objective, problem) = match method {
            Method::MinNorm | Method::Qp => (Objective::MinNorm, Problem::MinNorm),
            Method::MinSum | Method::Lp => (Objective::MinSum, Problem::MinSum),
        };
        let residual = |f: &SVector<f64, M>, s: f64| scaled_norm(&(structure * f - wrench * s));
        match method {
            Method::MinNorm | Method::MinSum => {
                let r = match scaling {
                    Scaling::Off => solve::solve(structure, wrench, bounds, objective),
                    Scaling::Largest => solve::solve_scaled(structure, wrench, bounds, objective),
                };
                match r {
                    Ok(sol) => Ok(Report {
                        feasible: true,
                        tensions: sol.tensions.iter().copied().collect(),
                        method,
                        residual: residual(&sol.tensions, sol.scale),
                        scale: sol.scale,
                        reason: None,
                    }),
                    Err(SolveError::Infeasible(why)) => {
                        Ok(Report::infeasible(method, why.to_string()))
                    }
                    Err(SolveError::RankDeficient) => Ok(Report::infeasible(
                        method,
                        SolveError::RankDeficient.to_string(),
                    )),
                    Err(e) => Err(DispatchError::Solve(e)),
                }
            }
            Method::Qp | Method::Lp => {
                bounds.validate().map_err(DispatchError::Solve)?;
                let upper = bounds.has_upper();
                let mut s = 1.0;
                if scaling == Scaling::Largest {
                    let lp = self.reference(N, M, Problem::MaxScale, upper)?;
                    match lp.solve_static(structure, wrench, bounds)? {
                        Outcome::Solved(sol) => s = sol.scale.clamp(0.0, 1.0),
                        Outcome::Infeasible => {
                            return Ok(Report::infeasible(
                                method,
                                "no multiple of the wrench is reachable within the bounds"
                                    .to_string(),
                            ));
                        }
                    }
                }
                let ref_solver = self.reference(N, M, problem, upper)?;
                let scaled = wrench * s;
                match ref_solver.solve_static(structure, &scaled, bounds)? {
                    Outcome::Solved(sol) => {
                        let f = SVector::<f64, M>::from_iterator(sol.tensions.iter().copied());
                        // Even the fallback can stop at reduced accuracy; an answer that
                        // misses a bound or the equality by more than 1e-6 of the
                        // problem's size is not passed off as a solution.
                        let size = 1.0 + f.amax() + bounds.min.amax();
                        let miss = f
                            .iter()
                            .zip(bounds.min.iter().zip(bounds.max.iter()))
                            .map(|(f, (lo, hi))| (lo - f).max(f - hi).max(0.0))
                            .fold(0.0_f64, f64::max);
                        let r = residual(&f, s);
                        let r_size = 1.0 + (wrench * s).amax() + structure.amax() * f.amax();
                        if !(miss <= 1e-6 * size && r <= 1e-6 * r_size) {
                            return Ok(Report::infeasible(
                                method,
                                format!(
                                    "clarabel stopped at {:?} with an inaccurate answer \
                                     (bound missed by {miss:.3e} N, residual {r:.3e}); no \
                                     trustworthy tensions",
                                    sol.status
                                ),
                            ));
                        }
                        Ok(Report {
                            feasible: true,
                            tensions: sol.tensions,
                            method,
                            residual: r,
                            scale: s,
                            reason: None,
                        })
                    }
                    Outcome::Infeasible => Ok(Report::infeasible(
                        method,
                        "clarabel certified primal infeasibility".to_string(),
                    )),
                }
            }
        }
    }

    /// Solves for a device at pose `q`; `wrench = None` takes the device's own load
    /// ([`CableRobot::holding_wrench`]).
    pub fn solve_robot<R, const N: usize, const M: usize>(
        &mut self,
        robot: &R,
        q: &SVector<f64, N>,
        wrench: Option<&SVector<f64, N>>,
        bounds: &Bounds<M>,
        method: Method,
        scaling: Scaling,
    ) -> Result<Report, DispatchError>
    where
        R: CableRobot<N, M> + ?Sized,
    {
        let k = robot.kinematics(q)?;
        let w = match wrench {
            Some(w) => *w,
            None => robot.holding_wrench(q)?,
        };
        self.solve_structure(&k.structure, &w, bounds, method, scaling)
    }

    /// Solves for a device model with run-time pose and wrench (SI), uniform bounds
    /// `[f_min, f_max]` (`f_max = +∞` for none).
    #[allow(clippy::too_many_arguments)]
    pub fn solve_model(
        &mut self,
        model: &Model,
        q: &[f64],
        wrench: Option<&[f64]>,
        f_min: f64,
        f_max: f64,
        method: Method,
        scaling: Scaling,
    ) -> Result<Report, DispatchError> {
        match model {
            Model::Planar3(r) => self.run(r, q, wrench, f_min, f_max, method, scaling),
            Model::Planar4(r) => self.run(r, q, wrench, f_min, f_max, method, scaling),
            Model::Shao(r) => self.run(r, q, wrench, f_min, f_max, method, scaling),
            Model::Wrist(r) => self.run(r, q, wrench, f_min, f_max, method, scaling),
            Model::General(g) => cdpr_device::with_general!(g, r => {
                self.run(r, q, wrench, f_min, f_max, method, scaling)
            }),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn run<R, const N: usize, const M: usize>(
        &mut self,
        robot: &R,
        q: &[f64],
        wrench: Option<&[f64]>,
        f_min: f64,
        f_max: f64,
        method: Method,
        scaling: Scaling,
    ) -> Result<Report, DispatchError>
    where
        R: CableRobot<N, M>,
    {
        let vec = |what, v: &[f64]| {
            if v.len() == N {
                Ok(SVector::<f64, N>::from_column_slice(v))
            } else {
                Err(DispatchError::Dimension {
                    what,
                    expected: N,
                    got: v.len(),
                })
            }
        };
        let q = vec("pose", q)?;
        let w = wrench.map(|w| vec("wrench", w)).transpose()?;
        let bounds = Bounds::<M>::uniform(f_min, f_max).map_err(DispatchError::Solve)?;
        self.solve_robot(robot, &q, w.as_ref(), &bounds, method, scaling)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use cdpr_device::Device;

    fn device(name: &str) -> Device {
        Device::load(format!(
            "{}/../../devices/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
    }

    #[test]
    fn residual_norm_does_not_overflow() {
        let v = SVector::<f64, 2>::new(3e300, 4e300);
        assert_eq!(scaled_norm(&v), 5e300);
        assert_eq!(scaled_norm(&SVector::<f64, 2>::zeros()), 0.0);
        assert!(scaled_norm(&SVector::<f64, 2>::new(f64::NAN, 1.0)).is_nan());
        assert_eq!(
            scaled_norm(&SVector::<f64, 2>::new(f64::INFINITY, 1.0)),
            f64::INFINITY
        );
    }

    /// A 1e9 N wrench: the exact force-scaling factor is the largest force along it
    /// (96.7 N at Sophia-4's centre, from a 150 N wrench the solvers handle easily) over
    /// 1e9. Clarabel on the unscaled LP said 2.9e-9.
    #[test]
    fn force_scaling_of_a_huge_wrench_is_exact() {
        let d = device("sophia4");
        let k = d.model.kinematics(&[0.0, 0.0]).unwrap();
        let w = SMatrix::<f64, 2, 4>::from_fn(|i, j| k.structure[i][j]);
        let (lo, hi) = (d.tension.f_min, d.tension.f_max);
        let mut lp = ReferenceSolver::new(2, 4, Problem::MaxScale, true).unwrap();
        let scale = |lp: &mut ReferenceSolver, fx: f64| {
            lp.solve(&w, &[fx, 0.0], &[lo; 4], &[hi; 4])
                .unwrap()
                .solution()
                .unwrap()
                .scale
        };
        let largest = scale(&mut lp, 150.0) * 150.0;
        assert!((96.0..97.5).contains(&largest), "{largest}");
        for fx in [1e9, 1e15, 1e300] {
            let s = scale(&mut lp, fx);
            assert!(
                ((s * fx - largest) / largest).abs() < 1e-7,
                "{fx:e}: s = {s:e}, exact {:e}",
                largest / fx
            );
        }
        // Through the dispatcher, every method agrees.
        for method in Method::ALL {
            let r = Dispatcher::new()
                .solve_model(
                    &d.model,
                    &[0.0, 0.0],
                    Some(&[1e9, 0.0]),
                    lo,
                    hi,
                    method,
                    Scaling::Largest,
                )
                .unwrap();
            assert!(
                ((r.scale * 1e9 - largest) / largest).abs() < 1e-7,
                "{method}: {r:?}"
            );
        }
        // Beyond the cables' reach, unscaled: infeasible, with the reason.
        let r = Dispatcher::new()
            .solve_model(
                &d.model,
                &[0.0, 0.0],
                Some(&[1e308, 0.0]),
                lo,
                hi,
                Method::MinNorm,
                Scaling::Off,
            )
            .unwrap();
        assert!(!r.feasible);
        assert!(
            r.reason
                .as_deref()
                .is_some_and(|w| w.contains("exceeds what the cables can exert")),
            "{r:?}"
        );
    }

    /// CI fuzz find (cli_vectors): Clarabel's QP stopped at reduced accuracy and the
    /// report called −8.3e-4 N "feasible" with a residual of 2.6e-3. The core solver of the
    /// same objective is the oracle: tensions the reference reports must satisfy the
    /// tolerance and agree with the core's, and where the core finds tensions the reference
    /// may only decline by naming its inaccurate answer (never by calling it infeasible).
    #[test]
    fn reference_answers_are_within_their_tolerance_or_not_feasible() {
        let d = device("shao-config2");
        let q = d.model.parse_pose("1333.1333333340,1,0").unwrap();
        let mut dispatcher = Dispatcher::new();
        let mut solve = |method, scaling| {
            dispatcher
                .solve_model(
                    &d.model,
                    &q,
                    None,
                    d.tension.f_min,
                    f64::INFINITY,
                    method,
                    scaling,
                )
                .unwrap()
        };
        for (method, core) in [(Method::Qp, Method::MinNorm), (Method::Lp, Method::MinSum)] {
            for scaling in [Scaling::Off, Scaling::Largest] {
                let r = solve(method, scaling);
                let c = solve(core, scaling);
                if r.feasible {
                    let size = 1.0 + r.tensions.iter().fold(0.0_f64, |a, f| a.max(f.abs()));
                    assert!(
                        r.tensions
                            .iter()
                            .all(|f| *f >= d.tension.f_min - 1e-6 * size),
                        "{r:?}"
                    );
                    assert!(r.residual <= 1e-6 * size, "{r:?}");
                    assert!(
                        c.feasible,
                        "the reference's tensions exist, the core found none: {c:?}"
                    );
                    let dev = r
                        .tensions
                        .iter()
                        .zip(&c.tensions)
                        .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
                    let obj = |t: &[f64]| match method {
                        Method::Qp => t.iter().map(|f| f * f).sum::<f64>(),
                        _ => t.iter().sum::<f64>(),
                    };
                    assert!(
                        dev <= 1e-5 * size
                            || (method == Method::Lp
                                && (obj(&r.tensions) - obj(&c.tensions)).abs() <= 1e-6 * size),
                        "reference {r:?}, core {c:?}"
                    );
                } else {
                    let why = r.reason.clone().unwrap_or_default();
                    assert!(!why.is_empty(), "{r:?}");
                    if c.feasible {
                        assert!(
                            why.contains("inaccurate"),
                            "the core holds the load ({c:?}); the reference may only decline \
                             an inaccurate answer, not: {why}"
                        );
                    }
                }
            }
        }
    }
}
