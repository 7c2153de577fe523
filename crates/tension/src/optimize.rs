//! Design optimisation over box-bounded parameters: grid search, a seeded and reproducible
//! real-coded genetic algorithm (as Sanjuan et al. use for the wrist), and Nelder–Mead local
//! refinement. Every method **maximises** `objective(x)`; return `f64::NEG_INFINITY` (or
//! NaN, treated the same) for a rejected design.
//!
//! Reproducibility: the GA draws from its own SplitMix64 generator seeded by the caller; the
//! objective is evaluated in parallel (rayon) but results are gathered in population order,
//! so the same seed gives the same run on any number of threads.

use rayon::prelude::*;
use serde::Serialize;

/// Why an optimisation could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptimizeError {
    /// A bound is not finite or `lo > hi`.
    #[error("parameter {index}: bounds [{lo}, {hi}] are not a finite interval")]
    Bounds {
        /// Parameter index.
        index: usize,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// No parameters.
    #[error("no parameters to optimise")]
    Empty,
    /// A setting is out of range.
    #[error("{0}")]
    Setting(&'static str),
}

/// Box bounds `lo[i] ≤ x[i] ≤ hi[i]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bounds {
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
}

impl Bounds {
    /// Validated bounds.
    pub fn new(lo: Vec<f64>, hi: Vec<f64>) -> Result<Self, OptimizeError> {
        if lo.is_empty() || lo.len() != hi.len() {
            return Err(OptimizeError::Empty);
        }
        for (index, (l, h)) in lo.iter().zip(hi.iter()).enumerate() {
            if !l.is_finite() || !h.is_finite() || l > h {
                return Err(OptimizeError::Bounds {
                    index,
                    lo: *l,
                    hi: *h,
                });
            }
        }
        Ok(Self { lo, hi })
    }

    /// Number of parameters.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// Clamps `x` into the box.
    pub fn clamp(&self, x: &mut [f64]) {
        for ((v, l), h) in x.iter_mut().zip(self.lo.iter()).zip(self.hi.iter()) {
            *v = v.clamp(*l, *h);
        }
    }
}

/// The best point found and how it was found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Optimum {
    /// The parameters.
    pub x: Vec<f64>,
    /// The objective there.
    pub value: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
    /// For the GA: the best value after each generation (generation 0 = initial population).
    pub history: Vec<f64>,
}

fn score(v: f64) -> f64 {
    if v.is_nan() { f64::NEG_INFINITY } else { v }
}

/// Exhaustive search over `steps[i]` equally spaced values per parameter (endpoints
/// included), in parallel. Ties go to the first point in row-major order.
pub fn grid_search<F>(
    bounds: &Bounds,
    steps: &[usize],
    objective: F,
) -> Result<Optimum, OptimizeError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    if steps.len() != bounds.dim() || steps.contains(&0) {
        return Err(OptimizeError::Setting(
            "grid search needs one positive step count per parameter",
        ));
    }
    let total: usize = steps.iter().product();
    let point = |mut k: usize| -> Vec<f64> {
        let mut x = vec![0.0; steps.len()];
        for d in (0..steps.len()).rev() {
            let i = k % steps[d];
            k /= steps[d];
            x[d] = cdpr_device::sampling::lin(bounds.lo[d], bounds.hi[d], steps[d], i);
        }
        x
    };
    let best = (0..total)
        .into_par_iter()
        .map(|k| (k, score(objective(&point(k)))))
        .reduce(
            || (usize::MAX, f64::NEG_INFINITY),
            |a, b| {
                if b.1 > a.1 || (b.1 == a.1 && b.0 < a.0) {
                    b
                } else {
                    a
                }
            },
        );
    let x = point(best.0.min(total.saturating_sub(1)));
    Ok(Optimum {
        x,
        value: best.1,
        evaluations: total,
        history: Vec::new(),
    })
}

/// SplitMix64: a small, fast, well-mixed generator; enough for a GA and fully reproducible.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform index in `0..n` (`n > 0`).
    pub fn index(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n.saturating_sub(1))
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * core::f64::consts::PI * u2).cos()
    }
}

/// Settings of the genetic algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GaSettings {
    /// Individuals per generation (≥ 4).
    pub population: usize,
    /// Generations after the initial one.
    pub generations: usize,
    /// Seed of the random generator.
    pub seed: u64,
    /// Probability that a pair of parents is recombined (blend crossover BLX-α).
    pub crossover: f64,
    /// α of BLX-α.
    pub blend: f64,
    /// Per-gene probability of a Gaussian mutation.
    pub mutation: f64,
    /// Standard deviation of a mutation as a fraction of the parameter's range.
    pub mutation_scale: f64,
    /// Individuals copied unchanged into the next generation (the best ones).
    pub elite: usize,
    /// Tournament size of the parent selection.
    pub tournament: usize,
}

