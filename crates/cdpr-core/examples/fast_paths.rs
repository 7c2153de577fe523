//! A fixed workload on the m = n + 1 and m = n + 2 tension solvers (2 × 3, 2 × 4, 3 × 4,
//! 6 × 7 and 6 × 8; f64 and f32; `solve`, `solve_scaled`, `solve_scaled_on`; both
//! objectives), printing one hash of every result's bits. Two builds that print the same
//! hash computed the same tensions bit for bit; under
//! `valgrind --tool=callgrind` the instruction counts of the solver functions compare
//! their cost: each entry point and objective is called through its own `#[inline(never)]`
//! function (`min_norm_solve`, `min_sum_scaled_on`, …), whose inclusive count
//! (`callgrind_annotate --inclusive=yes`) is the solver's alone.
//!
//! `cargo run --release -p cdpr-core --example fast_paths [cases [shape]]` (default 20 000
//! per shape; `shape` such as `f64-2x4` runs that shape alone, for counts per shape).

use cdpr_core::math::Real;
use cdpr_core::solve::{self, Bounds, Objective, Solution, SolveError};
use nalgebra::{SMatrix, SVector};

/// A fixed LCG in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// FNV-1a over the bits of the results.
struct Hash(u64);

impl Hash {
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }

    fn result<T: Real, const M: usize>(&mut self, r: &Result<Solution<M, T>, SolveError>) {
        match r {
            Ok(s) => {
                for v in s.tensions.iter() {
                    self.word(v.to_f64().to_bits());
                }
                self.word(s.scale.to_f64().to_bits());
                self.word(s.method as u64);
            }
            Err(e) => {
                // The error's text names its kind and its cables.
                for b in format!("{e}").bytes() {
                    self.word(u64::from(b));
                }
            }
        }
    }
}

/// The result of one solver entry point for one objective, out of line.
macro_rules! entry {
    ($name:ident, $objective:expr, $solve:ident($($arg:ident),*)) => {
        #[inline(never)]
        fn $name<T: Real, const N: usize, const M: usize>(
            w: &SMatrix<T, N, M>,
            $($arg: &SVector<T, N>,)*
            b: &Bounds<M, T>,
        ) -> Result<Solution<M, T>, SolveError> {
            solve::$solve(w, $($arg,)* b, $objective)
        }
    };
}

entry!(min_norm_solve, Objective::MinNorm, solve(f));
entry!(min_norm_scaled, Objective::MinNorm, solve_scaled(f));
entry!(
    min_norm_scaled_on,
    Objective::MinNorm,
    solve_scaled_on(base, f)
);
entry!(min_sum_solve, Objective::MinSum, solve(f));
entry!(min_sum_scaled, Objective::MinSum, solve_scaled(f));
entry!(
    min_sum_scaled_on,
    Objective::MinSum,
    solve_scaled_on(base, f)
);

fn shape<T: Real, const N: usize, const M: usize>(
    rng: &mut Lcg,
    hash: &mut Hash,
    cases: usize,
    only: Option<&str>,
) {
    let name = format!(
        "{}-{N}x{M}",
        if size_of::<T>() == 4 { "f32" } else { "f64" }
    );
    // Every shape draws its cases, so that one run alone solves the cases of the full run.
    let run = only.is_none_or(|o| o == name);
    for _ in 0..cases {
        let w = SMatrix::<T, N, M>::from_fn(|_, _| T::of(2.0 * rng.next() - 1.0));
        let f = SVector::<T, N>::from_fn(|_, _| T::of(20.0 * rng.next() - 10.0));
        let base = SVector::<T, N>::from_fn(|_, _| T::of(4.0 * rng.next() - 2.0));
        let lo = 5.0 * rng.next();
        let hi = if rng.next() < 0.2 {
            f64::INFINITY
        } else {
            lo + 1.0 + 40.0 * rng.next()
        };
        let Ok(b) = Bounds::<M, T>::uniform(T::of(lo), T::of(hi)) else {
            continue;
        };
        if !run {
            continue;
        }
        hash.result(&min_norm_solve(&w, &f, &b));
        hash.result(&min_norm_scaled(&w, &f, &b));
        hash.result(&min_norm_scaled_on(&w, &base, &f, &b));
        hash.result(&min_sum_solve(&w, &f, &b));
        hash.result(&min_sum_scaled(&w, &f, &b));
        hash.result(&min_sum_scaled_on(&w, &base, &f, &b));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cases: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let only = args.get(2).map(String::as_str);
    let mut rng = Lcg(0x9e37_79b9_7f4a_7c15);
    let mut hash = Hash(0xcbf2_9ce4_8422_2325);
    shape::<f64, 2, 3>(&mut rng, &mut hash, cases, only);
    shape::<f64, 2, 4>(&mut rng, &mut hash, cases, only);
    shape::<f64, 3, 4>(&mut rng, &mut hash, cases, only);
    shape::<f64, 6, 7>(&mut rng, &mut hash, cases, only);
    shape::<f64, 6, 8>(&mut rng, &mut hash, cases, only);
    shape::<f32, 2, 3>(&mut rng, &mut hash, cases, only);
    shape::<f32, 2, 4>(&mut rng, &mut hash, cases, only);
    shape::<f32, 3, 4>(&mut rng, &mut hash, cases, only);
    match only {
        None => println!("{cases} cases per shape, hash {:016x}", hash.0),
        Some(o) => println!("{cases} cases of {o}, hash {:016x}", hash.0),
    }
}
