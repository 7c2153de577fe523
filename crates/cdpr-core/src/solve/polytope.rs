//! The feasible tensions of one problem as a polytope in kernel coordinates, the common
//! input of [`super::dual_qp`] and [`super::simplex`].
//!
//! Every cable's tension is affine in the variables `x ∈ R^D`: `f_i = o_i + a_iᵀ x`. For
//! the kernel coordinates at a fixed scale (`x = z`, `D = M − N`), `a_i` is row i of the
//! kernel basis N and `o_i = f_b,i + s·f_p,i`; for force scaling (`x = (z, σ s)`,
//! `D = M − N + 1`) `a_i = (N_i, f_p,i / σ)` and `o_i = f_b,i`, with `σ = max |f_p,i|`
//! so that every coordinate is in newtons. The constraints, in the form `n_kᵀ x ≥ c_k`
//! with ids `k`:
//!
//! * `2i`: `f_i ≥ f_min,i` (`n = a_i`, `c = f_min,i − o_i`);
//! * `2i + 1`: `f_i ≤ f_max,i` (`n = −a_i`, `c = o_i − f_max,i`), absent for `f_max = ∞`;
//! * `2M`, `2M + 1` (force scaling only): `s ≥ 0` and `s ≤ 1` (`x_D ≥ 0`, `−x_D ≥ −σ`).
//!
//! A cable with `a_i = 0` (the kernel does not reach it: its tension is fixed) has no
//! constraint here; [`Polytope::fixed_conflict`] checks it.

use super::working_set::dot;
use super::{Bounds, CableSet, Infeasibility};
use crate::math::{Real, sqrt};

/// The polytope `{x : n_kᵀ x ≥ c_k}` of one problem.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Polytope<const M: usize, T: Real> {
    /// Dimension D of x (≤ M).
    pub(crate) dim: usize,
    /// `a_i` (first `dim` entries), zero for a fixed cable.
    pub(crate) rows: [[T; M]; M],
    /// `‖a_i‖`.
    pub(crate) norms: [T; M],
    /// `o_i`.
    pub(crate) offset: [T; M],
    pub(crate) lo: [T; M],
    pub(crate) hi: [T; M],
    /// Whether the last coordinate is `σ s`, with the force-scaling factor s ∈ [0, 1].
    pub(crate) scaled: bool,
    /// σ (1 without force scaling).
    pub(crate) unit: T,
}

impl<const M: usize, T: Real> Polytope<M, T> {
    /// The polytope of `f_i = offset_i + rows_iᵀ x` within `bounds`. Rows whose kernel part
    /// (the first `kernel` entries) is below `ZERO_KERNEL` have it set to zero; a row that is
    /// zero altogether is a fixed cable.
    pub(crate) fn new(
        dim: usize,
        kernel: usize,
        mut rows: [[T; M]; M],
        offset: [T; M],
        bounds: &Bounds<M, T>,
        scaled: bool,
        unit: T,
    ) -> Self {
        let mut norms = [T::zero(); M];
        for (row, n) in rows.iter_mut().zip(norms.iter_mut()) {
            let kn = dot(row, row, kernel);
            if kn <= T::ZERO_KERNEL * T::ZERO_KERNEL {
                for v in row.iter_mut().take(kernel) {
                    *v = T::zero();
                }
            }
            *n = sqrt(dot(row, row, dim));
        }
        let mut lo = [T::zero(); M];
        let mut hi = [T::zero(); M];
        for ((l, h), (bl, bh)) in lo
            .iter_mut()
            .zip(hi.iter_mut())
            .zip(bounds.min.iter().zip(bounds.max.iter()))
        {
            *l = *bl;
            *h = *bh;
        }
        Self {
            dim: dim.min(M),
            rows,
            norms,
            offset,
            lo,
            hi,
            scaled,
            unit,
        }
    }

    /// Number of constraint ids.
    #[inline]
    pub(crate) fn count(&self) -> usize {
        2 * M + 2
    }

    /// Whether constraint `k` exists.
    #[inline]
    pub(crate) fn live(&self, k: usize) -> bool {
        if k < 2 * M {
            let i = k / 2;
            let reached = self.norms.get(i).is_some_and(|n| *n > T::zero());
            reached && (k.is_multiple_of(2) || self.hi.get(i).is_some_and(|h| h.is_finite()))
        } else {
            self.scaled && k < 2 * M + 2
        }
    }

