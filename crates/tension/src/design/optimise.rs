//! The optimisation of a design's quantity over box-bounded parameters: an exhaustive grid,
//! the seeded GA, Nelder–Mead from the base design, or the GA then Nelder–Mead from its best
//! design ([`crate::optimize`]).

use serde::Serialize;

use super::{Design, DesignError, Evaluator, Param};
use crate::optimize::{self, Bounds, GaSettings};

/// The optimisation method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Method {
    /// Exhaustive grid ([`OptimiseSettings::steps`] values per parameter).
    Grid,
    /// The genetic algorithm (seeded, reproducible).
    Ga,
    /// Nelder–Mead from the base design.
    NelderMead,
    /// The GA, then Nelder–Mead from the GA's best design.
    GaNm,
}

impl Method {
    /// Whether it runs the GA.
    pub fn uses_ga(self) -> bool {
        matches!(self, Method::Ga | Method::GaNm)
    }

    /// Whether it runs Nelder–Mead.
    pub fn uses_nelder_mead(self) -> bool {
        matches!(self, Method::NelderMead | Method::GaNm)
    }

    /// The number of designs it evaluates at most over `dim` parameters (grid: the steps to
    /// the power `dim`; GA: population × (generations + 1); Nelder–Mead: `max_evals`), as a
    /// float: it may be beyond any ceiling.
    pub fn designs(self, s: &OptimiseSettings, dim: usize) -> f64 {
        let ga = s.population as f64 * (s.generations as f64 + 1.0);
        match self {
            Method::Grid => (s.steps as f64).powf(dim as f64),
            Method::Ga => ga,
            Method::NelderMead => s.max_evals as f64,
            Method::GaNm => ga + s.max_evals as f64,
        }
    }
}

/// The methods' settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct OptimiseSettings {
    /// GA: seed of its SplitMix64 generator.
    pub seed: u64,
    /// GA: individuals per generation (≥ 4).
    pub population: usize,
    /// GA: generations after the initial one.
    pub generations: usize,
    /// Grid: values per parameter (endpoints included).
    pub steps: usize,
    /// Nelder–Mead: largest number of evaluations.
    pub max_evals: usize,
}

impl Default for OptimiseSettings {
    /// Seed 1, population 40, 100 generations, 11 steps, 400 evaluations.
    fn default() -> Self {
        Self {
            seed: 1,
            population: 40,
            generations: 100,
            steps: 11,
            max_evals: 400,
        }
    }
}

/// A free parameter and its bounds `[lo, hi]` (the parameter's unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeParam {
    /// The parameter.
    pub param: Param,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// The best design found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DesignOptimum {
    /// The free parameters' values (same order as given).
    pub x: Vec<f64>,
    /// The quantity there (not negated, also when it is minimised).
    pub value: f64,
    /// Evaluations used.
    pub evaluations: usize,
    /// The GA's best quantity after each generation (generation 0 = the initial
    /// population); empty without the GA.
    pub history: Vec<f64>,
}

/// Optimises the evaluator's quantity over the `free` parameters of `base` (maximised or
/// minimised as [`super::Quantity::maximised`] says); a design the evaluator rejects or
/// whose quantity is not finite is never the optimum. Nelder–Mead starts at `base`'s values
/// clamped into the bounds, with initial steps of 0.1 of each range (0.02 after the GA).
pub fn optimise(
    ev: &Evaluator,
    base: &Design,
    free: &[FreeParam],
    method: Method,
    s: &OptimiseSettings,
) -> Result<DesignOptimum, DesignError> {
    let sign = if ev.quantity().maximised() { 1.0 } else { -1.0 };
    let objective = |x: &[f64]| -> f64 {
        let values: Vec<(Param, f64)> = free
            .iter()
            .map(|p| p.param)
            .zip(x.iter().copied())
            .collect();
        let v = ev.eval_at(base, &values);
        if v.is_finite() {
            sign * v
        } else {
            f64::NEG_INFINITY
        }
    };
    let bounds = Bounds::new(
        free.iter().map(|p| p.lo).collect(),
        free.iter().map(|p| p.hi).collect(),
    )?;
    let ga = GaSettings {
        population: s.population,
        generations: s.generations,
        seed: s.seed,
        ..GaSettings::default()
    };
    let x0: Vec<f64> = free
        .iter()
        .map(|p| base.get(p.param).unwrap_or(p.lo).clamp(p.lo, p.hi))
        .collect();
    let mut best = match method {
        Method::Grid => optimize::grid_search(&bounds, &vec![s.steps; free.len()], objective)?,
        Method::Ga | Method::GaNm => optimize::genetic(&bounds, &ga, objective)?,
        Method::NelderMead => {
            optimize::nelder_mead(&bounds, &x0, 0.1, s.max_evals, 1e-10, objective)?
        }
    };
    if method == Method::GaNm {
        let nm = optimize::nelder_mead(&bounds, &best.x, 0.02, s.max_evals, 1e-10, objective)?;
        let evals = best.evaluations + nm.evaluations;
        if nm.value >= best.value {
            best.x = nm.x;
            best.value = nm.value;
        }
        best.evaluations = evals;
    }
    Ok(DesignOptimum {
        x: best.x,
        value: sign * best.value,
        evaluations: best.evaluations,
        history: best.history.iter().map(|v| sign * v).collect(),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::design::{Quantity, QuantityOptions, WristParam};
    use crate::indices::WristReading;
    use cdpr_device::device::Device;
    use cdpr_device::sampling::ShaoReading;

    #[test]
    fn the_ga_is_reproducible_and_stays_in_the_bounds() {
        let d = Device::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../devices/wrist-cdwp.toml"
        ))
        .unwrap();
        let grid = d.workspace.samples(3, ShaoReading::Cap);
        let ev = Evaluator::new(
            &d,
            grid,
            Quantity::Gapti,
            &QuantityOptions::default(),
            WristReading::default(),
        )
        .unwrap();
        let base = Design::of(&d.model).unwrap();
        let free: Vec<FreeParam> = WristParam::TABLE_1
            .iter()
            .map(|(p, lo, hi)| FreeParam {
                param: Param::Wrist(*p),
                lo: *lo,
                hi: *hi,
            })
            .collect();
        let s = OptimiseSettings {
            population: 6,
            generations: 2,
            ..OptimiseSettings::default()
        };
        let a = optimise(&ev, &base, &free, Method::Ga, &s).unwrap();
        let b = optimise(&ev, &base, &free, Method::Ga, &s).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.history.len(), 3);
        assert!(a.history.windows(2).all(|w| w[1] >= w[0]));
        for (x, p) in a.x.iter().zip(&free) {
            assert!((p.lo..=p.hi).contains(x), "{x}");
        }
        assert_eq!(Method::Ga.designs(&s, free.len()), 18.0);
        assert_eq!(Method::Grid.designs(&s, 2), 121.0);
    }
}
