//! The feasible range of the force-scaling factor `s ∈ [0, 1]`, from linear Farkas
//! certificates `α + s β ≥ 0` (the kernel line's pairs of bounds, the kernel plane's pairs
//! and triples of half-planes): the set of feasible `s` is the interval where every
//! certificate holds, so its largest point is exact, without a search.

use super::{CableSet, Infeasibility, SolveError};
use crate::math::Real;

/// Accumulates linear certificates `α + s β ≥ 0` into the feasible range of `s` in [0, 1].
///
/// A certificate may fail by the tolerance of the problem at the `s` where it is tested,
/// which the caller supplies (`tol_at(s)`, sized by `s·f_p`: finding 4 of docs/FUZZING.md).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScaleRange<T: Real> {
    /// Largest lower bound on s: (s, β, why).
    lo: (T, T, (CableSet, CableSet)),
    /// Smallest upper bound on s: (s, α, why).
    hi: (T, T, (CableSet, CableSet)),
    /// The most violated certificate with β = 0 (the same for every s): (α, why).
    never: (T, (CableSet, CableSet)),
}

impl<T: Real> ScaleRange<T> {
    pub(crate) fn new() -> Self {
        let none = (CableSet::EMPTY, CableSet::EMPTY);
        Self {
            lo: (T::NEG_INFINITY, T::zero(), none),
            hi: (T::INFINITY, T::zero(), none),
            never: (T::zero(), none),
        }
    }

    /// Adds the certificate `α + s β ≥ 0` (in tension units).
    pub(crate) fn add(&mut self, alpha: T, beta: T, lower: CableSet, upper: CableSet) {
        let zero = T::zero();
        if beta > zero {
            let s = -alpha / beta;
            if s > self.lo.0 {
                self.lo = (s, beta, (lower, upper));
            }
        } else if beta < zero {
            let s = alpha / -beta;
            if s < self.hi.0 {
                self.hi = (s, alpha, (lower, upper));
            }
        } else if alpha < self.never.0 {
            self.never = (alpha, (lower, upper));
        }
    }

    /// The largest feasible s in [0, 1] (certificates may fail by at most `tol_at(s)`) and
    /// `tol_at(s)`, or the certificate that excludes every s in [0, 1].
    pub(crate) fn largest(&self, tol_at: impl Fn(T) -> T) -> Result<(T, T), SolveError> {
        let conflict = |(l, u): (CableSet, CableSet)| -> SolveError {
            Infeasibility::BoundsConflict { lower: l, upper: u }.into()
        };
        let zero = T::zero();
        let (hi, hi_alpha, hi_why) = self.hi;
        let (lo, lo_beta, lo_why) = self.lo;
        if hi.is_nan_value() || lo.is_nan_value() {
            return Err(Infeasibility::Borderline.into());
        }
        let mut s = hi.fmin(T::one());
        if s < zero {
            // The binding certificate at s = 0 is just α ≥ 0.
            if hi_alpha < -tol_at(zero) {
                return Err(conflict(hi_why));
            }
            s = zero;
        }
        let tol = tol_at(s);
        if self.never.0 < -tol {
            return Err(conflict(self.never.1));
        }
        if lo > s && lo_beta * (lo - s) > tol {
            let why = if hi >= T::one() {
                lo_why
            } else {
                (
                    CableSet(lo_why.0.0 | hi_why.0.0),
                    CableSet(lo_why.1.0 | hi_why.1.0),
                )
            };
            return Err(conflict(why));
        }
        Ok((s, tol))
    }

    /// [`ScaleRange::largest`] for the wrench `base + s·w` (`base`) or `s·w`: with a base
    /// load, the certificate that excludes s = 0 is an error too (the base must be held on
    /// its own, within the tolerance `tol_at(0)` of the base problem).
    #[inline]
    pub(crate) fn largest_held(
        &self,
        tol_at: impl Fn(T) -> T,
        base: bool,
    ) -> Result<(T, T), SolveError> {
        let largest = self.largest(&tol_at)?;
        if base && let Some(e) = self.excludes_zero(tol_at(T::zero())) {
            return Err(e);
        }
        Ok(largest)
    }

    /// The bounds (lower, upper cable sets) of the certificate that sets the largest s.
    pub(crate) fn binding(&self) -> (CableSet, CableSet) {
        self.hi.2
    }

    /// The certificate that excludes s = 0 (the base load alone cannot be held, beyond the
    /// tolerance `tol` of the base problem), if any.
    pub(crate) fn excludes_zero(&self, tol: T) -> Option<SolveError> {
        let conflict = |(l, u): (CableSet, CableSet)| -> SolveError {
            Infeasibility::BoundsConflict { lower: l, upper: u }.into()
        };
        let zero = T::zero();
        let (hi, hi_alpha, hi_why) = self.hi;
        let (lo, lo_beta, lo_why) = self.lo;
        if self.never.0 < -tol {
            return Some(conflict(self.never.1));
        }
        if hi < zero && hi_alpha < -tol {
            return Some(conflict(hi_why));
        }
        if lo > zero && lo_beta * lo > tol {
            return Some(conflict(lo_why));
        }
        None
    }
}
