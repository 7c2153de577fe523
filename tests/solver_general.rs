//! Property tests of the general tension solver (`cdpr_core::solve::general`) against the
//! Clarabel reference, 10 000 random cases per shape: 3 × 4 and 3 × 6 (spatial point mass
//! or planar rigid body), 6 × 7, 6 × 8 and 6 × 12 (spatial rigid bodies), with random
//! pulleys, poses, wrenches (the holding wrench plus a random extra) and bounds (with or
//! without f_max).
//!
//! Per case, for the general solver and for the dispatching `solve::solve` (which takes the
//! m = n + 1 and m = n + 2 specialisations for 3 × 4, 6 × 7 and 6 × 8):
//! * feasibility is classified with a margin `δ = 1e-6 × (largest bound)` (clearly
//!   feasible: still solvable with the bounds tightened by δ; clearly infeasible: still
//!   infeasible relaxed by δ; otherwise near the boundary, counted, the only cases that
//!   skip the comparison);
//! * clearly feasible ⇒ Clarabel solves it, the minimum-norm tensions equal Clarabel's QP
//!   within 1e-6 relative, the minimum sum equals Clarabel's LP optimum within 1e-6
//!   relative (and the tensions too unless the LP optimum is not unique: counted);
//! * clearly infeasible ⇒ Clarabel certifies infeasibility, and the core names the
//!   conflicting bounds: Clarabel confirms that those bounds alone (every other bound
//!   moved 1e3 × the problem's magnitude away) are still infeasible;
//! * every solution: `‖W f − s w‖ ≤ 1e-9 (‖W‖‖f‖ + ‖w‖)` and the bounds hold exactly;
//! * the general solver and the specialisations agree (feasibility, and tensions within
//!   1e-8 relative where the optimum is unique);
//! * force scaling, with and without a base load (`solve_scaled_on`: gravity held, the
//!   extra scaled): `s` equals Clarabel's `max s` LP within 1e-6, same classification;
//!   where the base alone cannot be held (Clarabel's QP says so) `solve_scaled_on` is an
//!   error by contract even if Clarabel's `max s` is positive (counted).
//!
//! Where Clarabel stops without an answer (its iteration limit) on a clearly feasible case,
//! the core's answers are checked by their KKT conditions instead; where Clarabel's
//! minimum-norm tensions differ by more than 1e-6 relative, the core's must satisfy their
//! KKT conditions and have a strictly smaller norm than Clarabel's (Clarabel's duality gap
//! of 1e-10 leaves its tensions uncertain along flat directions). Both counted, at most
//! 0.1 % each; the largest difference in the other cases is printed.
//! Skipped and counted: rank-deficient W, cases whose valid core tensions exceed 10⁴ × the
//! bounds (beyond Clarabel's accuracy without equilibration), and cases the core refuses as
//! borderline where Clarabel's tensions exceed 10³ × the bounds (the core's own rounding
//! check, `M ε max|f| ≤ tol`, refuses them by contract). Each skip class must stay
//! below 0.1 %, near-boundary cases below 1 %, and both outcomes must be well represented.
//! The largest QP step and simplex pivot counts seen are printed against their bound. The
//! seed is fixed; `SOLVER_PROPS_RANDOM=1` draws a fresh one.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::cell::RefCell;

use cdpr_core::CableRobot;
use cdpr_core::planar_body::PlanarBody;
use cdpr_core::point_mass::PointMass;
use cdpr_core::pose::Convention;
use cdpr_core::pulley::{Anchor, Pulley};
use cdpr_core::solve::general::{self, KernelSpace};
use cdpr_core::solve::{self, Bounds, Infeasibility, Objective, Solution, SolveError};
use cdpr_core::spatial_body::SpatialBody;
use cdpr_tension::reference::{Outcome, Problem, ReferenceSolver};
use nalgebra::{SMatrix, SVector, Vector2, Vector3};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRng, TestRunner};

const CASES: u32 = 10_000;
const MARGIN: f64 = 1e-6;
const REL: f64 = 1e-6;
const AGREE: f64 = 1e-8;
const RESIDUAL: f64 = 1e-9;
const EXTREME: f64 = 1e4;
/// Tensions beyond this many times the bounds are past the Householder path's rounding
/// check (`FEAS_TOL / (M ε)`: 3.8e3 for 12 cables) and refused as borderline.
const REFUSED: f64 = 1e3;

#[derive(Default, Debug)]
struct Stats {
    cases: u64,
    model_rejected: u64,
    rank_deficient: u64,
    extreme_tensions: u64,
    feasible: u64,
    infeasible: u64,
    near_boundary: u64,
    lp_degenerate: u64,
    certificates_confirmed: u64,
    fixed_cable: u64,
    borderline_verdicts: u64,
    specialisation_compared: u64,
    scaled_feasible: u64,
    scaled_partial: u64,
    scaled_infeasible: u64,
    scaled_near_boundary: u64,
    base_partial: u64,
    base_infeasible: u64,
    base_near_boundary: u64,
    base_unholdable: u64,
    reference_failed: u64,
    reference_failed_kkt_verified: u64,
    clarabel_imprecise: u64,
    clarabel_imprecise_max: f64,
    max_min_norm_difference: f64,
    clarabel_fallbacks: u64,
    max_qp_steps: usize,
    max_lp_pivots: usize,
}

