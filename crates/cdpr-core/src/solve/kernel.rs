//! Minimum-norm particular solution and orthonormal kernel basis of a full-row-rank W.
//!
//! Householder QR of Wᵀ (M × N): `Wᵀ = Q R`, `Q = H₀ H₁ … H_{N−1}`. Then
//! * `f_p = Q [R⁻ᵀ w; 0]` is the minimum-norm solution of `W f = w` (it lies in the row
//!   space of W, so it is orthogonal to the kernel);
//! * the last `K = M − N` columns of Q are an orthonormal basis of ker W.
//!
//! This is backward stable (no normal equations), allocation-free and works for any
//! N < M; every loop runs over a compile-time bound.

use nalgebra::{SMatrix, SVector};

use super::SolveError;
use crate::math::{Real, fsum, sqrt};

/// `f_p` and an orthonormal basis of ker W, for `W` of size N × M with `M = N + K`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernel<const M: usize, const K: usize, T: Real = f64> {
    /// The minimum-norm particular solution `W⁺ w`.
    pub particular: [T; M],
    /// `K` orthonormal vectors spanning ker W.
    pub basis: [[T; M]; K],
}

/// The Householder factorisation of Wᵀ (its reflectors and R).
#[derive(Clone, Copy, Debug)]
pub struct Factor<const N: usize, const M: usize, T: Real = f64> {
    /// Reflector vectors `v_k` (zero in entries `< k`); `H_k = I − β_k v_k v_kᵀ`.
    reflectors: [[T; M]; N],
    /// `β_k = 2 / ‖v_k‖²` (0 for `H_k = I`).
    betas: [T; N],
    /// `r[j][k] = R_kj` for `k ≤ j` (row j of W after the reflections).
    r: [[T; M]; N],
}

/// `Σ a_i b_i`.
#[inline]
pub(crate) fn dot<T: Real, const M: usize>(a: &[T; M], b: &[T; M]) -> T {
    fsum(a.iter().zip(b.iter()).map(|(x, y)| *x * *y))
}

/// `u ← (I − β v vᵀ) u`.
#[inline]
fn reflect<T: Real, const M: usize>(v: &[T; M], beta: T, u: &mut [T; M]) {
    let d = beta * dot(v, u);
    for (ui, vi) in u.iter_mut().zip(v.iter()) {
        *ui -= d * *vi;
    }
}

impl<T: Real, const N: usize, const M: usize> Factor<N, M, T> {
    /// Factorises Wᵀ. Errors with [`SolveError::RankDeficient`] when a row of W is (within
    /// [`super::RANK_TOL`]) in the span of the previous ones, and with [`SolveError::Shape`] when
    /// `N ≥ M`.
    pub fn new(structure: &SMatrix<T, N, M>) -> Result<Self, SolveError> {
        if N >= M {
            return Err(SolveError::Shape { dof: N, cables: M });
        }
        let zero = T::zero();
        let mut r = [[zero; M]; N];
        for (dst, src) in r.iter_mut().zip(structure.row_iter()) {
            for (d, s) in dst.iter_mut().zip(src.iter()) {
                *d = *s;
            }
        }
        let mut reflectors = [[zero; M]; N];
        let mut betas = [zero; N];
        // Rank is judged against the largest row too: a row that is tiny beside the others
        // (1e-125 next to 1e2, found by tests/robustness.rs) is numerically zero.
        let largest2 = r
            .iter()
            .map(|row| dot(row, row))
            .fold(zero, |a, b| a.fmax(b));
        for k in 0..N {
            let Some((row, later)) = r.get_mut(k..).and_then(|rest| rest.split_first_mut()) else {
                return Err(SolveError::Shape { dof: N, cables: M });
            };
            let row_norm2 = dot(row, row);
            // x = row[k..], alpha = −sign(x_k)‖x‖ (the only square root of the step).
            let mut v = [zero; M];
            let mut xk = zero;
            for (i, (vi, xi)) in v.iter_mut().zip(row.iter()).enumerate() {
                if i >= k {
                    *vi = *xi;
                }
                if i == k {
                    xk = *xi;
                }
            }
            let xnorm2 = dot(&v, &v);
            if !(xnorm2 > T::RANK_TOL * T::RANK_TOL * row_norm2.fmax(largest2))
                || !(row_norm2 > zero)
            {
                return Err(SolveError::RankDeficient);
            }
            let xnorm = sqrt(xnorm2);
            let alpha = if xk >= zero { -xnorm } else { xnorm };
            if let Some(vk) = v.get_mut(k) {
                *vk -= alpha;
            }
            let vv = dot(&v, &v);
            // ‖v‖² ≤ 4‖x‖² overflows for rows near 1e154 although ‖x‖² does not (β = 0 made
            // H_k = I and a wrong kernel), and a subnormal ‖v‖² makes β = 2/‖v‖² infinite
            // (found by fuzz/fuzz_targets/core_solvers.rs).
            if !vv.is_finite() || vv < T::MIN_POSITIVE {
                return Err(SolveError::RankDeficient);
            }
            let beta = if vv > zero { T::of(2.0) / vv } else { zero };
            // The row itself becomes alpha·e_k (plus its untouched leading entries).
            for (i, ri) in row.iter_mut().enumerate() {
                if i == k {
                    *ri = alpha;
                } else if i > k {
                    *ri = zero;
                }
            }
            for other in later.iter_mut() {
                reflect(&v, beta, other);
            }
            if let (Some(slot), Some(b)) = (reflectors.get_mut(k), betas.get_mut(k)) {
                *slot = v;
                *b = beta;
            }
        }
        Ok(Self {
            reflectors,
            betas,
            r,
        })
    }

