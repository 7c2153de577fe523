//! Sophia-3's explicit formula (eq 3 of the Sophia paper, after Gallina and Rosati).
//!
//! For a planar point mass with three cables (n = 2, m = 3), with `h` the strictly
//! positive kernel vector of W and `f̃_i` the solution of `W f = w` whose i-th component is
//! zero, the minimum-norm allowable solution is
//!
//! ```text
//! f̂ = f̃_i + β h,   β = max_t (f_min(t) − f̃_i(t)) / h(t).
//! ```
//!
//! It equals the minimum-norm solution of eq 2 without upper bound ([`super::line`]) when
//! `f_min ≥ 0`: the unconstrained minimum-norm solution is orthogonal to `h > 0`, so it has
//! a component `≤ 0`, hence violates (or touches) a lower bound, and the clamped optimum is
//! the smallest allowed β. This implementation is independent of the kernel-line solver:
//! `h` comes from 2 × 2 cofactors and `f̃_i` from Cramer's rule.

use nalgebra::{SMatrix, SVector};

use super::{
    Bounds, Infeasibility, Method, RANK_TOL, Solution, SolveError, cross, finish, tolerance,
};

/// Eq 3 for a 2 × 3 structure matrix with lower bounds `f_min` (no upper bound).
///
/// Errors: non-finite input, rank-deficient W, or a kernel that is not strictly positive
/// ([`Infeasibility::KernelNotPositive`]: the pose is outside the wrench-closure workspace,
/// where the formula does not apply).
pub fn sophia3_explicit(
    structure: &SMatrix<f64, 2, 3>,
    wrench: &SVector<f64, 2>,
    f_min: &SVector<f64, 3>,
) -> Result<Solution<3>, SolveError> {
    let bounds = Bounds {
        min: *f_min,
        max: SVector::repeat(f64::INFINITY),
    };
    super::validate(structure, wrench, &bounds)?;
    let c = [
        [structure.m11, structure.m21],
        [structure.m12, structure.m22],
        [structure.m13, structure.m23],
    ];
    let [c0, c1, c2] = &c;
    // Generalized cross product: W h = 0.
    let mut h = [cross(c1, c2), cross(c2, c0), cross(c0, c1)];
    let hn2: f64 = h.iter().map(|v| v * v).sum();
    let rows = structure.row(0).norm_squared() * structure.row(1).norm_squared();
    if !(hn2 > RANK_TOL * RANK_TOL * rows) {
        return Err(SolveError::RankDeficient);
    }
    if h.iter().sum::<f64>() < 0.0 {
        for v in h.iter_mut() {
            *v = -*v;
        }
    }
    let hmax = h.iter().fold(0.0_f64, |m, v| m.max(*v));
    if let Some(cable) = h.iter().position(|v| !(*v > 1e-12 * hmax)) {
        return Err(Infeasibility::KernelNotPositive { cable }.into());
    }
    // f̃_i with i the largest kernel component (the best-conditioned 2 × 2 system).
    let i = if h[0] >= h[1] && h[0] >= h[2] {
        0
    } else if h[1] >= h[2] {
        1
    } else {
        2
    };
    let w = [wrench.x, wrench.y];
    // Columns j, k in cyclic order after i, so det(c_j, c_k) = ±h_i ≠ 0.
    let (cj, ck) = match i {
        0 => (c1, c2),
        1 => (c2, c0),
        _ => (c0, c1),
    };
    let d = cross(cj, ck);
    let xj = cross(&w, ck) / d;
    let xk = cross(cj, &w) / d;
    let ft = match i {
        0 => [0.0, xj, xk],
        1 => [xk, 0.0, xj],
        _ => [xj, xk, 0.0],
    };
    let beta = ft
        .iter()
        .zip(h.iter())
        .zip(f_min.iter())
        .map(|((f, h), m)| (m - f) / h)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut f = [0.0; 3];
    let mut scale = 0.0_f64;
    for ((fi, t), hv) in f.iter_mut().zip(ft.iter()).zip(h.iter()) {
        *fi = t + beta * hv;
        // Sized by f̃_i and f_min, as the kernel-line solver's tolerance, not by f: a cable
        // far above its bound (1e18 N beside 1e8 N) made it swallow another cable's 1.5e7 N
        // distance to its bound (found by fuzz/fuzz_targets/core_solvers.rs).
        scale = scale.max(t.abs());
    }
    for m in f_min.iter() {
        scale = scale.max(m.abs());
    }
    finish(f, &bounds, tolerance(scale), Method::Sophia3Explicit, 1.0)
}