impl Default for GaSettings {
    fn default() -> Self {
        Self {
            population: 40,
            generations: 100,
            seed: 1,
            crossover: 0.9,
            blend: 0.3,
            mutation: 0.2,
            mutation_scale: 0.1,
            elite: 2,
            tournament: 3,
        }
    }
}

/// Real-coded GA: tournament selection, BLX-α crossover, Gaussian mutation clamped to the
/// box, elitism. Maximises `objective`. Same seed → same result.
pub fn genetic<F>(
    bounds: &Bounds,
    settings: &GaSettings,
    objective: F,
) -> Result<Optimum, OptimizeError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let s = settings;
    if s.population < 4 || s.elite >= s.population || s.tournament == 0 {
        return Err(OptimizeError::Setting(
            "GA needs population ≥ 4, elite < population and tournament ≥ 1",
        ));
    }
    let dim = bounds.dim();
    let mut rng = SplitMix64::new(s.seed);
    let mut pop: Vec<Vec<f64>> = (0..s.population)
        .map(|_| {
            (0..dim)
                .map(|d| bounds.lo[d] + (bounds.hi[d] - bounds.lo[d]) * rng.uniform())
                .collect()
        })
        .collect();
    let eval =
        |pop: &[Vec<f64>]| -> Vec<f64> { pop.par_iter().map(|x| score(objective(x))).collect() };
    let mut fit = eval(&pop);
    let mut evaluations = pop.len();
    let best_of = |fit: &[f64]| {
        fit.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |b, (i, v)| if *v > b.1 { (i, *v) } else { b },
        )
    };
    let mut history = vec![best_of(&fit).1];
    for _ in 0..s.generations {
        let mut order: Vec<usize> = (0..pop.len()).collect();
        order.sort_by(|a, b| fit[*b].total_cmp(&fit[*a]).then(a.cmp(b)));
        let mut next: Vec<Vec<f64>> = order
            .iter()
            .take(s.elite)
            .map(|i| pop[*i].clone())
            .collect();
        let pick = |rng: &mut SplitMix64| {
            let mut best = rng.index(pop.len());
            for _ in 1..s.tournament {
                let c = rng.index(pop.len());
                if fit[c] > fit[best] {
                    best = c;
                }
            }
            best
        };
        while next.len() < s.population {
            let (a, b) = (pick(&mut rng), pick(&mut rng));
            let (mut c1, mut c2) = (pop[a].clone(), pop[b].clone());
            if rng.uniform() < s.crossover {
                for d in 0..dim {
                    let (x, y) = (pop[a][d], pop[b][d]);
                    let (lo, hi) = (x.min(y), x.max(y));
                    let span = hi - lo;
                    let l = lo - s.blend * span;
                    let u = hi + s.blend * span;
                    c1[d] = l + (u - l) * rng.uniform();
                    c2[d] = l + (u - l) * rng.uniform();
                }
            }
            for c in [&mut c1, &mut c2] {
                for ((v, lo), hi) in c.iter_mut().zip(bounds.lo.iter()).zip(bounds.hi.iter()) {
                    if rng.uniform() < s.mutation {
                        *v += rng.normal() * s.mutation_scale * (hi - lo);
                    }
                }
                bounds.clamp(c);
            }
            next.push(c1);
            if next.len() < s.population {
                next.push(c2);
            }
        }
        // Elites keep their fitness; only the children are evaluated.
        let child_fit = eval(&next[s.elite..]);
        evaluations += child_fit.len();
        let mut new_fit: Vec<f64> = order.iter().take(s.elite).map(|i| fit[*i]).collect();
        new_fit.extend(child_fit);
        pop = next;
        fit = new_fit;
        history.push(best_of(&fit).1);
    }
    let (i, v) = best_of(&fit);
    Ok(Optimum {
        x: pop[i].clone(),
        value: v,
        evaluations,
        history,
    })
}

