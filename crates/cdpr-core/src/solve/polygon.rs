//! m = n + 2 (Sophia-4): the kernel of W is a plane.
//!
//! Every solution is `f = s·f_p + N z` with `f_p = W⁺ w`, `N` (M × 2) an orthonormal kernel
//! basis and `z ∈ R²`. Since `f_p ⟂ ker W`, `‖f‖² = s²‖f_p‖² + ‖z‖²`. Each bound is a
//! half-plane in z:
//!
//! * `f_i ≥ f_min,i`  ⇔  `−n_iᵀ z ≤ s f_p,i − f_min,i`,
//! * `f_i ≤ f_max,i`  ⇔  ` n_iᵀ z ≤ f_max,i − s f_p,i`,
//!
//! where `n_i` is row i of N. Their intersection is the *kernel polygon*.
//!
//! * **Minimum norm** = the point of the polygon nearest the origin. It is exact and found
//!   in fixed-size loops: (1) the origin, if it is inside; otherwise (2) the projection of
//!   the origin on each violated edge line, accepted if inside (it then satisfies the KKT
//!   conditions with one active bound); otherwise (3) each vertex (intersection of two edge
//!   lines) that is inside and has non-negative KKT multipliers. The optimum of a strictly
//!   convex problem is unique and one of these, so it depends continuously on W and w —
//!   the continuous "geometric" algorithm of the Sophia paper, unlike the nearest-pair
//!   decomposition it rejects.
//! * **Minimum sum**: `Σ f = s Σ f_p + cᵀ z` with `c = Nᵀ 1`; the optimum is a vertex of
//!   the polygon (which has no lines since N has rank 2). Ties (c normal to an edge) go to
//!   the vertex nearest the origin.
//! * **Emptiness** is certified by Farkas' lemma: the polygon `{A z ≤ b}` is empty iff some
//!   `y ≥ 0` with `yᵀA = 0` has `yᵀb < 0`; in the plane the extreme such `y` have at most
//!   three non-zeros (the 2 × 2 cofactors of a triple of normals, or an antiparallel pair),
//!   so checking every triple is exact. The same certificates, linear in `s`, give the
//!   exact largest feasible force-scaling factor, with or without a base load
//!   (`f = f_b + s·f_p + N z`, [`super::solve_scaled_on`]).

// Inlining: on hosted targets the hot path is inlined into `solve` whole
// (`inline(always)`). Out of line, the Result/Option values passed between its pieces go
// through memory, written as 8-byte halves and read back as 16-byte vectors, which stalls
// store forwarding on x86-64. On the motor board (`target_os = "none"`, in-order, no such
// stall) the compiler decides, to keep the flash small.

use nalgebra::{SMatrix, SVector};

use super::kernel::{Factor, Kernel};
use super::line::ScaleRange;
use super::{
    Bounds, CableSet, Infeasibility, Method, Objective, Solution, SolveError, check_inputs, finish,
    magnitude, magnitude_at, rounding_within, tolerance, validate,
};
use crate::math::{Real, finite, fsum};

/// Two edge lines whose unit normals have a cross product below this are parallel (f64;
/// `Real::PARALLEL` per precision).
pub const PARALLEL: f64 = 1e-13;

/// The 2 × 4 closed form refuses (as rank deficient) a W whose two rows, each scaled to
/// unit norm, are less than this far apart (the sine of their angle; f64, and
/// [`Real::RANK_TOL`] where that is larger: f32's 1e-3).
///
/// It solves through W Wᵀ and loses `κ² ε` of relative accuracy, κ the condition number of
/// W with its rows scaled to equal norms (`κ ≈ 2 / sin θ`). At 3e-5, `κ ≈ 6.7e4` and
/// `κ² ε ≈ 1e-6`: six digits are left. [`super::RANK_TOL`] (1e-9) alone let through
/// κ ≈ 6.6e9, where `κ² ε ≈ 4400` and no digit is left: finding 6 of docs/FUZZING.md. The
/// test is on the rows' angle, not their norms, so rows of different units or sizes are not
/// refused for that (the closed form's rounding does not depend on them). In f32, RANK_TOL
/// (1e-3) refuses κ beyond about 2000. The devices' W have κ ≤ 1e2 inside their workspaces.
pub const GRAM_RANK_TOL: f64 = 3e-5;

/// One bound as a half-plane `aᵀ z ≤ b0 + s g` in kernel coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane<T: Real = f64> {
    /// Outward normal (`±n_i`).
    pub a: [T; 2],
    /// `‖a‖²`.
    pub nn: T,
    /// Offset at s = 0.
    pub b0: T,
    /// Offset per unit of s.
    pub g: T,
    /// Offset at the current s.
    pub b: T,
    /// The cable (0-based).
    pub cable: usize,
    /// Whether this is the cable's upper bound.
    pub upper: bool,
    /// Whether the half-plane takes part (finite bound and the kernel reaches the cable).
    pub live: bool,
    /// Whether the kernel misses the cable (`n_i ≈ 0`): the bound is then a constant test.
    pub constant: bool,
}

impl<T: Real> Plane<T> {
    fn dead() -> Self {
        let zero = T::zero();
        Plane {
            a: [zero; 2],
            nn: zero,
            b0: zero,
            g: zero,
            b: zero,
            cable: 0,
            upper: false,
            live: false,
            constant: false,
        }
    }
}