struct Refs {
    solvers: Vec<(Problem, bool, ReferenceSolver)>,
}

impl Refs {
    fn new(n: usize, m: usize) -> Self {
        let mut solvers = Vec::new();
        for p in [Problem::MinNorm, Problem::MinSum, Problem::MaxScale] {
            for upper in [false, true] {
                solvers.push((p, upper, ReferenceSolver::new(n, m, p, upper).unwrap()));
            }
        }
        Self { solvers }
    }

    fn get(&mut self, p: Problem, upper: bool) -> &mut ReferenceSolver {
        &mut self
            .solvers
            .iter_mut()
            .find(|(q, u, _)| *q == p && *u == upper)
            .unwrap()
            .2
    }
}

fn magnitude<const M: usize>(b: &Bounds<M>) -> f64 {
    b.min
        .iter()
        .chain(b.max.iter().filter(|v| v.is_finite()))
        .fold(1e-3_f64, |m, v| m.max(v.abs()))
}

fn shifted<const M: usize>(b: &Bounds<M>, d: f64) -> Option<Bounds<M>> {
    let min = b.min.add_scalar(-d);
    let max = b.max.add_scalar(d);
    if min.iter().zip(max.iter()).any(|(l, h)| l > h) {
        None
    } else {
        Some(Bounds { min, max })
    }
}

fn inf_norm<const M: usize>(v: &SVector<f64, M>) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// Residual and bounds of a core solution of `W f = s·w` (`base + s·w`).
fn valid<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    base: &SVector<f64, N>,
    f: &SVector<f64, N>,
    b: &Bounds<M>,
    sol: &Solution<M>,
) -> Result<(), TestCaseError> {
    let t = &sol.tensions;
    let target = base + f * sol.scale;
    let res = (w * t - target).norm();
    let scale = w.norm() * t.norm() + target.norm();
    prop_assert!(
        res <= RESIDUAL * scale.max(1e-12),
        "residual {res:e} vs scale {scale:e}"
    );
    for ((x, lo), hi) in t.iter().zip(b.min.iter()).zip(b.max.iter()) {
        prop_assert!(
            *x >= *lo && *x <= *hi,
            "bound violated: {lo} <= {x} <= {hi}"
        );
    }
    prop_assert!((0.0..=1.0).contains(&sol.scale));
    Ok(())
}

/// The KKT conditions of a core answer, checked independently of the solvers: with `g` the
/// objective's gradient at f (`f` for the minimum norm, `1` for the minimum sum),
/// `g = Wᵀλ + Σ_active μ_i e_i` must have a solution (least squares, residual below 1e-9
/// relative) with `μ_i ≥ 0` at a lower bound and `μ_i ≤ 0` at an upper one (within 1e-9
/// relative).
fn kkt<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    sol: &Solution<M>,
    g: &SVector<f64, M>,
) -> bool {
    use cdpr_core::solve::Active;
    let active: Vec<usize> = (0..M).filter(|i| sol.active[*i] != Active::Free).collect();
    let mut a = nalgebra::DMatrix::<f64>::zeros(M, N + active.len());
    for i in 0..M {
        for r in 0..N {
            a[(i, r)] = w[(r, i)];
        }
    }
    for (c, i) in active.iter().enumerate() {
        a[(*i, N + c)] = 1.0;
    }
    let rhs = nalgebra::DVector::from_column_slice(g.as_slice());
    let Ok(x) = a.clone().svd(true, true).solve(&rhs, 1e-12) else {
        return false;
    };
    let scale = g.amax().max(1e-12);
    let residual = (&a * &x - &rhs).amax();
    let signs = active.iter().enumerate().all(|(c, i)| {
        let mu = x[N + c];
        match sol.active[*i] {
            Active::Lower => mu >= -1e-9 * scale,
            _ => mu <= 1e-9 * scale,
        }
    });
    residual <= 1e-9 * scale && signs
}

type Solver<const N: usize, const M: usize> = fn(
    &SMatrix<f64, N, M>,
    &SVector<f64, N>,
    &Bounds<M>,
    Objective,
) -> Result<Solution<M>, SolveError>;

/// (tight, relaxed): whether `run` still succeeds with the bounds tightened / relaxed by δ.
fn classify<const M: usize>(b: &Bounds<M>, run: impl Fn(&Bounds<M>) -> bool) -> (bool, bool) {
    let d = MARGIN * magnitude(b);
    let tight = shifted(b, -d).is_some_and(|t| run(&t));
    let relaxed = shifted(b, d).is_some_and(|r| run(&r));
    (tight, relaxed)
}