/// Nelder–Mead (maximising), started at `x0` with initial steps of `step` × range per
/// parameter, points clamped into the box. Stops after `max_evals` evaluations or when the
/// simplex's spread of values falls below `tol`.
pub fn nelder_mead<F>(
    bounds: &Bounds,
    x0: &[f64],
    step: f64,
    max_evals: usize,
    tol: f64,
    objective: F,
) -> Result<Optimum, OptimizeError>
where
    F: Fn(&[f64]) -> f64,
{
    let dim = bounds.dim();
    if x0.len() != dim {
        return Err(OptimizeError::Setting(
            "x0 has the wrong number of parameters",
        ));
    }
    // Minimise g = −objective.
    let evals = std::cell::Cell::new(0usize);
    let g = |x: &[f64]| {
        evals.set(evals.get() + 1);
        -score(objective(x))
    };
    let mut simplex: Vec<Vec<f64>> = Vec::with_capacity(dim + 1);
    let mut start = x0.to_vec();
    bounds.clamp(&mut start);
    simplex.push(start.clone());
    for d in 0..dim {
        let mut p = start.clone();
        let h = step * (bounds.hi[d] - bounds.lo[d]);
        p[d] = if p[d] + h <= bounds.hi[d] {
            p[d] + h
        } else {
            p[d] - h
        };
        bounds.clamp(&mut p);
        simplex.push(p);
    }
    let mut vals: Vec<f64> = simplex.iter().map(|p| g(p)).collect();
    while evals.get() < max_evals {
        let mut idx: Vec<usize> = (0..=dim).collect();
        idx.sort_by(|a, b| vals[*a].total_cmp(&vals[*b]));
        simplex = idx.iter().map(|i| simplex[*i].clone()).collect();
        vals = idx.iter().map(|i| vals[*i]).collect();
        let (best, worst) = (vals[0], vals[dim]);
        if (worst - best).abs() <= tol * (1.0 + best.abs()) && worst.is_finite() {
            break;
        }
        let centroid: Vec<f64> = (0..dim)
            .map(|d| simplex[..dim].iter().map(|p| p[d]).sum::<f64>() / dim as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            let mut p: Vec<f64> = (0..dim)
                .map(|d| centroid[d] + t * (simplex[dim][d] - centroid[d]))
                .collect();
            bounds.clamp(&mut p);
            p
        };
        let xr = along(-1.0);
        let fr = g(&xr);
        if fr < vals[0] {
            let xe = along(-2.0);
            let fe = g(&xe);
            if fe < fr {
                simplex[dim] = xe;
                vals[dim] = fe;
            } else {
                simplex[dim] = xr;
                vals[dim] = fr;
            }
        } else if fr < vals[dim - 1] {
            simplex[dim] = xr;
            vals[dim] = fr;
        } else {
            let xc = if fr < vals[dim] {
                along(-0.5)
            } else {
                along(0.5)
            };
            let fc = g(&xc);
            if fc < vals[dim].min(fr) {
                simplex[dim] = xc;
                vals[dim] = fc;
            } else {
                // Shrink toward the best point.
                for k in 1..=dim {
                    let p: Vec<f64> = (0..dim)
                        .map(|d| simplex[0][d] + 0.5 * (simplex[k][d] - simplex[0][d]))
                        .collect();
                    vals[k] = g(&p);
                    simplex[k] = p;
                }
            }
        }
    }
    let (i, v) =
        vals.iter().enumerate().fold(
            (0, f64::INFINITY),
            |b, (i, v)| if *v < b.1 { (i, *v) } else { b },
        );
    Ok(Optimum {
        x: simplex[i].clone(),
        value: -v,
        evaluations: evals.get(),
        history: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn bowl(x: &[f64]) -> f64 {
        -((x[0] - 0.3).powi(2) + 2.0 * (x[1] + 0.2).powi(2))
    }

    #[test]
    fn all_three_find_the_peak() {
        let b = Bounds::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
        let g = grid_search(&b, &[21, 21], bowl).unwrap();
        assert!((g.x[0] - 0.3).abs() < 1e-9 && (g.x[1] + 0.2).abs() < 1e-9);
        let ga = genetic(&b, &GaSettings::default(), bowl).unwrap();
        assert!(ga.value > -1e-3, "{ga:?}");
        let again = genetic(&b, &GaSettings::default(), bowl).unwrap();
        assert_eq!(ga, again, "same seed, same run");
        let nm = nelder_mead(&b, &[0.9, 0.9], 0.1, 500, 1e-14, bowl).unwrap();
        assert!(
            (nm.x[0] - 0.3).abs() < 1e-5 && (nm.x[1] + 0.2).abs() < 1e-5,
            "{nm:?}"
        );
        // A peak on the boundary is reached with clamping.
        let edge = |x: &[f64]| x[0] + x[1];
        let nm = nelder_mead(&b, &[0.0, 0.0], 0.2, 500, 1e-14, edge).unwrap();
        assert!((nm.value - 2.0).abs() < 1e-6, "{nm:?}");
    }
}
