//! Unit tests of the tension solvers (the property tests against Clarabel live in the root
//! package, tests/solver_*.rs).

use nalgebra::{SMatrix, SVector, Vector2};

use super::*;

fn sophia4_w(x: f64, y: f64) -> SMatrix<f64, 2, 4> {
    let exits = [(-0.2, -0.3), (0.2, -0.3), (0.45, 0.3), (-0.45, 0.3)];
    let mut w = SMatrix::<f64, 2, 4>::zeros();
    for (mut col, (ex, ey)) in w.column_iter_mut().zip(exits) {
        let d = Vector2::new(ex - x, ey - y).normalize();
        col[0] = d.x;
        col[1] = d.y;
    }
    w
}

fn sophia3_w(x: f64, y: f64) -> SMatrix<f64, 2, 3> {
    let exits = [(-0.45, 0.25), (0.45, 0.25), (x.clamp(-0.2, 0.2), -0.25)];
    let mut w = SMatrix::<f64, 2, 3>::zeros();
    for (mut col, (ex, ey)) in w.column_iter_mut().zip(exits) {
        let d = Vector2::new(ex - x, ey - y).normalize();
        col[0] = d.x;
        col[1] = d.y;
    }
    w
}

#[test]
fn validation() -> Result<(), SolveError> {
    let w = sophia4_w(0.0, 0.0);
    let f = SVector::<f64, 2>::new(0.0, -5.0);
    let b = Bounds::<4>::uniform(1.0, 50.0)?;
    let mut bad = w;
    bad[(1, 2)] = f64::NAN;
    assert_eq!(
        solve(&bad, &f, &b, Objective::MinNorm),
        Err(SolveError::NonFinite {
            input: Input::Structure,
            index: 5
        })
    );
    let badf = SVector::<f64, 2>::new(f64::INFINITY, 0.0);
    assert!(matches!(
        solve(&w, &badf, &b, Objective::MinNorm),
        Err(SolveError::NonFinite {
            input: Input::Wrench,
            ..
        })
    ));
    assert_eq!(
        Bounds::<4>::uniform(2.0, 1.0),
        Err(SolveError::InvalidBounds { cable: 0 })
    );
    let mut bb = b;
    bb.min[3] = 60.0;
    assert_eq!(
        solve(&w, &f, &bb, Objective::MinSum),
        Err(SolveError::InvalidBounds { cable: 3 })
    );
    bb.min[3] = f64::NAN;
    assert!(matches!(
        solve_scaled(&w, &f, &bb, Objective::MinNorm),
        Err(SolveError::NonFinite { .. })
    ));
    let mut bu = b;
    bu.max[1] = f64::NEG_INFINITY;
    assert!(matches!(
        solve(&w, &f, &bu, Objective::MinNorm),
        Err(SolveError::NonFinite {
            input: Input::UpperBound,
            index: 1
        })
    ));
    // Rank deficient: all cables parallel.
    let par = SMatrix::<f64, 2, 4>::from_columns(&[
        Vector2::new(1.0, 0.0),
        Vector2::new(-1.0, 0.0),
        Vector2::new(1.0, 0.0),
        Vector2::new(-1.0, 0.0),
    ]);
    assert_eq!(
        solve(&par, &f, &b, Objective::MinNorm),
        Err(SolveError::RankDeficient)
    );
    // Shape.
    let sq = SMatrix::<f64, 2, 2>::identity();
    assert!(matches!(
        solve(&sq, &f, &Bounds::<2>::lower(0.0)?, Objective::MinNorm),
        Err(SolveError::Shape { dof: 2, cables: 2 })
    ));
    Ok(())
}

