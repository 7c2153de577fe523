//! The core tension solvers (`cdpr_core::solve`: kernel line, kernel polygon, the general
//! active-set solver (2 × 5), Sophia-3's explicit formula, force scaling, the Householder
//! kernel) on arbitrary f64 input — NaN,
//! infinities, subnormals, zeros and extreme magnitudes included.
//!
//! Input: a shape byte, an objective byte, then W (column-major), w and the bounds, each
//! number read by `cdpr_fuzz::Reader::f64`.
//!
//! Promises checked on every `Ok`:
//! * every tension is finite and `f_min ≤ f ≤ f_max` exactly (cables within the solver's
//!   tolerance are snapped onto the bound), and `active` says which bound each sits on;
//! * `0 ≤ s ≤ 1`, and `s = 1` without force scaling;
//! * `W f = s·w` within the solver's own tolerance (see `residual_ok`);
//! * the unscaled solve and the scaled solve agree when the full wrench is feasible;
//! * with `f_min ≥ 0` the explicit formula (eq 3) and the kernel-line minimum-norm solver
//!   give the same tensions.
//!
//! And on every input: invalid input (non-finite W or w, bad bounds, no solver for the
//! shape) is an error, never a result.

#![no_main]
// `!(x <= t)` is deliberate throughout: a NaN must fail every "small enough" test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use cdpr_core::nalgebra::{SMatrix, SVector};
use cdpr_core::solve::{
    self, Active, Bounds, FEAS_TOL, Objective, Solution, SolveError, kernel, line, sophia3_explicit,
};
use cdpr_fuzz::{Reader, kappa2, max_abs, pow2_above};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut r = Reader::new(data);
    let shape = r.byte();
    let objective = if r.bool() {
        Objective::MinSum
    } else {
        Objective::MinNorm
    };
    match shape % 11 {
        0 => problem::<2, 3, 1>(&mut r, objective),
        1 => problem::<2, 4, 2>(&mut r, objective),
        2 => problem::<3, 4, 1>(&mut r, objective),
        3 => problem::<1, 2, 1>(&mut r, objective),
        4 => problem::<1, 3, 2>(&mut r, objective),
        5 => problem::<3, 5, 2>(&mut r, objective),
        6 => problem::<4, 5, 1>(&mut r, objective),
        7 => explicit(&mut r),
        8 => no_solver::<2, 2>(&mut r, objective),
        9 => problem::<2, 5, 3>(&mut r, objective),
        _ => problem::<4, 6, 2>(&mut r, objective),
    }
});

fn read_bounds<const M: usize>(r: &mut Reader) -> Bounds<M> {
    let built = match r.byte() % 5 {
        0 => {
            let (lo, hi) = (r.f64(), r.f64());
            Bounds::uniform(lo, hi)
        }
        1 => Bounds::lower(r.f64()),
        2 => {
            let (lo, hi) = (r.f64s::<M>(), r.f64s::<M>());
            Bounds::new(SVector::from(lo), SVector::from(hi))
        }
        3 => {
            // The usual session bounds: f_min ≥ 0, f_max finite or +∞.
            let lo = r.f64().abs();
            let hi = if r.bool() {
                f64::INFINITY
            } else {
                lo + r.f64().abs()
            };
            Bounds::uniform(lo, hi)
        }
        // The fields are public: unvalidated bounds, which every solver must re-check.
        _ => {
            let (lo, hi) = (r.f64s::<M>(), r.f64s::<M>());
            return Bounds {
                min: SVector::from(lo),
                max: SVector::from(hi),
            };
        }
    };
    match built {
        Ok(b) => {
            assert!(
                b.validate().is_ok(),
                "a constructor accepted invalid bounds {b:?}"
            );
            b
        }
        // Rejected bounds are still handed to the solvers, which must reject them too.
        Err(_) => Bounds {
            min: SVector::repeat(f64::NAN),
            max: SVector::repeat(f64::NAN),
        },
    }
}

fn problem<const N: usize, const M: usize, const K: usize>(r: &mut Reader, objective: Objective) {
    let structure = SMatrix::<f64, N, M>::from_fn(|_, _| r.f64());
    let wrench = SVector::<f64, N>::from_fn(|_, _| r.f64());
    let bounds = read_bounds::<M>(r);
    let valid = solve::validate(&structure, &wrench, &bounds).is_ok();

    let full = solve::solve(&structure, &wrench, &bounds, objective);
    let scaled = solve::solve_scaled(&structure, &wrench, &bounds, objective);
    for (result, name) in [(&full, "solve"), (&scaled, "solve_scaled")] {
        if let Ok(sol) = result {
            assert!(valid, "{name} returned {sol:?} for invalid input");
            promises(&structure, &wrench, &bounds, sol, name);
        }
    }
    if let Ok(f) = &full {
        assert_eq!(f.scale, 1.0, "solve returned a scaled solution {f:?}");
        match &scaled {
            Ok(s) => assert_eq!(
                f.tensions, s.tensions,
                "solve and solve_scaled disagree on a feasible full wrench"
            ),
            Err(e) => panic!("solve found {f:?} but solve_scaled failed: {e:?}"),
        }
    }
    kernel_promises::<N, M, K>(&structure, &wrench);
}

