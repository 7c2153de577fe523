//! Reference tension solvers on Clarabel (interior point), for any n and m.
//!
//! These are the slow, general baselines the allocation-free solvers of
//! [`cdpr_core::solve`] are checked and timed against:
//!
//! * [`Problem::MinNorm`]: the QP of eq 2 of the Sophia paper,
//!   `min ½‖f‖²` s.t. `W f = w`, `f_min ≤ f`, and (if built with `upper`) `f ≤ f_max`;
//! * [`Problem::MinSum`]: the LP `min Σ f` under the same constraints (Shao et al., eq 14);
//! * [`Problem::MaxScale`]: the LP `max s` s.t. `W f = s w`, the bounds and `0 ≤ s ≤ 1`
//!   (the force-scaling factor of the Sophia paper, figs 7–8), solved for `σ = s‖w‖∞` so
//!   that a wrench of any size gives data of the device's size; with a base load
//!   ([`ReferenceSolver::solve_on`]) `W f = base + s w`.
//!
//! A [`ReferenceSolver`] is built once per problem shape (n, m, problem, with or without
//! upper bound); each [`ReferenceSolver::solve`] only overwrites the data in place
//! (`update_A`, `update_b`) and re-runs the interior-point method. Presolve, equilibration
//! and zero-dropping are off so that the sparsity pattern (dense W plus the bound rows) and
//! the scaling never depend on the placeholder data the solver was built with. Tolerances
//! are tightened to 1e-10; if that strict solve stops without a verdict (numerical error,
//! insufficient progress) or with only a reduced-accuracy one (`AlmostSolved`), a second
//! solver with Clarabel's default tolerances, built once on first need, retries the same
//! data.
//!
//! Clarabel layout: `min ½ xᵀ P x + qᵀ x` s.t. `A x + s = b`, `s ∈ {0}ⁿ × R₊^k`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{Dim, Matrix, RawStorage};

/// Which optimisation problem the reference solves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Problem {
    /// `min ½‖f‖²` s.t. `W f = w` and the bounds (eq 2).
    MinNorm,
    /// `min Σ f` s.t. `W f = w` and the bounds.
    MinSum,
    /// `max s` s.t. `W f = s·w`, the bounds and `0 ≤ s ≤ 1`.
    MaxScale,
}

/// Errors of the reference solver.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// An input has the wrong length.
    #[error("{what} has {got} entries, the solver was built for {expected}")]
    Dimension {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// An input number is NaN or infinite (an upper bound may be +∞ only for a solver
    /// built without upper bounds, which ignores them).
    #[error("{what} {index} is not a finite number")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index inside it.
        index: usize,
    },
    /// `f_min > f_max` for this cable (0-based).
    #[error("cable {} has f_min > f_max", .cable + 1)]
    InvalidBounds {
        /// The cable.
        cable: usize,
    },
    /// No cables or no degrees of freedom.
    #[error("empty problem: {dof} degrees of freedom, {cables} cables")]
    Empty {
        /// Rows of W.
        dof: usize,
        /// Columns of W.
        cables: usize,
    },
    /// Clarabel refused the problem or the settings.
    #[error("clarabel setup failed: {0}")]
    Setup(String),
    /// Clarabel refused the data update.
    #[error("clarabel data update failed: {0}")]
    Update(#[from] clarabel::solver::DataUpdateError),
    /// Clarabel stopped without a solution or an infeasibility certificate.
    #[error("clarabel stopped with status {0:?}")]
    Status(SolverStatus),
}

/// A solution found by the reference solver.
#[derive(Clone, Debug, PartialEq)]
pub struct RefSolution {
    /// Cable tensions (N).
    pub tensions: Vec<f64>,
    /// The scale s (1 unless [`Problem::MaxScale`]).
    pub scale: f64,
    /// Objective value: `½‖f‖²`, `Σ f`, or `s`.
    pub objective: f64,
    /// Clarabel's status (`Solved` or `AlmostSolved`).
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// What the reference solver concluded.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Solved.
    Solved(RefSolution),
    /// Clarabel certified primal infeasibility (outside the workspace).
    Infeasible,
}

impl Outcome {
    /// The solution, if solved.
    pub fn solution(&self) -> Option<&RefSolution> {
        match self {
            Outcome::Solved(s) => Some(s),
            Outcome::Infeasible => None,
        }
    }
}