    /// `u ← Q u = H₀ H₁ … H_{N−1} u`.
    #[inline]
    fn apply_q(&self, u: &mut [T; M]) {
        for (v, beta) in self.reflectors.iter().zip(self.betas.iter()).rev() {
            reflect(v, *beta, u);
        }
    }

    /// The minimum-norm solution of `W f = w`.
    pub fn particular(&self, wrench: &SVector<T, N>) -> [T; M] {
        // Rᵀ y = w by forward substitution: y_i = (w_i − Σ_{k<i} R_ki y_k) / R_ii.
        let mut y = [T::zero(); M];
        for (i, (row, wi)) in self.r.iter().zip(wrench.iter()).enumerate() {
            let mut acc = *wi;
            let mut diag = T::one();
            for (k, (rki, yk)) in row.iter().zip(y.iter()).enumerate() {
                if k < i {
                    acc -= *rki * *yk;
                } else if k == i {
                    diag = *rki;
                }
            }
            if let Some(yi) = y.get_mut(i) {
                *yi = acc / diag;
            }
        }
        self.apply_q(&mut y);
        y
    }

    /// Column `N + t` of Q: the `t`-th orthonormal kernel vector (`t < M − N`).
    pub fn kernel_vector(&self, t: usize) -> [T; M] {
        let mut u = [T::zero(); M];
        if let Some(e) = u.get_mut(N + t) {
            *e = T::one();
        }
        self.apply_q(&mut u);
        u
    }
}

/// `f_p = W⁺ w` and an orthonormal basis of ker W (dimension `K = M − N`), in f64; see
/// [`Kernel::decompose`] for any precision.
pub fn decompose<const N: usize, const M: usize, const K: usize>(
    structure: &SMatrix<f64, N, M>,
    wrench: &SVector<f64, N>,
) -> Result<Kernel<M, K>, SolveError> {
    Kernel::decompose(structure, wrench)
}

impl<T: Real, const M: usize, const K: usize> Kernel<M, K, T> {
    /// `f_p = W⁺ w` and an orthonormal basis of ker W (dimension `K = M − N`).
    pub fn decompose<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
    ) -> Result<Self, SolveError> {
        if N + K != M {
            return Err(SolveError::Shape { dof: N, cables: M });
        }
        let qr = Factor::new(structure)?;
        let mut basis = [[T::zero(); M]; K];
        for (t, b) in basis.iter_mut().enumerate() {
            *b = qr.kernel_vector(t);
        }
        Ok(Kernel {
            particular: qr.particular(wrench),
            basis,
        })
    }
}
