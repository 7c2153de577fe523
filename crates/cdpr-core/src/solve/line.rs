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
//! "lower end ≤ upper end" pair holds, and each pair is a linear inequality in `s`.

use nalgebra::{SMatrix, SVector};

use super::kernel::{Kernel, decompose};
use super::{
    Bounds, CableSet, Infeasibility, Method, Objective, RANK_TOL, Solution, SolveError, finish,
    magnitude, tolerance, validate,
};

/// Kernel components below this (the kernel vector has unit norm) are treated as zero: the
/// cable's tension is then fixed by the equilibrium.
pub const ZERO_KERNEL: f64 = 1e-14;

/// `Σ h` below this is treated as zero (the minimum-sum problem is then degenerate: every
/// point of the interval has the same sum).
pub const ZERO_SUM: f64 = 1e-12;

/// One end of the λ interval and the bound that sets it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct End {
    /// The value of λ.
    pub value: f64,
    /// The cable whose bound sets it (`None` when the interval is unbounded on this side).
    pub cable: Option<usize>,
    /// Whether it is that cable's upper bound (otherwise its lower bound).
    pub upper: bool,
}

/// The feasible interval of λ at a given scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: End,
    /// Upper end.
    pub hi: End,
}

/// The solution set `f = s·f_p + λ h` of one m = n + 1 problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelLine<const M: usize> {
    /// A particular solution of `W f = w` (for 2 × 3 and 3 × 4, the one with a zero at the
    /// largest kernel component, from Cramer's rule; otherwise `W⁺ w`).
    pub particular: [f64; M],
    /// The kernel vector, scaled so that `max |h_i| = 1` and `Σ h ≥ 0`.
    pub h: [f64; M],
    /// `hᵀ h`.
    pub hh: f64,
    /// Feasibility tolerance (N).
    pub tol: f64,
}

#[inline]
fn at<const N: usize, const M: usize>(w: &SMatrix<f64, N, M>, r: usize, c: usize) -> f64 {
    w.get((r, c)).copied().unwrap_or(0.0)
}

#[inline]
fn det2(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn det3(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> f64 {
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0])
}

/// Product of the squared row norms of W (Hadamard's bound on det(W Wᵀ) = ‖h‖²).
fn row_product<const N: usize, const M: usize>(w: &SMatrix<f64, N, M>) -> f64 {
    w.row_iter().map(|r| r.norm_squared()).product()
}

fn argmax_abs(h: &[f64]) -> usize {
    let mut j = 0;
    let mut best = -1.0;
    for (i, v) in h.iter().enumerate() {
        if v.abs() > best {
            best = v.abs();
            j = i;
        }
    }
    j
}

fn widen<const K: usize, const M: usize>(v: &[f64; K]) -> [f64; M] {
    let mut out = [0.0; M];
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = *x;
    }
    out
}

/// 2 × 3: `h` by 2 × 2 cofactors, a particular solution by Cramer's rule (no square root).
fn closed_form_2x3<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
) -> Result<([f64; M], [f64; M]), SolveError> {
    let c = [0, 1, 2].map(|j| [at(w, 0, j), at(w, 1, j)]);
    let [c0, c1, c2] = &c;
    let h = [det2(c1, c2), det2(c2, c0), det2(c0, c1)];
    let hn2: f64 = h.iter().map(|v| v * v).sum();
    if !(hn2 > RANK_TOL * RANK_TOL * row_product(w)) {
        return Err(SolveError::RankDeficient);
    }
    let wv = [
        f.get(0).copied().unwrap_or(0.0),
        f.get(1).copied().unwrap_or(0.0),
    ];
    // The other two columns in cyclic order after j, so det(c_a, c_b) = h_j.
    let (j, a, b) = match argmax_abs(&h) {
        0 => (0, c1, c2),
        1 => (1, c2, c0),
        _ => (2, c0, c1),
    };
    let d = det2(a, b);
    let (xa, xb) = (det2(&wv, b) / d, det2(a, &wv) / d);
    let p = match j {
        0 => [0.0, xa, xb],
        1 => [xb, 0.0, xa],
        _ => [xa, xb, 0.0],
    };
    Ok((widen(&p), widen(&h)))
}

