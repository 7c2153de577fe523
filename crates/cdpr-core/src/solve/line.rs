//! m = n + 1 (Sophia-3, Shao's exoskeleton, the wrist): the kernel of W is a line.
//!
//! Every solution is `f = s·f_p + λ h` with `f_p` a particular solution and `h` the kernel
//! vector. For 2 × 3 and 3 × 4 both come in closed form without a square root: `h` from
//! the N × N cofactors of W (the generalized cross product), `f_p` by Cramer's rule on the
//! best-conditioned N × N minor; other shapes use the Householder factorisation of
//! [`super::kernel`]. Each bound `f_min,i ≤ f_i ≤ f_max,i` is a bound on λ, so together
//! they cut the line into an interval `[λ_lo, λ_hi]`:
//! * minimum norm: `‖f‖²` is a parabola in λ with its vertex at `λ₀ = −hᵀ f_p / hᵀ h`, so
//!   the answer is `λ₀` clamped into the interval;
//! * minimum sum: `Σ f = s Σ f_p + λ Σ h`, so the answer is the interval end at which
//!   `λ Σ h` is smallest (if `Σ h = 0` every point is optimal and the minimum-norm one is
//!   returned).
//!
//! An empty interval is reported with the two bounds that contradict each other. For force
//! scaling the largest feasible `s` is exact: the interval is non-empty iff every
//! "lower end ≤ upper end" pair holds, and each pair is a linear inequality in `s`. With a
//! base load (`f = f_b + s·f_p + λ h`, [`super::solve_scaled_on`]) the pairs stay linear.

use nalgebra::{SMatrix, SVector};

use super::driver::{self, Largest, SolutionSet};
use super::kernel::Factor;
use super::scale_range::ScaleRange;
use super::{
    Bounds, CableSet, Infeasibility, Method, Objective, Solution, SolveError, at, cross, magnitude,
    tolerance, tolerance_at, validate,
};
use crate::math::{Real, fsum};

/// Kernel components below this (the kernel vector has unit norm) are treated as zero: the
/// cable's tension is then fixed by the equilibrium (f64; `Real::ZERO_KERNEL` per precision).
pub const ZERO_KERNEL: f64 = 1e-14;

/// `Σ h` below this is treated as zero (the minimum-sum problem is then degenerate: every
/// point of the interval has the same sum; f64, `Real::ZERO_SUM` per precision).
pub const ZERO_SUM: f64 = 1e-12;

/// One end of the λ interval and the bound that sets it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct End<T: Real = f64> {
    /// The value of λ.
    pub value: T,
    /// The cable whose bound sets it (`None` when the interval is unbounded on this side).
    pub cable: Option<usize>,
    /// Whether it is that cable's upper bound (otherwise its lower bound).
    pub upper: bool,
}

/// The feasible interval of λ at a given scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval<T: Real = f64> {
    /// Lower end.
    pub lo: End<T>,
    /// Upper end.
    pub hi: End<T>,
}

/// The solution set `f = f_b + s·f_p + λ h` of one m = n + 1 problem (`f_b = 0` without a
/// base load).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelLine<const M: usize, T: Real = f64> {
    /// A particular solution of `W f = w` (for 2 × 3 and 3 × 4, the one with a zero at the
    /// largest kernel component, from Cramer's rule; otherwise `W⁺ w`).
    pub particular: [T; M],
    /// The kernel vector, scaled so that `max |h_i| = 1` and `Σ h ≥ 0`.
    pub h: [T; M],
    /// `hᵀ h`.
    pub hh: T,
    /// Feasibility tolerance (N) of the full wrench (`s = 1`); at another scale the
    /// tolerance is sized by `s·f_p` instead ([`KernelLine::tol_at`]).
    pub tol: T,
    /// The particular solution `f_b` of the base load, if there is one.
    pub base: Option<[T; M]>,
}

#[inline]
fn det3<T: Real>(a: &[T; 3], b: &[T; 3], c: &[T; 3]) -> T {
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0])
}

/// Product of the squared row norms of W (Hadamard's bound on det(W Wᵀ) = ‖h‖²).
fn row_product<T: Real, const N: usize, const M: usize>(w: &SMatrix<T, N, M>) -> T {
    w.row_iter()
        .map(|r| r.norm_squared())
        .fold(T::one(), |a, b| a * b)
}

