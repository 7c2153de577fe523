//! The command line's pose and wrench syntax (`--pose`, `--wrench`:
//! `cdpr_device::device::parse_vector` through `Model::parse_pose`/`parse_wrench`), followed by
//! what `cdpr kinematics` and `cdpr solve` do with the parsed values.
//!
//! Input: byte 0 picks the device (`devices/*.toml`), byte 1 the `cdpr solve` options
//! (method, `--scale`, `--no-upper`, whether a wrench is given); the rest is UTF-8 text, the
//! pose up to the first newline and the wrench after it.
//!
//! Promises checked: a pose or wrench that parses has the device's length and finite SI
//! values; kinematics that succeed are finite; a feasible `cdpr solve` report has tensions
//! within `[f_min, f_max]` (exactly for the core methods, within Clarabel's tolerance for
//! `qp`/`lp`), `0 ≤ s ≤ 1`, and a finite residual, small beside the problem for the core
//! methods.

#![no_main]
// `!(x <= t)` is deliberate throughout: a NaN must fail every "small enough" test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{SMatrix, SVector};
use cdpr_core::solve::{FEAS_TOL, Scaling, kernel};
use cdpr_fuzz::{devices, kappa2, max_abs, pow2_above};
use libfuzzer_sys::fuzz_target;
use cdpr_device::device::Model;
use cdpr_tension::dispatch::{Dispatcher, Method};

/// `CDPR_FUZZ_CORE_ONLY=1` (set by `fuzz/run.sh ci`): the core methods only. Clarabel's
/// timers live in a `HashMap`, whose per-process random keys change the probe paths and so
/// the coverage libFuzzer sees: with the reference methods no run repeats, which CI needs.
fn core_only() -> bool {
    static CORE_ONLY: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *CORE_ONLY.get_or_init(|| std::env::var_os("CDPR_FUZZ_CORE_ONLY").is_some_and(|v| v == "1"))
}

fuzz_target!(|data: &[u8]| {
    let (Some(&which), Some(&opts), Some(rest)) = (data.first(), data.get(1), data.get(2..)) else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let d = &devices()[usize::from(which) % devices().len()];
    let (pose_text, wrench_text) = match text.split_once('\n') {
        Some((p, w)) => (p, Some(w)),
        None => (text, None),
    };
    // Both parsers see both strings: every input exercises the pose and the wrench syntax.
    for s in [Some(pose_text), wrench_text].into_iter().flatten() {
        for (what, n, parsed) in [
            ("pose", d.model.pose_coords().len(), d.model.parse_pose(s)),
            (
                "wrench",
                d.model.wrench_coords().len(),
                d.model.parse_wrench(s),
            ),
        ] {
            if let Ok(v) = parsed {
                assert!(
                    v.len() == n && v.iter().all(|x| x.is_finite()),
                    "{what} `{s}` parsed to {v:?} for {}",
                    d.name
                );
            }
        }
    }
    let Ok(q) = d.model.parse_pose(pose_text) else {
        return;
    };
    // `cdpr kinematics`.
    if let Ok(k) = d.model.kinematics(&q) {
        assert!(
            k.structure.iter().flatten().all(|v| v.is_finite())
                && k.lengths.iter().all(|v| v.is_finite())
                && k.gravity_wrench.iter().all(|v| v.is_finite()),
            "non-finite kinematics for {} at {q:?}: {k:?}",
            d.name
        );
    }
    // `cdpr solve`.
    let methods: &[Method] = if core_only() {
        &[Method::MinNorm, Method::MinSum]
    } else {
        &Method::ALL
    };
    let method = methods[usize::from(opts) % methods.len()];
    let scaling = if opts & 4 != 0 {
        Scaling::Largest
    } else {
        Scaling::Off
    };
    let f_min = d.tension.f_min;
    let f_max = if opts & 8 != 0 {
        f64::INFINITY
    } else {
        d.tension.f_max
    };
    let w = match wrench_text {
        Some(w) if opts & 16 == 0 => match d.model.parse_wrench(w) {
            Ok(v) => Some(v),
            Err(_) => return,
        },
        _ => None,
    };
    let mut dispatcher = Dispatcher::new();
    let Ok(report) =
        dispatcher.solve_model(&d.model, &q, w.as_deref(), f_min, f_max, method, scaling)
    else {
        return;
    };
    if !report.feasible {
        return;
    }
    let core = matches!(method, Method::MinNorm | Method::MinSum);
    // Open finding 7 of docs/FUZZING.md: with a wrench near 1e308 Clarabel's iterates
    // overflow and `lp`/`qp` report "feasible" tensions of −4e307 N. The reference methods
    // are checked on wrenches up to 1e100 only.
    if !core && w.as_deref().is_some_and(|w| !(max_abs(w) <= 1e100)) {
        return;
    }
    // Clarabel's tolerances are relative to the size of its iterates.
    let slack = if core {
        0.0
    } else {
        1e-6 * (1.0 + f_min.abs() + max_abs(&report.tensions))
    };
    assert!(
        report.tensions.len() == d.model.cables()
            && report
                .tensions
                .iter()
                .all(|f| f.is_finite() && f_min - slack <= *f && *f <= f_max + slack),
        "{} at {q:?}, wrench {w:?}: {method} tensions {:?} outside [{f_min}, {f_max}]",
        d.name,
        report.tensions
    );
    assert!(
        report.scale.is_finite() && (0.0..=1.0).contains(&report.scale),
        "scale {}",
        report.scale
    );
    // The residual ‖W f − s·w‖ beside the size of the problem, plus what snapping a cable
    // onto its bound within the core solvers' tolerance moves (FEAS_TOL × the largest
    // bound or tension; × 100 for the scaled polygon's second pass, × 4 for the closed
    // forms' particular solution).
    let Ok(k) = d.model.kinematics(&q) else {
        return;
    };
    let Some(wrench) = w.or_else(|| holding_wrench(&d.model, &q)) else {
        return;
    };
    let m = d.model.cables() as f64;
    let entries: Vec<f64> = k.structure.iter().flatten().copied().collect();
    let w_max = max_abs(&entries);
    // The solvers' tolerance counts the particular solution of the wrench exerted, s·W⁺w
    // (docs/FUZZING.md, finding 4: it was the full wrench's, also when s < 1).
    let f_p: Vec<f64> = particular(&d.model, &k.structure, &wrench)
        .unwrap_or_default()
        .iter()
        .map(|v| report.scale * v)
        .collect();
    let f_big = max_abs(&report.tensions)
        .max(f_min.abs())
        .max(max_abs(&f_p));
    let magnitude = f_big.max(if f_max.is_finite() {
        f_max.min(1e6 * f_big.max(1.0))
    } else {
        0.0
    });
    // The report's residual is a plain 2-norm: it overflows beyond ~1e150 (a wrench of
    // 1e300 N·m gives `residual inf`; noticed, harmless), so only moderate problems are
    // checked.
    if !(max_abs(&wrench) <= 1e100 && max_abs(&report.tensions) <= 1e100) {
        return;
    }
    let size = w_max * max_abs(&report.tensions) * m + max_abs(&wrench);
    // Snapping, and the rounding of f = f_p + N z on every cable (see core_solvers.rs).
    let snapping = m * w_max * (400.0 * FEAS_TOL * magnitude + 10.0 * m * f64::EPSILON * f_big);
    // Rounding, which the 2 × 4 closed form suffers as κ² ε (finding 6: it refuses rows
    // less than 3e-5 rad apart; κ here is W's own, larger when the rows' norms differ).
    let scale = pow2_above(w_max);
    let scaled: Vec<Vec<f64>> = k
        .structure
        .iter()
        .map(|r| r.iter().map(|v| v / scale).collect())
        .collect();
    let rel = (1e3 * f64::EPSILON * kappa2(&scaled)).max(1e-6);
    // The reference (Clarabel) methods promise no residual: an `AlmostSolved` answer is
    // reported feasible with its residual (0.15 N·m on a 1 N·m wrench at Shao's β = 90°,
    // found by this target), so only that residual's finiteness is checked for them.
    let allowed = if core {
        rel * size + snapping + 1e-300
    } else {
        f64::MAX
    };
    assert!(
        report.residual.is_finite() && report.residual <= allowed,
        "{} at {q:?}, wrench {wrench:?}: {method} residual {} (allowed {allowed:e}): tensions {:?}, scale {}, W = {:?}",
        d.name,
        report.residual,
        report.tensions,
        report.scale,
        k.structure
    );
});