fn no_solver<const N: usize, const M: usize>(r: &mut Reader, objective: Objective) {
    let structure = SMatrix::<f64, N, M>::from_fn(|_, _| r.f64());
    let wrench = SVector::<f64, N>::from_fn(|_, _| r.f64());
    let bounds = read_bounds::<M>(r);
    for result in [
        solve::solve(&structure, &wrench, &bounds, objective),
        solve::solve_scaled(&structure, &wrench, &bounds, objective),
    ] {
        assert!(
            matches!(result, Err(SolveError::Shape { .. })),
            "{N} × {M} has no solver, got {result:?}"
        );
    }
}

fn explicit(r: &mut Reader) {
    let structure = SMatrix::<f64, 2, 3>::from_fn(|_, _| r.f64());
    let wrench = SVector::<f64, 2>::from_fn(|_, _| r.f64());
    let f_min = SVector::<f64, 3>::from(if r.bool() {
        let v = r.f64();
        [v; 3]
    } else {
        r.f64s::<3>()
    });
    let bounds = Bounds {
        min: f_min,
        max: SVector::repeat(f64::INFINITY),
    };
    let valid = solve::validate(&structure, &wrench, &bounds).is_ok();
    let e = sophia3_explicit(&structure, &wrench, &f_min);
    if let Ok(sol) = &e {
        assert!(valid, "sophia3_explicit returned {sol:?} for invalid input");
        promises(&structure, &wrench, &bounds, sol, "sophia3_explicit");
        // Eq 3 is eq 2 without upper bound when f_min ≥ 0: the same tensions (to rounding,
        // on representable, well-conditioned problems: see `residual_ok`).
        if f_min.iter().all(|v| *v >= 0.0)
            && representable(structure.as_slice())
            && representable(wrench.as_slice())
            && representable(f_min.as_slice())
            && kappa2(&rows(
                &(structure / pow2_above(max_abs(structure.as_slice()))),
            )) < 1e6
            && let Ok(l) = line::solve(&structure, &wrench, &bounds, Objective::MinNorm)
        {
            let big = max_abs(l.tensions.as_slice())
                .max(max_abs(sol.tensions.as_slice()))
                .max(max_abs(f_min.as_slice()));
            let diff = max_abs((l.tensions - sol.tensions).as_slice());
            assert!(
                diff <= 1e-6 * big,
                "eq 3 gives {:?}, the kernel line {:?} (difference {diff:e})",
                sol.tensions,
                l.tensions
            );
        }
    }
    let _ = solve::solve_scaled(&structure, &wrench, &bounds, Objective::MinNorm);
}

/// The largest |f_min|, finite |f_max| (up to 1e6 times the rest) and |f_p|, as the
/// solvers size their tolerance (`solve::magnitude`).
fn magnitude<const M: usize>(bounds: &Bounds<M>, particular: &[f64]) -> f64 {
    let mut s = max_abs(bounds.min.as_slice()).max(max_abs(particular));
    let upper = bounds
        .max
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    s = s.max(upper.min(1e6 * s.max(1.0)));
    s
}

fn promises<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    wrench: &SVector<f64, N>,
    bounds: &Bounds<M>,
    sol: &Solution<M>,
    name: &str,
) {
    let f = &sol.tensions;
    assert!(
        sol.scale.is_finite() && (0.0..=1.0).contains(&sol.scale),
        "{name}: scale {} outside [0, 1]",
        sol.scale
    );
    for (i, ((t, a), (lo, hi))) in f
        .iter()
        .zip(sol.active.iter())
        .zip(bounds.min.iter().zip(bounds.max.iter()))
        .enumerate()
    {
        assert!(
            t.is_finite() && lo <= t && t <= hi,
            "{name}: tension {i} = {t} outside [{lo}, {hi}]"
        );
        let consistent = match a {
            Active::Lower => t == lo,
            Active::Upper => t == hi,
            Active::Free => lo < t && t < hi,
        };
        assert!(
            consistent,
            "{name}: cable {i} = {t} marked {a:?} in [{lo}, {hi}]"
        );
    }
    assert!(
        residual_ok(structure, wrench, bounds, f.as_slice(), sol.scale),
        "{name}: W f ≠ s·w: W = {structure:?}, w = {wrench:?}, bounds = {bounds:?}, solution {sol:?}"
    );
}

/// Whether every entry of W and w is zero or of a magnitude in [1e-60, 1e60]: then no
/// product of up to five of them (the 3 × 4 closed form's Cramer numerators) leaves the
/// normal range of f64, and `W f = s·w` can be promised to rounding. Outside it (subnormal
/// or extreme magnitudes) the solvers must still return a finite, in-bounds answer or an
/// error, but gradual underflow may cost all relative precision of a tiny particular
/// solution: with W = [3.4e38, −1] and w = 6.8e-251 the Householder product β·(v·y)
/// underflows and f_p comes out with the wrong sign (found by this target; f_p ≈ 1e-289,
/// no device is within 200 orders of magnitude of it).
fn representable(values: &[f64]) -> bool {
    values
        .iter()
        .all(|v| *v == 0.0 || (1e-60..=1e60).contains(&v.abs()))
}

