//! Property tests: the allocation-free core tension solvers against the Clarabel reference,
//! 10 000 random cases per device family (Sophia-4, Sophia-3, Shao, wrist).
//!
//! Each case draws design parameters, a pose (inside or outside the workspace), a wrench
//! (the holding wrench plus a random extra) and bounds (with or without `f_max`), then:
//!
//! * classifies feasibility with a margin: `δ = 1e-6 × (largest bound)`. The case is
//!   *clearly feasible* when the core solver still succeeds with the bounds tightened by δ,
//!   *clearly infeasible* when it still fails with them relaxed by δ, and *near the boundary*
//!   otherwise (counted, reported, and only those skip the comparison);
//! * clearly feasible ⇒ Clarabel solves it and the core minimum-norm tensions equal
//!   Clarabel's QP within 1e-6 relative; the core minimum sum equals Clarabel's LP optimum
//!   within 1e-6 relative, and the tensions too unless the LP optimum is not unique (then
//!   Clarabel's own point is verified optimal and distinct; counted as degenerate);
//! * clearly infeasible ⇒ Clarabel certifies infeasibility and the core reports a reason;
//! * every core solution: `‖W f − s w‖ < 1e-9 (‖W‖‖f‖ + ‖w‖)` and the bounds hold exactly;
//! * force scaling: the core `s` equals Clarabel's `max s` LP within 1e-6, with the same
//!   margin-based classification.
//!
//! Also skipped and counted (never silently): rank-deficient W, and poses where the core's
//! valid solution needs tensions above 10⁴ × the bounds (ill-conditioned, beyond Clarabel's
//! accuracy without equilibration). The run asserts each skip class stays below 1 % (0.1 %
//! for the last two). The seed is fixed; `SOLVER_PROPS_RANDOM=1` draws a fresh one.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use std::cell::RefCell;

use cdpr_core::CableRobot;
use cdpr_core::planar::{Exit, PlanarRobot};
use cdpr_core::shao::{ShaoExo, ShaoParams};
use cdpr_core::solve::{self, Bounds, Objective, Solution, SolveError};
use cdpr_core::wrist::{Wrist, WristParams};
use cdpr_tension::reference::{Outcome, Problem, ReferenceSolver};
use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRng, TestRunner};

const CASES: u32 = 10_000;
const MARGIN: f64 = 1e-6;
const REL: f64 = 1e-6;
const RESIDUAL: f64 = 1e-9;
const EXTREME: f64 = 1e4;

#[derive(Default, Debug)]
struct Stats {
    cases: u64,
    model_rejected: u64,
    rank_deficient: u64,
    feasible: u64,
    infeasible: u64,
    near_boundary: u64,
    lp_degenerate: u64,
    scaled_feasible: u64,
    scaled_partial: u64,
    scaled_infeasible: u64,
    scaled_near_boundary: u64,
    reference_failed: u64,
    clarabel_fallbacks: u64,
    extreme_tensions: u64,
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

/// Residual and bounds of a core solution.
fn valid<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
    b: &Bounds<M>,
    sol: &Solution<M>,
) -> Result<(), TestCaseError> {
    let t = &sol.tensions;
    let res = (w * t - f * sol.scale).norm();
    let scale = w.norm() * t.norm() + f.norm() * sol.scale;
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

fn classify<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
    b: &Bounds<M>,
    scaled: bool,
) -> (bool, bool) {
    let d = MARGIN * magnitude(b);
    let run = |bb: &Bounds<M>| {
        if scaled {
            solve::solve_scaled(w, f, bb, Objective::MinNorm).is_ok()
        } else {
            solve::solve(w, f, bb, Objective::MinNorm).is_ok()
        }
    };
    let tight = shifted(b, -d).is_some_and(|t| run(&t));
    let relaxed = shifted(b, d).is_some_and(|r| run(&r));
    (tight, relaxed)
}