/// The settings used by every reference solver: presolve, equilibration and zero-dropping
/// off (so data updates are always allowed and never depend on the placeholder data),
/// tolerances tightened to 1e-10. With `strict = false`: Clarabel's default tolerances
/// (1e-8), used as a fallback when the strict solve stops on a numerical error.
pub fn settings(strict: bool) -> Result<DefaultSettings<f64>, ReferenceError> {
    let mut b = DefaultSettingsBuilder::default();
    b.verbose(false)
        .presolve_enable(false)
        .equilibrate_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(200);
    if strict {
        b.tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .tol_ktratio(1e-8);
    }
    b.build().map_err(|e| ReferenceError::Setup(e.to_string()))
}

/// A Clarabel solver for one problem shape, reused across solves.
///
/// It holds a strict solver (tolerances 1e-10) and, built on first need, a fallback with
/// Clarabel's default tolerances that is tried when the strict one stops without a
/// solution or a certificate (numerical error, insufficient progress, iteration limit) or
/// at reduced accuracy.
pub struct ReferenceSolver {
    n: usize,
    m: usize,
    problem: Problem,
    upper: bool,
    solver: DefaultSolver<f64>,
    fallback: Option<DefaultSolver<f64>>,
    fallbacks_used: u64,
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    cones: Vec<SupportedConeT<f64>>,
    a_nz: Vec<f64>,
    b: Vec<f64>,
}

impl std::fmt::Debug for ReferenceSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReferenceSolver")
            .field("n", &self.n)
            .field("m", &self.m)
            .field("problem", &self.problem)
            .field("upper", &self.upper)
            .finish_non_exhaustive()
    }
}

impl ReferenceSolver {
    /// Builds the solver for `n` degrees of freedom and `m` cables. With `upper = false`
    /// the upper bounds passed to [`ReferenceSolver::solve`] are ignored (eq 2 without its
    /// upper constraint).
    pub fn new(n: usize, m: usize, problem: Problem, upper: bool) -> Result<Self, ReferenceError> {
        if n == 0 || m == 0 {
            return Err(ReferenceError::Empty { dof: n, cables: m });
        }
        let scaled = problem == Problem::MaxScale;
        let nx = m + usize::from(scaled);
        let rows = n + m * (1 + usize::from(upper)) + 2 * usize::from(scaled);
        // A, column by column: the W column (dense, so the pattern never changes), then the
        // bound rows.
        let mut colptr = Vec::with_capacity(nx + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for j in 0..m {
            for i in 0..n {
                rowval.push(i);
                nzval.push(1.0);
            }
            rowval.push(n + j);
            nzval.push(-1.0);
            if upper {
                rowval.push(n + m + j);
                nzval.push(1.0);
            }
            colptr.push(rowval.len());
        }
        if scaled {
            let r = n + m * (1 + usize::from(upper));
            for i in 0..n {
                rowval.push(i);
                nzval.push(-1.0);
            }
            rowval.push(r);
            nzval.push(-1.0);
            rowval.push(r + 1);
            nzval.push(1.0);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(rows, nx, colptr, rowval, nzval.clone());
        let p = match problem {
            Problem::MinNorm => CscMatrix::identity(nx),
            Problem::MinSum | Problem::MaxScale => CscMatrix::zeros((nx, nx)),
        };
        let mut q = vec![0.0; nx];
        match problem {
            Problem::MinNorm => {}
            Problem::MinSum => q.iter_mut().for_each(|v| *v = 1.0),
            Problem::MaxScale => {
                if let Some(v) = q.last_mut() {
                    *v = -1.0;
                }
            }
        }
        let mut b = vec![0.0; rows];
        if scaled && let Some(v) = b.last_mut() {
            *v = 1.0;
        }
        let cones = vec![
            SupportedConeT::ZeroConeT(n),
            SupportedConeT::NonnegativeConeT(rows - n),
        ];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings(true)?)
            .map_err(|e| ReferenceError::Setup(e.to_string()))?;
        Ok(Self {
            n,
            m,
            problem,
            upper,
            solver,
            fallback: None,
            fallbacks_used: 0,
            p,
            q,
            a,
            cones,
            a_nz: nzval,
            b,
        })
    }

    /// How many solves needed the fallback solver so far.
    pub fn fallbacks_used(&self) -> u64 {
        self.fallbacks_used
    }

    /// The problem this solver was built for.
    pub fn problem(&self) -> Problem {
        self.problem
    }

    /// Whether it enforces the upper bounds.
    pub fn has_upper(&self) -> bool {
        self.upper
    }

    /// Solves for structure matrix `structure` (n × m, any nalgebra storage), wrench
    /// `wrench` (n) and bounds `f_min`, `f_max` (m each).
    pub fn solve<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        structure: &Matrix<f64, R, C, S>,
        wrench: &[f64],
        f_min: &[f64],
        f_max: &[f64],
    ) -> Result<Outcome, ReferenceError> {
        self.run(structure, wrench, None, f_min, f_max)
    }

