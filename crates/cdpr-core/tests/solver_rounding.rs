//! Regression tests of the core solvers' numerical honesty (findings 4, 5 and 6 of
//! docs/FUZZING.md): an answer is returned only if its residual `‖W f − s·w‖` is within the
//! solver's tolerance and rounding; otherwise the solver refuses the problem.
//!
//! * Force scaling sizes its tolerance by the wrench actually exerted, `s·w` (finding 4).
//! * An answer from a Householder kernel whose own rounding (`M ε max|f|`) exceeds the
//!   tolerance is refused as borderline (finding 5).
//! * A W so ill-conditioned that the 2 × 4 closed form keeps no digit (`κ² ε ≥ 1`) is
//!   refused as rank deficient, in f64 and f32 (finding 6).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{SMatrix, SVector, Vector2};
use cdpr_core::planar::{SOPHIA4_EXITS, Sophia4};
use cdpr_core::solve::{self, Bounds, Infeasibility, Objective, SolveError};

/// Sophia-4 as devices/sophia4.toml describes it.
fn sophia4() -> Sophia4 {
    Sophia4::new(SOPHIA4_EXITS, 0.8, 0.0).unwrap()
}

/// `max_i |(W f − s·w)_i|`.
fn residual<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
    sol: &solve::Solution<M>,
) -> f64 {
    (w * sol.tensions - f * sol.scale).abs().max()
}

/// Finding 4: `cdpr solve -d sophia4 --pose 85888880.1,5 --wrench 1,88888.08 --method
/// min-sum --scale` (the fuzz target's input). 86 000 km to the right of the frame every
/// cable pulls along −x (W's first row is −1 to 2e-15), so `W f = s·(1, 88888)` needs
/// `Σ f = −s < 0`: no `s ∈ [0, 1]` is feasible with `f ≥ 5 N`. The particular solution of
/// the full wrench is 1.3e13 N, and its tolerance (130 N) let `s = 0` pass with every cable
/// at f_min: 20 N exerted for 0. The same 100 m in front of the robot (every cable along
/// −y), with w = (1e10, 0) N (|f_p| ≈ 1e12 N, tolerance 11 N) and (0, 1e13) N. The
/// tolerance at `s` is now sized by `s·f_p`, and each problem is reported infeasible.
#[test]
fn force_scaling_sizes_its_tolerance_by_the_scaled_wrench() {
    let b = Bounds::<4>::uniform(5.0, 87.0).unwrap();
    let zero = SVector::<f64, 2>::zeros();
    for (pose, f) in [
        (Vector2::new(0.0, 100.0), SVector::<f64, 2>::new(1e10, 0.0)),
        (Vector2::new(0.0, 100.0), SVector::<f64, 2>::new(0.0, 1e13)),
        (
            Vector2::new(85888880.1, 5.0),
            SVector::<f64, 2>::new(1.0, 88888.08),
        ),
    ] {
        let w = sophia4().kinematics(&pose).unwrap().structure;
        for obj in [Objective::MinSum, Objective::MinNorm] {
            for on_base in [false, true] {
                let r = if on_base {
                    solve::solve_scaled_on(&w, &zero, &f, &b, obj)
                } else {
                    solve::solve_scaled(&w, &f, &b, obj)
                };
                match r {
                    Ok(sol) => panic!(
                        "{pose:?}, {f:?}, {obj:?} (on a base: {on_base}): an infeasible problem \
                         answered with {sol:?} (residual {:e})",
                        residual(&w, &f, &sol)
                    ),
                    Err(e) => assert!(
                        matches!(
                            e,
                            SolveError::Infeasible(Infeasibility::BoundsConflict { .. })
                        ),
                        "{pose:?}, {f:?}, {obj:?}: expected a bounds conflict, got {e:?}"
                    ),
                }
            }
        }
    }
}