#[test]
fn kernel_is_orthonormal_and_particular_is_min_norm() -> Result<(), SolveError> {
    let w = sophia4_w(0.1, -0.05);
    let f = SVector::<f64, 2>::new(3.0, -5.0);
    let k: kernel::Kernel<4, 2> = kernel::decompose(&w, &f)?;
    let p = SVector::<f64, 4>::from(k.particular);
    assert!((w * p - f).norm() < 1e-14);
    let n0 = SVector::<f64, 4>::from(k.basis[0]);
    let n1 = SVector::<f64, 4>::from(k.basis[1]);
    assert!((w * n0).norm() < 1e-14 && (w * n1).norm() < 1e-14);
    assert!((n0.norm() - 1.0).abs() < 1e-14 && (n1.norm() - 1.0).abs() < 1e-14);
    assert!(n0.dot(&n1).abs() < 1e-14);
    assert!(p.dot(&n0).abs() < 1e-14 && p.dot(&n1).abs() < 1e-14);
    Ok(())
}

#[test]
fn sophia4_holds_gravity() -> Result<(), SolveError> {
    let w = sophia4_w(0.0, 0.0);
    let f = SVector::<f64, 2>::new(0.0, 5.0);
    let b = Bounds::<4>::uniform(1.0, 50.0)?;
    for obj in [Objective::MinNorm, Objective::MinSum] {
        let s = solve(&w, &f, &b, obj)?;
        assert!((w * s.tensions - f).norm() < 1e-12);
        assert!(s.tensions.iter().all(|t| (1.0..=50.0).contains(t)));
        assert_eq!(s.scale, 1.0);
    }
    Ok(())
}

#[test]
fn scaling_keeps_direction() -> Result<(), SolveError> {
    let w = sophia4_w(0.0, 0.1);
    let f = SVector::<f64, 2>::new(0.0, 500.0);
    let b = Bounds::<4>::uniform(1.0, 30.0)?;
    assert!(matches!(
        solve(&w, &f, &b, Objective::MinNorm),
        Err(SolveError::Infeasible(Infeasibility::BoundsConflict { .. }))
    ));
    let s = solve_scaled(&w, &f, &b, Objective::MinNorm)?;
    assert!(s.scale > 0.0 && s.scale < 1.0);
    assert!((w * s.tensions - f * s.scale).norm() < 1e-10);
    assert!(!s.at_upper().is_empty());
    // Slightly more is infeasible.
    assert!(solve(&w, &(f * (s.scale * (1.0 + 1e-6))), &b, Objective::MinNorm).is_err());
    assert!(solve(&w, &(f * (s.scale * (1.0 - 1e-6))), &b, Objective::MinNorm).is_ok());
    Ok(())
}

#[test]
fn sophia3_formula_matches_line() -> Result<(), SolveError> {
    let f_min = SVector::<f64, 3>::repeat(1.0);
    let b = Bounds::<3>::lower(1.0)?;
    for (x, y) in [(0.0, 0.0), (0.1, 0.05), (-0.2, -0.1), (0.3, 0.15)] {
        let w = sophia3_w(x, y);
        for f in [Vector2::new(0.0, -5.0), Vector2::new(2.0, 3.0)] {
            let e = sophia3_explicit(&w, &f, &f_min)?;
            let l = line::solve(&w, &f, &b, Objective::MinNorm)?;
            assert!((e.tensions - l.tensions).norm() < 1e-10 * (1.0 + l.tensions.norm()));
        }
    }
    // Outside the triangle the kernel is not positive.
    let w = sophia3_w(0.0, 0.6);
    assert!(matches!(
        sophia3_explicit(&w, &Vector2::new(0.0, -1.0), &f_min),
        Err(SolveError::Infeasible(
            Infeasibility::KernelNotPositive { .. }
        ))
    ));
    Ok(())
}

#[test]
fn line_infeasible_reports_reason() -> Result<(), SolveError> {
    // Outside the Sophia-3 triangle, pulling away from all exits is impossible.
    let w = sophia3_w(0.0, 0.6);
    let b = Bounds::<3>::uniform(1.0, 40.0)?;
    let r = solve(&w, &Vector2::new(0.0, 20.0), &b, Objective::MinNorm);
    assert!(matches!(
        r,
        Err(SolveError::Infeasible(Infeasibility::BoundsConflict { .. }))
    ));
    Ok(())
}