#[inline]
fn cross<T: Real>(a: &[T; 2], b: &[T; 2]) -> T {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn dot2<T: Real>(a: &[T; 2], b: &[T; 2]) -> T {
    a[0] * b[0] + a[1] * b[1]
}

#[inline]
fn at<T: Real, const N: usize, const M: usize>(w: &SMatrix<T, N, M>, r: usize, c: usize) -> T {
    w.get((r, c)).copied().unwrap_or_else(T::zero)
}

/// W's columns (2 × 4), its Gram matrix `W Wᵀ`, and its 2 × 2 minors `p_ab = det(c_a, c_b)`
/// (in the order 01, 02, 03, 12, 13, 23) with their squares and `det W Wᵀ = Σ p_ab²`
/// (Cauchy–Binet: accurate to a few ε relative, where `g00 g11 − g01²` cancels to
/// ε g00 g11 of noise when the rows are nearly parallel, which made the conditioning test
/// accept a pivot made of rounding: finding 6 of docs/FUZZING.md, κ ≈ 6.6e9).
#[derive(Clone, Copy)]
struct Minors2x4<T> {
    c: [[T; 2]; 4],
    g00: T,
    g01: T,
    g11: T,
    p: [T; 6],
    q: [T; 6],
    gdet: T,
}

impl<T: Real> Minors2x4<T> {
    /// With the conditioning test of `super::validate` (pivots of G's elimination, g00 and
    /// det G / g00, against its largest diagonal), made here on this G instead of a second
    /// one, and the rows' angle, sin²θ = det G / (g00 g11), against GRAM_RANK_TOL².
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn new<const N: usize, const M: usize>(w: &SMatrix<T, N, M>) -> Result<Self, SolveError> {
        let zero = T::zero();
        let c = [0, 1, 2, 3].map(|j| [at(w, 0, j), at(w, 1, j)]);
        let [c0, c1, c2, c3] = c;
        let (mut g00, mut g01, mut g11) = (zero, zero, zero);
        for col in &c {
            g00 += col[0] * col[0];
            g01 += col[0] * col[1];
            g11 += col[1] * col[1];
        }
        let p = [
            cross(&c0, &c1),
            cross(&c0, &c2),
            cross(&c0, &c3),
            cross(&c1, &c2),
            cross(&c1, &c3),
            cross(&c2, &c3),
        ];
        let q = p.map(|v| v * v);
        let gdet = (q[0] + q[1]) + (q[2] + q[3]) + (q[4] + q[5]);
        let largest = g00.fmax(g11);
        let rank_tol = T::RANK_TOL * T::RANK_TOL * largest;
        let gram_tol = T::of(GRAM_RANK_TOL).fmax(T::RANK_TOL);
        if !(g00 > rank_tol)
            || !(gdet > rank_tol * g00)
            || !(gdet > gram_tol * gram_tol * g00 * g11)
        {
            return Err(SolveError::RankDeficient);
        }
        Ok(Self {
            c,
            g00,
            g01,
            g11,
            p,
            q,
            gdet,
        })
    }

    /// `f_p = Wᵀ y` with `G y = f` (`inv_det = 1 / det G`): the minimum-norm solution.
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn particular<const N: usize, const M: usize>(&self, f: &SVector<T, N>, inv_det: T) -> [T; M] {
        let zero = T::zero();
        let (f0, f1) = (
            f.get(0).copied().unwrap_or(zero),
            f.get(1).copied().unwrap_or(zero),
        );
        let y0 = (self.g11 * f0 - self.g01 * f1) * inv_det;
        let y1 = (self.g00 * f1 - self.g01 * f0) * inv_det;
        let mut particular = [zero; M];
        for (p, col) in particular.iter_mut().zip(self.c.iter()) {
            *p = col[0] * y0 + col[1] * y1;
        }
        particular
    }
}

/// Minimum sum for 2 × 4 by LP duality, without the kernel (no square root). The dual of
/// `min Σ f` s.t. `W f = w`, `lo ≤ f ≤ hi` is `max_λ g(λ) = wᵀλ + Σ_k min(r_k lo_k, r_k hi_k)`
/// with `r_k = 1 − c_kᵀλ` (c_k the columns of W): concave and piecewise linear, its breaks
/// on the four lines `c_kᵀλ = 1`. Its maximum, when the primal is feasible, is at one of
/// the six points where two of them meet (W has rank 2, so the pieces have vertices). At
/// the best one, (i, j), complementary slackness fixes the other two cables at the bound
/// their reduced cost r_k points to, and `W f = w` gives f_i and f_j (Cramer). With both
/// `|r_k|` clear of zero that f is the unique optimum; it is returned only if f_i and f_j
/// are within their bounds (within `tol`). Anything else (a tie, a reduced cost near zero,
/// an infeasible problem) is `None`, for the kernel polygon to settle.
#[cfg_attr(not(target_os = "none"), inline(always))]
fn min_sum_dual<T: Real, const N: usize, const M: usize>(
    m: &Minors2x4<T>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    tol: T,
) -> Option<[T; M]> {
    let zero = T::zero();
    let one = T::one();
    let w = [
        wrench.get(0).copied().unwrap_or(zero),
        wrench.get(1).copied().unwrap_or(zero),
    ];
    // Fixed-size views; every index below is a constant once the six calls are inlined.
    let [lo] = &bounds.min.data.0;
    let [hi] = &bounds.max.data.0;
    let lo = |k: usize| lo.get(k).copied().unwrap_or(zero);
    let hi = |k: usize| hi.get(k).copied().unwrap_or(T::INFINITY);
    let col = |k: usize| m.c.get(k).copied().unwrap_or([zero; 2]);
    let nn = [0, 1, 2, 3].map(|k| dot2(&col(k), &col(k)));
    let nn = |k: usize| nn.get(k).copied().unwrap_or(zero);
    let term = |r: T, k: usize| if r >= zero { r * lo(k) } else { r * hi(k) };
    // g at the meeting point λ of lines i and j (`p = p_ij`, `q = p_ij²`), with the other
    // two cables k, l and their reduced costs; −∞ for parallel columns (no such point).
    // Everything the answer needs is kept with g: recomputing it for the winner is slower
    // (a dependency chain after the comparison), though fewer instructions.
    let vertex = |i: usize, j: usize, k: usize, l: usize, p: T, q: T| {
        let (ci, cj) = (col(i), col(j));
        let inv = one / p;
        let lambda = [(cj[1] - ci[1]) * inv, (ci[0] - cj[0]) * inv];
        let (rk, rl) = (one - dot2(&col(k), &lambda), one - dot2(&col(l), &lambda));
        let g = if q > T::PARALLEL * T::PARALLEL * nn(i) * nn(j) {
            dot2(&w, &lambda) + term(rk, k) + term(rl, l)
        } else {
            T::NEG_INFINITY
        };
        (g, (i, j, k, l, inv, rk, rl, lambda))
    };
    let [p01, p02, p03, p12, p13, p23] = m.p;
    let [q01, q02, q03, q12, q13, q23] = m.q;
    let cands = [
        vertex(0, 1, 2, 3, p01, q01),
        vertex(0, 2, 1, 3, p02, q02),
        vertex(0, 3, 1, 2, p03, q03),
        vertex(1, 2, 0, 3, p12, q12),
        vertex(1, 3, 0, 2, p13, q13),
        vertex(2, 3, 0, 1, p23, q23),
    ];
    // The largest g (the first of equals); none if every one is −∞ (or NaN).
    let mut best = None;
    let mut best_g = T::NEG_INFINITY;
    for (g, v) in cands {
        if g > best_g {
            (best, best_g) = (Some(v), g);
        }
    }
    let (i, j, k, l, inv, rk, rl, lambda) = best?;
    // Reduced costs clear of zero (relative to the terms of 1 − c_kᵀλ), so that the
    // optimum is unique; and no infinite bound is picked.
    let clear = |r: T, k: usize| r.abs() > T::MULTIPLIER_TOL * (one + dot2(&col(k), &lambda).abs());
    if !(clear(rk, k) && clear(rl, l)) {
        return None;
    }
    let at_bound = |r: T, k: usize| if r > zero { lo(k) } else { hi(k) };
    let (fk, fl) = (at_bound(rk, k), at_bound(rl, l));
    if !(finite(fk) && finite(fl)) {
        return None;
    }
    let (ck, cl, ci, cj) = (col(k), col(l), col(i), col(j));
    let rhs = [
        w[0] - ck[0] * fk - cl[0] * fl,
        w[1] - ck[1] * fk - cl[1] * fl,
    ];
    let fi = cross(&rhs, &cj) * inv;
    let fj = cross(&ci, &rhs) * inv;
    let within = |f: T, k: usize| f >= lo(k) - tol && f <= hi(k) + tol;
    if !(within(fi, i) && within(fj, j)) {
        return None;
    }
    let mut f = [zero; M];
    for (t, v) in f.iter_mut().enumerate() {
        *v = if t == i {
            fi
        } else if t == j {
            fj
        } else if t == k {
            fk
        } else {
            fl
        };
    }
    Some(f)
}

/// Minimum norm for 2 × 4 in tension space, without the kernel basis (no square root):
/// the same steps as [`Poly::nearest`], each a small solve. The origin of the kernel plane
/// is `f_p`; the foot on the edge line of a violated bound `f_a = β` is
/// `f_p + (β − p_a) P e_a / P_aa`, with `P = I − Wᵀ (W Wᵀ)⁻¹ W` the projector onto ker W; a
/// vertex fixes two cables a, b at bounds and gives the other two by Cramer's rule, with
/// the multipliers `μ = β − c_ᵀλ` of the two fixed ones from `f_c = c_cᵀλ`, `f_d = c_dᵀλ`
/// (`f = Wᵀλ + Σ μ e`, the stationarity of ½‖f‖²; μ ≥ 0 at a lower bound, ≤ 0 at an upper
/// one, within `tol`). The answers are those of the polygon, to rounding, and in the same
/// order of search. `Unknown` (a cable the kernel misses, parallel lines, nothing found) leaves
/// the case to the kernel polygon.
#[cfg_attr(not(target_os = "none"), inline(always))]
fn min_norm_active<T: Real, const N: usize, const M: usize>(
    m: &Minors2x4<T>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    particular: &[T; M],
    tol: T,
) -> Fast<[T; M]> {
    let zero = T::zero();
    let one = T::one();
    let [lo] = &bounds.min.data.0;
    let [hi] = &bounds.max.data.0;
    let lo = |k: usize| lo.get(k).copied().unwrap_or(zero);
    let hi = |k: usize| hi.get(k).copied().unwrap_or(T::INFINITY);
    let col = |k: usize| m.c.get(k).copied().unwrap_or([zero; 2]);
    let p = |k: usize| particular.get(k).copied().unwrap_or(zero);
    let within = |f: T, k: usize| f >= lo(k) - tol && f <= hi(k) + tol;
    // (1) The origin: f_p.
    let target = |k: usize| {
        let (pk, l, h) = (p(k), lo(k), hi(k));
        if pk < l - tol {
            Some(l)
        } else if pk > h + tol {
            Some(h)
        } else {
            None
        }
    };
    let violated = [target(0), target(1), target(2), target(3)];
    if violated.iter().all(Option::is_none) {
        return Fast::Found(*particular);
    }
    // The projector onto ker W from the minors, without cancellation (Cauchy–Binet, with
    // `adj(W Wᵀ) = Σ_j (J c_j)(J c_j)ᵀ`): `det(W Wᵀ) P_aa = Σ of p² over the pairs without
    // a` and `det(W Wᵀ) P_ka = −Σ_j p_kj p_aj` (k ≠ a). `1 − c_aᵀ (W Wᵀ)⁻¹ c_a` cancels to
    // noise for a cable the kernel (nearly) misses, whose fixed tension then looked free
    // (found by tests/robustness.rs).
    let [p01, p02, p03, p12, p13, p23] = m.p;
    let [q01, q02, q03, q12, q13, q23] = m.q;
    let minor = [
        [zero, p01, p02, p03],
        [-p01, zero, p12, p13],
        [-p02, -p12, zero, p23],
        [-p03, -p13, -p23, zero],
    ];
    let free = [
        q12 + q13 + q23,
        q02 + q03 + q23,
        q01 + q03 + q13,
        q01 + q02 + q12,
    ];
    let row = |k: usize| minor.get(k).copied().unwrap_or([zero; 4]);
    // (2) The feet on the violated bounds' lines (KKT with that bound alone):
    // f_k = p_k + (β − p_a) P_ka / P_aa.
    let mut feet = [[zero; M]; 4];
    for (((a, beta), foot), saa) in violated
        .iter()
        .enumerate()
        .zip(feet.iter_mut())
        .zip(free.iter())
    {
        let Some(beta) = *beta else { continue };
        if !(*saa > T::ZERO_KERNEL * T::ZERO_KERNEL * m.gdet) {
            // The kernel misses a cable whose fixed tension is out of bounds.
            return Fast::Unknown;
        }
        let t = (beta - p(a)) / *saa;
        let ra = row(a);
        let mut ok = true;
        for (k, fk) in foot.iter_mut().enumerate() {
            let rk = row(k);
            let pka = -(rk[0] * ra[0] + rk[1] * ra[1] + rk[2] * ra[2] + rk[3] * ra[3]);
            *fk = if k == a { beta } else { p(k) + t * pka };
            ok &= k == a || within(*fk, k);
        }
        if ok {
            return Fast::Found(*foot);
        }
    }
    // (3') Whether some violated bound's edge line meets the polygon (within `tol`). The
    // optimum is on one of them, so none means an empty polygon, told before the vertex
    // search: `Empty` spares force scaling (whose full-wrench polygon is usually empty) that
    // search and the kernel polygon's, and `solve` reports the same (infeasible), so that
    // the two never disagree. Along a line, f = foot + t v with v the
    // cofactor vector that leaves out the cable (the kernel direction keeping its tension);
    // each other cable bounds t, and the ends are compared as fractions (no division).
    let along = [
        [zero, p23, -p13, p12],
        [p23, zero, -p03, p02],
        [p13, -p03, zero, p01],
        [p12, -p02, p01, zero],
    ];
    let mut meets = [true; 4];
    for (((a, beta), foot), (v, meet)) in violated
        .iter()
        .enumerate()
        .zip(feet.iter())
        .zip(along.iter().zip(meets.iter_mut()))
    {
        if beta.is_none() {
            continue;
        }
        // t ≥ n_l / d_l and t ≤ n_u / d_u (d > 0), the tightest so far, from −∞/1 and ∞/1.
        let (mut nl, mut dl) = (T::NEG_INFINITY, one);
        let (mut nu, mut du) = (T::INFINITY, one);
        let mut cut = false;
        for (k, (f, s)) in foot.iter().zip(v.iter()).enumerate() {
            if k == a {
                continue;
            }
            let (l, h) = (lo(k) - tol, hi(k) + tol);
            if *s == zero {
                cut |= *f < l || *f > h;
                continue;
            }
            let den = s.abs();
            let (na, nb) = if *s > zero {
                (l - *f, h - *f)
            } else {
                (*f - h, *f - l)
            };
            // Infinite ends (no upper bound) compare correctly: every d is finite and > 0.
            if na * dl > nl * den {
                (nl, dl) = (na, den);
            }
            if nb * du < nu * den {
                (nu, du) = (nb, den);
            }
        }
        *meet = !cut && !(nl * du > nu * dl);
    }
    let meet =
        |a: usize| violated.get(a).is_some_and(Option::is_some) && meets.get(a) == Some(&true);
    if !(meet(0) | meet(1) | meet(2) | meet(3)) {
        return Fast::Empty;
    }
    // (3) Vertices: cables a (a violated bound) and b at bounds, c and d from W f = w.
    // The other two cables of each pair, and the index of their minor in `m.p`.
    const OTHERS: [[(usize, usize, usize); 4]; 4] = [
        [(0, 0, 0), (2, 3, 5), (1, 3, 4), (1, 2, 3)],
        [(2, 3, 5), (0, 0, 0), (0, 3, 2), (0, 2, 1)],
        [(1, 3, 4), (0, 3, 2), (0, 0, 0), (0, 1, 0)],
        [(1, 2, 3), (0, 2, 1), (0, 1, 0), (0, 0, 0)],
    ];
    let w = [
        wrench.get(0).copied().unwrap_or(zero),
        wrench.get(1).copied().unwrap_or(zero),
    ];
    for (a, beta_a) in violated.iter().enumerate() {
        let Some(beta_a) = *beta_a else { continue };
        for b in 0..4 {
            if b == a {
                continue;
            }
            let Some(&(c, d, n)) = OTHERS.get(a).and_then(|row| row.get(b)) else {
                continue;
            };
            let (Some(pcd), Some(qcd)) = (m.p.get(n).copied(), m.q.get(n).copied()) else {
                continue;
            };
            let (cc, cd) = (col(c), col(d));
            if !(qcd > T::PARALLEL * T::PARALLEL * dot2(&cc, &cc) * dot2(&cd, &cd)) {
                continue;
            }
            let inv = one / pcd;
            let (ca, cb) = (col(a), col(b));
            for (upper, beta_b) in [(false, lo(b)), (true, hi(b))] {
                if upper && !finite(beta_b) {
                    continue;
                }
                // Pairs of two violated bounds are visited once.
                if violated.get(b).copied().flatten() == Some(beta_b) && b < a {
                    continue;
                }
                let rhs = [
                    w[0] - ca[0] * beta_a - cb[0] * beta_b,
                    w[1] - ca[1] * beta_a - cb[1] * beta_b,
                ];
                let (fc, fd) = (cross(&rhs, &cd) * inv, cross(&cc, &rhs) * inv);
                // λ from c_cᵀλ = f_c, c_dᵀλ = f_d.
                let lambda = [
                    (fc * cd[1] - fd * cc[1]) * inv,
                    (cc[0] * fd - cd[0] * fc) * inv,
                ];
                let mu_a = beta_a - dot2(&ca, &lambda);
                let mu_b = beta_b - dot2(&cb, &lambda);
                // μ ≥ 0 at a lower bound, ≤ 0 at an upper one (a's bound is the one the
                // origin violates: its lower bound if p_a is below it).
                let sa = if beta_a == lo(a) && p(a) < beta_a {
                    one
                } else {
                    -one
                };
                let sb = if upper { -one } else { one };
                if sa * mu_a >= -tol && sb * mu_b >= -tol && within(fc, c) && within(fd, d) {
                    let mut f = [zero; M];
                    for (k, fk) in f.iter_mut().enumerate() {
                        *fk = if k == a {
                            beta_a
                        } else if k == b {
                            beta_b
                        } else if k == c {
                            fc
                        } else {
                            fd
                        };
                    }
                    return Fast::Found(f);
                }
            }
        }
    }
    Fast::Unknown
}

/// The 2 × 4 paths without the kernel basis ([`min_norm_active`], [`min_sum_dual`]), used by
/// `solve` and by the full-wrench attempt of force scaling alike (the same answer, bit for
/// bit), and both report an `Empty` polygon as infeasible. `Unknown` for every other shape
/// and case.
#[cfg_attr(not(target_os = "none"), inline(always))]
fn fast_2x4<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Fast<Solution<M, T>> {
    // The inputs checked and the tolerance sized as `KernelPlane::new` does (an error is
    // the kernel polygon's to report).
    if !(N == 2 && M == 4) || check_inputs(structure, wrench, bounds).is_err() {
        return Fast::Unknown;
    }
    let Ok(m) = Minors2x4::new(structure) else {
        return Fast::Unknown;
    };
    let inv_det = T::one() / m.gdet;
    if !finite(inv_det) {
        return Fast::Unknown;
    }
    let particular: [T; M] = m.particular(wrench, inv_det);
    let tol = tolerance(magnitude(bounds, &particular, None));
    // A particular solution that overflowed gives an infinite tolerance, which every
    // tension would meet: the kernel polygon decides (it refuses such a problem).
    if !finite(tol) {
        return Fast::Unknown;
    }
    let found = match objective {
        Objective::MinNorm => min_norm_active(&m, wrench, bounds, &particular, tol),
        Objective::MinSum => match min_sum_dual(&m, wrench, bounds, tol) {
            Some(f) => Fast::Found(f),
            None => Fast::Unknown,
        },
    };
    match found {
        Fast::Found(f) => match answer(f, bounds, tol, objective, T::one(), false) {
            Ok(sol) => Fast::Found(sol),
            Err(_) => Fast::Unknown,
        },
        Fast::Empty => Fast::Empty,
        Fast::Unknown => Fast::Unknown,
    }
}

/// What a 2 × 4 path without the kernel basis found: the answer, an empty polygon (no
/// tension meets the bounds; the kernel polygon gives the reason), or nothing it can vouch
/// for (the kernel polygon decides).
enum Fast<S> {
    Found(S),
    Empty,
    Unknown,
}

/// 2 × 4 in closed form (two square roots, two divisions, no loops): with
/// `p_ab = det(c_a, c_b)` the 2 × 2 minors of W's columns, the kernel vector that leaves out
/// cable l is the cofactor vector of the other three (`(p₁₂, −p₀₂, p₀₁, 0)` for l = 3); l is
/// the one with the largest `‖v_l‖²`, which is at least half of `det W Wᵀ` (each `p_ab²`
/// is in two of the four). The second kernel vector is the generalised cross product
/// `⋆(r₁ ∧ r₂ ∧ n₀)` of W's rows and the first: its entries are 3 × 3 minors, expanded
/// along n₀ in the same `p_ab`; it is orthogonal to n₀ without a Gram–Schmidt step, and
/// `‖n₁‖² = ‖n₀‖² det W Wᵀ`, so both normalisations start at once instead of in a chain
/// of division, square root and division (the solve is bound by latency, not by
/// instructions). `f_p = Wᵀ (W Wᵀ)⁻¹ w` with the explicit 2 × 2 inverse (and `f_b` of the
/// base load with the same inverse).
#[cfg_attr(not(target_os = "none"), inline(always))]
fn closed_form_2x4<T: Real, const N: usize, const M: usize>(
    w: &SMatrix<T, N, M>,
    f: &SVector<T, N>,
    base: Option<&SVector<T, N>>,
) -> Result<(Kernel<M, 2, T>, Option<[T; M]>), SolveError> {
    let zero = T::zero();
    let one = T::one();
    let m = Minors2x4::new(w)?;
    let gdet = m.gdet;
    let [p01, p02, p03, p12, p13, p23] = m.p;
    let [q01, q02, q03, q12, q13, q23] = m.q;
    // ‖v_l‖² for l = 0..3 and the largest, by selects (no NaN: W is finite).
    let cand = [
        [zero, p23, -p13, p12],
        [p23, zero, -p03, p02],
        [p13, -p03, zero, p01],
        [p12, -p02, p01, zero],
    ];
    let [s0, s1, s2, s3] = [
        q12 + q13 + q23,
        q02 + q03 + q23,
        q01 + q03 + q13,
        q01 + q02 + q12,
    ];
    let (l01, b01) = if s1 > s0 { (1, s1) } else { (0, s0) };
    let (l23, b23) = if s3 > s2 { (3, s3) } else { (2, s2) };
    let (l, big) = if b23 > b01 { (l23, b23) } else { (l01, b01) };
    let n0 = cand.get(l).copied().unwrap_or([zero; 4]);
    let inv0 = one / crate::math::sqrt(big);
    let inv1 = one / crate::math::sqrt(big * gdet);
    let inv_det = one / gdet;
    // n₁_m = (−1)^m det [r₁; r₂; n₀] without column m.
    let n1 = [
        n0[1] * p23 - n0[2] * p13 + n0[3] * p12,
        n0[2] * p03 - n0[0] * p23 - n0[3] * p02,
        n0[0] * p13 - n0[1] * p03 + n0[3] * p01,
        n0[1] * p02 - n0[0] * p12 - n0[2] * p01,
    ];
    if !(finite(inv0) && finite(inv1) && finite(inv_det)) {
        return Err(SolveError::RankDeficient);
    }
    let particular_of = |f: &SVector<T, N>| m.particular(f, inv_det);
    let particular = particular_of(f);
    let base = base.map(particular_of);
    let mut basis = [[zero; M]; 2];
    let [b0, b1] = &mut basis;
    for (((x, y), a), b) in b0.iter_mut().zip(b1.iter_mut()).zip(n0).zip(n1) {
        *x = a * inv0;
        *y = b * inv1;
    }
    Ok((Kernel { particular, basis }, base))
}

/// The solution set `f = s·f_p + N z` (`f_b + s·f_p + N z` with a base load) of one
/// m = n + 2 problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelPlane<const M: usize, T: Real = f64> {
    /// `f_p = W⁺ w`.
    pub particular: [T; M],
    /// The two orthonormal kernel vectors (columns of N).
    pub basis: [[T; M]; 2],
    /// Feasibility tolerance (N) of the full wrench (`s = 1`); at another scale the
    /// tolerance is sized by `s·f_p` instead ([`KernelPlane::tol_at`]).
    pub tol: T,
    /// `f_b = W⁺ base` of the base load, if there is one.
    pub base: Option<[T; M]>,
}

