//! Robustness of every input boundary against arbitrary input: the device and scenario
//! parsers, the CLI pose/wrench syntax and the core solvers never panic — they return an
//! error, or a result that keeps its promises. The property tests here run with every
//! `cargo test`; the libFuzzer targets of `fuzz/` (docs/FUZZING.md) search the same
//! boundaries far longer, and every bug they found has a regression test at the end of this
//! file.
//!
//! Never panicking is not enough: every `Ok` is checked against its promises (finite
//! kinematics, tensions within the bounds, `W f = s w`), and problems that are feasible by
//! construction (tensions drawn inside the bounds, the wrench they exert) must be solved, so
//! a solver that answered every input with an error would fail here.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use std::path::Path;

use cdpr_core::nalgebra::{SMatrix, SVector};
use cdpr_core::solve::kernel::{self, Kernel};
use cdpr_core::solve::{
    Bounds, Objective, Solution, SolveError, line, solve, solve_scaled, sophia3_explicit,
};
use cdpr_device::device::Device;
use proptest::prelude::*;

fn device_text(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("devices")
            .join(name),
    )
    .unwrap()
}

/// Any f64, NaN, infinities and subnormals included, often.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e3..1e3f64,
        1 => prop::num::f64::ANY,
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, f64::MIN_POSITIVE, 5e-324, f64::MAX, f64::MIN]),
    ]
}

/// The promises of a core solution: finite tensions within `[lo, hi]` (to the solvers'
/// tolerance, relative to the largest bound and tension), `0 ≤ s ≤ 1`, and `W f = s w` (∞-norm,
/// relative to `‖W‖ max|f| + ‖w‖`: no squares, so no overflow at 1e177).
fn keeps_promises<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
    lo: f64,
    hi: f64,
    s: &Solution<M>,
) -> Result<(), TestCaseError> {
    for t in s.tensions.iter() {
        prop_assert!(
            t.is_finite()
                && *t >= lo - 1e-9 * lo.abs().max(1.0)
                && *t <= hi + 1e-9 * hi.abs().max(1.0),
            "{N}×{M}: tension {t} outside [{lo}, {hi}]"
        );
    }
    prop_assert!((0.0..=1.0).contains(&s.scale), "{N}×{M}: scale {}", s.scale);
    let big = s
        .tensions
        .abs()
        .max()
        .max(lo.abs())
        .max(if hi.is_finite() { hi.abs() } else { 0.0 });
    let scale = w.abs().max() * big + f.abs().max();
    let residual = (w * s.tensions - f * s.scale).abs().max();
    prop_assert!(
        residual <= 1e-6 * scale.max(1.0),
        "{N}×{M}: residual {residual} (scale {scale})"
    );
    Ok(())
}

/// `σ_min / σ_max` of W (nalgebra's SVD, not the solvers' factorisations).
fn conditioning<const N: usize, const M: usize>(w: &SMatrix<f64, N, M>) -> f64 {
    let sv = nalgebra::DMatrix::from_column_slice(N, M, w.as_slice())
        .svd(false, false)
        .singular_values;
    sv.min() / sv.max()
}