fn argmax_abs<T: Real>(h: &[T]) -> usize {
    let mut j = 0;
    let mut best = -T::one();
    for (i, v) in h.iter().enumerate() {
        if v.abs() > best {
            best = v.abs();
            j = i;
        }
    }
    j
}

fn widen<T: Real, const K: usize, const M: usize>(v: &[T; K]) -> [T; M] {
    let mut out = [T::zero(); M];
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = *x;
    }
    out
}

/// The particular solutions of `W f = w` and of `W f = base` (if given) and the kernel
/// vector.
type Parts<T, const M: usize> = ([T; M], Option<[T; M]>, [T; M]);

/// 2 × 3: `h` by 2 × 2 cofactors, a particular solution by Cramer's rule (no square root).
#[cfg_attr(not(target_os = "none"), inline(always))]
fn closed_form_2x3<T: Real, const N: usize, const M: usize>(
    w: &SMatrix<T, N, M>,
    f: &SVector<T, N>,
    base: Option<&SVector<T, N>>,
) -> Result<Parts<T, M>, SolveError> {
    let c = [0, 1, 2].map(|j| [at(w, 0, j), at(w, 1, j)]);
    let [c0, c1, c2] = &c;
    let h = [cross(c1, c2), cross(c2, c0), cross(c0, c1)];
    let hn2 = fsum(h.iter().map(|v| *v * *v));
    if !(hn2 > T::RANK_TOL * T::RANK_TOL * row_product(w)) {
        return Err(SolveError::RankDeficient);
    }
    // The other two columns in cyclic order after j, so det(c_a, c_b) = h_j.
    let (j, a, b) = match argmax_abs(&h) {
        0 => (0, c1, c2),
        1 => (1, c2, c0),
        _ => (2, c0, c1),
    };
    let d = cross(a, b);
    let zero = T::zero();
    let solve = |f: &SVector<T, N>| {
        let wv = [
            f.get(0).copied().unwrap_or(zero),
            f.get(1).copied().unwrap_or(zero),
        ];
        let (xa, xb) = (cross(&wv, b) / d, cross(a, &wv) / d);
        let p = match j {
            0 => [zero, xa, xb],
            1 => [xb, zero, xa],
            _ => [xa, xb, zero],
        };
        widen(&p)
    };
    Ok((solve(f), base.map(solve), widen(&h)))
}

/// 3 × 4: `h` by 3 × 3 cofactors, a particular solution by Cramer's rule (no square root).
#[cfg_attr(not(target_os = "none"), inline(always))]
fn closed_form_3x4<T: Real, const N: usize, const M: usize>(
    w: &SMatrix<T, N, M>,
    f: &SVector<T, N>,
    base: Option<&SVector<T, N>>,
) -> Result<Parts<T, M>, SolveError> {
    let c = [0, 1, 2, 3].map(|j| [at(w, 0, j), at(w, 1, j), at(w, 2, j)]);
    let [c0, c1, c2, c3] = &c;
    let h = [
        det3(c1, c2, c3),
        -det3(c0, c2, c3),
        det3(c0, c1, c3),
        -det3(c0, c1, c2),
    ];
    let hn2 = fsum(h.iter().map(|v| *v * *v));
    if !(hn2 > T::RANK_TOL * T::RANK_TOL * row_product(w)) {
        return Err(SolveError::RankDeficient);
    }
    let (j, a, b, cc) = match argmax_abs(&h) {
        0 => (0, c1, c2, c3),
        1 => (1, c0, c2, c3),
        2 => (2, c0, c1, c3),
        _ => (3, c0, c1, c2),
    };
    let d = det3(a, b, cc);
    let zero = T::zero();
    let solve = |f: &SVector<T, N>| {
        let wv = [0, 1, 2].map(|i| f.get(i).copied().unwrap_or(zero));
        let xa = det3(&wv, b, cc) / d;
        let xb = det3(a, &wv, cc) / d;
        let xc = det3(a, b, &wv) / d;
        let p = match j {
            0 => [zero, xa, xb, xc],
            1 => [xa, zero, xb, xc],
            2 => [xa, xb, zero, xc],
            _ => [xa, xb, xc, zero],
        };
        widen(&p)
    };
    Ok((solve(f), base.map(solve), widen(&h)))
}