/// Clarabel confirms that the bounds named by the certificate alone are infeasible.
fn confirm<const N: usize, const M: usize>(
    refs: &mut Refs,
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
    b: &Bounds<M>,
    why: &Infeasibility,
) -> Result<bool, TestCaseError> {
    let Infeasibility::BoundsConflict { lower, upper } = *why else {
        return Ok(false);
    };
    prop_assert!(!(lower.is_empty() && upper.is_empty()), "empty certificate");
    let far = 1e3 * magnitude(b);
    let mut only = Bounds::<M> {
        min: SVector::repeat(-far),
        max: SVector::repeat(far),
    };
    for i in 0..M {
        if lower.contains(i) {
            only.min[i] = b.min[i];
        }
        if upper.contains(i) {
            prop_assert!(b.max[i].is_finite(), "certificate names an infinite f_max");
            only.max[i] = b.max[i];
        }
    }
    // The named bounds, relaxed by the margin, must still be infeasible.
    let relaxed = shifted(&only, MARGIN * magnitude(b)).unwrap();
    let r = refs
        .get(Problem::MinNorm, true)
        .solve_static(w, f, &relaxed);
    prop_assert!(
        matches!(r, Ok(Outcome::Infeasible)),
        "the certificate's bounds alone are feasible: lower {lower} upper {upper}: {r:?}"
    );
    Ok(true)
}