impl<const M: usize, T: Real> KernelPlane<M, T> {
    /// Decomposes W and w (validating them and the bounds).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn new<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
    ) -> Result<Self, SolveError> {
        Self::new_on(structure, wrench, bounds, None)
    }

    /// Like [`KernelPlane::new`], for the wrench `base + s·w`.
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn new_on<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
        base: Option<&SVector<T, N>>,
    ) -> Result<Self, SolveError> {
        let (k, base) = if N == 2 && M == 4 {
            check_inputs(structure, wrench, bounds)?;
            if let Some(b) = base {
                check_inputs(structure, b, bounds)?;
            }
            closed_form_2x4(structure, wrench, base)?
        } else {
            validate(structure, wrench, bounds)?;
            if let Some(b) = base {
                check_inputs(structure, b, bounds)?;
            }
            let qr = Factor::new(structure)?;
            let k = Kernel {
                particular: qr.particular(wrench),
                basis: [qr.kernel_vector(0), qr.kernel_vector(1)],
            };
            (k, base.map(|b| qr.particular(b)))
        };
        let tol = tolerance(magnitude(bounds, &k.particular, base.as_ref()));
        Ok(Self {
            particular: k.particular,
            basis: k.basis,
            tol,
            base,
        })
    }

    /// Feasibility tolerance (N) of the wrench `s·w` (`base + s·w`): sized by the bounds
    /// and `s·f_p` (and `f_b`), so a scaled-down answer is not allowed the full wrench's
    /// slack (finding 4 of docs/FUZZING.md). [`KernelPlane::tol`] at `s = 1`.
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

    /// `f_b,i + s·f_p,i` for each cable (`s·f_p,i` without a base).
    #[inline]
    fn offsets(&self, s: T) -> [T; M] {
        let mut o = [T::zero(); M];
        match &self.base {
            None => {
                for (o, p) in o.iter_mut().zip(self.particular.iter()) {
                    *o = s * *p;
                }
            }
            Some(b) => {
                for ((o, p), b) in o.iter_mut().zip(self.particular.iter()).zip(b.iter()) {
                    *o = *b + s * *p;
                }
            }
        }
        o
    }

    /// The half-planes of the bounds for the wrench `s·w`. Errors when a cable the kernel
    /// does not reach has its (fixed) tension outside its bounds.
    pub fn planes(&self, bounds: &Bounds<M, T>, s: T) -> Result<[[Plane<T>; 2]; M], SolveError> {
        let planes = self.planes_unchecked(bounds, s);
        let tol = self.tol_at(bounds, s);
        for p in planes.as_flattened() {
            if p.constant && p.b < -tol {
                return Err(Infeasibility::FixedCable { cable: p.cable }.into());
            }
        }
        Ok(planes)
    }

    /// The half-planes, without the fixed-cable test.
    pub fn planes_unchecked(&self, bounds: &Bounds<M, T>, s: T) -> [[Plane<T>; 2]; M] {
        let zero = T::zero();
        let mut planes = [[Plane::dead(); 2]; M];
        let [n0, n1] = &self.basis;
        let offsets = self.offsets(s);
        for (i, ((((pl, p), (x, y)), (fmin, fmax)), off)) in planes
            .iter_mut()
            .zip(self.particular.iter())
            .zip(n0.iter().zip(n1.iter()))
            .zip(bounds.min.iter().zip(bounds.max.iter()))
            .zip(offsets.iter())
            .enumerate()
        {
            let (p, x, y, fmin, fmax, off) = (*p, *x, *y, *fmin, *fmax, *off);
            let (b0_lo, b0_hi) = match &self.base {
                None => (-fmin, fmax),
                Some(b) => {
                    let fb = b.get(i).copied().unwrap_or(zero);
                    (fb - fmin, fmax - fb)
                }
            };
            let nn = x * x + y * y;
            let constant = nn <= T::ZERO_KERNEL * T::ZERO_KERNEL;
            let (a, nn) = if constant {
                ([zero; 2], zero)
            } else {
                ([x, y], nn)
            };
            pl[0] = Plane {
                a: [-a[0], -a[1]],
                nn,
                b0: b0_lo,
                g: p,
                b: off - fmin,
                cable: i,
                upper: false,
                live: !constant,
                constant,
            };
            pl[1] = Plane {
                a,
                nn,
                b0: b0_hi,
                g: -p,
                b: fmax - off,
                cable: i,
                upper: true,
                live: !constant && fmax.is_finite(),
                constant: constant && fmax.is_finite(),
            };
        }
        planes
    }

    /// `s·f_p + N z` (`f_b + s·f_p + N z`).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn point(&self, s: T, z: [T; 2]) -> [T; M] {
        let mut f = self.offsets(s);
        let [n0, n1] = &self.basis;
        for ((fi, x), y) in f.iter_mut().zip(n0.iter()).zip(n1.iter()) {
            *fi = *fi + z[0] * *x + z[1] * *y;
        }
        f
    }

    /// `c = Nᵀ 1`: the gradient of `Σ f` in kernel coordinates.
    pub fn sum_gradient(&self) -> [T; 2] {
        let [n0, n1] = &self.basis;
        [fsum(n0.iter().copied()), fsum(n1.iter().copied())]
    }

    /// The optimal z on the polygon of the wrench `s·w`: `Ok(None)` if no candidate point is
    /// inside (within `tol`), an error if a cable the kernel does not reach is out of bounds.
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn optimize(
        &self,
        bounds: &Bounds<M, T>,
        s: T,
        objective: Objective,
        tol: T,
    ) -> Result<Option<[T; 2]>, SolveError> {
        let poly = Poly::new(self, bounds, s, tol)?;
        Ok(match objective {
            Objective::MinNorm => poly.nearest(),
            Objective::MinSum => {
                let c = self.sum_gradient();
                if dot2(&c, &c) <= T::ZERO_SUM * T::ZERO_SUM {
                    poly.nearest()
                } else {
                    poly.lowest(&c)
                }
            }
        })
    }

    /// The largest `s ∈ [0, 1]` for which the polygon is non-empty (exact, from the Farkas
    /// certificates, each linear in s).
    pub fn max_scale(&self, bounds: &Bounds<M, T>) -> Result<T, SolveError> {
        Ok(self
            .scale_range(bounds)
            .largest(|s| self.tol_at(bounds, s))?
            .0)
    }

    /// The certificates of the feasible range of s.
    fn scale_range(&self, bounds: &Bounds<M, T>) -> ScaleRange<T> {
        // A cable the kernel does not reach is handled by its own certificate.
        let mut range = ScaleRange::new();
        fast_certificates(self, bounds, |alpha, beta, lower, upper| {
            range.add(alpha, beta, lower, upper)
        });
        range
    }

    /// Why the polygon at scale `s` is empty: the most violated certificate, or
    /// [`Infeasibility::Borderline`] if none is violated beyond the tolerance of the full
    /// wrench ([`KernelPlane::tol`]).
    pub fn conflict(&self, bounds: &Bounds<M, T>, s: T) -> Infeasibility {
        let mut worst = -self.tol;
        let mut why = Infeasibility::Borderline;
        fast_certificates(self, bounds, |alpha, beta, lower, upper| {
            let v = alpha + s * beta;
            if v < worst {
                worst = v;
                why = Infeasibility::BoundsConflict { lower, upper };
            }
        });
        why
    }
}

