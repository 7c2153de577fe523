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

/// A deterministic stream of numbers in [0, 1) (xorshift), for sweeps without a dependency.
struct Stream(u64);

impl Stream {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The base-load force scaling against its definition: `base + s·w` is held with the largest
/// s (a little more is infeasible, a little less feasible), the base itself is not scaled,
/// and an unholdable base is an error.
#[test]
fn scaling_on_a_base_load_is_exact() -> Result<(), SolveError> {
    let b4 = Bounds::<4>::uniform(5.0, 87.0)?;
    let b3 = Bounds::<3>::uniform(2.0, 60.0)?;
    let mut r = Stream(0x2545_f491_4f6c_dd1d);
    let (mut scaled, mut checked) = (0, 0);
    for _ in 0..400 {
        let (x, y) = (0.4 * r.next() - 0.2, 0.3 * r.next() - 0.15);
        let base = Vector2::new(0.0, 40.0 * r.next() - 20.0);
        let a = core::f64::consts::TAU * r.next();
        let push = Vector2::new(a.cos(), a.sin()) * (600.0 * r.next());
        let w4 = sophia4_w(x, y);
        let w3 = sophia3_w(x, y);
        for obj in [Objective::MinNorm, Objective::MinSum] {
            let cases = [
                (
                    check_on(&w4, &base, &push, &b4, obj),
                    solve(&w4, &base, &b4, obj).is_ok(),
                ),
                (
                    check_on(&w3, &base, &push, &b3, obj),
                    solve(&w3, &base, &b3, obj).is_ok(),
                ),
            ];
            for (res, base_holds) in cases {
                match res {
                    Ok(s) => {
                        assert!(base_holds, "a result although the base cannot be held");
                        checked += 1;
                        if s < 1.0 {
                            scaled += 1;
                        }
                    }
                    Err(e) => assert!(!base_holds, "base holdable, yet {e}"),
                }
            }
        }
    }
    assert!(
        checked > 1000 && scaled > 300,
        "{checked} checked, {scaled} scaled"
    );
    Ok(())
}

/// `solve_scaled_on` for one case: the residual and bounds of its result, and that s is the
/// largest by probing 1e-6 above and below; returns s.
fn check_on<const M: usize>(
    w: &SMatrix<f64, 2, M>,
    base: &Vector2<f64>,
    push: &Vector2<f64>,
    b: &Bounds<M>,
    obj: Objective,
) -> Result<f64, SolveError> {
    let sol = solve_scaled_on(w, base, push, b, obj)?;
    let s = sol.scale;
    assert!((0.0..=1.0).contains(&s));
    let target = base + push * s;
    let res = (w * sol.tensions - target).norm();
    assert!(res <= 1e-9 * (1.0 + target.norm()), "residual {res}");
    for ((t, lo), hi) in sol.tensions.iter().zip(b.min.iter()).zip(b.max.iter()) {
        assert!(t >= lo && t <= hi);
    }
    if s == 1.0 {
        assert_eq!(
            Ok(sol.tensions),
            solve(w, &(base + push), b, obj).map(|x| x.tensions),
            "the full request is solved as `solve` does"
        );
    } else {
        let d = 1e-6 * (1.0 + s);
        assert!(
            solve(w, &(base + push * (s + d)), b, obj).is_err(),
            "s = {s} is not the largest"
        );
        if s > d {
            assert!(
                solve(w, &(base + push * (s - d)), b, obj).is_ok(),
                "s = {s}: a little less is not feasible"
            );
        }
    }
    Ok(s)
}

/// The f32 solvers against the f64 ones over the Sophia-4 and Sophia-3 workspaces: the same
/// verdict wherever the f64 problem is clear of the feasibility boundary by more than the
/// f32 tolerance, tensions within twice the f32 solver's feasibility tolerance (`FEAS_TOL`
/// = 1e-4 relative: 17 mN at f_max = 87 N), and the same force-scaling factor within 1e-4.
#[test]
fn f32_solvers_agree_with_f64() -> Result<(), SolveError> {
    fn to32<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> SMatrix<f32, R, C> {
        m.map(|v| v as f32)
    }
    let mut r = Stream(0x9e37_79b9_7f4a_7c15);
    let (mut compared, mut scaled) = (0, 0);
    for _ in 0..2000 {
        let (x, y) = (0.5 * r.next() - 0.25, 0.4 * r.next() - 0.2);
        let a = core::f64::consts::TAU * r.next();
        let f = Vector2::new(a.cos(), a.sin()) * (150.0 * r.next());
        let b = Bounds::<4>::uniform(5.0, 87.0)?;
        let b32 = b.cast::<f32>()?;
        let w = sophia4_w(x, y);
        for obj in [Objective::MinNorm, Objective::MinSum] {
            let (w32, f32) = (to32(&w), to32(&f));
            let r64 = solve_scaled(&w, &f, &b, obj);
            let r32 = solve_scaled(&w32, &f32, &b32, obj);
            match (r64, r32) {
                (Ok(s64), Ok(s32)) => {
                    compared += 1;
                    if s64.scale < 1.0 {
                        scaled += 1;
                    }
                    let dt = s64
                        .tensions
                        .iter()
                        .zip(s32.tensions.iter())
                        .fold(0.0_f64, |m, (a, b)| m.max((a - f64::from(*b)).abs()));
                    // A cable within the f32 solver's tolerance of a bound is set onto it in
                    // f32 and may not be in f64 (f64's tolerance is 1e7 times finer); the
                    // rounding of W and w to f32 moves the tensions by ≈ 1e-4 N more.
                    let tol = 2.0 * f64::from(polygon::KernelPlane::new(&w32, &f32, &b32)?.tol);
                    assert!(dt <= tol, "({x}, {y}) {f:?} {obj:?}: tensions {dt} N apart");
                    assert!((s64.scale - f64::from(s32.scale)).abs() <= 1e-4);
                }
                (Err(_), Err(_)) => {}
                (r64, r32) => {
                    // Only on the boundary: the f64 verdict flips within the f32 tolerance.
                    let near = [0.9999, 1.0001]
                        .iter()
                        .any(|k| solve_scaled(&w, &(f * *k), &b, obj).is_ok() != r64.is_ok());
                    assert!(near, "({x}, {y}) {f:?} {obj:?}: f64 {r64:?}, f32 {r32:?}");
                }
            }
        }
    }
    assert!(
        compared > 3000 && scaled > 300,
        "{compared} compared, {scaled} scaled"
    );
    Ok(())
}
