//! The 2 × 4 fast path (Sophia-4): the answers without the kernel basis, in tension space
//! (the minimum norm by the polygon's steps, the minimum sum by LP duality), and the kernel
//! basis itself in closed form, all from W's 2 × 2 minors.

use nalgebra::{SMatrix, SVector};

use super::{GRAM_RANK_TOL, dot2, method};
use crate::math::{Real, finite};
use crate::solve::driver::{Fast, answer};
use crate::solve::kernel::Kernel;
use crate::solve::{
    Bounds, Objective, Solution, SolveError, at, check_inputs, cross, magnitude, tolerance,
};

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
    /// With the conditioning test of `solve::validate` (pivots of G's elimination, g00 and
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
/// the same steps as [`Poly::nearest`](super::nearest::Poly::nearest), each a small solve.
/// The origin of the kernel plane is `f_p`; the foot on the edge line of a violated bound
/// `f_a = β` is `f_p + (β − p_a) P e_a / P_aa`, with `P = I − Wᵀ (W Wᵀ)⁻¹ W` the projector
/// onto ker W; a vertex fixes two cables a, b at bounds and gives the other two by Cramer's
/// rule, with the multipliers `μ = β − c_ᵀλ` of the two fixed ones from `f_c = c_cᵀλ`,
/// `f_d = c_dᵀλ` (`f = Wᵀλ + Σ μ e`, the stationarity of ½‖f‖²; μ ≥ 0 at a lower bound,
/// ≤ 0 at an upper one, within `tol`). The answers are those of the polygon, to rounding,
/// and in the same order of search. `Unknown` (a cable the kernel misses, parallel lines,
/// nothing found) leaves the case to the kernel polygon.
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
pub(super) fn fast_2x4<T: Real, const N: usize, const M: usize>(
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
        Fast::Found(f) => match answer(f, bounds, tol, method(objective), T::one(), false) {
            Ok(sol) => Fast::Found(sol),
            Err(_) => Fast::Unknown,
        },
        Fast::Empty => Fast::Empty,
        Fast::Unknown => Fast::Unknown,
    }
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
pub(super) fn closed_form_2x4<T: Real, const N: usize, const M: usize>(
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    extern crate std;

    use super::*;
    use crate::solve::driver::SolutionSet;
    use crate::solve::polygon::{KernelPlane, solve, solve_scaled};

    /// The answer of the kernel polygon alone (without the fast path), at s = 1.
    fn kernel_polygon(
        w: &SMatrix<f64, 2, 4>,
        f: &SVector<f64, 2>,
        b: &Bounds<4>,
        objective: Objective,
    ) -> Result<Solution<4>, SolveError> {
        let kp = KernelPlane::new(w, f, b)?;
        let t = kp.optimum(b, objective, true)?;
        answer(t, b, kp.tol, method(objective), 1.0, false)
    }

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
            let kernel = kernel_polygon(&w, &f, &b, Objective::MinNorm);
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
            let kernel = kernel_polygon(&w, &f, &b, Objective::MinSum);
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
