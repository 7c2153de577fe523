//! Sophia-3's explicit formula (eq 3 of the Sophia paper) equals the kernel-line
//! minimum-norm solver (eq 2 without upper bound) wherever the kernel is strictly positive,
//! and is refused (with its reason) where it is not.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_core::CableRobot;
use cdpr_core::planar::{Exit, Sophia3};
use cdpr_core::solve::{self, Bounds, Infeasibility, Objective, SolveError};
use nalgebra::SVector;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn explicit_formula_equals_kernel_line(
        ex in proptest::collection::vec(-0.08..0.08f64, 4),
        slider in (-0.3..-0.2f64, -0.3..-0.1f64, 0.1..0.3f64),
        mass in 0.2..3.0f64,
        tilt in 0.0..1.0f64,
        x in -0.6..0.6f64,
        y in -0.45..0.45f64,
        extra in proptest::collection::vec(-15.0..15.0f64, 2),
        f_min in proptest::collection::vec(0.0..5.0f64, 3),
    ) {
        let r = Sophia3::new(
            [
                Exit::Fixed { x: -0.45 + ex[0], y: 0.25 + ex[1] },
                Exit::Fixed { x: 0.45 + ex[2], y: 0.25 + ex[3] },
                Exit::Slider { y: slider.0, x_min: slider.1, x_max: slider.2 },
            ],
            mass,
            tilt,
        )
        .unwrap();
        let q = SVector::<f64, 2>::new(x, y);
        let Ok(k) = r.kinematics(&q) else { return Ok(()) };
        let w = r.holding_wrench(&q).unwrap() + SVector::<f64, 2>::from_column_slice(&extra);
        let f_min = SVector::<f64, 3>::from_column_slice(&f_min);
        let bounds = Bounds { min: f_min, max: SVector::repeat(f64::INFINITY) };
        let line = solve::solve(&k.structure, &w, &bounds, Objective::MinNorm);
        match solve::sophia3_explicit(&k.structure, &w, &f_min) {
            Ok(e) => {
                let l = line.expect("the explicit formula found tensions, the line solver did not");
                let rel = (e.tensions - l.tensions).amax() / l.tensions.amax();
                prop_assert!(rel < 1e-9, "eq 3 {:?} vs line {:?}", e.tensions, l.tensions);
                prop_assert_eq!(e.at_lower(), l.at_lower());
                prop_assert!((k.structure * e.tensions - w).norm() < 1e-9 * (1.0 + w.norm() + e.tensions.norm()));
            }
            Err(SolveError::Infeasible(Infeasibility::KernelNotPositive { .. })) => {
                // Outside the wrench-closure workspace: the line solver may still hold some
                // wrenches, but the kernel really is not one-signed.
                let ker = solve::kernel::decompose::<2, 3, 1>(&k.structure, &w).unwrap().basis[0];
                let pos = ker.iter().filter(|v| **v > 1e-12).count();
                let neg = ker.iter().filter(|v| **v < -1e-12).count();
                prop_assert!(pos < 3 && neg < 3, "kernel {ker:?} is one-signed");
            }
            Err(SolveError::RankDeficient) => {}
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}