/// One edge line `aᵀ z = b` of the polygon (the bound of `cable`, `aᵀ z ≤ b` inside).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Edge<T> {
    a: [T; 2],
    nn: T,
    b: T,
    cable: usize,
}

/// The kernel polygon at one scale, as the optimisers see it: per cable,
/// `f_min − tol ≤ s p_i + n_iᵀ z ≤ f_max + tol`. Edges are computed on the fly.
struct Poly<'a, const M: usize, T: Real> {
    kp: &'a KernelPlane<M, T>,
    lo: &'a [T; M],
    hi: &'a [T; M],
    tol: T,
    /// Per cable `(s p_i, n_i, ‖n_i‖²)` (`f_b,i + s p_i` with a base), with `n_i = 0` where
    /// the kernel misses the cable (computed once: every optimiser reads them many times).
    cables: [(T, [T; 2], T); M],
}

impl<'a, const M: usize, T: Real> Poly<'a, M, T> {
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn new(
        kp: &'a KernelPlane<M, T>,
        bounds: &'a Bounds<M, T>,
        s: T,
        tol: T,
    ) -> Result<Self, SolveError> {
        let zero = T::zero();
        // Fixed-size views (slices would hide M from the optimiser).
        let [lo] = &bounds.min.data.0;
        let [hi] = &bounds.max.data.0;
        let [b0, b1] = &kp.basis;
        let mut cables = [(zero, [zero; 2], zero); M];
        for (c, ((p, x), y)) in cables
            .iter_mut()
            .zip(kp.offsets(s).iter().zip(b0.iter()).zip(b1.iter()))
        {
            let (p, x, y) = (*p, *x, *y);
            let nn = x * x + y * y;
            *c = if nn <= T::ZERO_KERNEL * T::ZERO_KERNEL {
                (p, [zero; 2], zero)
            } else {
                (p, [x, y], nn)
            };
        }
        for (i, ((p, _, nn), (lo, hi))) in cables.iter().zip(lo.iter().zip(hi.iter())).enumerate() {
            // The equilibrium fixes the tension of a cable the kernel does not reach.
            if *nn == zero && (*p < *lo - tol || *p > *hi + tol) {
                return Err(Infeasibility::FixedCable { cable: i }.into());
            }
        }
        Ok(Self {
            kp,
            lo,
            hi,
            tol,
            cables,
        })
    }