/// Finding 4, m = n + 1: the same on the kernel line (a 2 × 3 robot, Sophia-3's exits,
/// 100 m in front of it). With w = (1e11, 0) N (|f_p| ≈ 1.6e13 N, tolerance 160 N) and
/// (0, 1e13) N, `s = 0` was answered with every cable at f_min = 5 N, 15 N exerted for 0.
#[test]
fn force_scaling_on_the_kernel_line_sizes_its_tolerance_by_the_scaled_wrench() {
    let exits = [(-0.45, 0.25), (0.45, 0.25), (0.0, -0.25)];
    let p = Vector2::new(0.0, 100.0);
    let mut w = SMatrix::<f64, 2, 3>::zeros();
    for (mut c, (x, y)) in w.column_iter_mut().zip(exits) {
        let d = (Vector2::new(x, y) - p).normalize();
        c[0] = d.x;
        c[1] = d.y;
    }
    let b = Bounds::<3>::uniform(5.0, 87.0).unwrap();
    let zero = SVector::<f64, 2>::zeros();
    for f in [
        SVector::<f64, 2>::new(1e11, 0.0),
        SVector::<f64, 2>::new(0.0, 1e13),
    ] {
        for obj in [Objective::MinSum, Objective::MinNorm] {
            for r in [
                solve::solve_scaled(&w, &f, &b, obj),
                solve::solve_scaled_on(&w, &zero, &f, &b, obj),
            ] {
                match r {
                    Ok(sol) => panic!(
                        "{f:?}, {obj:?}: an infeasible problem answered with {sol:?} \
                         (residual {:e})",
                        residual(&w, &f, &sol)
                    ),
                    Err(e) => assert!(
                        matches!(
                            e,
                            SolveError::Infeasible(Infeasibility::BoundsConflict { .. })
                        ),
                        "{f:?}, {obj:?}: expected a bounds conflict, got {e:?}"
                    ),
                }
            }
        }
    }
}

/// Finding 5: the kernel polygon of W = [1e-9, −1.6449e8, −1.2722e5] has two nearly
/// parallel edges (cables 2 and 3) that meet at z ≈ 2.7e19, where rounding (ε·|z| ≈ 6000 N)
/// exceeds every bound; the vertex passed the bound tests, and this infeasible problem
/// (`W f ≤ −4.3e11` for `f ≥ 2647 N`, against `w = −26310`) was answered with
/// `f_1 = 2.7e19 N` and a residual of 4.1e11. Such an answer is now refused.
#[test]
fn an_answer_whose_rounding_exceeds_the_tolerance_is_refused() {
    let w = SMatrix::<f64, 1, 3>::from_row_slice(&[1e-9, -1.6449e8, -1.2722e5]);
    let f = SVector::<f64, 1>::new(-26310.0);
    // 26471 · 0.1, as the fuzz target's reader builds it (2647.1000000000004).
    let b = Bounds::<3>::lower(26471.0 * 0.1).unwrap();
    for obj in [Objective::MinNorm, Objective::MinSum] {
        for scaled in [false, true] {
            let r = if scaled {
                solve::solve_scaled(&w, &f, &b, obj)
            } else {
                solve::solve(&w, &f, &b, obj)
            };
            if let Ok(sol) = r {
                panic!(
                    "{obj:?} (scaled: {scaled}): an infeasible problem answered with {sol:?} \
                     (residual {:e})",
                    residual(&w, &f, &sol)
                );
            }
        }
    }
    // The same problem well inside: answered, exactly.
    let f = SVector::<f64, 1>::new(-5e12);
    let sol = solve::solve(&w, &f, &b, Objective::MinNorm).unwrap();
    assert!(residual(&w, &f, &sol) <= 1e-9 * 5e12, "{sol:?}");
}

/// Finding 5 on a kernel line from Householder reflections (every shape but 2 × 3 and
/// 3 × 4). W = [4.58e-15, −0.301] and f ≥ 0.809 N need f_1 = 2.0010e14 N; the kernel
/// vector's small component (1.5e-14) is known to ε absolutely, 1.5 % of itself, and the
/// answer was f_1 = 2.0432e14 N, 2 % off (a residual of 1e-2 of the problem). The rounding
/// bound `M ε max|f|` = 0.09 N exceeds the tolerance (8e-12 N): refused as borderline. A
/// cofactor line (2 × 3 here) computes the same kind of answer accurately, cable by cable,
/// and keeps it.
#[test]
fn a_householder_line_whose_rounding_exceeds_the_tolerance_is_borderline() {
    let w = SMatrix::<f64, 1, 2>::from_row_slice(&[4.5790027365628486e-15, -0.3014304601928901]);
    let f = SVector::<f64, 1>::new(0.6724840632806441);
    let b = Bounds::<2>::lower(0.8086964287764945).unwrap();
    for obj in [Objective::MinNorm, Objective::MinSum] {
        match solve::solve(&w, &f, &b, obj) {
            Ok(sol) => panic!(
                "{obj:?}: {sol:?} has a residual of {:e}",
                residual(&w, &f, &sol)
            ),
            Err(e) => assert_eq!(e, SolveError::Infeasible(Infeasibility::Borderline)),
        }
    }
    // f_1 − 1e-9 f_3 = −1, f_2 = f_3, f ≥ 1: f = (1, 2e9, 2e9), exactly.
    let w = SMatrix::<f64, 2, 3>::from_row_slice(&[1.0, 0.0, -1e-9, 0.0, 1.0, -1.0]);
    let f = SVector::<f64, 2>::new(-1.0, 0.0);
    let sol = solve::solve(&w, &f, &Bounds::lower(1.0).unwrap(), Objective::MinNorm).unwrap();
    assert!(residual(&w, &f, &sol) <= 1e-6, "{sol:?}");
    assert_eq!(sol.tensions[0], 1.0);
}