/// A problem feasible by construction: every tension strictly inside `[lo, lo + span]`,
/// and the wrench they exert. The solvers must find tensions (the minimum norm and the
/// minimum sum no larger than these), and force scaling must not scale.
fn solves_feasible<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    inside: &[f64],
    lo: f64,
    span: f64,
) -> Result<(), TestCaseError> {
    let t = SVector::<f64, M>::from_iterator(inside.iter().map(|u| lo + span * u));
    let f = w * t;
    let b = Bounds::<M>::uniform(lo, lo + span).unwrap();
    // Nearly dependent rows are refused on purpose (RANK_TOL, GRAM_RANK_TOL = 3e-5); a
    // margin of 30 over the polygon's threshold.
    let refusable = conditioning(w) < 1e-3;
    for obj in [Objective::MinNorm, Objective::MinSum] {
        for scaled in [false, true] {
            let r = if scaled {
                solve_scaled(w, &f, &b, obj)
            } else {
                solve(w, &f, &b, obj)
            };
            match r {
                Ok(s) => {
                    keeps_promises(w, &f, lo, lo + span, &s)?;
                    prop_assert_eq!(s.scale, 1.0, "{}×{}: the full wrench is feasible", N, M);
                    let tol = 1e-9 * (t.norm() + 1.0);
                    match obj {
                        Objective::MinNorm => prop_assert!(
                            s.tensions.norm() <= t.norm() + tol,
                            "{N}×{M}: ‖f‖ {} above the feasible {}",
                            s.tensions.norm(),
                            t.norm()
                        ),
                        Objective::MinSum => prop_assert!(
                            s.tensions.sum() <= t.sum() + tol * M as f64,
                            "{N}×{M}: Σf {} above the feasible {}",
                            s.tensions.sum(),
                            t.sum()
                        ),
                    }
                }
                Err(SolveError::RankDeficient) if refusable => {}
                Err(e) => prop_assert!(
                    false,
                    "{N}×{M} {obj:?} (scaled {scaled}): {e} on a feasible problem, W = {w}, t = {t}"
                ),
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(common::seed::config(3000))]

    #[test]
    fn device_parser_never_panics_on_arbitrary_text(text in ".{0,400}") {
        let _ = Device::parse(&text, Path::new("fuzz.toml"));
    }

    /// Mutations of real device files: one byte range replaced by arbitrary text.
    #[test]
    fn device_parser_never_panics_on_mutated_files(
        which in prop::sample::select(vec!["sophia4.toml", "sophia3.toml", "shao-config1.toml", "wrist-cdwp.toml"]),
        at in 0.0..1.0f64, len in 0usize..12, with in ".{0,12}",
    ) {
        let text = device_text(which);
        let mut start = ((text.len() as f64) * at) as usize;
        while !text.is_char_boundary(start) { start -= 1; }
        let mut end = (start + len).min(text.len());
        while !text.is_char_boundary(end) { end -= 1; }
        let mutated = format!("{}{}{}", &text[..start], with, &text[end..]);
        if let Ok(d) = Device::parse(&mutated, Path::new("fuzz.toml")) {
            // Whatever parses must give finite kinematics at its workspace centre or a clean error.
            if let Ok(k) = d.model.kinematics(&d.workspace.centre()) {
                for (i, l) in k.lengths.iter().enumerate() {
                    let (b, p) = (k.base_points[i], k.platform_points[i]);
                    let dist = ((b[0] - p[0]).powi(2) + (b[1] - p[1]).powi(2) + (b[2] - p[2]).powi(2)).sqrt();
                    prop_assert!(l.is_finite() && *l > 0.0 && (l - dist).abs() <= 1e-12 * dist.max(1.0), "cable {i}: length {l}, points {dist} apart");
                    let n = k.directions[i].iter().map(|v| v * v).sum::<f64>().sqrt();
                    prop_assert!((n - 1.0).abs() < 1e-12, "cable {i}: direction of norm {n}");
                }
                prop_assert!(k.structure.iter().flatten().all(|v| v.is_finite()), "W {:?}", k.structure);
            }
        }
    }

    #[test]
    fn scenario_parser_never_panics(text in ".{0,300}", numbers in prop::collection::vec(any_f64(), 3)) {
        let device = Device::parse(&device_text("sophia4.toml"), Path::new("sophia4.toml")).unwrap();
        let _ = cdpr_device::Scenario::parse(&text, Path::new("fuzz.toml"), device.clone());
        let structured = format!(
            "name = \"f\"\ndevice = \"x\"\nseed = 1\nduration_s = {}\n[patient]\nimpairment = {}\nstiffness = {}\n[exercise]\nkind = \"centre_out\"\n",
            numbers[0], numbers[1], numbers[2]
        );
        let _ = cdpr_device::Scenario::parse(&structured, Path::new("fuzz.toml"), device);
    }

    #[test]
    fn pose_and_wrench_syntax_never_panics(text in ".{0,60}") {
        let d = Device::parse(&device_text("shao-config1.toml"), Path::new("shao.toml")).unwrap();
        if let Ok(q) = d.model.parse_pose(&text) {
            prop_assert!(q.iter().all(|v| v.is_finite()), "a parsed pose is finite: {q:?}");
            let _ = d.model.kinematics(&q);
        }
        let _ = d.model.parse_wrench(&text);
    }

    /// The core solvers on arbitrary numbers: an error, or tensions that keep every promise.
    #[test]
    fn core_solvers_never_panic_and_keep_their_promises(
        w in prop::collection::vec(any_f64(), 8), f in prop::collection::vec(any_f64(), 2),
        lo in any_f64(), hi in any_f64(), scaled: bool, min_sum: bool,
    ) {
        let wm = SMatrix::<f64, 2, 4>::from_column_slice(&w);
        let fv = SVector::<f64, 2>::from_column_slice(&f);
        let obj = if min_sum { Objective::MinSum } else { Objective::MinNorm };
        let Ok(b) = Bounds::<4>::uniform(lo, hi) else { return Ok(()) };
        let r = if scaled { solve_scaled(&wm, &fv, &b, obj) } else { solve(&wm, &fv, &b, obj) };
        if let Ok(s) = r {
            keeps_promises(&wm, &fv, lo, hi, &s)?;
        }
        // And the 3 × 4 and 2 × 3 shapes.
        let w34 = SMatrix::<f64, 3, 4>::from_iterator(w.iter().cycle().take(12).copied());
        let f3 = SVector::<f64, 3>::from_iterator(f.iter().cycle().take(3).copied());
        if let Ok(s) = solve(&w34, &f3, &b, obj) {
            keeps_promises(&w34, &f3, lo, hi, &s)?;
            prop_assert_eq!(s.scale, 1.0);
        }
        let w23 = SMatrix::<f64, 2, 3>::from_iterator(w.iter().take(6).copied());
        if let Ok(b3) = Bounds::<3>::uniform(lo, hi)
            && let Ok(s) = solve_scaled(&w23, &fv, &b3, obj)
        {
            keeps_promises(&w23, &fv, lo, hi, &s)?;
        }
    }

    /// Feasible by construction, for every shape: an answer, and the right kind of answer.
    #[test]
    fn core_solvers_solve_problems_feasible_by_construction(
        w in prop::collection::vec(-1e3..1e3f64, 12), inside in prop::collection::vec(0.02..0.98f64, 4),
        lo in prop_oneof![Just(0.0), 0.0..100.0f64], span in 1.0..1000.0f64,
    ) {
        solves_feasible(&SMatrix::<f64, 2, 4>::from_column_slice(&w[..8]), &inside, lo, span)?;
        solves_feasible(&SMatrix::<f64, 3, 4>::from_column_slice(&w), &inside, lo, span)?;
        solves_feasible(&SMatrix::<f64, 2, 3>::from_column_slice(&w[..6]), &inside[..3], lo, span)?;
    }
}

// ---------------------------------------------------------------------------------------
// Regressions found by the fuzz targets (fuzz/fuzz_targets/core_solvers.rs; the inputs are
// the minimised crash files, W given column by column).

/// `max_i |(W f − s·w)_i| / (Σ_j |W_ij f_j| + |s w_i|)`: the componentwise relative residual.
fn relative_residual<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
    t: &SVector<f64, M>,
    s: f64,
) -> f64 {
    (0..N)
        .map(|i| {
            let size: f64 =
                (0..M).map(|j| (w[(i, j)] * t[j]).abs()).sum::<f64>() + (s * f[i]).abs();
            ((w.row(i) * t)[0] - s * f[i]).abs() / size.max(f64::MIN_POSITIVE)
        })
        .fold(0.0, f64::max)
}

/// Eq 3 sized its snapping tolerance by the largest tension (1.9e18 N on a column of
/// 0.02), which swallowed cable 2's 1.5e7 N distance to its bound: cable 2 was snapped onto
/// f_min and W f was off by 2.6e15. Sized by f̃_i and f_min (as the kernel line) it agrees
/// with the kernel-line solver, as the module documents.
#[test]
fn explicit_formula_tolerance_is_sized_by_the_bounds_not_the_tensions() {
    let w = SMatrix::<f64, 2, 3>::from_column_slice(&[
        0.019321624289291007,
        -5.872761767629815e-21,
        -174770000.0,
        -174770000.0,
        -174770000.0,
        201060000.0,
    ]);
    let f = SVector::<f64, 2>::new(-9.267003526449027e-47, -14.068);
    let f_min = SVector::<f64, 3>::repeat(99830000.0);
    let e = sophia3_explicit(&w, &f, &f_min).unwrap();
    let l = line::solve(
        &w,
        &f,
        &Bounds::lower(99830000.0).unwrap(),
        Objective::MinNorm,
    )
    .unwrap();
    assert!(relative_residual(&w, &f, &e.tensions, 1.0) < 1e-9, "{e:?}");
    assert!(
        (e.tensions - l.tensions).abs().max() <= 1e-6 * l.tensions.abs().max(),
        "eq 3 {:?}, kernel line {:?}",
        e.tensions,
        l.tensions
    );
    assert!(
        e.tensions[1] > 1.1e8,
        "cable 2 is free, not at f_min: {e:?}"
    );
}

/// A row near 1e154: ‖x‖² is finite but the reflector's ‖v‖² ≤ 4‖x‖² overflowed, β became
/// 0, H = I, and the "kernel" e₂ was not in ker W — the solver returned f = [7.07, 0] for
/// W = [a, a], w = 10a (the answer is [5, 5]). Now such rows are refused.
#[test]
fn kernel_refuses_a_reflector_that_overflows() {
    let a = -6.677614145500822e153;
    let w = SMatrix::<f64, 1, 2>::from_column_slice(&[a, a]);
    let f = SVector::<f64, 1>::new(10.0 * a);
    let k: Result<Kernel<2, 1>, _> = kernel::decompose(&w, &f);
    assert_eq!(
        k.err(),
        Some(SolveError::RankDeficient),
        "the row must be refused"
    );
    // The solvers refuse it too, or (their 1 × 2 kernel line needs no reflector) answer
    // [5, 5] exactly as W f = w asks.
    let b = Bounds::uniform(0.0, 10.0).unwrap();
    for obj in [Objective::MinNorm, Objective::MinSum] {
        match solve(&w, &f, &b, obj) {
            Ok(s) => {
                assert!(relative_residual(&w, &f, &s.tensions, 1.0) < 1e-9, "{s:?}");
                if obj == Objective::MinNorm {
                    assert!(
                        (s.tensions - SVector::<f64, 2>::repeat(5.0)).amax() < 1e-9,
                        "{s:?}"
                    );
                }
            }
            Err(e) => assert_eq!(e, SolveError::RankDeficient, "{obj:?}"),
        }
    }
}

/// A subnormal row (‖W‖² = 9e-311): β = 2/‖v‖² was infinite and the kernel basis NaN/∞.
#[test]
fn kernel_refuses_a_subnormal_reflector() {
    let w = SMatrix::<f64, 1, 3>::from_column_slice(&[1e-310, -9.324401825809941e-156, 5e-324]);
    let k: Result<Kernel<3, 2>, _> = kernel::decompose(&w, &SVector::<f64, 1>::new(1e-300));
    assert_eq!(
        k.err(),
        Some(SolveError::RankDeficient),
        "the row must be refused"
    );
}

/// A 2 × 4 problem whose particular solution overflows (|w| = 2.2e304): the min-sum fast
/// path sized its tolerance by it, got ∞, and accepted every cable at its fixed bound 0,
/// which exerts nothing. Found by the property test above with a random seed.
#[test]
fn min_sum_refuses_a_wrench_whose_particular_solution_overflows() {
    let w = SMatrix::<f64, 2, 4>::from_column_slice(&[
        -386.1111618990126,
        -806.5024548173044,
        0.0,
        0.0,
        379.3121480013351,
        -837.7658564938213,
        0.0,
        0.0,
    ]);
    let f = SVector::<f64, 2>::new(2.18099929786226e304, 0.0);
    let b = Bounds::uniform(0.0, 0.0).unwrap();
    for obj in [Objective::MinNorm, Objective::MinSum] {
        for r in [solve(&w, &f, &b, obj), solve_scaled(&w, &f, &b, obj)] {
            match r {
                Ok(s) => assert!(
                    relative_residual(&w, &f, &s.tensions, s.scale) < 1e-9,
                    "{obj:?}: {s:?} does not exert the wrench"
                ),
                Err(e) => assert!(matches!(e, SolveError::Infeasible(_)), "{obj:?}: {e:?}"),
            }
        }
    }
}