    /// `(s p_i, n_i, ‖n_i‖²)`, with `n_i = 0` for a cable the kernel does not reach.
    #[inline]
    fn cable(&self, i: usize) -> (T, [T; 2], T) {
        let zero = T::zero();
        self.cables
            .get(i)
            .copied()
            .unwrap_or((zero, [zero; 2], zero))
    }

    #[inline]
    fn bounds(&self, i: usize) -> (T, T) {
        (
            self.lo.get(i).copied().unwrap_or(T::NEG_INFINITY),
            self.hi.get(i).copied().unwrap_or(T::INFINITY),
        )
    }

    /// The edge line of cable i's lower or upper bound (`None`: no such line).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn edge(&self, i: usize, upper: bool) -> Option<Edge<T>> {
        let (p, n, nn) = self.cable(i);
        let (lo, hi) = self.bounds(i);
        if nn == T::zero() {
            None
        } else if upper {
            finite(hi).then_some(Edge {
                a: n,
                nn,
                b: hi - p,
                cable: i,
            })
        } else {
            Some(Edge {
                a: [-n[0], -n[1]],
                nn,
                b: p - lo,
                cable: i,
            })
        }
    }

    /// Whether `s p + N z` is within the bounds (± tol).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn inside(&self, z: &[T; 2]) -> bool {
        let tol = self.tol;
        let [b0, b1] = &self.kp.basis;
        // Every cable, without an early exit (the compiler leaves `all` out of line, and M is
        // small).
        let mut ok = true;
        for (((p, _, _), (x, y)), (lo, hi)) in self
            .cables
            .iter()
            .zip(b0.iter().zip(b1.iter()))
            .zip(self.lo.iter().zip(self.hi.iter()))
        {
            let f = *p + *x * z[0] + *y * z[1];
            ok &= (f >= *lo - tol) & (f <= *hi + tol);
        }
        ok
    }

    /// Visits every edge line (cable by cable, lower then upper bound).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn for_each_edge(&self, mut visit: impl FnMut(Edge<T>) -> bool) -> bool {
        for i in 0..M {
            for upper in [false, true] {
                if let Some(e) = self.edge(i, upper)
                    && visit(e)
                {
                    return true;
                }
            }
        }
        false
    }

    /// The point of the polygon nearest the origin.
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn nearest(&self) -> Option<[T; 2]> {
        let tol = self.tol;
        let zero = T::zero();
        // (1) The origin (no bound violated).
        if self
            .cables
            .iter()
            .zip(self.lo.iter().zip(self.hi.iter()))
            .all(|((p, _, nn), (lo, hi))| *nn == zero || !(*p < *lo - tol || *p > *hi + tol))
        {
            return Some([zero; 2]);
        }
        // The bounds the origin violates (at most one per cable).
        let mut violated = [None; M];
        for (i, (v, (p, _, nn))) in violated.iter_mut().zip(self.cables.iter()).enumerate() {
            let (lo, hi) = self.bounds(i);
            if *nn == zero {
                continue;
            } else if *p < lo - tol {
                *v = self.edge(i, false);
            } else if *p > hi + tol {
                *v = self.edge(i, true);
            }
        }
        // (2) Projections on the violated edge lines: z = a b / ‖a‖² (KKT with one active
        // bound, multiplier −b/‖a‖² > 0).
        for e in violated.iter().flatten() {
            let t = e.b / e.nn;
            let z = [e.a[0] * t, e.a[1] * t];
            if self.inside(&z) {
                return Some(z);
            }
        }
        // (3) Vertices with non-negative multipliers, z + μ_p a_p + μ_q a_q = 0. At such a
        // vertex at least one of the two bounds is violated by the origin (otherwise
        // ‖z‖² ≤ 0), so p runs over the violated ones only; the cheap multiplier test comes
        // before the inside test.
        let mut found = None;
        for p in violated.iter().flatten() {
            let hit = self.for_each_edge(|q| {
                // Pairs of two violated bounds are visited once.
                if q.cable == p.cable || (q.b < -tol && q.cable < p.cable) {
                    return false;
                }
                let Some((z, det)) = vertex(p, &q) else {
                    return false;
                };
                let (mp, mq) = multipliers(p, &q, &z, det);
                if mp >= -tol && mq >= -tol && self.inside(&z) {
                    found = Some(z);
                    return true;
                }
                false
            });
            if hit {
                return found;
            }
        }
        // Rounding only: the nearest vertex that is inside.
        self.best_vertex(None, None)
    }

    /// The vertex inside the polygon with the smallest key, `‖z‖²` or (with `sum = Some(c)`)
    /// `cᵀz` (optionally only those whose multipliers for `-g` are non-negative, within
    /// `mu_tol`; one with both strictly positive is the unique optimum and returned at
    /// once), over every pair of edges. One instance for every caller (the flash).
    fn best_vertex(&self, sum: Option<&[T; 2]>, kkt: Option<(&[T; 2], T)>) -> Option<[T; 2]> {
        let zero = T::zero();
        let mut edges = [[None; 2]; M];
        for (i, e) in edges.iter_mut().enumerate() {
            *e = [self.edge(i, false), self.edge(i, true)];
        }
        let mut best: Option<([T; 2], T)> = None;
        for (i, ei) in edges.iter().enumerate() {
            for p in ei.iter().flatten() {
                for ej in edges.iter().skip(i + 1) {
                    for q in ej.iter().flatten() {
                        let mut strict = false;
                        if let Some((g, mu_tol)) = kkt {
                            // Multiplier signs first, without dividing: μ = num / det.
                            let det = cross(&p.a, &q.a);
                            let np = q.a[0] * g[1] - g[0] * q.a[1];
                            let nq = g[0] * p.a[1] - p.a[0] * g[1];
                            let (np, nq, d) = if det < zero {
                                (-np, -nq, -det)
                            } else {
                                (np, nq, det)
                            };
                            if np < -mu_tol * d || nq < -mu_tol * d {
                                continue;
                            }
                            strict = np > mu_tol * d && nq > mu_tol * d;
                        }
                        let Some((z, _)) = vertex(p, q) else {
                            continue;
                        };
                        if !self.inside(&z) {
                            continue;
                        }
                        if strict {
                            // Both multipliers strictly positive at two independent active
                            // bounds: the optimum is this vertex alone.
                            return Some(z);
                        }
                        let v = sum.map_or(dot2(&z, &z), |c| dot2(c, &z));
                        if best.is_none_or(|(_, bv)| v < bv) {
                            best = Some((z, v));
                        }
                    }
                }
            }
        }
        best.map(|(z, _)| z)
    }

    /// The vertex of the polygon minimising `cᵀ z` (ties: the one nearest the origin).
    ///
    /// An optimal vertex has multipliers `μ ≥ 0` with `c + μ_p a_p + μ_q a_q = 0`: those are
    /// tested first (cheap), and only such vertices are tested for being inside. Among them
    /// (several only when c is normal to an edge: a tie) the nearest the origin wins. (The
    /// clean 2 × 4 case never gets here: [`min_sum_dual`] answers it by LP duality; a second
    /// scan of the cable pairs by duality here would not fit the motor board's flash.)
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn lowest(&self, c: &[T; 2]) -> Option<[T; 2]> {
        // Relative multiplier tolerance: |c| ≤ √M and the normals have |a| ≤ 1.
        let mu_tol = T::MULTIPLIER_TOL * (c[0].abs() + c[1].abs());
        self.best_vertex(None, Some((c, mu_tol)))
            // Rounding only: the lowest vertex that is inside.
            .or_else(|| self.best_vertex(Some(c), None))
    }
}