#[allow(clippy::too_many_arguments)]
fn check<const N: usize, const M: usize>(
    refs: &mut Refs,
    st: &mut Stats,
    w: &SMatrix<f64, N, M>,
    g: &SVector<f64, N>,
    e: &SVector<f64, N>,
    b: &Bounds<M>,
) -> Result<(), TestCaseError> {
    st.cases += 1;
    let f = g + e;
    let zero = SVector::<f64, N>::zeros();
    let upper = b.has_upper();
    let gen_solve: Solver<N, M> = general::solve;
    let norm = gen_solve(w, &f, b, Objective::MinNorm);
    if norm == Err(SolveError::RankDeficient) {
        st.rank_deficient += 1;
        return Ok(());
    }
    let sum = gen_solve(w, &f, b, Objective::MinSum);
    prop_assert_eq!(norm.is_ok(), sum.is_ok(), "{:?} {:?}", norm, sum);
    prop_assert!(norm != Err(SolveError::IterationLimit) && sum != Err(SolveError::IterationLimit));
    for s in [&norm, &sum].into_iter().flatten() {
        valid(w, &zero, &f, b, s)?;
        prop_assert_eq!(s.scale, 1.0);
    }
    // Work: the largest step and pivot counts.
    if let Ok(ks) = KernelSpace::new(w, &f, b) {
        for o in [Objective::MinNorm, Objective::MinSum] {
            if let Ok((_, effort)) = ks.optimize(b, 1.0, o, ks.tol) {
                st.max_qp_steps = st.max_qp_steps.max(effort.qp_steps);
                st.max_lp_pivots = st.max_lp_pivots.max(effort.lp_pivots);
            }
        }
        if let Ok((_, effort)) = ks.max_scale(b) {
            st.max_qp_steps = st.max_qp_steps.max(effort.qp_steps);
            st.max_lp_pivots = st.max_lp_pivots.max(effort.lp_pivots);
        }
    }
    if let Ok(n) = &norm
        && n.tensions.amax() > EXTREME * magnitude(b)
    {
        st.extreme_tensions += 1;
        return Ok(());
    }
    let (tight, relaxed) = classify(b, |bb| {
        general::solve(w, &f, bb, Objective::MinNorm).is_ok()
    });
    prop_assert!(!tight || norm.is_ok(), "feasible with tighter bounds only");
    prop_assert!(
        relaxed || norm.is_err(),
        "infeasible with looser bounds only"
    );

    // The dispatching solver (the specialisations for m = n + 1, n + 2) agrees.
    let d_norm = solve::solve(w, &f, b, Objective::MinNorm);
    let d_sum = solve::solve(w, &f, b, Objective::MinSum);
    if M <= N + 2 && (tight || !relaxed) {
        st.specialisation_compared += 1;
        prop_assert_eq!(
            d_norm.is_ok(),
            tight,
            "specialisation feasibility: {:?}",
            d_norm
        );
        prop_assert_eq!(d_sum.is_ok(), tight);
        if let (Ok(a), Ok(c)) = (&norm, &d_norm) {
            let rel = inf_norm(&(a.tensions - c.tensions)) / inf_norm(&c.tensions).max(1e-9);
            prop_assert!(
                rel <= AGREE,
                "min-norm: general {:?} specialised {:?}",
                a.tensions,
                c.tensions
            );
        }
        if let (Ok(a), Ok(c)) = (&sum, &d_sum) {
            let rel = (a.sum() - c.sum()).abs() / c.sum().abs().max(1e-9);
            prop_assert!(
                rel <= AGREE,
                "min-sum: general {} specialised {}",
                a.sum(),
                c.sum()
            );
        }
    } else if M > N + 2 {
        // The same function.
        prop_assert_eq!(&d_norm, &norm);
        prop_assert_eq!(&d_sum, &sum);
    }

    let qp = refs.get(Problem::MinNorm, upper).solve_static(w, &f, b);
    let lp = refs.get(Problem::MinSum, upper).solve_static(w, &f, b);
    let (qp, lp) = match (qp, lp) {
        (Ok(q), Ok(l)) => (q, l),
        (q, l) => {
            st.reference_failed += 1;
            if tight && let (Ok(cn), Ok(cs)) = (&norm, &sum) {
                // Clarabel stopped without an answer (its iteration limit) on a clearly
                // feasible case: the core's answers must then prove themselves optimal by
                // their KKT conditions.
                prop_assert!(
                    kkt(w, cn, &cn.tensions),
                    "min-norm KKT fails: {cn:?}, clarabel {q:?}"
                );
                prop_assert!(
                    kkt(w, cs, &SVector::repeat(1.0)),
                    "min-sum KKT fails: {cs:?}, clarabel {l:?}"
                );
                st.reference_failed_kkt_verified += 1;
                return Ok(());
            }
            prop_assert!(
                !tight && relaxed,
                "clarabel failed on a clear case: {q:?} {l:?}"
            );
            return Ok(());
        }
    };
    if tight {
        st.feasible += 1;
        let (Ok(cn), Ok(cs)) = (&norm, &sum) else {
            unreachable!()
        };
        let Outcome::Solved(rq) = &qp else {
            return Err(TestCaseError::fail(format!(
                "clarabel QP infeasible on a clearly feasible case: core {cn:?}"
            )));
        };
        let Outcome::Solved(rl) = &lp else {
            return Err(TestCaseError::fail(
                "clarabel LP infeasible, clearly feasible",
            ));
        };
        let rqv = SVector::<f64, M>::from_column_slice(&rq.tensions);
        let rel = inf_norm(&(cn.tensions - rqv)) / inf_norm(&rqv).max(1e-9);
        if rel > REL {
            // Clarabel stops at a duality gap of 1e-10 relative, which leaves its tensions
            // uncertain by about the square root of that along a flat direction of ½‖f‖². A
            // difference is accepted only if the core's answer proves itself optimal (KKT)
            // and is strictly better than Clarabel's; counted, and it must stay rare.
            let better = cn.tensions.norm_squared() < rqv.norm_squared();
            prop_assert!(
                better && kkt(w, cn, &cn.tensions),
                "min-norm differs: rel {rel:e}\ncore {:?}\nclarabel {:?}",
                cn.tensions,
                rqv
            );
            st.clarabel_imprecise += 1;
            st.clarabel_imprecise_max = st.clarabel_imprecise_max.max(rel);
        } else {
            st.max_min_norm_difference = st.max_min_norm_difference.max(rel);
        }
        prop_assert!(0.5 * cn.tensions.norm_squared() <= rq.objective * (1.0 + 1e-7) + 1e-12);
        let rlv = SVector::<f64, M>::from_column_slice(&rl.tensions);
        let obj_rel = (cs.sum() - rl.objective).abs() / rl.objective.abs().max(1e-9);
        prop_assert!(
            obj_rel <= REL,
            "min-sum objective differs: {} vs {} ({obj_rel:e})",
            cs.sum(),
            rl.objective
        );
        let rel = inf_norm(&(cs.tensions - rlv)) / inf_norm(&rlv).max(1e-9);
        if rel > REL {
            // A non-unique LP optimum: Clarabel's point must be a valid optimum too.
            let d = MARGIN * magnitude(b);
            let feas = rlv
                .iter()
                .zip(b.min.iter().zip(b.max.iter()))
                .all(|(x, (lo, hi))| *x >= lo - d && *x <= hi + d);
            let res = (w * rlv - f).norm() <= 1e-6 * (w.norm() * rlv.norm() + f.norm());
            prop_assert!(
                feas && res,
                "min-sum tensions differ and clarabel's point is not a valid optimum: rel {rel:e}\ncore {:?}\nclarabel {:?}",
                cs.tensions,
                rlv
            );
            st.lp_degenerate += 1;
        }
    } else if !relaxed {
        // Tensions far beyond the bounds (f_max = ∞, W nearly losing rank) that the core
        // refuses as borderline because its own rounding (M ε max|f|) would exceed the
        // tolerance, which Clarabel (without that check) returns: counted with the extremes.
        if let (Outcome::Solved(r), Err(SolveError::Infeasible(Infeasibility::Borderline))) =
            (&qp, &norm)
            && r.tensions.iter().fold(0.0_f64, |a, t| a.max(t.abs())) > REFUSED * magnitude(b)
        {
            st.extreme_tensions += 1;
            return Ok(());
        }
        st.infeasible += 1;
        prop_assert_eq!(
            &qp,
            &Outcome::Infeasible,
            "clarabel QP solved a clearly infeasible case"
        );
        prop_assert_eq!(
            &lp,
            &Outcome::Infeasible,
            "clarabel LP solved a clearly infeasible case"
        );
        for r in [&norm, &sum] {
            let Err(SolveError::Infeasible(why)) = r else {
                return Err(TestCaseError::fail(format!("core: {r:?}")));
            };
            match why {
                Infeasibility::BoundsConflict { .. } => {
                    if confirm(refs, w, &f, b, why)? {
                        st.certificates_confirmed += 1;
                    }
                }
                Infeasibility::FixedCable { .. } => st.fixed_cable += 1,
                _ => st.borderline_verdicts += 1,
            }
        }
    } else {
        st.near_boundary += 1;
    }

    // Force scaling of the whole wrench.
    let scaled = general::solve_scaled(w, &f, b, Objective::MinNorm);
    let scaled_sum = general::solve_scaled(w, &f, b, Objective::MinSum);
    prop_assert_eq!(
        scaled.is_ok(),
        scaled_sum.is_ok(),
        "{:?} {:?}",
        scaled,
        scaled_sum
    );
    for s in [&scaled, &scaled_sum].into_iter().flatten() {
        valid(w, &zero, &f, b, s)?;
    }
    if let (Ok(full), Ok(s)) = (&norm, &scaled) {
        prop_assert_eq!(s.scale, 1.0);
        prop_assert_eq!(s.tensions, full.tensions);
    }
    if let (Ok(a), Ok(c)) = (&scaled, &scaled_sum) {
        prop_assert!((a.scale - c.scale).abs() <= 1e-9, "{} {}", a.scale, c.scale);
    }
    let (tight, relaxed) = classify(b, |bb| {
        general::solve_scaled(w, &f, bb, Objective::MinNorm).is_ok()
    });
    match refs.get(Problem::MaxScale, upper).solve_static(w, &f, b) {
        Err(err) => {
            st.reference_failed += 1;
            prop_assert!(!tight && relaxed, "clarabel max-scale failed: {err}");
        }
        Ok(ms) if tight => {
            let Ok(cs) = &scaled else { unreachable!() };
            let Outcome::Solved(r) = &ms else {
                return Err(TestCaseError::fail(format!(
                    "clarabel max-scale infeasible, core s = {}",
                    cs.scale
                )));
            };
            prop_assert!(
                (cs.scale - r.scale).abs() <= REL,
                "scale differs: core {} clarabel {}",
                cs.scale,
                r.scale
            );
            if cs.scale < 1.0 {
                st.scaled_partial += 1;
            } else {
                st.scaled_feasible += 1;
            }
            if M <= N + 2 {
                let d = solve::solve_scaled(w, &f, b, Objective::MinNorm);
                prop_assert!(
                    d.as_ref().is_ok_and(|d| (d.scale - cs.scale).abs() <= 1e-9),
                    "specialisation scale {d:?} vs general {}",
                    cs.scale
                );
            }
        }
        Ok(ms) if !relaxed => {
            st.scaled_infeasible += 1;
            prop_assert!(
                matches!(scaled, Err(SolveError::Infeasible(_))),
                "{scaled:?}"
            );
            prop_assert_eq!(&ms, &Outcome::Infeasible);
        }
        Ok(_) => st.scaled_near_boundary += 1,
    }

    // Force scaling on a base load: gravity held, the extra scaled.
    let on = general::solve_scaled_on(w, g, e, b, Objective::MinNorm);
    if let Ok(s) = &on {
        valid(w, g, e, b, s)?;
    }
    let on_sum = general::solve_scaled_on(w, g, e, b, Objective::MinSum);
    prop_assert_eq!(on.is_ok(), on_sum.is_ok());
    if let Ok(s) = &on_sum {
        valid(w, g, e, b, s)?;
    }
    let (tight, relaxed) = classify(b, |bb| {
        general::solve_scaled_on(w, g, e, bb, Objective::MinNorm).is_ok()
    });
    match refs
        .get(Problem::MaxScale, upper)
        .solve_on_static(w, g, e, b)
    {
        Err(err) => {
            st.reference_failed += 1;
            prop_assert!(
                !tight && relaxed,
                "clarabel max-scale on a base failed: {err}"
            );
        }
        Ok(ms) if tight => {
            let Ok(cs) = &on else { unreachable!() };
            let Outcome::Solved(r) = &ms else {
                return Err(TestCaseError::fail(format!(
                    "clarabel max-scale on a base infeasible, core s = {}",
                    cs.scale
                )));
            };
            prop_assert!(
                (cs.scale - r.scale).abs() <= REL,
                "scale on a base differs: core {} clarabel {}",
                cs.scale,
                r.scale
            );
            if cs.scale < 1.0 {
                st.base_partial += 1;
            }
            if M <= N + 2 {
                let d = solve::solve_scaled_on(w, g, e, b, Objective::MinNorm);
                prop_assert!(
                    d.as_ref().is_ok_and(|d| (d.scale - cs.scale).abs() <= 1e-9),
                    "specialisation scale on a base {d:?} vs general {}",
                    cs.scale
                );
            }
        }
        Ok(ms) if !relaxed => {
            st.base_infeasible += 1;
            prop_assert!(matches!(on, Err(SolveError::Infeasible(_))), "{on:?}");
            if ms != Outcome::Infeasible {
                // The base is never scaled: if it cannot be held alone, that is the error,
                // even where a part of the extra would help (Clarabel's max s is then > 0).
                let alone = refs.get(Problem::MinNorm, upper).solve_static(w, g, b);
                prop_assert!(
                    matches!(alone, Ok(Outcome::Infeasible)),
                    "core: {on:?}, clarabel max s: {ms:?}, the base alone: {alone:?}"
                );
                st.base_unholdable += 1;
            }
        }
        Ok(_) => st.base_near_boundary += 1,
    }
    Ok(())
}