impl<const M: usize, T: Real> KernelLine<M, T> {
    /// Decomposes W and w (validating them and the bounds).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn new<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
    ) -> Result<Self, SolveError> {
        Self::new_on(structure, wrench, bounds, None)
    }

    /// Like [`KernelLine::new`], for the wrench `base + s·w`.
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn new_on<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
        base: Option<&SVector<T, N>>,
    ) -> Result<Self, SolveError> {
        validate(structure, wrench, bounds)?;
        if let Some(b) = base {
            validate(structure, b, bounds)?;
        }
        let (particular, base, mut h) = if N == 2 && M == 3 {
            closed_form_2x3(structure, wrench, base)?
        } else if N == 3 && M == 4 {
            closed_form_3x4(structure, wrench, base)?
        } else {
            let qr = Factor::new(structure)?;
            (
                qr.particular(wrench),
                base.map(|b| qr.particular(b)),
                qr.kernel_vector(0),
            )
        };
        let zero = T::zero();
        let hmax = h.iter().fold(zero, |m, v| m.fmax(v.abs()));
        if !(hmax > zero) {
            return Err(SolveError::RankDeficient);
        }
        let scale = if fsum(h.iter().copied()) < zero {
            -T::one() / hmax
        } else {
            T::one() / hmax
        };
        for v in h.iter_mut() {
            *v *= scale;
        }
        let tol = tolerance(magnitude(bounds, &particular, base.as_ref()));
        Ok(Self {
            particular,
            h,
            hh: dot(&h, &h),
            tol,
            base,
        })
    }

    /// Feasibility tolerance (N) of the wrench `s·w` (`base + s·w`), [`tolerance_at`]: [`KernelLine::tol`] at `s = 1`.
    pub fn tol_at(&self, bounds: &Bounds<M, T>, s: T) -> T {
        tolerance_at(self.tol, bounds, &self.particular, self.base.as_ref(), s)
    }

    /// `f_b,i + s·f_p,i`: cable i's tension at λ = 0.
    #[inline]
    fn offset(&self, i: usize, s: T) -> T {
        let p = self.particular.get(i).copied().unwrap_or_else(T::zero);
        match &self.base {
            None => s * p,
            Some(b) => b.get(i).copied().unwrap_or_else(T::zero) + s * p,
        }
    }

    /// The interval of λ allowed by the bounds for the wrench `s·w` (`base + s·w`), within
    /// the tolerance at that scale ([`KernelLine::tol_at`]).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn interval(&self, bounds: &Bounds<M, T>, s: T) -> Result<Interval<T>, SolveError> {
        self.interval_within(bounds, s, self.tol_at(bounds, s))
    }

    /// [`KernelLine::interval`] within the tolerance `tol`.
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn interval_within(
        &self,
        bounds: &Bounds<M, T>,
        s: T,
        tol: T,
    ) -> Result<Interval<T>, SolveError> {
        let mut lo = End {
            value: T::NEG_INFINITY,
            cable: None,
            upper: false,
        };
        let mut hi = End {
            value: T::INFINITY,
            cable: None,
            upper: true,
        };
        // Fixed-size views (nalgebra's iterators cost more here than the arithmetic).
        let [mins] = &bounds.min.data.0;
        let [maxs] = &bounds.max.data.0;
        for (i, ((h, fmin), fmax)) in self.h.iter().zip(mins).zip(maxs).enumerate() {
            let (h, fmin, fmax) = (*h, *fmin, *fmax);
            let f0 = self.offset(i, s);
            if h.abs() <= T::ZERO_KERNEL {
                if f0 < fmin - tol || f0 > fmax + tol {
                    return Err(Infeasibility::FixedCable { cable: i }.into());
                }
                continue;
            }
            let from_min = (fmin - f0) / h;
            let from_max = (fmax - f0) / h;
            let (l, l_upper, u, u_upper) = if h > T::zero() {
                (from_min, false, from_max, true)
            } else {
                (from_max, true, from_min, false)
            };
            if l > lo.value {
                lo = End {
                    value: l,
                    cable: Some(i),
                    upper: l_upper,
                };
            }
            if u < hi.value {
                hi = End {
                    value: u,
                    cable: Some(i),
                    upper: u_upper,
                };
            }
        }
        // |h_i| ≤ 1, so an overlap of `tol` in λ violates no bound by more than `tol`.
        if lo.value > hi.value + tol {
            let mut lower = CableSet::EMPTY;
            let mut upper = CableSet::EMPTY;
            for e in [lo, hi] {
                if let Some(c) = e.cable {
                    if e.upper {
                        upper = upper.with(c);
                    } else {
                        lower = lower.with(c);
                    }
                }
            }
            return Err(Infeasibility::BoundsConflict { lower, upper }.into());
        }
        Ok(Interval { lo, hi })
    }

    /// The optimal λ on a non-empty interval (of the wrench at scale `s`).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn pick(&self, iv: &Interval<T>, objective: Objective, s: T) -> T {
        let (l, u) = if iv.lo.value <= iv.hi.value {
            (iv.lo.value, iv.hi.value)
        } else {
            // Overlap within tolerance: the interval is a point.
            let m = T::of(0.5) * (iv.lo.value + iv.hi.value);
            (m, m)
        };
        let lambda0 = match &self.base {
            // Without a base, the scale only matters where the interval is a point.
            None => -dot(&self.h, &self.particular) / self.hh,
            Some(b) => {
                let mut f0 = *b;
                for (f, p) in f0.iter_mut().zip(self.particular.iter()) {
                    *f += s * *p;
                }
                -dot(&self.h, &f0) / self.hh
            }
        };
        match objective {
            Objective::MinSum => {
                let c = fsum(self.h.iter().copied());
                if c > T::ZERO_SUM && l.is_finite() {
                    l
                } else {
                    lambda0.fmax(l).fmin(u)
                }
            }
            Objective::MinNorm => lambda0.fmax(l).fmin(u),
        }
    }

    /// `s·f_p + λ h` (`f_b + s·f_p + λ h`).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub fn point(&self, s: T, lambda: T) -> [T; M] {
        let mut f = [T::zero(); M];
        for (i, (fi, h)) in f.iter_mut().zip(self.h.iter()).enumerate() {
            *fi = self.offset(i, s) + lambda * *h;
        }
        f
    }

    /// The largest `s ∈ [0, 1]` for which the interval is non-empty (exact: each pair of a
    /// "λ ≥" and a "λ ≤" bound, and each bound on a cable the kernel does not reach, is a
    /// linear inequality `α + s β ≥ 0`).
    pub fn max_scale(&self, bounds: &Bounds<M, T>) -> Result<T, SolveError> {
        Ok(self
            .scale_range(bounds)?
            .largest(|s| self.tol_at(bounds, s))?
            .0)
    }

    /// The certificates of the feasible range of s.
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn scale_range(&self, bounds: &Bounds<M, T>) -> Result<ScaleRange<T>, SolveError> {
        // Constraint k: a_k λ ≤ b_k + s g_k, from cable `cable`, bound `upper`.
        #[derive(Clone, Copy)]
        struct Row<T> {
            a: T,
            b: T,
            g: T,
            cable: usize,
            upper: bool,
            live: bool,
        }
        let zero = T::zero();
        let dead = Row {
            a: zero,
            b: zero,
            g: zero,
            cable: 0,
            upper: false,
            live: false,
        };
        let mut rows = [[dead; 2]; M];
        for (i, (((r, p), h), (fmin, fmax))) in rows
            .iter_mut()
            .zip(self.particular.iter())
            .zip(self.h.iter())
            .zip(bounds.min.iter().zip(bounds.max.iter()))
            .enumerate()
        {
            let (p, fmin, fmax) = (*p, *fmin, *fmax);
            let h = if h.abs() <= T::ZERO_KERNEL { zero } else { *h };
            let (b_lo, b_hi) = match &self.base {
                None => (-fmin, fmax),
                Some(b) => {
                    let fb = b.get(i).copied().unwrap_or(zero);
                    (fb - fmin, fmax - fb)
                }
            };
            r[0] = Row {
                a: -h,
                b: b_lo,
                g: p,
                cable: i,
                upper: false,
                live: true,
            };
            r[1] = Row {
                a: h,
                b: b_hi,
                g: -p,
                cable: i,
                upper: true,
                live: fmax.is_finite(),
            };
        }
        let rows = rows.as_flattened();
        let mut range = ScaleRange::new();
        for rk in rows.iter() {
            if !rk.live {
                continue;
            }
            let set = |r: &Row<T>, lo: CableSet, up: CableSet| {
                if r.upper {
                    (lo, up.with(r.cable))
                } else {
                    (lo.with(r.cable), up)
                }
            };
            if rk.a == zero {
                let (lo, up) = set(rk, CableSet::EMPTY, CableSet::EMPTY);
                range.add(rk.b, rk.g, lo, up);
                continue;
            }
            if rk.a < zero {
                continue;
            }
            for rl in rows.iter().filter(|r| r.live && r.a < zero) {
                // y = (−a_l, a_k) ≥ 0 cancels λ; normalise so y sums to 1.
                let wk = -rl.a;
                let wl = rk.a;
                let n = wk + wl;
                let alpha = (wk * rk.b + wl * rl.b) / n;
                let beta = (wk * rk.g + wl * rl.g) / n;
                let (lo, up) = set(rk, CableSet::EMPTY, CableSet::EMPTY);
                let (lo, up) = set(rl, lo, up);
                range.add(alpha, beta, lo, up);
            }
        }
        Ok(range)
    }
}