/// Intersection of two edge lines, if they are not parallel, with `1 / (a_p × a_q)`.
#[inline]
fn vertex<T: Real>(p: &Edge<T>, q: &Edge<T>) -> Option<([T; 2], T)> {
    let det = cross(&p.a, &q.a);
    if !(det * det > T::PARALLEL * T::PARALLEL * p.nn * q.nn) {
        return None;
    }
    let inv = T::one() / det;
    let z = [
        (p.b * q.a[1] - p.a[1] * q.b) * inv,
        (p.a[0] * q.b - p.b * q.a[0]) * inv,
    ];
    Some((z, inv))
}

/// Multipliers `(μ_p, μ_q)` with `μ_p a_p + μ_q a_q = −g` (Cramer, `inv = 1 / (a_p × a_q)`).
#[inline]
fn multipliers<T: Real>(p: &Edge<T>, q: &Edge<T>, g: &[T; 2], inv: T) -> (T, T) {
    (
        (q.a[0] * g[1] - g[0] * q.a[1]) * inv,
        (g[0] * p.a[1] - p.a[0] * g[1]) * inv,
    )
}

/// [`certificates`] without building the planes, for the common case: when no cable is
/// missed by the kernel and no two of a triple's normals are parallel (within
/// [`PARALLEL`] of the triple's largest cross product), each triple of cables has exactly
/// two certificates. With σ = ±1 for the upper/lower plane of a cable (normal σ n), the
/// cofactors are (σ_j σ_k X_jk, σ_k σ_i X_ki, σ_i σ_j X_ij), X_ab = n_a × n_b. Flipping every
/// σ leaves them as they are, and of the four other sign classes exactly one gives them one
/// sign: σ_i = 1, S = sgn(X_ij X_jk X_ki), σ_j = S sgn X_ij, σ_k = S sgn X_ki. The
/// normalised multipliers are then (|X_jk|, |X_ki|, |X_ij|) / Σ for both. Anything
/// degenerate is left to [`certificates`], which tries every combination; the visits come
/// in the same order as there.
#[cfg_attr(not(target_os = "none"), inline(always))]
fn fast_certificates<T: Real, const M: usize>(
    kp: &KernelPlane<M, T>,
    bounds: &Bounds<M, T>,
    mut visit: impl FnMut(T, T, CableSet, CableSet),
) {
    let zero = T::zero();
    let [b0, b1] = &kp.basis;
    // Fixed-size views (nalgebra's iterators cost more here than the arithmetic).
    let [lo] = &bounds.min.data.0;
    let [hi] = &bounds.max.data.0;
    // Per cable: its normal, and (b0, g) of its lower and upper planes (the upper one only
    // with a finite bound).
    let mut n = [[zero; 2]; M];
    let mut sides = [[(zero, zero); 2]; M];
    let mut upper_live = [false; M];
    let mut degenerate = false;
    for (i, ((((ni, side), live), (x, y)), (lo, hi))) in n
        .iter_mut()
        .zip(sides.iter_mut())
        .zip(upper_live.iter_mut())
        .zip(b0.iter().zip(b1.iter()))
        .zip(lo.iter().zip(hi.iter()))
        .enumerate()
    {
        *ni = [*x, *y];
        degenerate |= !(*x * *x + *y * *y > T::ZERO_KERNEL * T::ZERO_KERNEL);
        let p = kp.particular.get(i).copied().unwrap_or(zero);
        let fb = kp
            .base
            .as_ref()
            .and_then(|b| b.get(i).copied())
            .unwrap_or(zero);
        *side = [(fb - *lo, p), (*hi - fb, -p)];
        *live = hi.is_finite();
    }
    // X_ij = n_i × n_j, and the test of every triple at once: a pair within PARALLEL of the
    // largest cross product of all may be degenerate in some triple (the triple's own
    // largest is no larger), so it sends the whole case to the full enumeration.
    let mut xt = [[zero; M]; M];
    let mut largest = zero;
    let mut smallest = T::INFINITY;
    for i in 0..M {
        for j in (i + 1)..M {
            let x = cross(
                &n.get(i).copied().unwrap_or([zero; 2]),
                &n.get(j).copied().unwrap_or([zero; 2]),
            );
            if let Some(v) = xt.get_mut(i).and_then(|row| row.get_mut(j)) {
                *v = x;
            }
            let a = x.abs();
            largest = if a > largest { a } else { largest };
            smallest = if a < smallest { a } else { smallest };
        }
    }
    let x = |i: usize, j: usize| {
        xt.get(i)
            .and_then(|row| row.get(j))
            .copied()
            .unwrap_or(zero)
    };
    degenerate |= !(smallest > T::PARALLEL * largest);
    if degenerate {
        certificates(&kp.planes_unchecked(bounds, zero), visit);
        return;
    }
    let side = |c: usize, u: usize| {
        let live = u == 0 || upper_live.get(c).copied().unwrap_or(false);
        live.then(|| sides.get(c).and_then(|s| s.get(u)).copied())
            .flatten()
    };
    for i in 0..M {
        for j in (i + 1)..M {
            for k in (j + 1)..M {
                let (xij, xjk, xki) = (x(i, j), x(j, k), -x(i, k));
                // S > 0 iff an even number of the X are negative.
                let negative = [xij, xjk, xki].iter().filter(|v| **v < zero).count();
                let s_pos = negative % 2 == 0;
                let uj = usize::from(s_pos == (xij > zero));
                let uk = usize::from(s_pos == (xki > zero));
                let y = [xjk.abs(), xki.abs(), xij.abs()];
                let inv = T::one() / (y[0] + y[1] + y[2]);
                // The lower plane of cable i first, as in the scan of `certificates`.
                for (ui, uj, uk) in [(0, 1 - uj, 1 - uk), (1, uj, uk)] {
                    let (Some(p), Some(q), Some(r)) = (side(i, ui), side(j, uj), side(k, uk))
                    else {
                        continue;
                    };
                    let alpha = (y[0] * p.0 + y[1] * q.0 + y[2] * r.0) * inv;
                    let beta = (y[0] * p.1 + y[1] * q.1 + y[2] * r.1) * inv;
                    let (mut lower, mut upper) = (CableSet::EMPTY, CableSet::EMPTY);
                    for (c, u) in [(i, ui), (j, uj), (k, uk)] {
                        if u == 1 {
                            upper = upper.with(c);
                        } else {
                            lower = lower.with(c);
                        }
                    }
                    visit(alpha, beta, lower, upper);
                }
            }
        }
    }
}

/// The point where the edge lines of the binding certificate's three bounds meet at scale
/// `s` (two of them intersected: the pair with the largest cross product), if the
/// certificate has three bounds of three cables and the point is inside the polygon
/// within `tol`.
#[cfg_attr(not(target_os = "none"), inline(always))]
fn binding_point<T: Real, const M: usize>(
    kp: &KernelPlane<M, T>,
    bounds: &Bounds<M, T>,
    (lower, upper): (CableSet, CableSet),
    s: T,
    tol: T,
) -> Option<[T; 2]> {
    if lower.len() + upper.len() != 3 || lower.0 & upper.0 != 0 {
        return None;
    }
    let poly = Poly::new(kp, bounds, s, tol).ok()?;
    // The three edges, in cable order.
    let mut edges = [None; 3];
    let mut k = 0;
    for i in 0..M {
        let up = upper.contains(i);
        if (up || lower.contains(i))
            && let Some(slot) = edges.get_mut(k)
        {
            *slot = poly.edge(i, up);
            k += 1;
        }
    }
    let [Some(a), Some(b), Some(c)] = edges else {
        return None;
    };
    let (ab, bc, ca) = (
        cross(&a.a, &b.a).abs(),
        cross(&b.a, &c.a).abs(),
        cross(&c.a, &a.a).abs(),
    );
    let (p, q) = if ab >= bc && ab >= ca {
        (a, b)
    } else if bc >= ca {
        (b, c)
    } else {
        (c, a)
    };
    let (z, _) = vertex(&p, &q)?;
    poly.inside(&z).then_some(z)
}

