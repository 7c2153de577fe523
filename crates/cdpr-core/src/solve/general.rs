//! Any redundancy: exact minimum-norm and minimum-sum tensions and force scaling for every
//! shape `1 ≤ N < M ≤ 32` (tested for M − N from 1 to 6 and M up to 12), allocation-free.
//!
//! Every solution is `f = f_b + s·f_p + N z` with `f_p = W⁺ w` (`f_b = W⁺ base` with a
//! base load, else 0) and `N` an orthonormal basis of ker W, both from the Householder
//! factorisation of [`super::kernel`]. The bounds cut the kernel space `z ∈ R^(M−N)` into
//! a polytope ([`super::polytope`]); since `f_b + s·f_p ⟂ ker W`,
//! `‖f‖² = ‖f_b + s·f_p‖² + ‖z‖²`:
//!
//! * **minimum norm**: the point of the polytope nearest the origin, by the dual
//!   active-set method of Goldfarb and Idnani ([`super::dual_qp`]), which also certifies an
//!   empty polytope (a Farkas certificate naming the conflicting bounds);
//! * **minimum sum**: from that point, the primal simplex in inequality form with Bland's
//!   rule ([`super::simplex`]) on `Σ f = const + (Nᵀ1)ᵀ z`; if `Nᵀ1 = 0` every feasible f
//!   has the same sum and the minimum-norm one is returned;
//! * **force scaling**: the full wrench first (exactly as [`solve`]); if its polytope is
//!   empty, a feasible `(z, s)` by the dual QP on the polytope of `(z, s)`, `0 ≤ s ≤ 1`
//!   (empty: the error, with its certificate; with a base load, the QP at `s = 0`, which
//!   must be feasible), then the simplex on `max s` from that point, then the objective's
//!   solver at the largest `s`.
//!
//! Workspaces are arrays of M (kernel coordinates, working-set factors of at most
//! M − N + 1 constraints); the dual QP takes at most [`step_limit`]`(M)` = 16 M + 32 steps
//! and the simplex as many pivots, else [`SolveError::IterationLimit`]. Answers go through
//! the same checks as the fast paths' ([`super::finish`], and [`super::rounding_within`]
//! for the Householder basis). [`super::solve`] takes this path for every `M > N + 2`;
//! m = n + 1 and m = n + 2 keep their specialisations ([`super::line`],
//! [`super::polygon`]), which this path agrees with (tests/solver_general.rs).

use nalgebra::{SMatrix, SVector};

use super::driver::{self, Largest, SolutionSet};
use super::dual_qp::min_norm;
pub use super::dual_qp::step_limit;
use super::kernel::Factor;
use super::polytope::Polytope;
use super::simplex::minimize;
use super::working_set::WorkingSet;
use super::{
    Bounds, CableSet, Infeasibility, Method, Objective, Solution, SolveError, check_inputs,
    magnitude, magnitude_at, tolerance, validate,
};
use crate::math::{Real, fsum};

/// Largest number of cables of this path (the width of [`super::CableSet`]).
pub const MAX_CABLES: usize = 32;

/// How much work one optimisation took.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Effort {
    /// Steps of the dual QP (constraint adds and drops).
    pub qp_steps: usize,
    /// Pivots of the simplex.
    pub lp_pivots: usize,
}

/// The solution set `f = f_b + s·f_p + N z` of one problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelSpace<const M: usize, T: Real = f64> {
    /// `f_p = W⁺ w`.
    pub particular: [T; M],
    /// `f_b = W⁺ base`, with a base load.
    pub base: Option<[T; M]>,
    /// Row i of the kernel basis N (first [`KernelSpace::dim`] entries).
    pub rows: [[T; M]; M],
    /// `M − N`, the dimension of ker W.
    pub dim: usize,
    /// Feasibility tolerance (N) of the full wrench; [`KernelSpace::tol_at`] at other s.
    pub tol: T,
}