    /// Like [`ReferenceSolver::solve`] for the wrench `base + s·w`: [`Problem::MaxScale`]
    /// maximises `s` s.t. `W f = base + s·w` (the base held in full, the request scaled);
    /// the other problems solve for `base + wrench`.
    pub fn solve_on<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        structure: &Matrix<f64, R, C, S>,
        base: &[f64],
        wrench: &[f64],
        f_min: &[f64],
        f_max: &[f64],
    ) -> Result<Outcome, ReferenceError> {
        if base.len() != self.n {
            return Err(ReferenceError::Dimension {
                what: "base wrench",
                expected: self.n,
                got: base.len(),
            });
        }
        if let Some(index) = base.iter().position(|x| !x.is_finite()) {
            return Err(ReferenceError::NonFinite {
                what: "base wrench component",
                index,
            });
        }
        if self.problem == Problem::MaxScale {
            self.run(structure, wrench, Some(base), f_min, f_max)
        } else {
            let total: Vec<f64> = base.iter().zip(wrench).map(|(b, w)| b + w).collect();
            self.run(structure, &total, None, f_min, f_max)
        }
    }

    fn run<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        structure: &Matrix<f64, R, C, S>,
        wrench: &[f64],
        base: Option<&[f64]>,
        f_min: &[f64],
        f_max: &[f64],
    ) -> Result<Outcome, ReferenceError> {
        let (n, m) = (self.n, self.m);
        let check = |what, got, expected| {
            if got == expected {
                Ok(())
            } else {
                Err(ReferenceError::Dimension {
                    what,
                    expected,
                    got,
                })
            }
        };
        check("structure matrix rows", structure.nrows(), n)?;
        check("structure matrix columns", structure.ncols(), m)?;
        check("wrench", wrench.len(), n)?;
        check("f_min", f_min.len(), m)?;
        check("f_max", f_max.len(), m)?;
        let finite = |what, v: &[f64]| match v.iter().position(|x| !x.is_finite()) {
            Some(index) => Err(ReferenceError::NonFinite { what, index }),
            None => Ok(()),
        };
        finite("wrench component", wrench)?;
        finite("lower bound of cable", f_min)?;
        if self.upper {
            finite("upper bound of cable", f_max)?;
        } else if let Some(index) = f_max.iter().position(|x| x.is_nan()) {
            return Err(ReferenceError::NonFinite {
                what: "upper bound of cable",
                index,
            });
        }
        if let Some(cable) = f_min.iter().zip(f_max).position(|(lo, hi)| lo > hi) {
            return Err(ReferenceError::InvalidBounds { cable });
        }

        // A: per column, n entries of W then −1 (lower) and +1 (upper); the s column is
        // fixed except for −w.
        if let Some(index) = structure.iter().position(|x| !x.is_finite()) {
            return Err(ReferenceError::NonFinite {
                what: "structure matrix entry",
                index,
            });
        }
        let stride = n + 1 + usize::from(self.upper);
        let mut entries = structure.iter();
        for col in self.a_nz.chunks_mut(stride).take(m) {
            for (v, x) in col.iter_mut().take(n).zip(entries.by_ref()) {
                *v = *x;
            }
        }
        let scaled = self.problem == Problem::MaxScale;
        // MaxScale is solved for σ = s·c, c = max(‖w‖∞, 1) (N or N·m): the s column is −w/c
        // and σ ≤ min(c, 2·(reach + ‖base‖∞)·c/‖w‖∞), reach = Σ_j ‖W_j‖∞·max(|f_min,j|,
        // |f_max,j|) ≥ ‖W f‖∞, since s·‖w‖∞ = ‖W f − base‖∞ at most. So every entry is of
        // the device's size whatever the wrench's. Unscaled, a 1e9 N wrench made the column
        // 1e9 times the rest, and Clarabel's relative tolerances accepted s = 2.9e-9 (gap
        // 2.6e-11 < 1e-10) where the optimum is 9.67e-8; with c = ‖w‖∞ alone, a 1e-7 N·m
        // wrench shrank σ to Clarabel's absolute tolerance (s = 0.99997 where it is 1).
        let size = wrench.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let c = size.max(1.0);
        if scaled {
            let start = m * stride;
            for (v, wi) in self.a_nz.iter_mut().skip(start).take(n).zip(wrench) {
                *v = -wi / c;
            }
            let reach: f64 = if self.upper {
                (0..m)
                    .map(|j| {
                        let col = (0..n).fold(0.0_f64, |a, i| a.max(structure[(i, j)].abs()));
                        col * f_min[j].abs().max(f_max[j].abs())
                    })
                    .sum()
            } else {
                f64::INFINITY
            };
            let base_size = base.map_or(0.0, |b| b.iter().fold(0.0_f64, |a, x| a.max(x.abs())));
            if let Some(v) = self.b.last_mut() {
                // σ = s·c with s·‖w‖∞ ≤ reach + ‖base‖∞.
                let bound = if size > 0.0 {
                    2.0 * (reach + base_size) * (c / size)
                } else {
                    c
                };
                *v = c.min(bound);
            }
        }
        // b: [w (or the base, 0 without one, when scaled); −f_min; f_max; 0; 1].
        for (i, (v, wi)) in self.b.iter_mut().take(n).zip(wrench).enumerate() {
            *v = if scaled {
                base.and_then(|b| b.get(i)).copied().unwrap_or(0.0)
            } else {
                *wi
            };
        }
        for (v, lo) in self.b.iter_mut().skip(n).take(m).zip(f_min) {
            *v = -lo;
        }
        if self.upper {
            for (v, hi) in self.b.iter_mut().skip(n + m).take(m).zip(f_max) {
                *v = *hi;
            }
        }
        self.solver.update_A(&self.a_nz)?;
        self.solver.update_b(&self.b)?;
        self.solver.solve();
        let mut sol = &self.solver.solution;
        // A reduced-accuracy stop of the strict solver is retried too: its "almost"
        // answers can miss a bound or the equality by 1e-5 relative (CI fuzz find).
        if !matches!(
            sol.status,
            SolverStatus::Solved | SolverStatus::PrimalInfeasible
        ) {
            if self.fallback.is_none() {
                let s = DefaultSolver::new(
                    &self.p,
                    &self.q,
                    &self.a,
                    &self.b,
                    &self.cones,
                    settings(false)?,
                )
                .map_err(|e| ReferenceError::Setup(e.to_string()))?;
                self.fallback = Some(s);
            }
            if let Some(fb) = self.fallback.as_mut() {
                fb.update_A(&self.a_nz)?;
                fb.update_b(&self.b)?;
                fb.solve();
                self.fallbacks_used += 1;
                sol = &fb.solution;
            }
        }
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let tensions: Vec<f64> = sol.x.iter().take(m).copied().collect();
                let scale = if scaled {
                    sol.x.get(m).copied().unwrap_or(c) / c
                } else {
                    1.0
                };
                let objective = match self.problem {
                    Problem::MinNorm => 0.5 * tensions.iter().map(|t| t * t).sum::<f64>(),
                    Problem::MinSum => tensions.iter().sum(),
                    Problem::MaxScale => scale,
                };
                Ok(Outcome::Solved(RefSolution {
                    tensions,
                    scale,
                    objective,
                    status: sol.status,
                    iterations: sol.iterations,
                }))
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Ok(Outcome::Infeasible)
            }
            other => Err(ReferenceError::Status(other)),
        }
    }

    /// [`ReferenceSolver::solve_on`] for the fixed-size types of `cdpr_core`.
    pub fn solve_on_static<const N: usize, const M: usize>(
        &mut self,
        structure: &nalgebra::SMatrix<f64, N, M>,
        base: &nalgebra::SVector<f64, N>,
        wrench: &nalgebra::SVector<f64, N>,
        bounds: &cdpr_core::solve::Bounds<M>,
    ) -> Result<Outcome, ReferenceError> {
        self.solve_on(
            structure,
            base.as_slice(),
            wrench.as_slice(),
            bounds.min.as_slice(),
            bounds.max.as_slice(),
        )
    }

    /// [`ReferenceSolver::solve`] for the fixed-size types of `cdpr_core`.
    pub fn solve_static<const N: usize, const M: usize>(
        &mut self,
        structure: &nalgebra::SMatrix<f64, N, M>,
        wrench: &nalgebra::SVector<f64, N>,
        bounds: &cdpr_core::solve::Bounds<M>,
    ) -> Result<Outcome, ReferenceError> {
        self.solve(
            structure,
            wrench.as_slice(),
            bounds.min.as_slice(),
            bounds.max.as_slice(),
        )
    }
}