/// Visits every Farkas certificate `α + s β ≥ 0` of the polygon (normalised so that its
/// multipliers sum to 1, hence in tension units), with the cables whose lower and upper
/// bounds it combines.
fn certificates<T: Real, const M: usize>(
    planes: &[[Plane<T>; 2]; M],
    mut visit: impl FnMut(T, T, CableSet, CableSet),
) {
    let zero = T::zero();
    let flat = planes.as_flattened();
    let add = |p: &Plane<T>, (lo, up): (CableSet, CableSet)| {
        if p.upper {
            (lo, up.with(p.cable))
        } else {
            (lo.with(p.cable), up)
        }
    };
    let none = (CableSet::EMPTY, CableSet::EMPTY);
    // Bounds on cables the kernel does not reach: 0 ≤ b0 + s g.
    for p in flat.iter().filter(|p| p.constant) {
        let (lo, up) = add(p, none);
        visit(p.b0, p.g, lo, up);
    }
    // Triples (which include antiparallel pairs as a zero cofactor), in the order of the
    // flat plane list, of three different cables. The normals are ±n_i, so every cofactor
    // is ± a cross product n_i × n_j of two cables: those are computed once (negation and
    // the antisymmetry of × are exact, so the values are those of the triple's own crosses).
    let normal = |i: usize| planes.get(i).map_or([zero; 2], |pl| pl[1].a);
    let mut xt = [[zero; M]; M];
    for i in 0..M {
        for j in (i + 1)..M {
            let x = cross(&normal(i), &normal(j));
            if let Some(v) = xt.get_mut(i).and_then(|row| row.get_mut(j)) {
                *v = x;
            }
            if let Some(v) = xt.get_mut(j).and_then(|row| row.get_mut(i)) {
                *v = -x;
            }
        }
    }
    // `a_p × a_q` for the planes (cable i, upper ui) and (cable j, upper uj): a lower bound's
    // normal is −n.
    let x = |i: usize, ui: bool, j: usize, uj: bool| {
        let v = xt
            .get(i)
            .and_then(|row| row.get(j))
            .copied()
            .unwrap_or(zero);
        if ui == uj { v } else { -v }
    };
    let plane = |c: usize, u: usize| planes.get(c).and_then(|pl| pl.get(u)).filter(|p| p.live);
    for ci in 0..M {
        for ui in 0..2 {
            let Some(p) = plane(ci, ui) else { continue };
            for cj in (ci + 1)..M {
                for uj in 0..2 {
                    let Some(q) = plane(cj, uj) else { continue };
                    let y2 = x(ci, p.upper, cj, q.upper);
                    for ck in (cj + 1)..M {
                        for uk in 0..2 {
                            let Some(r) = plane(ck, uk) else { continue };
                            let mut y =
                                [x(cj, q.upper, ck, r.upper), x(ck, r.upper, ci, p.upper), y2];
                            let big = y.iter().fold(zero, |m, v| m.fmax(v.abs()));
                            if !(big > zero) {
                                continue;
                            }
                            let eps = T::PARALLEL * big;
                            let sign = if y.iter().all(|v| *v >= -eps) {
                                T::one()
                            } else if y.iter().all(|v| *v <= eps) {
                                -T::one()
                            } else {
                                continue;
                            };
                            for v in y.iter_mut() {
                                *v = (sign * *v).fmax(zero);
                            }
                            let n = y[0] + y[1] + y[2];
                            let alpha = (y[0] * p.b0 + y[1] * q.b0 + y[2] * r.b0) / n;
                            let beta = (y[0] * p.g + y[1] * q.g + y[2] * r.g) / n;
                            let mut why = none;
                            for (yk, pk) in y.iter().zip([p, q, r]) {
                                if *yk > zero {
                                    why = add(pk, why);
                                }
                            }
                            visit(alpha, beta, why.0, why.1);
                        }
                    }
                }
            }
        }
    }
}

fn method(objective: Objective) -> Method {
    match objective {
        Objective::MinNorm => Method::PolygonMinNorm,
        Objective::MinSum => Method::PolygonMinSum,
    }
}

/// Solves at scale `s` on a polygon known (or expected) to be non-empty.
#[cfg_attr(not(target_os = "none"), inline(always))]
fn solve_at<T: Real, const M: usize>(
    kp: &KernelPlane<M, T>,
    bounds: &Bounds<M, T>,
    s: T,
    objective: Objective,
    householder: bool,
) -> Result<Solution<M, T>, SolveError> {
    match kp.optimize(bounds, s, objective, kp.tol)? {
        Some(z) => answer(kp.point(s, z), bounds, kp.tol, objective, s, householder),
        None => {
            // A cable the kernel misses, out of its bounds, is the reason if there is one.
            kp.planes(bounds, s)?;
            Err(kp.conflict(bounds, s).into())
        }
    }
}

/// Whether [`KernelPlane::new`] takes the basis from the Householder factorisation (every
/// shape but the closed form's 2 × 4), whose rounding spreads over every cable.
#[inline]
const fn householder<const N: usize, const M: usize>() -> bool {
    !(N == 2 && M == 4)
}

/// The solution at `f`; with a Householder basis, only if its rounding (`M ε max|f|`) is
/// within `tol` ([`rounding_within`]). The 2 × 4 closed form's basis is made of cofactors
/// and their generalised cross product (each entry a short sum of products of W's
/// entries, then one scaling), accurate cable by cable, where a Householder basis spreads
/// `ε ‖z‖` over every cable.
#[cfg_attr(not(target_os = "none"), inline(always))]
fn answer<T: Real, const M: usize>(
    f: [T; M],
    bounds: &Bounds<M, T>,
    tol: T,
    objective: Objective,
    s: T,
    householder: bool,
) -> Result<Solution<M, T>, SolveError> {
    if householder {
        rounding_within(&f, tol)?;
    }
    finish(f, bounds, tol, method(objective), s)
}

/// Solves an m = n + 2 problem for the full wrench.
pub fn solve<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    let fast = fast_2x4(structure, wrench, bounds, objective);
    if let Fast::Found(sol) = fast {
        return Ok(sol);
    }
    let kp = KernelPlane::new(structure, wrench, bounds)?;
    if matches!(fast, Fast::Empty) {
        // Infeasible: the reason from the kernel polygon (a cable it misses, or the most
        // violated certificate).
        kp.planes(bounds, T::one())?;
        return Err(kp.conflict(bounds, T::one()).into());
    }
    solve_at(&kp, bounds, T::one(), objective, householder::<N, M>())
}

/// Solves an m = n + 2 problem with force scaling: the largest feasible `s·w`, `s ∈ [0, 1]`.
pub fn solve_scaled<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    // The full wrench first, exactly as `solve` computes it (the same rounding); an empty
    // polygon goes straight to the largest s.
    let fast = fast_2x4(structure, wrench, bounds, objective);
    if let Fast::Found(sol) = fast {
        return Ok(sol);
    }
    let kp = KernelPlane::new(structure, wrench, bounds)?;
    let hh = householder::<N, M>();
    if !matches!(fast, Fast::Empty)
        && let Some(sol) = full(&kp, bounds, objective, hh)
    {
        return sol;
    }
    scale_down(&kp, bounds, objective, hh)
}

/// Like [`solve_scaled`], for `base + s·w` ([`super::solve_scaled_on`]).
pub fn solve_scaled_on<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    base: &SVector<T, N>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    // The full wrench first, exactly as `solve(base + w)` computes it (the same rounding);
    // an empty polygon goes straight to the largest s.
    let fast = fast_2x4(structure, &(base + wrench), bounds, objective);
    if let Fast::Found(sol) = fast {
        return Ok(sol);
    }
    let hh = householder::<N, M>();
    // An empty polygon needs no kernel of the full wrench (its checks passed in `fast_2x4`).
    if !matches!(fast, Fast::Empty)
        && let Some(sol) = full(
            &KernelPlane::new(structure, &(base + wrench), bounds)?,
            bounds,
            objective,
            hh,
        )
    {
        return sol;
    }
    let kp = KernelPlane::new_on(structure, wrench, bounds, Some(base))?;
    scale_down(&kp, bounds, objective, hh)
}