/// 3 × 4: `h` by 3 × 3 cofactors, a particular solution by Cramer's rule (no square root).
fn closed_form_3x4<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
) -> Result<([f64; M], [f64; M]), SolveError> {
    let c = [0, 1, 2, 3].map(|j| [at(w, 0, j), at(w, 1, j), at(w, 2, j)]);
    let [c0, c1, c2, c3] = &c;
    let h = [
        det3(c1, c2, c3),
        -det3(c0, c2, c3),
        det3(c0, c1, c3),
        -det3(c0, c1, c2),
    ];
    let hn2: f64 = h.iter().map(|v| v * v).sum();
    if !(hn2 > RANK_TOL * RANK_TOL * row_product(w)) {
        return Err(SolveError::RankDeficient);
    }
    let wv = [0, 1, 2].map(|i| f.get(i).copied().unwrap_or(0.0));
    let (j, a, b, cc) = match argmax_abs(&h) {
        0 => (0, c1, c2, c3),
        1 => (1, c0, c2, c3),
        2 => (2, c0, c1, c3),
        _ => (3, c0, c1, c2),
    };
    let d = det3(a, b, cc);
    let xa = det3(&wv, b, cc) / d;
    let xb = det3(a, &wv, cc) / d;
    let xc = det3(a, b, &wv) / d;
    let p = match j {
        0 => [0.0, xa, xb, xc],
        1 => [xa, 0.0, xb, xc],
        2 => [xa, xb, 0.0, xc],
        _ => [xa, xb, xc, 0.0],
    };
    Ok((widen(&p), widen(&h)))
}

impl<const M: usize> KernelLine<M> {
    /// Decomposes W and w (validating them and the bounds).
    pub fn new<const N: usize>(
        structure: &SMatrix<f64, N, M>,
        wrench: &SVector<f64, N>,
        bounds: &Bounds<M>,
    ) -> Result<Self, SolveError> {
        validate(structure, wrench, bounds)?;
        let (particular, mut h) = if N == 2 && M == 3 {
            closed_form_2x3(structure, wrench)?
        } else if N == 3 && M == 4 {
            closed_form_3x4(structure, wrench)?
        } else {
            let k: Kernel<M, 1> = decompose(structure, wrench)?;
            let [h] = k.basis;
            (k.particular, h)
        };
        let hmax = h.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if !(hmax > 0.0) {
            return Err(SolveError::RankDeficient);
        }
        let scale = if h.iter().sum::<f64>() < 0.0 {
            -1.0 / hmax
        } else {
            1.0 / hmax
        };
        for v in h.iter_mut() {
            *v *= scale;
        }
        let tol = tolerance(magnitude(bounds, &particular));
        Ok(Self {
            particular,
            h,
            hh: dot(&h, &h),
            tol,
        })
    }