/// The wrench `cdpr solve` uses without `--wrench` (`CableRobot::holding_wrench`).
fn holding_wrench(model: &Model, q: &[f64]) -> Option<Vec<f64>> {
    fn of<R: CableRobot<N, M>, const N: usize, const M: usize>(
        r: &R,
        q: &[f64],
    ) -> Option<Vec<f64>> {
        (q.len() == N)
            .then(|| {
                r.holding_wrench(&SVector::<f64, N>::from_column_slice(q))
                    .ok()
            })
            .flatten()
            .map(|w| w.iter().copied().collect())
    }
    match model {
        Model::Planar3(r) => of(r, q),
        Model::Planar4(r) => of(r, q),
        Model::Shao(r) => of(r, q),
        Model::Wrist(r) => of(r, q),
        Model::General(g) => cdpr_device::with_general!(g, r => of(r, q)),
    }
}

/// `W⁺ w` (the minimum-norm particular solution) for a device's W given row by row.
fn particular(model: &Model, structure: &[Vec<f64>], wrench: &[f64]) -> Option<Vec<f64>> {
    fn of<const N: usize, const M: usize>(s: &[Vec<f64>], w: &[f64]) -> Option<Vec<f64>> {
        if s.len() != N || w.len() != N || s.iter().any(|r| r.len() != M) {
            return None;
        }
        let structure = SMatrix::<f64, N, M>::from_fn(|i, j| s[i][j]);
        let q = kernel::Factor::new(&structure).ok()?;
        Some(
            q.particular(&SVector::<f64, N>::from_column_slice(w))
                .to_vec(),
        )
    }
    /// `of` for the shape of `_robot`.
    fn shaped<R: CableRobot<N, M>, const N: usize, const M: usize>(
        _robot: &R,
        s: &[Vec<f64>],
        w: &[f64],
    ) -> Option<Vec<f64>> {
        of::<N, M>(s, w)
    }
    match model {
        Model::Planar3(_) | Model::Wrist(_) => of::<2, 3>(structure, wrench),
        Model::Planar4(_) => of::<2, 4>(structure, wrench),
        Model::Shao(_) => of::<3, 4>(structure, wrench),
        Model::General(g) => cdpr_device::with_general!(g, r => shaped(r, structure, wrench)),
    }
}