/// The solution at s = 1, if the optimiser finds a point (`finish` may still reject it).
fn full<T: Real, const M: usize>(
    kp: &KernelPlane<M, T>,
    bounds: &Bounds<M, T>,
    objective: Objective,
    householder: bool,
) -> Option<Result<Solution<M, T>, SolveError>> {
    let one = T::one();
    // Exactly as `solve` optimises (the last resort for rounding included): whenever
    // `solve` answers, force scaling answers the same (found by fuzz/fuzz_targets/
    // core_solvers.rs when this attempt skipped the last resort: a 3 × 5 problem with
    // tensions of 1e188 N that `solve` answered within the tolerance, and the certificates
    // called infeasible).
    match kp.optimize(bounds, one, objective, kp.tol) {
        Ok(Some(z)) => Some(answer(
            kp.point(one, z),
            bounds,
            kp.tol,
            objective,
            one,
            householder,
        )),
        _ => None,
    }
}

/// The largest feasible s (the full wrench being out of reach) and the tensions there.
fn scale_down<T: Real, const M: usize>(
    kp: &KernelPlane<M, T>,
    bounds: &Bounds<M, T>,
    objective: Objective,
    householder: bool,
) -> Result<Solution<M, T>, SolveError> {
    let range = kp.scale_range(bounds);
    // s and the tolerance of the wrench actually exerted there, s·w (base + s·w).
    let (s, tol) = range.largest(|s| kp.tol_at(bounds, s))?;
    if kp.base.is_some()
        && let Some(e) = range.excludes_zero(kp.tol_at(bounds, T::zero()))
    {
        return Err(e);
    }
    // At the largest s the polygon has shrunk to a point or a segment. When the binding
    // certificate combines three bounds of three cables with positive multipliers, the
    // polygon is the point where their three edge lines meet: the answer for every
    // objective, found without the optimisers' search.
    if s < T::one()
        && let Some(z) = binding_point(kp, bounds, range.binding(), s, tol)
    {
        return answer(kp.point(s, z), bounds, tol, objective, s, householder);
    }
    // Otherwise the optimisers; allow a little more slack than usual for the rounding in s
    // before declaring it borderline.
    for tol in [tol, T::of(1e2) * tol] {
        if let Some(z) = kp.optimize(bounds, s, objective, tol)? {
            return answer(kp.point(s, z), bounds, tol, objective, s, householder);
        }
    }
    Err(Infeasibility::Borderline.into())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    extern crate std;

    use super::*;

    /// A fixed LCG in [0, 1), so that the random cases are the same on every run.
    fn lcg(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A random 2 × 4 problem: W, w, the bounds and their ends (no upper bound a fifth of
    /// the time).
    fn random_problem(
        next: &mut impl FnMut() -> f64,
    ) -> (SMatrix<f64, 2, 4>, SVector<f64, 2>, Bounds<4>, f64, f64) {
        let w = SMatrix::<f64, 2, 4>::from_fn(|_, _| 2.0 * next() - 1.0);
        let f = SVector::<f64, 2>::from_fn(|_, _| 20.0 * next() - 10.0);
        let lo = 5.0 * next();
        let hi = if next() < 0.2 {
            f64::INFINITY
        } else {
            lo + 1.0 + 40.0 * next()
        };
        (w, f, Bounds::<4>::uniform(lo, hi).unwrap(), lo, hi)
    }

    /// The minimum norm in tension space (2 × 4) is the kernel polygon's answer, to rounding,
    /// wherever it answers; it answers every feasible case here, calls no feasible one
    /// empty, and tells most infeasible ones empty.
    #[test]
    fn the_tension_space_minimum_norm_is_the_kernel_polygons() {
        let mut next = lcg(0x9e37_79b9_7f4a_7c15_u64);
        let (mut fast, mut feasible, mut empty, mut infeasible) = (0, 0, 0, 0);
        for _ in 0..20_000 {
            let (w, f, b, lo, hi) = random_problem(&mut next);
            let kernel = KernelPlane::new(&w, &f, &b)
                .and_then(|kp| solve_at(&kp, &b, 1.0, Objective::MinNorm, false));
            match (fast_2x4(&w, &f, &b, Objective::MinNorm), kernel) {
                (Fast::Found(d), Ok(k)) => {
                    fast += 1;
                    let scale = 1.0 + k.tensions.amax();
                    assert!(
                        (d.tensions - k.tensions).amax() <= 1e-9 * scale,
                        "tension space {:?} kernel {:?} for W {w}, w {f}, [{lo}, {hi}]",
                        d.tensions,
                        k.tensions
                    );
                }
                (Fast::Found(d), Err(e)) => panic!("{d:?} where the kernel polygon says {e}"),
                (Fast::Empty, Ok(k)) => panic!("empty, where the kernel polygon has {k:?}"),
                (Fast::Empty, Err(_)) => empty += 1,
                (Fast::Unknown, Ok(_)) => feasible += 1,
                (Fast::Unknown, Err(_)) => infeasible += 1,
            }
        }
        std::println!(
            "{fast} in tension space, {feasible} feasible left to the kernel polygon, \
             {empty} infeasible told empty, {infeasible} other infeasible"
        );
        assert!(
            fast > 2_000 && fast > 20 * feasible,
            "{fast} fast, {feasible} not"
        );
        assert!(empty > 1_000, "{empty} told empty");
    }

    /// A cable the kernel misses (here two whose columns of W are zero, so the equilibrium
    /// fixes the other two) is fixed, not free: its projector diagonal comes from the
    /// minors, exactly 0 here, where `1 − c_aᵀ (W Wᵀ)⁻¹ c_a` cancelled to rounding and the
    /// tension-space minimum norm answered an infeasible problem with a residual of 965 N
    /// (found by tests/robustness.rs while this path was written).
    #[test]
    fn a_cable_fixed_by_the_equilibrium_is_not_free_in_tension_space() {
        let w = SMatrix::<f64, 2, 4>::from_column_slice(&[
            673.6979857198295,
            130.1319301757086,
            0.0,
            -311.73704976404724,
            0.0,
            0.0,
            0.0,
            -0.0,
        ]);
        let f = SVector::<f64, 2>::new(0.0, 965.0481256291506);
        let b = Bounds::<4>::uniform(0.0, 0.0).unwrap();
        assert!(!matches!(
            fast_2x4(&w, &f, &b, Objective::MinNorm),
            Fast::Found(_)
        ));
        for obj in [Objective::MinNorm, Objective::MinSum] {
            assert!(solve(&w, &f, &b, obj).is_err(), "{obj:?}");
            assert!(
                solve_scaled(&w, &f, &b, obj).is_err_and(|e| e != SolveError::RankDeficient)
                    || solve_scaled(&w, &f, &b, obj).is_ok_and(|s| s.scale < 1.0),
                "{obj:?}"
            );
        }
    }

    /// The dual minimum sum (2 × 4) is the kernel polygon's answer, to rounding, wherever it
    /// answers; it answers most feasible cases and no infeasible one (random W, wrench and
    /// bounds; a fixed LCG, so the cases are the same on every run).
    #[test]
    fn the_dual_minimum_sum_is_the_kernel_polygons() {
        let mut next = lcg(0x2545_f491_4f6c_dd1d_u64);
        let (mut dual, mut feasible, mut infeasible) = (0, 0, 0);
        for _ in 0..20_000 {
            let (w, f, b, lo, hi) = random_problem(&mut next);
            let kernel = KernelPlane::new(&w, &f, &b)
                .and_then(|kp| solve_at(&kp, &b, 1.0, Objective::MinSum, false));
            match (fast_2x4(&w, &f, &b, Objective::MinSum), kernel) {
                (Fast::Found(d), Ok(k)) => {
                    dual += 1;
                    let scale = 1.0 + k.tensions.amax();
                    assert!(
                        (d.tensions - k.tensions).amax() <= 1e-9 * scale,
                        "dual {:?} kernel {:?} for W {w}, w {f}, [{lo}, {hi}]",
                        d.tensions,
                        k.tensions
                    );
                    assert_eq!(d.scale, 1.0);
                }
                (Fast::Found(d), Err(e)) => panic!("dual {d:?} where the kernel polygon says {e}"),
                (_, Ok(_)) => feasible += 1,
                (_, Err(_)) => infeasible += 1,
            }
        }
        std::println!(
            "{dual} by the dual, {feasible} feasible left to the kernel polygon, {infeasible} infeasible"
        );
        // Most feasible cases go the dual way; the rest are ties or near-zero reduced costs.
        assert!(
            dual > 2_000 && dual > 20 * feasible,
            "{dual} dual, {feasible} not"
        );
        assert!(infeasible > 1_000, "{infeasible} infeasible");
        // Σ f fixed by the equilibrium (a row of W is all ones): every feasible f is optimal,
        // every reduced cost is zero, and the tie (the point nearest the origin) is the
        // kernel polygon's to settle.
        let w = SMatrix::<f64, 2, 4>::from_row_slice(&[1.0, 1.0, 1.0, 1.0, 0.3, -0.2, 0.5, -0.7]);
        let f = SVector::<f64, 2>::new(10.0, 0.5);
        let b = Bounds::<4>::uniform(1.0, 10.0).unwrap();
        assert!(matches!(
            fast_2x4(&w, &f, &b, Objective::MinSum),
            Fast::Unknown
        ));
        let tie = solve(&w, &f, &b, Objective::MinSum).unwrap();
        let nearest = solve(&w, &f, &b, Objective::MinNorm).unwrap();
        assert!(
            (tie.tensions - nearest.tensions).amax() <= 1e-12,
            "{tie:?} {nearest:?}"
        );
    }
}