#[inline]
fn dot<T: Real, const M: usize>(a: &[T; M], b: &[T; M]) -> T {
    super::kernel::dot(a, b)
}

/// Solves an m = n + 1 problem for the full wrench.
pub fn solve<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    driver::solve::<KernelLine<M, T>, T, N, M>(structure, wrench, bounds, objective)
}

/// Solves an m = n + 1 problem with force scaling: the largest feasible `s·w`, `s ∈ [0, 1]`.
pub fn solve_scaled<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    driver::solve_scaled::<KernelLine<M, T>, T, N, M>(structure, wrench, bounds, objective)
}

/// Like [`solve_scaled`], for `base + s·w` ([`super::solve_scaled_on`]).
pub fn solve_scaled_on<T: Real, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    base: &SVector<T, N>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError> {
    driver::solve_scaled_on::<KernelLine<M, T>, T, N, M>(structure, base, wrench, bounds, objective)
}

impl<const M: usize, T: Real> SolutionSet<M, T> for KernelLine<M, T> {
    #[inline(always)]
    fn decompose<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
        base: Option<&SVector<T, N>>,
    ) -> Result<Self, SolveError> {
        Self::new_on(structure, wrench, bounds, base)
    }

    /// Every shape but the closed forms' 2 × 3 and 3 × 4.
    #[inline(always)]
    fn householder<const N: usize>() -> bool {
        !((N == 2 && M == 3) || (N == 3 && M == 4))
    }

    #[inline(always)]
    fn method(objective: Objective) -> Method {
        match objective {
            Objective::MinNorm => Method::LineMinNorm,
            Objective::MinSum => Method::LineMinSum,
        }
    }

    #[inline(always)]
    fn full_tol(&self) -> T {
        self.tol
    }

    /// The interval's optimal point; the interval's own error (the two bounds that
    /// contradict each other) when it is empty.
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn optimum(
        &self,
        bounds: &Bounds<M, T>,
        objective: Objective,
        _explain: bool,
    ) -> Result<[T; M], SolveError> {
        let one = T::one();
        // `tol_at(1)` is `tol`.
        let iv = self.interval_within(bounds, one, self.tol)?;
        let lambda = self.pick(&iv, objective, one);
        Ok(self.point(one, lambda))
    }

    #[inline(always)]
    fn largest(&self, bounds: &Bounds<M, T>) -> Result<Largest<T>, SolveError> {
        let (s, tol) = self
            .scale_range(bounds)?
            .largest_held(|s| self.tol_at(bounds, s), self.base.is_some())?;
        Ok(Largest {
            s,
            tol,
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
        let iv = self.interval_within(bounds, at.s, at.tol)?;
        let lambda = self.pick(&iv, objective, at.s);
        Ok((self.point(at.s, lambda), at.tol))
    }
}