type Case<const N: usize, const M: usize> = (
    SMatrix<f64, N, M>,
    SVector<f64, N>,
    SVector<f64, N>,
    Bounds<M>,
);

fn run_shape<S, F, const N: usize, const M: usize>(name: &str, strategy: S, build: F)
where
    S: Strategy,
    F: Fn(&S::Value) -> Option<Case<N, M>>,
{
    let refs = RefCell::new(Refs::new(N, M));
    let stats = RefCell::new(Stats::default());
    let config = Config {
        cases: CASES,
        failure_persistence: None,
        max_shrink_iters: 2000,
        ..Config::default()
    };
    let mut runner = if std::env::var_os("SOLVER_PROPS_RANDOM").is_some() {
        TestRunner::new(config)
    } else {
        let rng = TestRng::deterministic_rng(config.rng_algorithm);
        TestRunner::new_with_rng(config, rng)
    };
    let result = runner.run(&strategy, |v| {
        let Some((w, g, e, b)) = build(&v) else {
            stats.borrow_mut().model_rejected += 1;
            return Ok(());
        };
        check(
            &mut refs.borrow_mut(),
            &mut stats.borrow_mut(),
            &w,
            &g,
            &e,
            &b,
        )
    });
    let mut st = stats.into_inner();
    st.clarabel_fallbacks = refs
        .borrow()
        .solvers
        .iter()
        .map(|(_, _, s)| s.fallbacks_used())
        .sum();
    println!(
        "{name}: {st:#?}\n{name}: step bound {} (QP steps and simplex pivots each)",
        general::step_limit(M)
    );
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    let compared = st.cases - st.rank_deficient - st.extreme_tensions;
    assert!(st.cases + st.model_rejected >= u64::from(CASES));
    assert!(
        st.model_rejected * 1000 <= u64::from(CASES),
        "{name}: model rejections"
    );
    assert!(
        st.rank_deficient * 1000 <= st.cases,
        "{name}: rank deficiency"
    );
    assert!(
        st.extreme_tensions * 1000 <= st.cases,
        "{name}: extreme tensions"
    );
    assert!(
        st.near_boundary * 100 <= compared,
        "{name}: near-boundary cases"
    );
    assert!(
        st.scaled_near_boundary * 100 <= compared,
        "{name}: near-boundary (scaled)"
    );
    assert!(
        st.base_near_boundary * 100 <= compared,
        "{name}: near-boundary (base)"
    );
    assert!(
        st.feasible * 10 >= compared,
        "{name}: too few feasible cases"
    );
    assert!(
        st.infeasible * 20 >= compared,
        "{name}: too few infeasible cases"
    );
    assert!(
        st.scaled_partial * 50 >= compared,
        "{name}: too few scaled cases"
    );
    assert!(
        st.base_partial * 50 >= compared,
        "{name}: too few scaled cases on a base"
    );
    // Nearly every clearly infeasible verdict names its bounds, confirmed by Clarabel.
    assert!(
        st.borderline_verdicts * 100 <= st.infeasible,
        "{name}: too many uncertified verdicts"
    );
    assert!(
        st.reference_failed_kkt_verified * 1000 <= st.cases,
        "{name}: clarabel failed too often"
    );
    assert!(
        st.clarabel_imprecise * 1000 <= st.cases,
        "{name}: clarabel imprecise too often"
    );
    assert!(st.max_qp_steps < general::step_limit(M));
    assert!(st.max_lp_pivots < general::step_limit(M));
}