    /// The interval of λ allowed by the bounds for the wrench `s·w`.
    pub fn interval(&self, bounds: &Bounds<M>, s: f64) -> Result<Interval, SolveError> {
        let mut lo = End {
            value: f64::NEG_INFINITY,
            cable: None,
            upper: false,
        };
        let mut hi = End {
            value: f64::INFINITY,
            cable: None,
            upper: true,
        };
        for (i, (((p, h), fmin), fmax)) in self
            .particular
            .iter()
            .zip(self.h.iter())
            .zip(bounds.min.iter())
            .zip(bounds.max.iter())
            .enumerate()
        {
            let f0 = s * p;
            if h.abs() <= ZERO_KERNEL {
                if f0 < fmin - self.tol || f0 > fmax + self.tol {
                    return Err(Infeasibility::FixedCable { cable: i }.into());
                }
                continue;
            }
            let from_min = (fmin - f0) / h;
            let from_max = (fmax - f0) / h;
            let (l, l_upper, u, u_upper) = if *h > 0.0 {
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
        if lo.value > hi.value + self.tol {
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

    /// The optimal λ on a non-empty interval.
    pub fn pick(&self, iv: &Interval, objective: Objective) -> f64 {
        let (l, u) = if iv.lo.value <= iv.hi.value {
            (iv.lo.value, iv.hi.value)
        } else {
            // Overlap within tolerance: the interval is a point.
            let m = 0.5 * (iv.lo.value + iv.hi.value);
            (m, m)
        };
        let lambda0 = -dot(&self.h, &self.particular) / self.hh;
        match objective {
            Objective::MinSum => {
                let c: f64 = self.h.iter().sum();
                if c > ZERO_SUM && l.is_finite() {
                    l
                } else {
                    lambda0.max(l).min(u)
                }
            }
            Objective::MinNorm => lambda0.max(l).min(u),
        }
    }

    /// `s·f_p + λ h`.
    pub fn point(&self, s: f64, lambda: f64) -> [f64; M] {
        let mut f = [0.0; M];
        for ((fi, p), h) in f.iter_mut().zip(self.particular.iter()).zip(self.h.iter()) {
            *fi = s * p + lambda * h;
        }
        f
    }

    /// The largest `s ∈ [0, 1]` for which the interval is non-empty (exact: each pair of a
    /// "λ ≥" and a "λ ≤" bound, and each bound on a cable the kernel does not reach, is a
    /// linear inequality `α + s β ≥ 0`).
    pub fn max_scale(&self, bounds: &Bounds<M>) -> Result<f64, SolveError> {
        // Constraint k: a_k λ ≤ b_k + s g_k, from cable `cable`, bound `upper`.
        #[derive(Clone, Copy)]
        struct Row {
            a: f64,
            b: f64,
            g: f64,
            cable: usize,
            upper: bool,
            live: bool,
        }
        let dead = Row {
            a: 0.0,
            b: 0.0,
            g: 0.0,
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
            let h = if h.abs() <= ZERO_KERNEL { 0.0 } else { *h };
            r[0] = Row {
                a: -h,
                b: -fmin,
                g: *p,
                cable: i,
                upper: false,
                live: true,
            };
            r[1] = Row {
                a: h,
                b: *fmax,
                g: -p,
                cable: i,
                upper: true,
                live: fmax.is_finite(),
            };
        }
        let rows = rows.as_flattened();
        let mut range = ScaleRange::new(self.tol);
        for rk in rows.iter() {
            if !rk.live {
                continue;
            }
            let set = |r: &Row, lo: CableSet, up: CableSet| {
                if r.upper {
                    (lo, up.with(r.cable))
                } else {
                    (lo.with(r.cable), up)
                }
            };
            if rk.a == 0.0 {
                let (lo, up) = set(rk, CableSet::EMPTY, CableSet::EMPTY);
                range.add(rk.b, rk.g, lo, up);
                continue;
            }
            if rk.a < 0.0 {
                continue;
            }
            for rl in rows.iter().filter(|r| r.live && r.a < 0.0) {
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
        range.largest()
    }
}

#[inline]
fn dot<const M: usize>(a: &[f64; M], b: &[f64; M]) -> f64 {
    a.iter().zip(b.iter()).map(|(x, y)| x * y).sum()
}

/// Accumulates linear certificates `α + s β ≥ 0` into the feasible range of `s` in [0, 1].
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScaleRange {
    tol: f64,
    /// Largest lower bound on s: (s, β, why).
    lo: (f64, f64, (CableSet, CableSet)),
    /// Smallest upper bound on s: (s, α, why).
    hi: (f64, f64, (CableSet, CableSet)),
    /// A certificate with β = 0 that fails for every s.
    never: Option<(CableSet, CableSet)>,
}

impl ScaleRange {
    pub(crate) fn new(tol: f64) -> Self {
        let none = (CableSet::EMPTY, CableSet::EMPTY);
        Self {
            tol,
            lo: (f64::NEG_INFINITY, 0.0, none),
            hi: (f64::INFINITY, 0.0, none),
            never: None,
        }
    }

    /// Adds the certificate `α + s β ≥ 0` (in tension units).
    pub(crate) fn add(&mut self, alpha: f64, beta: f64, lower: CableSet, upper: CableSet) {
        if beta > 0.0 {
            let s = -alpha / beta;
            if s > self.lo.0 {
                self.lo = (s, beta, (lower, upper));
            }
        } else if beta < 0.0 {
            let s = alpha / -beta;
            if s < self.hi.0 {
                self.hi = (s, alpha, (lower, upper));
            }
        } else if alpha < -self.tol && self.never.is_none() {
            self.never = Some((lower, upper));
        }
    }

    /// The largest feasible s in [0, 1] (certificates may fail by at most `tol`), or the
    /// certificate that excludes every s in [0, 1].
    pub(crate) fn largest(&self) -> Result<f64, SolveError> {
        let conflict = |(l, u): (CableSet, CableSet)| -> SolveError {
            Infeasibility::BoundsConflict { lower: l, upper: u }.into()
        };
        if let Some(why) = self.never {
            return Err(conflict(why));
        }
        let (hi, hi_alpha, hi_why) = self.hi;
        let (lo, lo_beta, lo_why) = self.lo;
        if hi.is_nan() || lo.is_nan() {
            return Err(Infeasibility::Borderline.into());
        }
        let mut s = hi.min(1.0);
        if s < 0.0 {
            // The binding certificate at s = 0 is just α ≥ 0.
            if hi_alpha < -self.tol {
                return Err(conflict(hi_why));
            }
            s = 0.0;
        }
        if lo > s && lo_beta * (lo - s) > self.tol {
            let why = if hi >= 1.0 {
                lo_why
            } else {
                (
                    CableSet(lo_why.0.0 | hi_why.0.0),
                    CableSet(lo_why.1.0 | hi_why.1.0),
                )
            };
            return Err(conflict(why));
        }
        Ok(s)
    }
}

/// Solves an m = n + 1 problem for the full wrench.
pub fn solve<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    wrench: &SVector<f64, N>,
    bounds: &Bounds<M>,
    objective: Objective,
) -> Result<Solution<M>, SolveError> {
    let line = KernelLine::new(structure, wrench, bounds)?;
    let iv = line.interval(bounds, 1.0)?;
    let lambda = line.pick(&iv, objective);
    finish(
        line.point(1.0, lambda),
        bounds,
        line.tol,
        method(objective),
        1.0,
    )
}

/// Solves an m = n + 1 problem with force scaling: the largest feasible `s·w`, `s ∈ [0, 1]`.
pub fn solve_scaled<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    wrench: &SVector<f64, N>,
    bounds: &Bounds<M>,
    objective: Objective,
) -> Result<Solution<M>, SolveError> {
    let line = KernelLine::new(structure, wrench, bounds)?;
    // Fast path: the full wrench is feasible.
    if let Ok(iv) = line.interval(bounds, 1.0) {
        let lambda = line.pick(&iv, objective);
        return finish(
            line.point(1.0, lambda),
            bounds,
            line.tol,
            method(objective),
            1.0,
        );
    }
    let s = line.max_scale(bounds)?;
    let iv = line.interval(bounds, s)?;
    let lambda = line.pick(&iv, objective);
    finish(
        line.point(s, lambda),
        bounds,
        line.tol,
        method(objective),
        s,
    )
}

fn method(objective: Objective) -> Method {
    match objective {
        Objective::MinNorm => Method::LineMinNorm,
        Objective::MinSum => Method::LineMinSum,
    }
}
