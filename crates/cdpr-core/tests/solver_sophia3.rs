//! Sophia-3's explicit formula (eq 3 of the Sophia paper) equals the kernel-line
//! minimum-norm solver (eq 2 without upper bound) wherever the kernel is strictly positive,
//! and is refused (with its reason) where it is not.
//!
//! Every case is counted by outcome and none is skipped silently: rank-deficient structure
//! matrices (a pose on the line through two exits) must stay below 0.1 % of the cases, and
//! both the solved and the refused branch must be well represented. The seed is fixed
//! (`tests/common/seed.rs`); a failing case is saved and replayed first.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use std::cell::RefCell;

use cdpr_core::CableRobot;
use cdpr_core::planar::{Exit, Sophia3};
use cdpr_core::solve::{self, Bounds, Infeasibility, Objective, SolveError};
use nalgebra::SVector;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

const CASES: u32 = 10_000;

#[derive(Default, Debug)]
struct Stats {
    cases: u64,
    /// The pose sits on an exit.
    no_kinematics: u64,
    /// Eq 3 solved (and agreed with the kernel line).
    solved: u64,
    /// Eq 3 refused: the kernel is not one-signed.
    kernel_not_positive: u64,
    rank_deficient: u64,
}

#[test]
fn explicit_formula_equals_kernel_line() {
    let strategy = (
        proptest::collection::vec(-0.08..0.08f64, 4),
        (-0.3..-0.2f64, -0.3..-0.1f64, 0.1..0.3f64),
        (0.2..3.0f64, 0.0..1.0f64),
        (-0.6..0.6f64, -0.45..0.45f64),
        proptest::collection::vec(-15.0..15.0f64, 2),
        proptest::collection::vec(0.0..5.0f64, 3),
    );
    let stats = RefCell::new(Stats::default());
    let config = Config {
        source_file: Some(file!()),
        test_name: Some("explicit_formula_equals_kernel_line"),
        ..common::seed::config(CASES)
    };
    let mut runner = TestRunner::new(config);
    let result = runner.run(
        &strategy,
        |(ex, slider, (mass, tilt), (x, y), extra, f_min)| {
            let mut st = stats.borrow_mut();
            st.cases += 1;
            let r = Sophia3::new(
                [
                    Exit::Fixed {
                        x: -0.45 + ex[0],
                        y: 0.25 + ex[1],
                    },
                    Exit::Fixed {
                        x: 0.45 + ex[2],
                        y: 0.25 + ex[3],
                    },
                    Exit::Slider {
                        y: slider.0,
                        x_min: slider.1,
                        x_max: slider.2,
                    },
                ],
                mass,
                tilt,
            )
            .unwrap();
            let q = SVector::<f64, 2>::new(x, y);
            let Ok(k) = r.kinematics(&q) else {
                st.no_kinematics += 1;
                return Ok(());
            };
            let w = r.holding_wrench(&q).unwrap() + SVector::<f64, 2>::from_column_slice(&extra);
            let f_min = SVector::<f64, 3>::from_column_slice(&f_min);
            let bounds = Bounds {
                min: f_min,
                max: SVector::repeat(f64::INFINITY),
            };
            let line = solve::solve(&k.structure, &w, &bounds, Objective::MinNorm);
            match solve::sophia3_explicit(&k.structure, &w, &f_min) {
                Ok(e) => {
                    st.solved += 1;
                    let l =
                        line.expect("the explicit formula found tensions, the line solver did not");
                    let rel = (e.tensions - l.tensions).amax() / l.tensions.amax();
                    prop_assert!(rel < 1e-9, "eq 3 {:?} vs line {:?}", e.tensions, l.tensions);
                    prop_assert_eq!(e.at_lower(), l.at_lower());
                    prop_assert!(
                        (k.structure * e.tensions - w).norm()
                            < 1e-9 * (1.0 + w.norm() + e.tensions.norm())
                    );
                }
                Err(SolveError::Infeasible(Infeasibility::KernelNotPositive { .. })) => {
                    st.kernel_not_positive += 1;
                    // Outside the wrench-closure workspace: the line solver may still hold
                    // some wrenches, but the kernel really is not one-signed.
                    let ker = solve::kernel::decompose::<2, 3, 1>(&k.structure, &w)
                        .unwrap()
                        .basis[0];
                    let pos = ker.iter().filter(|v| **v > 1e-12).count();
                    let neg = ker.iter().filter(|v| **v < -1e-12).count();
                    prop_assert!(pos < 3 && neg < 3, "kernel {ker:?} is one-signed");
                }
                Err(SolveError::RankDeficient) => {
                    st.rank_deficient += 1;
                    // Rank deficient means two columns (nearly) parallel: the line solver
                    // must refuse it too.
                    prop_assert_eq!(line.err(), Some(SolveError::RankDeficient));
                }
                Err(e) => prop_assert!(false, "unexpected error {e}"),
            }
            Ok(())
        },
    );
    let st = stats.into_inner();
    println!("sophia-3 eq 3 vs kernel line: {st:#?}");
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(st.cases >= u64::from(CASES));
    assert!(
        st.rank_deficient * 1000 <= st.cases,
        "rank-deficient cases: {st:?}"
    );
    assert!(st.no_kinematics * 1000 <= st.cases, "{st:?}");
    // Both branches well represented.
    assert!(st.solved * 10 >= st.cases, "too few solved cases: {st:?}");
    assert!(
        st.kernel_not_positive * 10 >= st.cases,
        "too few refused cases: {st:?}"
    );
}