/// Bounds: `f_min` in [1, 20] N, `f_max = f_min + [10, 500]` N, or none a quarter of the time.
fn bounds_strategy<const M: usize>() -> impl Strategy<Value = Bounds<M>> {
    (1.0..20.0f64, 10.0..500.0f64, 0..4u8).prop_map(|(lo, sp, up)| Bounds {
        min: SVector::repeat(lo),
        max: SVector::repeat(if up == 0 { f64::INFINITY } else { lo + sp }),
    })
}

/// Extra wrench: zero a quarter of the time, else forces up to `force` N and moments up to
/// `moment` N·m (rows ≥ 3 of a 6-row wrench; a planar body scales its row 2 itself).
fn extra<const N: usize>(force: f64, moment: f64) -> impl Strategy<Value = SVector<f64, N>> {
    (proptest::collection::vec(-1.0..1.0f64, N), 0..4u8).prop_map(move |(v, z)| {
        if z == 0 {
            SVector::zeros()
        } else {
            SVector::from_fn(|i, _| v[i] * if N == 6 && i >= 3 { moment } else { force })
        }
    })
}

/// A random point on the surface of the box `[−h, h]³` (one of its faces, uniformly).
fn on_box(u: [f64; 3], face: u8, h: f64) -> Vector3<f64> {
    let axis = usize::from(face % 3);
    let side = if face >= 3 { 1.0 } else { -1.0 };
    let mut p = Vector3::new(u[0] * h, u[1] * h, u[2] * h);
    p[axis] = side * h;
    p
}