    /// `n_k` and `‖n_k‖`.
    #[inline]
    pub(crate) fn normal(&self, k: usize) -> ([T; M], T) {
        let mut n = [T::zero(); M];
        if k < 2 * M {
            let i = k / 2;
            if let (Some(row), Some(norm)) = (self.rows.get(i), self.norms.get(i)) {
                for (ni, ri) in n.iter_mut().zip(row.iter()).take(self.dim) {
                    *ni = if k.is_multiple_of(2) { *ri } else { -*ri };
                }
                return (n, *norm);
            }
            (n, T::zero())
        } else {
            if let Some(e) = self.dim.checked_sub(1).and_then(|d| n.get_mut(d)) {
                *e = if k == 2 * M { T::one() } else { -T::one() };
            }
            (n, T::one())
        }
    }

    /// `c_k`.
    #[inline]
    pub(crate) fn rhs(&self, k: usize) -> T {
        let i = k / 2;
        let get = |a: &[T; M]| a.get(i).copied().unwrap_or_else(T::zero);
        if k < 2 * M {
            if k.is_multiple_of(2) {
                get(&self.lo) - get(&self.offset)
            } else {
                get(&self.offset) - get(&self.hi)
            }
        } else if k == 2 * M {
            T::zero()
        } else {
            -self.unit
        }
    }

    /// The tensions `o + A x`.
    #[inline]
    pub(crate) fn tensions(&self, x: &[T; M]) -> [T; M] {
        let mut f = self.offset;
        for (fi, row) in f.iter_mut().zip(self.rows.iter()) {
            *fi += dot(row, x, self.dim);
        }
        f
    }

    /// `A dx`: the tension change along `dx`.
    #[inline]
    pub(crate) fn change(&self, dx: &[T; M]) -> [T; M] {
        let mut df = [T::zero(); M];
        for (d, row) in df.iter_mut().zip(self.rows.iter()) {
            *d = dot(row, dx, self.dim);
        }
        df
    }

    /// The last coordinate (s, for force scaling).
    #[inline]
    fn last(&self, x: &[T; M]) -> T {
        self.dim
            .checked_sub(1)
            .and_then(|d| x.get(d))
            .copied()
            .unwrap_or_else(T::zero)
    }

    /// `n_kᵀ x − c_k` at `x`, whose tensions are `f` (N for a cable's bound).
    #[inline]
    pub(crate) fn slack(&self, k: usize, f: &[T; M], x: &[T; M]) -> T {
        let i = k / 2;
        if k < 2 * M {
            let fi = f.get(i).copied().unwrap_or_else(T::zero);
            if k.is_multiple_of(2) {
                fi - self.lo.get(i).copied().unwrap_or_else(T::zero)
            } else {
                self.hi.get(i).copied().unwrap_or(T::INFINITY) - fi
            }
        } else if k == 2 * M {
            self.last(x)
        } else {
            self.unit - self.last(x)
        }
    }

    /// `n_kᵀ dx`, with `df = A dx`.
    #[inline]
    pub(crate) fn along(&self, k: usize, df: &[T; M], dx: &[T; M]) -> T {
        if k < 2 * M {
            let d = df.get(k / 2).copied().unwrap_or_else(T::zero);
            if k.is_multiple_of(2) { d } else { -d }
        } else if k == 2 * M {
            self.last(dx)
        } else {
            -self.last(dx)
        }
    }

    /// A fixed cable (no constraint here) whose tension is outside its bounds by more than
    /// `tol`, if any.
    pub(crate) fn fixed_conflict(&self, tol: T) -> Option<Infeasibility> {
        for (i, ((n, o), (lo, hi))) in self
            .norms
            .iter()
            .zip(self.offset.iter())
            .zip(self.lo.iter().zip(self.hi.iter()))
            .enumerate()
        {
            // `!(..)`: a NaN is a conflict.
            if *n == T::zero() && !(*o >= *lo - tol && *o <= *hi + tol) {
                return Some(Infeasibility::FixedCable { cable: i });
            }
        }
        None
    }

    /// The bounds of the constraints `ids` as a conflict (the s constraints are left out).
    pub(crate) fn conflict(ids: impl Iterator<Item = usize>) -> Infeasibility {
        let (mut lower, mut upper) = (CableSet::EMPTY, CableSet::EMPTY);
        for k in ids {
            if k < 2 * M {
                if k.is_multiple_of(2) {
                    lower = lower.with(k / 2);
                } else {
                    upper = upper.with(k / 2);
                }
            }
        }
        Infeasibility::BoundsConflict { lower, upper }
    }
}