fn check<const N: usize, const M: usize>(
    refs: &mut Refs,
    st: &mut Stats,
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
    b: &Bounds<M>,
) -> Result<(), TestCaseError> {
    st.cases += 1;
    let upper = b.has_upper();
    let norm = solve::solve(w, f, b, Objective::MinNorm);
    if norm == Err(SolveError::RankDeficient) {
        st.rank_deficient += 1;
        return Ok(());
    }
    let sum = solve::solve(w, f, b, Objective::MinSum);
    prop_assert_eq!(norm.is_ok(), sum.is_ok());
    for s in [&norm, &sum].into_iter().flatten() {
        valid(w, f, b, s)?;
        prop_assert_eq!(s.scale, 1.0);
    }
    // Poses where holding the wrench takes tensions 10⁴ times the bounds (a cable almost
    // through the joint axis, no upper bound) are beyond Clarabel's reach without
    // equilibration; the core result was validated above, the comparison is skipped and
    // counted.
    if let Ok(n) = &norm
        && n.tensions.amax() > EXTREME * magnitude(b)
    {
        st.extreme_tensions += 1;
        return Ok(());
    }
    let (tight, relaxed) = classify(w, f, b, false);
    prop_assert!(!tight || norm.is_ok(), "feasible with tighter bounds only");
    prop_assert!(
        relaxed || norm.is_err(),
        "infeasible with looser bounds only"
    );

    let qp = refs.get(Problem::MinNorm, upper).solve_static(w, f, b);
    let lp = refs.get(Problem::MinSum, upper).solve_static(w, f, b);
    let (qp, lp) = match (qp, lp) {
        (Ok(q), Ok(l)) => (q, l),
        (q, l) => {
            // Only acceptable near the boundary (reported).
            st.reference_failed += 1;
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
        prop_assert!(
            rel <= REL,
            "min-norm differs: rel {rel:e}\ncore {:?}\nclarabel {:?}",
            cn.tensions,
            rqv
        );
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
            // Non-unique LP optimum: Clarabel's point must itself be feasible and optimal,
            // and distinct from the core's vertex.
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
        // Minimum norm really is the smallest: never above Clarabel's objective.
        prop_assert!(0.5 * cn.tensions.norm_squared() <= rq.objective * (1.0 + 1e-7) + 1e-12);
    } else if !relaxed {
        st.infeasible += 1;
        prop_assert!(
            matches!(norm, Err(SolveError::Infeasible(_))),
            "core: {norm:?}"
        );
        prop_assert!(matches!(sum, Err(SolveError::Infeasible(_))));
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
    } else {
        st.near_boundary += 1;
    }

    // Force scaling.
    let scaled = solve::solve_scaled(w, f, b, Objective::MinNorm);
    if let Ok(s) = &scaled {
        valid(w, f, b, s)?;
        if let Ok(full) = &norm {
            prop_assert_eq!(s.scale, 1.0);
            prop_assert_eq!(s.tensions, full.tensions);
        }
    }
    let scaled_sum = solve::solve_scaled(w, f, b, Objective::MinSum);
    prop_assert_eq!(scaled.is_ok(), scaled_sum.is_ok());
    if let (Ok(a), Ok(c)) = (&scaled, &scaled_sum) {
        valid(w, f, b, c)?;
        prop_assert_eq!(a.scale, c.scale);
    }
    let (tight, relaxed) = classify(w, f, b, true);
    let ms = match refs.get(Problem::MaxScale, upper).solve_static(w, f, b) {
        Ok(o) => o,
        Err(e) => {
            st.reference_failed += 1;
            prop_assert!(!tight && relaxed, "clarabel max-scale failed: {e}");
            return Ok(());
        }
    };
    if tight {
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
    } else if !relaxed {
        st.scaled_infeasible += 1;
        prop_assert!(matches!(scaled, Err(SolveError::Infeasible(_))));
        prop_assert_eq!(&ms, &Outcome::Infeasible);
    } else {
        st.scaled_near_boundary += 1;
    }
    Ok(())
}

fn bounds_strategy<const M: usize>(
    fmin: (f64, f64),
    span: (f64, f64),
) -> impl Strategy<Value = Bounds<M>> {
    (fmin.0..fmin.1, span.0..span.1, any::<bool>()).prop_map(|(lo, sp, up)| Bounds {
        min: SVector::repeat(lo),
        max: SVector::repeat(if up { lo + sp } else { f64::INFINITY }),
    })
}

/// Extra wrench: zero a quarter of the time (pure holding), otherwise random.
fn extra<const N: usize>(size: f64) -> impl Strategy<Value = SVector<f64, N>> {
    (proptest::collection::vec(-size..size, N), 0..4u8).prop_map(|(v, z)| {
        if z == 0 {
            SVector::zeros()
        } else {
            SVector::from_column_slice(&v)
        }
    })
}

fn run_family<S, F, const N: usize, const M: usize>(name: &str, strategy: S, build: F)
where
    S: Strategy,
    F: Fn(&S::Value) -> Option<(SMatrix<f64, N, M>, SVector<f64, N>, Bounds<M>)>,
{
    let refs = RefCell::new(Refs::new(N, M));
    let stats = RefCell::new(Stats::default());
    // A fixed seed: the printed statistics are reproducible run to run.
    let config = Config {
        cases: CASES,
        failure_persistence: None,
        max_shrink_iters: 2000,
        ..Config::default()
    };
    // SOLVER_PROPS_RANDOM=1 draws a fresh seed instead (for stress runs).
    let mut runner = if std::env::var_os("SOLVER_PROPS_RANDOM").is_some() {
        TestRunner::new(config)
    } else {
        let rng = TestRng::deterministic_rng(config.rng_algorithm);
        TestRunner::new_with_rng(config, rng)
    };
    let result = runner.run(&strategy, |v| {
        let Some((w, f, b)) = build(&v) else {
            stats.borrow_mut().model_rejected += 1;
            return Ok(());
        };
        check(&mut refs.borrow_mut(), &mut stats.borrow_mut(), &w, &f, &b)
    });
    let mut st = stats.into_inner();
    st.clarabel_fallbacks = refs
        .borrow()
        .solvers
        .iter()
        .map(|(_, _, s)| s.fallbacks_used())
        .sum();
    println!("{name}: {st:#?}");
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    let compared = st.cases - st.rank_deficient;
    assert!(st.cases + st.model_rejected >= u64::from(CASES));
    // Honest skipping: only a small fraction may sit within the margin of the boundary.
    assert!(
        st.near_boundary * 100 <= compared,
        "{name}: too many near-boundary cases"
    );
    assert!(
        st.scaled_near_boundary * 100 <= compared,
        "{name}: too many near-boundary cases (scaled)"
    );
    assert!(
        st.rank_deficient * 1000 <= st.cases,
        "{name}: rank deficiency"
    );
    assert!(
        st.extreme_tensions * 1000 <= st.cases,
        "{name}: extreme tensions"
    );
    assert!(st.model_rejected * 1000 <= u64::from(CASES));
    // Both outcomes must be well represented.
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
}

#[test]
fn sophia4_core_equals_clarabel() {
    let exits = (
        proptest::collection::vec(-0.08..0.08f64, 8),
        0.2..3.0f64,
        0.0..1.0f64,
    );
    let pose = (-0.6..0.6f64, -0.45..0.45f64);
    let strategy = (
        exits,
        pose,
        extra::<2>(15.0),
        bounds_strategy::<4>((0.2, 5.0), (2.0, 60.0)),
    );
    run_family("sophia-4", strategy, |(d, (x, y), e, b)| {
        let (ex, mass, tilt) = d;
        let nominal = [(-0.2, -0.3), (0.2, -0.3), (0.45, 0.3), (-0.45, 0.3)];
        let mut exits = [Exit::Fixed { x: 0.0, y: 0.0 }; 4];
        for (i, (nx, ny)) in nominal.iter().enumerate() {
            exits[i] = Exit::Fixed {
                x: nx + ex[2 * i],
                y: ny + ex[2 * i + 1],
            };
        }
        let r = PlanarRobot::new(exits, *mass, *tilt).ok()?;
        let q = SVector::<f64, 2>::new(*x, *y);
        let k = r.kinematics(&q).ok()?;
        Some((k.structure, r.holding_wrench(&q).ok()? + e, *b))
    });
}

#[test]
fn sophia3_core_equals_clarabel() {
    let design = (
        proptest::collection::vec(-0.08..0.08f64, 4),
        (-0.3..-0.2f64, -0.3..-0.1f64, 0.1..0.3f64),
        0.2..3.0f64,
        0.0..1.0f64,
    );
    let pose = (-0.6..0.6f64, -0.45..0.45f64);
    let strategy = (
        design,
        pose,
        extra::<2>(15.0),
        bounds_strategy::<3>((0.2, 5.0), (2.0, 60.0)),
    );
    run_family("sophia-3", strategy, |(d, (x, y), e, b)| {
        let (ex, (sy, x_min, x_max), mass, tilt) = d;
        let exits = [
            Exit::Fixed {
                x: -0.45 + ex[0],
                y: 0.25 + ex[1],
            },
            Exit::Fixed {
                x: 0.45 + ex[2],
                y: 0.25 + ex[3],
            },
            Exit::Slider {
                y: *sy,
                x_min: *x_min,
                x_max: *x_max,
            },
        ];
        let r = PlanarRobot::new(exits, *mass, *tilt).ok()?;
        let q = SVector::<f64, 2>::new(*x, *y);
        let k = r.kinematics(&q).ok()?;
        Some((k.structure, r.holding_wrench(&q).ok()? + e, *b))
    });
}

#[test]
fn shao_core_equals_clarabel() {
    let deg = std::f64::consts::PI / 180.0;
    let design = (
        (0.6..1.4f64, 0.15..0.45f64, 0.6..1.4f64),
        (70.0..130.0f64, 0.0..40.0f64, 60.0..120.0f64, 60.0..120.0f64),
        (0.0..45.0f64, 0.0..45.0f64, 0.5..2.0f64),
    );
    let pose = (-80.0..80.0f64, -80.0..80.0f64, -20.0..20.0f64);
    let strategy = (
        design,
        pose,
        extra::<3>(1.0),
        bounds_strategy::<4>((0.05, 1.0), (1.0, 20.0)),
    );
    run_family("shao", strategy, move |(d, (a, bt, g), e, b)| {
        let ((rr, r, h), (e1, e2, e3, e4), (theta, phi, load)) = d;
        let exo = ShaoExo::new(ShaoParams {
            base_radius: *rr,
            cuff_radius: *r,
            cuff_distance: *h,
            e1: e1 * deg,
            e2: e2 * deg,
            e3: e3 * deg,
            e4: e4 * deg,
            theta: theta * deg,
            phi: phi * deg,
            load: *load,
        })
        .ok()?;
        let q = SVector::<f64, 3>::new(a * deg, bt * deg, g * deg);
        let k = exo.kinematics(&q).ok()?;
        Some((k.structure, exo.holding_wrench(&q).ok()? + e, *b))
    });
}

#[test]
fn wrist_core_equals_clarabel() {
    let deg = std::f64::consts::PI / 180.0;
    let design = (
        (0.02..0.04f64, 0.03..0.05f64, 0.08..0.16f64, 0.01..0.03f64),
        (0.0..1.0f64, 0.0..0.1f64),
        proptest::collection::vec(-1.0..1.0f64, 3),
    );
    let pose = (-80.0..80.0f64, -80.0..80.0f64);
    let strategy = (
        design,
        pose,
        extra::<2>(1.0),
        bounds_strategy::<3>((1.0, 10.0), (10.0, 300.0)),
    );
    run_family("wrist", strategy, move |(d, (tx, ty), e, b)| {
        let ((ra, rb, h, hb), (mass, com), g) = d;
        let wr = Wrist::new(WristParams {
            ra: *ra,
            rb: *rb,
            h: *h,
            hb: *hb,
            load_mass: *mass,
            load_com: *com,
            gravity_dir: [g[0], g[1], g[2] - 1.5],
        })
        .ok()?;
        let q = SVector::<f64, 2>::new(tx * deg, ty * deg);
        let k = wr.kinematics(&q).ok()?;
        Some((k.structure, wr.holding_wrench(&q).ok()? + e, *b))
    });
}