impl<const M: usize, T: Real> KernelSpace<M, T> {
    /// Decomposes W and w (validating them and the bounds).
    pub fn new<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
    ) -> Result<Self, SolveError> {
        Self::new_on(structure, wrench, bounds, None)
    }

    /// Like [`KernelSpace::new`], for the wrench `base + s·w`.
    pub fn new_on<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
        base: Option<&SVector<T, N>>,
    ) -> Result<Self, SolveError> {
        if N == 0 || N >= M || M > MAX_CABLES {
            return Err(SolveError::Shape { dof: N, cables: M });
        }
        validate(structure, wrench, bounds)?;
        if let Some(b) = base {
            check_inputs(structure, b, bounds)?;
        }
        let qr = Factor::new(structure)?;
        let dim = M - N;
        let mut rows = [[T::zero(); M]; M];
        for t in 0..dim {
            let v = qr.kernel_vector(t);
            for (row, vi) in rows.iter_mut().zip(v.iter()) {
                if let Some(e) = row.get_mut(t) {
                    *e = *vi;
                }
            }
        }
        let particular = qr.particular(wrench);
        let base = base.map(|b| qr.particular(b));
        let tol = tolerance(magnitude(bounds, &particular, base.as_ref()));
        Ok(Self {
            particular,
            base,
            rows,
            dim,
            tol,
        })
    }

    /// Feasibility tolerance (N) of the wrench `s·w` (`base + s·w`), sized by the bounds,
    /// `s·f_p` and `f_b`.
    pub fn tol_at(&self, bounds: &Bounds<M, T>, s: T) -> T {
        if s == T::one() {
            self.tol
        } else {
            tolerance(magnitude_at(
                bounds,
                &self.particular,
                self.base.as_ref(),
                s,
            ))
        }
    }

    /// `f_b + s·f_p`.
    fn offsets(&self, s: T) -> [T; M] {
        let mut o = [T::zero(); M];
        for (i, (o, p)) in o.iter_mut().zip(self.particular.iter()).enumerate() {
            let b = self
                .base
                .as_ref()
                .and_then(|b| b.get(i))
                .copied()
                .unwrap_or_else(T::zero);
            *o = b + s * *p;
        }
        o
    }

    /// `f_b + s·f_p + N z`.
    pub fn point(&self, s: T, z: &[T; M]) -> [T; M] {
        let mut f = self.offsets(s);
        for (fi, row) in f.iter_mut().zip(self.rows.iter()) {
            *fi += fsum(
                row.iter()
                    .zip(z.iter())
                    .take(self.dim)
                    .map(|(a, b)| *a * *b),
            );
        }
        f
    }

    fn polytope(&self, bounds: &Bounds<M, T>, s: T) -> Polytope<M, T> {
        Polytope::new(
            self.dim,
            self.dim,
            self.rows,
            self.offsets(s),
            bounds,
            false,
            T::one(),
        )
    }

    /// The optimal kernel coordinates `z` at scale `s` (violations up to `tol` allowed), and
    /// the work it took; [`SolveError::Infeasible`] with the conflicting bounds when the
    /// polytope is empty.
    pub fn optimize(
        &self,
        bounds: &Bounds<M, T>,
        s: T,
        objective: Objective,
        tol: T,
    ) -> Result<([T; M], Effort), SolveError> {
        let poly = self.polytope(bounds, s);
        if let Some(why) = poly.fixed_conflict(tol) {
            return Err(why.into());
        }
        let mut ws = WorkingSet::new(self.dim);
        let mut effort = Effort::default();
        let mut z = min_norm(&poly, tol, &mut ws, &mut effort.qp_steps)?;
        if objective == Objective::MinSum {
            // c = Nᵀ 1 over the cables the kernel reaches (the others are fixed).
            let mut c = [T::zero(); M];
            for row in poly.rows.iter() {
                for (ci, ri) in c.iter_mut().zip(row.iter()).take(self.dim) {
                    *ci += *ri;
                }
            }
            let cc = fsum(c.iter().take(self.dim).map(|v| *v * *v));
            if cc > T::ZERO_SUM * T::ZERO_SUM {
                minimize(&poly, &c, &mut z, &mut ws, &mut effort.lp_pivots)?;
            }
        }
        Ok((z, effort))
    }

    /// The largest `s ∈ [0, 1]` whose polytope is non-empty, and the work it took. Errors
    /// (with the certificate) when no `s ∈ [0, 1]` is feasible, and with a base load when
    /// `s = 0` is not (the base must be held on its own).
    pub fn max_scale(&self, bounds: &Bounds<M, T>) -> Result<(T, Effort), SolveError> {
        let zero = T::zero();
        let mut effort = Effort::default();
        // x = (z, σ s): f = f_b + (N, f_p / σ) x, every coordinate in newtons.
        let k = self.dim;
        let unit = self
            .particular
            .iter()
            .fold(zero, |a, p| a.fmax(p.abs()))
            .fmax(T::MIN_POSITIVE);
        let mut rows = self.rows;
        for (row, p) in rows.iter_mut().zip(self.particular.iter()) {
            if let Some(e) = row.get_mut(k) {
                *e = *p / unit;
            }
        }
        let lifted = Polytope::new(k + 1, k, rows, self.offsets(zero), bounds, true, unit);
        let tol = self.tol_at(bounds, zero);
        if let Some(why) = lifted.fixed_conflict(tol) {
            return Err(why.into());
        }
        let mut ws = WorkingSet::new(k + 1);
        let mut x = if self.base.is_some() {
            // The base alone first: its polytope at s = 0 must not be empty.
            let poly0 = self.polytope(bounds, zero);
            let mut ws0 = WorkingSet::new(k);
            let mut x = min_norm(&poly0, tol, &mut ws0, &mut effort.qp_steps)?;
            if let Some(e) = x.get_mut(k) {
                *e = zero;
            }
            // Its active set lifted, and s ≥ 0: independent, all active at (z0, 0).
            for id in core::iter::once(2 * M).chain(ws0.ids().iter().copied()) {
                let (n, norm) = lifted.normal(id);
                if !ws.add(id, ws.coordinates(&n), norm) {
                    return Err(Infeasibility::Borderline.into());
                }
            }
            x
        } else {
            // Any feasible (z, s): the lifted polytope's point nearest the origin.
            min_norm(&lifted, tol, &mut ws, &mut effort.qp_steps)?
        };
        let mut g = [zero; M];
        if let Some(e) = g.get_mut(k) {
            *e = -T::one();
        }
        minimize(&lifted, &g, &mut x, &mut ws, &mut effort.lp_pivots)?;
        let s = x.get(k).copied().unwrap_or(zero) / unit;
        if !s.is_finite() {
            return Err(Infeasibility::Borderline.into());
        }
        Ok((s.fmax(zero).fmin(T::one()), effort))
    }
}

