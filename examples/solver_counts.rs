//! Runs `count` solves of one solver on one shape of the general families (the cases of
//! `benches/solvers.rs`), for instruction counts under callgrind, which do not depend on the
//! machine's load: the cost per solve is `(Ir(count) − Ir(0)) / count`.
//!
//! `cargo build --release --example solver_counts`, then
//! `valgrind --tool=callgrind target/release/examples/solver_counts SHAPE SOLVER COUNT`
//! with SHAPE one of point3x4, point3x6, body6x7, body6x8, body6x12 and SOLVER one of
//! core_min_norm, core_min_sum, core_scaled (the dispatching `solve` / `solve_scaled`),
//! general_min_norm, general_min_sum (the general active-set solver), clarabel_qp,
//! clarabel_lp, clarabel_scaled (the reference: the `max s` LP, then the QP at s·w).
//! `scripts/solver_counts.sh` runs them all and prints the table.

#![allow(clippy::unwrap_used, clippy::expect_used)] // a measurement harness fails loudly

#[path = "../benches/common/general_cases.rs"]
mod general_cases;

use std::hint::black_box;

use cdpr_core::solve::{self, Bounds, Objective};
use cdpr_tension::reference::{Outcome, Problem, ReferenceSolver};
use general_cases::{Case, Shape};

fn run<const N: usize, const M: usize>(shape: Shape<N, M>, solver: &str, count: usize) -> usize {
    let b: Bounds<M> = shape.bounds;
    let upper = b.has_upper();
    let scaled = solver.ends_with("scaled");
    let cases: &[Case<N, M>] = if scaled { &shape.scaled } else { &shape.cases };
    let mut qp = ReferenceSolver::new(N, M, Problem::MinNorm, upper).unwrap();
    let mut lp = ReferenceSolver::new(N, M, Problem::MinSum, upper).unwrap();
    let mut ms = ReferenceSolver::new(N, M, Problem::MaxScale, upper).unwrap();
    let mut ok = 0;
    for i in 0..count {
        let (w, f) = &cases[i % cases.len()];
        let (w, f) = (black_box(w), black_box(f));
        let good = match solver {
            "core_min_norm" => solve::solve(w, f, &b, Objective::MinNorm).is_ok(),
            "core_min_sum" => solve::solve(w, f, &b, Objective::MinSum).is_ok(),
            "core_scaled" => solve::solve_scaled(w, f, &b, Objective::MinNorm).is_ok(),
            "general_min_norm" => solve::general::solve(w, f, &b, Objective::MinNorm).is_ok(),
            "general_min_sum" => solve::general::solve(w, f, &b, Objective::MinSum).is_ok(),
            "clarabel_qp" => qp.solve_static(w, f, &b).unwrap() != Outcome::Infeasible,
            "clarabel_lp" => lp.solve_static(w, f, &b).unwrap() != Outcome::Infeasible,
            "clarabel_scaled" => {
                let s = match ms.solve_static(w, f, &b).unwrap() {
                    Outcome::Solved(r) => r.scale.clamp(0.0, 1.0),
                    Outcome::Infeasible => 0.0,
                };
                qp.solve_static(w, &(f * s), &b).unwrap() != Outcome::Infeasible
            }
            other => panic!("unknown solver {other}"),
        };
        ok += usize::from(good);
    }
    ok
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(shape), Some(solver), Some(count)) = (args.get(1), args.get(2), args.get(3)) else {
        eprintln!("usage: solver_counts SHAPE SOLVER COUNT");
        std::process::exit(2);
    };
    let count: usize = count.parse().expect("COUNT is a number");
    let ok = match shape.as_str() {
        "point3x4" => run(general_cases::point3x4(), solver, count),
        "point3x6" => run(general_cases::point3x6(), solver, count),
        "body6x7" => run(general_cases::body6x7(), solver, count),
        "body6x8" => run(general_cases::body6x8(), solver, count),
        "body6x12" => run(general_cases::body6x12(), solver, count),
        other => panic!("unknown shape {other}"),
    };
    println!("{shape} {solver}: {ok} of {count} solved");
}