/// An optional pulley (a third of the time) with a random axis and a 1–5 cm radius.
fn maybe_pulley(i: usize, p: Vector3<f64>, pick: u8, radius: f64, axis: [f64; 3]) -> Anchor<f64> {
    let a = Vector3::from(axis) - p;
    if pick == 0 && a.norm() > 0.1 {
        Anchor::with_pulley(p, Pulley::new(i, radius, a).unwrap())
    } else {
        Anchor::point(p)
    }
}

type AnchorSpec = ([f64; 3], u8, u8, f64, [f64; 3]);

fn anchor_spec() -> impl Strategy<Value = AnchorSpec> {
    (
        prop::array::uniform3(-1.0..1.0f64),
        0..6u8,
        0..3u8,
        0.01..0.05f64,
        prop::array::uniform3(-0.5..0.5f64),
    )
}

fn anchors_from<const M: usize>(spec: &[AnchorSpec], half: f64) -> [Anchor<f64>; M] {
    std::array::from_fn(|i| {
        let (u, face, pick, radius, axis) = spec[i];
        maybe_pulley(i, on_box(u, face, half), pick, radius, axis)
    })
}

/// 3 × M: a spatial point mass, or (`planar`) a planar rigid body, both from random
/// anchors; the pose is inside the frame.
fn three_dof<const M: usize>(
    planar: bool,
    spec: &[AnchorSpec],
    attach: &[[f64; 2]],
    (mass, q): (f64, [f64; 3]),
    e: &SVector<f64, 3>,
    b: &Bounds<M>,
) -> Option<Case<3, M>> {
    if planar {
        let anchors = std::array::from_fn(|i| {
            let (u, face, _, _, _) = spec[i];
            // The anchors on the square's edges, no pulleys (their axes would leave the plane).
            let mut p = on_box([u[0], u[1], 0.0], face % 2 + 3 * (face / 3), 1.0);
            p.z = 0.0;
            Anchor::point(p)
        });
        let attach =
            std::array::from_fn(|i| Vector2::new(0.15 * attach[i][0], 0.15 * attach[i][1]));
        let r = PlanarBody::<M>::new(
            anchors,
            attach,
            mass,
            Vector2::new(0.01, -0.02),
            Vector2::new(0.0, -9.81),
        )
        .ok()?;
        let q = SVector::<f64, 3>::new(0.5 * q[0], 0.5 * q[1], 0.6 * q[2]);
        let k = r.kinematics(&q).ok()?;
        // The third row is a moment (N·m): a tenth of the force's range.
        let e = SVector::<f64, 3>::new(e[0], e[1], 0.1 * e[2]);
        Some((k.structure, r.holding_wrench(&q).ok()?, e, *b))
    } else {
        let r = PointMass::<M>::new(anchors_from(spec, 1.0), mass, Vector3::new(0.0, 0.0, -9.81))
            .ok()?;
        let q = SVector::<f64, 3>::new(0.6 * q[0], 0.6 * q[1], 0.6 * q[2]);
        let k = r.kinematics(&q).ok()?;
        Some((k.structure, r.holding_wrench(&q).ok()?, *e, *b))
    }
}

/// The platform corner of each frame corner's cable in the structured designs: the lower
/// cables straight, the upper ones twisted, which closes the wrench set over the central
/// workspace (an untwisted or mirrored cube does not close it anywhere).
const TWIST: [usize; 8] = [0, 1, 2, 3, 5, 6, 7, 4];

