//! Linear programs on a polytope: the primal simplex method in inequality form (an
//! active-set method whose vertices are the simplex's bases), for the minimum sum
//! (`min Σ f`, `x = z`) and the force-scaling factor (`max s`, `x = (z, s)`).
//!
//! `min gᵀx` s.t. `n_kᵀ x ≥ c_k`, from a feasible `x` and a working set of active,
//! independent constraints (the dual QP's, [`super::dual_qp`]). Each pivot either moves
//! along `p = −J₂J₂ᵀ g` (the steepest descent that keeps the working set active) to the
//! first constraint it meets, which joins the working set; or, when `g` lies in the span
//! of the active normals, computes the multipliers `λ = R⁻¹ J₁ᵀ g` (`g = Σ λ_j n_j`) and
//! stops if all are non-negative (optimal: the KKT conditions hold), else drops one
//! constraint with a negative multiplier. Once at a vertex, every move is along an edge:
//! this is the simplex method, and Bland's rule (the smallest constraint id both for the
//! constraint to drop and among ties of the ratio test) rules out cycling on degenerate
//! vertices. The problems here are bounded (`Σ f ≥ Σ f_min`, `s ≤ 1`); an unbounded ray is
//! reported as [`Infeasibility::Borderline`]. At the end the point is recomputed from its
//! active constraints (`x = J₁ R⁻ᵀ c_A + J₂J₂ᵀ x`), so that the active bounds hold to
//! rounding. At most [`super::dual_qp::step_limit`] pivots, then
//! [`SolveError::IterationLimit`].

use super::dual_qp::step_limit;
use super::polytope::Polytope;
use super::working_set::{WorkingSet, dot};
use super::{Infeasibility, SolveError};
use crate::math::{Real, sqrt};

/// Minimises `gᵀx` over `poly` from the feasible `x`, whose active constraints are in `ws`
/// (a working set in `R^poly.dim`). `steps` counts pivots.
pub(crate) fn minimize<const M: usize, T: Real>(
    poly: &Polytope<M, T>,
    g: &[T; M],
    x: &mut [T; M],
    ws: &mut WorkingSet<M, T>,
    steps: &mut usize,
) -> Result<(), SolveError> {
    let zero = T::zero();
    let dim = poly.dim;
    let gnorm = sqrt(dot(g, g, dim));
    if !(gnorm > zero) {
        return Ok(());
    }
    let mut pivots = 0;
    loop {
        pivots += 1;
        *steps += 1;
        if pivots > step_limit(M) {
            return Err(SolveError::IterationLimit);
        }
        let d = ws.coordinates(g);
        let (pg, pp) = ws.free_part(&d);
        if pp > T::RANK_TOL * T::RANK_TOL * gnorm * gnorm {
            // Move along p = −J₂J₂ᵀ g to the first blocking constraint.
            let mut p = [zero; M];
            for (pi, gi) in p.iter_mut().zip(pg.iter()).take(dim) {
                *pi = -*gi;
            }
            let pnorm = sqrt(pp);
            let f = poly.tensions(x);
            let df = poly.change(&p);
            let mut t = T::INFINITY;
            let mut block = None;
            for k in 0..poly.count() {
                if !poly.live(k) || ws.contains(k) {
                    continue;
                }
                let rate = poly.along(k, &df, &p);
                let (_, norm) = poly.normal(k);
                if rate < -T::of(4.0) * T::RANK_TOL * norm * pnorm {
                    let tk = poly.slack(k, &f, x).fmax(zero) / -rate;
                    if tk < t {
                        t = tk;
                        block = Some(k);
                    }
                }
            }
            let Some(k) = block else {
                return Err(SolveError::Infeasible(Infeasibility::Borderline));
            };
            for (xi, pi) in x.iter_mut().zip(p.iter()).take(dim) {
                *xi += t * *pi;
            }
            let (n, norm) = poly.normal(k);
            if !ws.add(k, ws.coordinates(&n), norm) {
                return Err(SolveError::Infeasible(Infeasibility::Borderline));
            }
        } else {
            // g in the span of the active normals: its multipliers decide.
            let lambda = ws.solve_r(&d);
            let mut drop = None;
            let mut smallest_id = usize::MAX;
            for (c, (l, k)) in lambda.iter().zip(ws.ids().iter()).enumerate() {
                let (_, norm) = poly.normal(*k);
                if *l * norm < -T::MULTIPLIER_TOL * gnorm && *k < smallest_id {
                    smallest_id = *k;
                    drop = Some(c);
                }
            }
            match drop {
                Some(c) => ws.drop(c),
                None => break,
            }
        }
    }
    let mut rhs = [zero; M];
    for (v, k) in rhs.iter_mut().zip(ws.ids().iter()) {
        *v = poly.rhs(*k);
    }
    *x = ws.project(&rhs, x);
    Ok(())
}