/// Solves a problem of any shape for the full wrench.
pub fn solve<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    driver::solve::<KernelSpace<M, T>, T, N, M>(structure, wrench, bounds, objective)
}

/// Solves a problem of any shape with force scaling: the largest feasible `s·w`,
/// `s ∈ [0, 1]`.
pub fn solve_scaled<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    driver::solve_scaled::<KernelSpace<M, T>, T, N, M>(structure, wrench, bounds, objective)
}

/// Like [`solve_scaled`], for `base + s·w` ([`super::solve_scaled_on`]).
pub fn solve_scaled_on<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    base: &SVector<T, N>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    driver::solve_scaled_on::<KernelSpace<M, T>, T, N, M>(
        structure, base, wrench, bounds, objective,
    )
}

impl<const M: usize, T: Real> SolutionSet<M, T> for KernelSpace<M, T> {
    #[inline(always)]
    fn decompose<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
        base: Option<&SVector<T, N>>,
    ) -> Result<Self, SolveError> {
        Self::new_on(structure, wrench, bounds, base)
    }

    /// Always: the basis is the Householder factorisation's.
    #[inline(always)]
    fn householder<const N: usize>() -> bool {
        true
    }

    #[inline(always)]
    fn method(objective: Objective) -> Method {
        match objective {
            Objective::MinNorm => Method::ActiveSetMinNorm,
            Objective::MinSum => Method::SimplexMinSum,
        }
    }

    #[inline(always)]
    fn full_tol(&self) -> T {
        self.tol
    }

    /// The optimisers' answer; an empty polytope's error is the dual QP's certificate.
    #[inline]
    fn optimum(
        &self,
        bounds: &Bounds<M, T>,
        objective: Objective,
        _explain: bool,
    ) -> Result<[T; M], SolveError> {
        let one = T::one();
        let (z, _) = self.optimize(bounds, one, objective, self.tol)?;
        Ok(self.point(one, &z))
    }

    /// By the simplex on the polytope of `(z, s)` ([`KernelSpace::max_scale`]).
    #[inline(always)]
    fn largest(&self, bounds: &Bounds<M, T>) -> Result<Largest<T>, SolveError> {
        let (s, _) = self.max_scale(bounds)?;
        Ok(Largest {
            s,
            tol: self.tol_at(bounds, s),
            binding: (CableSet::EMPTY, CableSet::EMPTY),
        })
    }

    #[inline(always)]
    fn at_largest(
        &self,
        bounds: &Bounds<M, T>,
        objective: Objective,
        at: &Largest<T>,
    ) -> Result<([T; M], T), SolveError> {
        // At the largest s the polytope is degenerate (a point or a face); allow a little
        // more slack for the rounding in s before declaring it borderline.
        for tol in [at.tol, T::of(1e2) * at.tol] {
            match self.optimize(bounds, at.s, objective, tol) {
                Ok((z, _)) => return Ok((self.point(at.s, &z), tol)),
                Err(SolveError::Infeasible(_)) => {}
                Err(e) => return Err(e),
            }
        }
        Err(Infeasibility::Borderline.into())
    }
}