/// A frame corner of the cube `[−h, h]³` (bit 0: x, bit 1: y, bit 2: z).
fn corner(i: usize, h: f64) -> Vector3<f64> {
    Vector3::new(
        if i & 1 == 0 { -h } else { h },
        if i & 2 == 0 { -h } else { h },
        if i & 4 == 0 { -h } else { h },
    )
}

/// 6 × M: a spatial rigid body. A quarter of the designs are random (anchors anywhere on
/// the frame's faces, attachments anywhere on the platform: mostly outside their
/// wrench-feasible workspace), the rest structured like the usual 8-cable frames: anchors at the cube's corners
/// (the first one left out for 7 cables; for 12, four more at the top edges' midpoints),
/// the upper cables twisted ([`TWIST`]), all perturbed.
fn six_dof<const M: usize>(
    structured: bool,
    spec: &[AnchorSpec],
    attach: &[[f64; 3]],
    (mass, conv, t, a): (f64, bool, [f64; 3], [f64; 3]),
    e: &SVector<f64, 6>,
    b: &Bounds<M>,
) -> Option<Case<6, M>> {
    let (anchors, attach) = if structured {
        let skip = usize::from(M == 7);
        let tops = [
            Vector3::new(0.0, -1.0, 1.0),
            Vector3::new(0.0, 1.0, 1.0),
            Vector3::new(-1.0, 0.0, 1.0),
            Vector3::new(1.0, 0.0, 1.0),
        ];
        let anchors: [Anchor<f64>; M] = std::array::from_fn(|i| {
            let (u, _, pick, radius, axis) = spec[i];
            let p = match tops.get((i + skip).wrapping_sub(8)) {
                Some(top) if i + skip >= 8 => *top,
                _ => corner(i + skip, 1.0),
            } + Vector3::from(u) * 0.15;
            maybe_pulley(i, p, pick, radius, axis)
        });
        let attach: [Vector3<f64>; M] = std::array::from_fn(|i| {
            let jitter = Vector3::from(attach[i]) * 0.03;
            if let Some(c) = TWIST.get(i + skip) {
                corner(*c, 0.15) + jitter
            } else {
                Vector3::from(attach[i]) * 0.15
            }
        });
        (anchors, attach)
    } else {
        (
            anchors_from(spec, 1.0),
            std::array::from_fn(|i| Vector3::from(attach[i]) * 0.15),
        )
    };
    let conv = if conv {
        Convention::FixedXyz
    } else {
        Convention::EulerXyz
    };
    let r = SpatialBody::<M>::new(
        anchors,
        attach,
        mass,
        Vector3::new(0.0, 0.0, -0.03),
        Vector3::new(0.0, 0.0, -9.81),
        conv,
    )
    .ok()?;
    let q = SVector::<f64, 6>::new(
        0.4 * t[0],
        0.4 * t[1],
        0.4 * t[2],
        0.5 * a[0],
        0.5 * a[1],
        0.5 * a[2],
    );
    let k = r.kinematics(&q).ok()?;
    Some((k.structure, r.holding_wrench(&q).ok()?, *e, *b))
}

macro_rules! three_dof_test {
    ($name:ident, $label:literal, $m:literal) => {
        #[test]
        fn $name() {
            let strategy = (
                any::<bool>(),
                proptest::collection::vec(anchor_spec(), $m),
                proptest::collection::vec(prop::array::uniform2(-1.0..1.0f64), $m),
                (0.5..10.0f64, prop::array::uniform3(-1.0..1.0f64)),
                extra::<3>(50.0, 5.0),
                bounds_strategy::<$m>(),
            );
            run_shape($label, strategy, |(planar, spec, attach, pose, e, b)| {
                three_dof::<$m>(*planar, spec, attach, *pose, e, b)
            });
        }
    };
}

macro_rules! six_dof_test {
    ($name:ident, $label:literal, $m:literal) => {
        #[test]
        fn $name() {
            let strategy = (
                0..4u8,
                proptest::collection::vec(anchor_spec(), $m),
                proptest::collection::vec(prop::array::uniform3(-1.0..1.0f64), $m),
                (
                    0.5..10.0f64,
                    any::<bool>(),
                    prop::array::uniform3(-1.0..1.0f64),
                    prop::array::uniform3(-1.0..1.0f64),
                ),
                extra::<6>(50.0, 5.0),
                bounds_strategy::<$m>(),
            );
            run_shape(
                $label,
                strategy,
                |(structured, spec, attach, pose, e, b)| {
                    six_dof::<$m>(*structured != 0, spec, attach, *pose, e, b)
                },
            );
        }
    };
}

three_dof_test!(general_3x4_equals_clarabel, "3x4", 4);
three_dof_test!(general_3x6_equals_clarabel, "3x6", 6);
six_dof_test!(general_6x7_equals_clarabel, "6x7", 7);
six_dof_test!(general_6x8_equals_clarabel, "6x8", 8);
six_dof_test!(general_6x12_equals_clarabel, "6x12", 12);