/// `W f = s·w` row by row, within rounding and the solver's snapping.
///
/// W is scaled by a power of two so that its entries are ≤ 1 (exact, and no overflow in
/// W·f at W ≈ 1e300). Snapping moves a cable by at most the solver's tolerance
/// `FEAS_TOL · magnitude` of the wrench exerted, `s·w` (its particular solution is `s·f_p`:
/// finding 4 of docs/FUZZING.md; × 100 on the second pass of the scaled polygon solver; the
/// particular solution the closed forms use is at most twice the minimum-norm one, so × 4
/// covers it): `tol · Σ_j |W_ij|`. Rounding is allowed `max(1e-6, 1e3 ε κ²)` of the row's
/// size `Σ_j |W_ij f_j| + |s w_i|`, κ the condition number of W: the 2 × 4 kernel plane
/// solves through `W Wᵀ` and loses κ² ε, not κ ε (it refuses rows less than 3e-5 rad apart,
/// κ ≳ 7e4 after equilibration: finding 6 of docs/FUZZING.md; κ here is W's own, which rows
/// of different norms make larger; κ ≤ 1e2 on every device inside its workspace).
///
/// Every solver writes `f = f_p + N z` (or `f̃ + β h`); a Householder basis is known to `ε`
/// absolutely, so a large `z` carries an absolute error `~ε ‖f‖` onto every cable:
/// `10 M ε max|f| · Σ_j |W_ij|` more is allowed. The Householder shapes refuse an answer
/// whose `M ε max|f|` exceeds their tolerance (finding 5 of docs/FUZZING.md: tensions of
/// 1e11–1e19 N, where no bound test meant anything); the cofactor shapes are accurate cable
/// by cable.
fn residual_ok<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    wrench: &SVector<f64, N>,
    bounds: &Bounds<M>,
    f: &[f64],
    s: f64,
) -> bool {
    if !representable(structure.as_slice()) || !representable(wrench.as_slice()) {
        return true;
    }
    // The particular solution of the wrench exerted, s·w.
    let particular = kernel::Factor::new(structure)
        .map(|q| q.particular(wrench))
        .map(|p| p.iter().map(|v| s * v).collect::<Vec<f64>>())
        .unwrap_or_default();
    let solver_tol = FEAS_TOL * magnitude(bounds, &particular);
    let tol = 4.0 * 100.0 * solver_tol + 10.0 * M as f64 * f64::EPSILON * max_abs(f);
    let c = pow2_above(max_abs(structure.as_slice()));
    let rel = (1e3 * f64::EPSILON * kappa2(&rows(&(structure / c)))).max(1e-6);
    if !(rel < 1.0) {
        return true;
    }
    (0..N).all(|i| {
        let target = s * wrench[i] / c;
        let (mut exerted, mut size, mut row) = (0.0, target.abs(), 0.0);
        for j in 0..M {
            let a = structure[(i, j)] / c;
            exerted += a * f[j];
            size += (a * f[j]).abs();
            row += a.abs();
        }
        (exerted - target).abs() <= rel * size + tol * row + 1e-300
    })
}

/// W row by row.
fn rows<const N: usize, const M: usize>(w: &SMatrix<f64, N, M>) -> Vec<Vec<f64>> {
    w.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The Householder kernel: orthonormal basis of ker W and a particular solution.
fn kernel_promises<const N: usize, const M: usize, const K: usize>(
    structure: &SMatrix<f64, N, M>,
    wrench: &SVector<f64, N>,
) {
    let Ok(k) = kernel::decompose::<N, M, K>(structure, wrench) else {
        return;
    };
    if !(structure.iter().chain(wrench.iter()).all(|v| v.is_finite())) {
        return; // decompose trusts its caller (solve::validate) for finiteness
    }
    let c = pow2_above(max_abs(structure.as_slice()));
    for (a, u) in k.basis.iter().enumerate() {
        for (b, v) in k.basis.iter().enumerate() {
            let d: f64 = u.iter().zip(v.iter()).map(|(x, y)| x * y).sum();
            let want = if a == b { 1.0 } else { 0.0 };
            assert!(
                (d - want).abs() <= 1e-9,
                "kernel basis not orthonormal: <n{a}, n{b}> = {d} for W = {structure:?}"
            );
        }
        for i in 0..N {
            let wn: f64 = (0..M).map(|j| structure[(i, j)] / c * u[j]).sum();
            assert!(
                wn.abs() <= 1e-8,
                "kernel vector {a} not in ker W: (W n)_{i} = {wn:e} (scaled) for W = {structure:?}"
            );
        }
    }
    if k.particular.iter().all(|v| v.is_finite()) {
        assert!(
            residual_ok(
                structure,
                wrench,
                &Bounds {
                    min: SVector::zeros(),
                    max: SVector::repeat(f64::INFINITY),
                },
                &k.particular,
                1.0
            ),
            "W f_p ≠ w: W = {structure:?}, w = {wrench:?}, f_p = {:?}",
            k.particular
        );
    }
}
