//! Minimum norm in kernel coordinates: the point of a polytope nearest the origin, by
//! Goldfarb and Idnani's dual active-set method (D. Goldfarb, A. Idnani, "A numerically
//! stable dual method for solving strictly convex quadratic programs", Math. Programming
//! 27, 1983) for the identity Hessian.
//!
//! `min ½‖x‖²` s.t. `n_kᵀ x ≥ c_k`. It starts at the unconstrained minimum `x = 0` with no
//! active constraint (dual feasible) and repeatedly adds the most violated constraint `p`
//! (by distance, `slack / ‖n_p‖`): the primal step `Δx = J₂J₂ᵀ n_p` moves along the
//! directions that keep the active set active, the dual step `r = R⁻¹ J₁ᵀ n_p` changes
//! the active multipliers; a multiplier that would turn negative first drops its
//! constraint (partial step), else `p` becomes active (full step). Every full step raises
//! the dual objective, so no active set repeats. When `n_p` lies in the span of the active
//! normals and no multiplier blocks, the dual is unbounded and the polytope is empty:
//! `n_p − Σ r_j n_j = 0` with `r_j ≤ 0` is a Farkas certificate whose value is the
//! violation of `p` (> the tolerance), naming the bounds that conflict.
//!
//! Constraints violated by at most `tol` (N) count as satisfied, as everywhere in
//! [`crate::solve`]. The loop is bounded by [`step_limit`] (adds plus drops); reaching it
//! is [`SolveError::IterationLimit`], never a made-up answer.

use super::polytope::Polytope;
use super::working_set::WorkingSet;
use super::{Infeasibility, SolveError};
use crate::math::Real;

/// Most steps (constraint adds plus drops) of one QP, and pivots of one LP
/// ([`super::simplex`]), for `m` cables: `16 m + 32`.
pub const fn step_limit(m: usize) -> usize {
    16 * m + 32
}

/// The most violated live constraint not in the working set, by more than `tol`.
#[inline]
fn most_violated<const M: usize, T: Real>(
    poly: &Polytope<M, T>,
    ws: &WorkingSet<M, T>,
    x: &[T; M],
    tol: T,
) -> Option<usize> {
    let f = poly.tensions(x);
    let mut worst = T::zero();
    let mut pick = None;
    for k in 0..poly.count() {
        if !poly.live(k) {
            continue;
        }
        let slack = poly.slack(k, &f, x);
        // `!(slack >= −tol)`: a NaN is violated.
        if !(slack >= -tol) && !ws.contains(k) {
            let (_, norm) = poly.normal(k);
            let score = slack / norm;
            if !(score >= worst) {
                worst = score;
                pick = Some(k);
                if score.is_nan_value() {
                    break;
                }
            }
        }
    }
    pick
}

/// The point of `poly` nearest the origin (violations up to `tol` allowed), with the
/// working set `ws` (empty on entry, in `R^poly.dim`) left at its active constraints.
/// `steps` counts adds and drops.
pub(crate) fn min_norm<const M: usize, T: Real>(
    poly: &Polytope<M, T>,
    tol: T,
    ws: &mut WorkingSet<M, T>,
    steps: &mut usize,
) -> Result<[T; M], SolveError> {
    let zero = T::zero();
    let dim = poly.dim;
    let mut x = [zero; M];
    // Multipliers of the active constraints, in the working set's column order.
    let mut u = [zero; M];
    while let Some(p) = most_violated(poly, ws, &x, tol) {
        let (n, norm) = poly.normal(p);
        let mut up = zero;
        loop {
            *steps += 1;
            if *steps > step_limit(M) {
                return Err(SolveError::IterationLimit);
            }
            let d = ws.coordinates(&n);
            let (dx, dd) = ws.free_part(&d);
            let r = ws.solve_r(&d);
            let q = ws.len();
            // Partial step: the first active multiplier to reach zero.
            let mut t1 = T::INFINITY;
            let mut block = None;
            for (c, (uc, rc)) in u.iter().zip(r.iter()).take(q).enumerate() {
                if *rc > zero {
                    let t = *uc / *rc;
                    if t < t1 {
                        t1 = t;
                        block = Some(c);
                    }
                }
            }
            let dependent = !(dd > T::RANK_TOL * T::RANK_TOL * norm * norm);
            if dependent && block.is_none() {
                // Dual unbounded: n_p = Σ r_j n_j with every r_j ≤ 0.
                let ids = ws.ids();
                let involved = ids
                    .iter()
                    .zip(r.iter())
                    .filter(|(_, rc)| **rc < zero)
                    .map(|(k, _)| *k);
                return Err(SolveError::Infeasible(Polytope::<M, T>::conflict(
                    core::iter::once(p).chain(involved),
                )));
            }
            let f = poly.tensions(&x);
            let slack = poly.slack(p, &f, &x);
            let t2 = if dependent {
                T::INFINITY
            } else {
                (-slack / dd).fmax(zero)
            };
            let t = t1.fmin(t2);
            if !dependent {
                for (xi, di) in x.iter_mut().zip(dx.iter()).take(dim) {
                    *xi += t * *di;
                }
            }
            for (uc, rc) in u.iter_mut().zip(r.iter()).take(q) {
                *uc -= t * *rc;
            }
            up += t;
            if t2 <= t1 {
                // Full step: p becomes active.
                if !ws.add(p, d, norm) {
                    return Err(SolveError::Infeasible(Infeasibility::Borderline));
                }
                if let Some(slot) = u.get_mut(q) {
                    *slot = up;
                }
                break;
            }
            // Partial step: drop the blocking constraint, then try p again.
            let Some(l) = block else {
                return Err(SolveError::Infeasible(Infeasibility::Borderline));
            };
            ws.drop(l);
            for c in l..q {
                let next = u.get(c + 1).copied().unwrap_or(zero);
                if let Some(uc) = u.get_mut(c) {
                    *uc = next;
                }
            }
        }
    }
    // Every active constraint exactly active (to rounding): x = J₁ R⁻ᵀ c_A (the optimum of
    // ½‖x‖² has no free part).
    let mut rhs = [zero; M];
    for (v, k) in rhs.iter_mut().zip(ws.ids().iter()) {
        *v = poly.rhs(*k);
    }
    Ok(ws.project(&rhs, &[zero; M]))
}