/// Finding 6: W with rows (0, 0, 0, −1.7e6) and (0, 0, −2.57, −1.7e8) has κ ≈ 6.6e9 (its
/// rows 1.5e-8 rad apart). The 2 × 4 closed form works through W Wᵀ, whose determinant
/// cancels to noise, and answered `W f = w` with a residual of 2.3e6 on 3.4e7 (f_4 = 18.6
/// where the equilibrium fixes 20). It is now refused as rank deficient, in f64 and f32.
#[test]
fn a_structure_matrix_with_no_digit_left_is_rank_deficient() {
    let w = SMatrix::<f64, 2, 4>::from_row_slice(&[
        0.0, 0.0, 0.0, -1.7e6, //
        0.0, 0.0, -2.57, -1.7e8,
    ]);
    // f_3 = 10, f_4 = 20.
    let f = SVector::<f64, 2>::new(-3.4e7, -3.4e9 - 25.7);
    for b in [
        Bounds::<4>::lower(0.0).unwrap(),
        Bounds::<4>::uniform(0.0, 100.0).unwrap(),
    ] {
        for obj in [Objective::MinNorm, Objective::MinSum] {
            let r = solve::solve(&w, &f, &b, obj);
            assert_eq!(r, Err(SolveError::RankDeficient), "{obj:?}, {b:?}");
            let r = solve::solve_scaled(&w, &f, &b, obj);
            assert_eq!(r, Err(SolveError::RankDeficient), "scaled {obj:?}, {b:?}");
            let w32 = w.cast::<f32>();
            let r = solve::solve(&w32, &f.cast::<f32>(), &b.cast::<f32>().unwrap(), obj);
            assert_eq!(r, Err(SolveError::RankDeficient), "f32 {obj:?}, {b:?}");
        }
    }
    // The same rows 1e-4 rad apart keep their digits and are solved.
    let w = SMatrix::<f64, 2, 4>::from_row_slice(&[
        0.0, 0.0, 0.0, -1.7e6, //
        0.0, 0.0, -1.7e4, -1.7e8,
    ]);
    let f = w * SVector::<f64, 4>::new(0.0, 0.0, 10.0, 20.0);
    let sol = solve::solve(&w, &f, &Bounds::lower(0.0).unwrap(), Objective::MinNorm).unwrap();
    assert!(
        (sol.tensions - SVector::<f64, 4>::new(0.0, 0.0, 10.0, 20.0))
            .abs()
            .max()
            <= 1e-6,
        "{sol:?}"
    );
}

/// Finding 6's refusal is aimed: the kernel line (cofactors, Cramer's rule) and the
/// Householder kernel lose only κ ε, and the 2 × 4 closed form's rounding depends on the
/// rows' angle, not their norms, so these keep being solved (to κ ε, or exactly).
#[test]
fn conditioning_refuses_only_where_digits_are_lost() {
    // 2 × 3 rows 1e-7 apart (κ ≈ 3e7): the cofactor line keeps ~8 digits.
    let w = SMatrix::<f64, 2, 3>::from_row_slice(&[
        1.0,
        2.0,
        -3.0, //
        1.0,
        2.0 + 1e-7,
        -3.0,
    ]);
    let t = SVector::<f64, 3>::new(3.0, 1.0, 2.0);
    let f = w * t;
    let sol = solve::solve(&w, &f, &Bounds::lower(0.0).unwrap(), Objective::MinNorm).unwrap();
    assert!(residual(&w, &f, &sol) <= 1e-6, "{sol:?}");
    // 2 × 4 rows of norms 2 and 2e-7, at right angles: solved exactly.
    let w = SMatrix::<f64, 2, 4>::from_row_slice(&[
        1.0, 1.0, -1.0, -1.0, //
        1e-7, -1e-7, 1e-7, -1e-7,
    ]);
    let t = SVector::<f64, 4>::new(3.0, 1.0, 2.0, 4.0);
    let f = w * t;
    let sol = solve::solve(&w, &f, &Bounds::lower(0.0).unwrap(), Objective::MinNorm).unwrap();
    assert!(residual(&w, &f, &sol) <= 1e-12, "{sol:?}");
}
