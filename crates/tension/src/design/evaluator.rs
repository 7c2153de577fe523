//! The evaluation of a [`Quantity`] for a [`Design`] over a fixed workspace sampling: Shao's
//! coverage, MFI and AFI (and their minimum and mean over inner designs), the wrist's GAPTI
//! and the planar layouts' i_F statistics and wrench-feasible coverage.

use cdpr_core::wrist::Wrist;

use super::{Design, DesignError, Param, Quantity};
use crate::atlas::Axis;
use crate::indices::{self, LafiSign, PlanarEvaluator, ShaoEvaluator, WristReading};
use cdpr_device::device::{Device, Model};
use cdpr_device::sampling::SampleGrid;

/// The options of the planar quantities.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct QuantityOptions {
    /// [`Quantity::IfShare`]'s i_F threshold (N, finite and ≥ 0); required by it.
    pub threshold: Option<f64>,
    /// [`Quantity::WrenchCoverage`]'s extra wrenches `[fx, fy]` (N) on top of holding the
    /// load (empty: the load alone).
    pub wrenches: Vec<[f64; 2]>,
}

/// A range of values of one parameter: `lo, lo + step, …` up to `hi` (as
/// [`Axis::stepped`]), or `lo` and `hi` alone without a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sweep {
    /// The parameter.
    pub param: Param,
    /// First value (the parameter's unit).
    pub lo: f64,
    /// Last value.
    pub hi: f64,
    /// Step (> 0), or `None` for `[lo, hi]`.
    pub step: Option<f64>,
}

impl Sweep {
    /// The values of the sweep.
    pub fn values(&self) -> Vec<f64> {
        match self.step {
            Some(s) => Axis::stepped("", self.lo, self.hi, s).values,
            None => vec![self.lo, self.hi],
        }
    }
}

/// `to = from` after every change of a design (Shao's configuration I: `e3 = e4`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tie {
    /// The parameter that follows.
    pub to: Param,
    /// The parameter it follows.
    pub from: Param,
}

/// Everything needed to evaluate a quantity for a design; shared across threads.
#[derive(Clone, Debug)]
pub struct Evaluator {
    shao: Option<ShaoEvaluator>,
    wrist_grid: Option<SampleGrid>,
    planar: Option<PlanarEvaluator>,
    threshold: f64,
    wrist_reading: WristReading,
    quantity: Quantity,
    inner: Vec<Sweep>,
    ties: Vec<Tie>,
}

impl Evaluator {
    /// Checks that `quantity` applies to `device` with these options, before any work:
    /// a planar quantity needs a planar device; [`Quantity::IfShare`] needs a threshold; a
    /// threshold must be a finite force ≥ 0 N; the planar options apply to the planar
    /// quantities only; the other quantities need a device of their family. Returns the
    /// threshold (0 when none applies).
    pub fn check(
        device: &Device,
        quantity: Quantity,
        threshold: Option<f64>,
        has_wrenches: bool,
    ) -> Result<f64, DesignError> {
        let family_error = || DesignError::Family {
            quantity,
            device: device.name.clone(),
            family: device.model.family(),
        };
        let planar_device = matches!(device.model, Model::Planar3(_) | Model::Planar4(_));
        if quantity.planar() {
            if !planar_device {
                return Err(DesignError::NeedsPlanar {
                    quantity,
                    device: device.name.clone(),
                    family: device.model.family(),
                });
            }
            return match (quantity, threshold) {
                (Quantity::IfShare, None) => Err(DesignError::MissingThreshold(quantity)),
                (_, Some(t)) if !(t.is_finite() && t >= 0.0) => Err(DesignError::Threshold(t)),
                (_, t) => Ok(t.unwrap_or(0.0)),
            };
        }
        if has_wrenches || threshold.is_some() {
            return Err(DesignError::PlanarOptions);
        }
        match (&device.model, quantity.shoulder()) {
            (Model::Shao(_), true) | (Model::Wrist(_), false) => Ok(0.0),
            _ => Err(family_error()),
        }
    }

    /// An evaluator of `quantity` for the designs of `device` over `grid` (its required
    /// workspace's sampling), after [`Evaluator::check`]. Shao's indices use the compressive
    /// LAFI sign; GAPTI uses `wrist_reading`. No inner designs and no ties until
    /// [`Evaluator::with_inner`] and [`Evaluator::with_ties`].
    pub fn new(
        device: &Device,
        grid: SampleGrid,
        quantity: Quantity,
        options: &QuantityOptions,
        wrist_reading: WristReading,
    ) -> Result<Self, DesignError> {
        let threshold = Self::check(
            device,
            quantity,
            options.threshold,
            !options.wrenches.is_empty(),
        )?;
        let mut ev = Self {
            shao: None,
            wrist_grid: None,
            planar: None,
            threshold,
            wrist_reading,
            quantity,
            inner: Vec::new(),
            ties: Vec::new(),
        };
        match &device.model {
            Model::Planar3(_) | Model::Planar4(_) => {
                ev.planar = Some(PlanarEvaluator::new(
                    &grid,
                    device.tension.f_min,
                    device.tension.f_max,
                    &options.wrenches,
                )?);
            }
            Model::Shao(_) => ev.shao = Some(ShaoEvaluator::new(&grid, LafiSign::Compressive)),
            Model::Wrist(_) => ev.wrist_grid = Some(grid),
            Model::General(_) => {
                return Err(DesignError::Family {
                    quantity,
                    device: device.name.clone(),
                    family: device.model.family(),
                });
            }
        }
        Ok(ev)
    }

    /// With the inner designs that [`Quantity::MinMfi`] and [`Quantity::MeanAfi`] scan in
    /// each design (every combination of the sweeps' values; with e1 or e2 among them, the
    /// combinations with e2 > e1 are skipped: configuration II's constraint e2 ≤ e1).
    pub fn with_inner(mut self, inner: Vec<Sweep>) -> Self {
        self.inner = inner;
        self
    }

    /// With ties applied, in order, after every change of a design.
    pub fn with_ties(mut self, ties: Vec<Tie>) -> Self {
        self.ties = ties;
        self
    }

    /// The quantity.
    pub fn quantity(&self) -> Quantity {
        self.quantity
    }

    /// What is evaluated, with its unit (the threshold named for [`Quantity::IfShare`]).
    pub fn label(&self) -> String {
        match self.quantity {
            Quantity::IfShare => format!(
                "share of the workspace with i_F ≥ {} N (0..1)",
                self.threshold
            ),
            q => q.label().to_string(),
        }
    }

    /// Applies the ties to `design`.
    pub fn tie(&self, design: &mut Design) -> Result<(), DesignError> {
        for t in &self.ties {
            let v = design.get(t.from)?;
            design.set(t.to, v)?;
        }
        Ok(())
    }

    /// The quantity for `base` with `values` set, then the ties applied; `NaN` when a value
    /// is rejected or the design cannot be evaluated.
    pub fn eval_at(&self, base: &Design, values: &[(Param, f64)]) -> f64 {
        let mut d = *base;
        for (p, v) in values {
            if d.set(*p, *v).is_err() {
                return f64::NAN;
            }
        }
        if self.tie(&mut d).is_err() {
            return f64::NAN;
        }
        self.eval(&d)
    }

    /// The quantity for `design`; `NaN` when it cannot be evaluated.
    pub fn eval(&self, design: &Design) -> f64 {
        self.try_eval(design).unwrap_or(f64::NAN)
    }

    /// The quantity for `design` (ties are not applied: see [`Evaluator::eval_at`]).
    pub fn try_eval(&self, design: &Design) -> Result<f64, DesignError> {
        let q = self.quantity;
        match (design, &self.shao, &self.planar, &self.wrist_grid) {
            (Design::Shao(p), Some(ev), _, _) => match q {
                Quantity::Coverage => Ok(ev.stats(p)?.coverage),
                Quantity::Mfi | Quantity::Afi => {
                    let s = ev.stats(p)?;
                    if s.infeasible > 0 {
                        return Ok(f64::NAN);
                    }
                    Ok(if q == Quantity::Mfi { s.mfi } else { s.afi })
                }
                Quantity::MinMfi | Quantity::MeanAfi => {
                    let mut best = f64::INFINITY;
                    let (mut sum, mut k) = (0.0, 0usize);
                    self.for_each_inner(&self.inner, *design, &mut |d| {
                        if let Design::Shao(p) = d
                            && let Ok(s) = ev.stats(&p)
                            && s.infeasible == 0
                        {
                            best = best.min(s.mfi);
                            sum += s.afi;
                            k += 1;
                        }
                    })?;
                    Ok(match (q, k) {
                        (_, 0) => 0.0,
                        (Quantity::MinMfi, _) => best,
                        _ => sum / k as f64,
                    })
                }
                _ => Err(DesignError::Mismatch(q)),
            },
            (Design::Planar(p), _, Some(ev), _) => {
                let s = ev.stats(p, &[self.threshold])?;
                match q {
                    Quantity::IfShare => Ok(s.shares[0]),
                    Quantity::IfMean => Ok(s.mean_if),
                    Quantity::IfMin => Ok(s.min_if),
                    Quantity::WrenchCoverage => Ok(s.coverage),
                    _ => Err(DesignError::Mismatch(q)),
                }
            }
            (Design::Wrist(p), _, _, Some(g)) => {
                let w = Wrist::new(*p)?;
                Ok(indices::gapti(&w, g, self.wrist_reading)?.gapti)
            }
            _ => Err(DesignError::Mismatch(q)),
        }
    }

    fn for_each_inner(
        &self,
        inner: &[Sweep],
        base: Design,
        f: &mut dyn FnMut(Design),
    ) -> Result<(), DesignError> {
        match inner.split_first() {
            None => {
                let mut d = base;
                self.tie(&mut d)?;
                f(d);
                Ok(())
            }
            Some((r, rest)) => {
                let constrained = inner.iter().any(|r| {
                    matches!(
                        r.param,
                        Param::Shao(super::ShaoParam::E1 | super::ShaoParam::E2)
                    )
                });
                for v in r.values() {
                    let mut d = base;
                    d.set(r.param, v)?;
                    // Configuration II's constraint e2 ≤ e1.
                    if let Design::Shao(p) = d
                        && p.e2 > p.e1 + 1e-12
                        && constrained
                    {
                        continue;
                    }
                    self.for_each_inner(rest, d, f)?;
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::design::ShaoParam;
    use cdpr_device::sampling::ShaoReading;

    fn device(name: &str) -> Device {
        Device::load(format!(
            "{}/../../devices/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
    }

    fn evaluator(d: &Device, q: Quantity, o: &QuantityOptions) -> Result<Evaluator, DesignError> {
        let grid = d.workspace.samples(5, ShaoReading::Cap);
        Evaluator::new(d, grid, q, o, WristReading::default())
    }

    #[test]
    fn quantities_of_another_family_and_misplaced_options_are_refused() {
        let shao = device("shao-config1");
        let planar = device("sophia4");
        let none = QuantityOptions::default();
        assert!(matches!(
            evaluator(&shao, Quantity::IfMean, &none),
            Err(DesignError::NeedsPlanar { .. })
        ));
        assert!(matches!(
            evaluator(&shao, Quantity::Gapti, &none),
            Err(DesignError::Family { .. })
        ));
        assert!(matches!(
            evaluator(&planar, Quantity::IfShare, &none),
            Err(DesignError::MissingThreshold(Quantity::IfShare))
        ));
        let bad = QuantityOptions {
            threshold: Some(-1.0),
            wrenches: vec![],
        };
        assert_eq!(
            evaluator(&planar, Quantity::IfShare, &bad).unwrap_err(),
            DesignError::Threshold(-1.0)
        );
        let t = QuantityOptions {
            threshold: Some(10.0),
            wrenches: vec![],
        };
        assert_eq!(
            evaluator(&shao, Quantity::Coverage, &t).unwrap_err(),
            DesignError::PlanarOptions
        );
        assert!(evaluator(&planar, Quantity::IfShare, &t).is_ok());
    }

    #[test]
    fn eval_at_sets_the_values_then_applies_the_ties() {
        let d = device("shao-config1");
        let base = Design::of(&d.model).unwrap();
        let (e3, e4) = (Param::Shao(ShaoParam::E3), Param::Shao(ShaoParam::E4));
        let ev = evaluator(&d, Quantity::Coverage, &QuantityOptions::default())
            .unwrap()
            .with_ties(vec![Tie { to: e3, from: e4 }]);
        let mut by_hand = base;
        by_hand.set(e4, 60.0).unwrap();
        by_hand.set(e3, 60.0).unwrap();
        let direct = ev.try_eval(&by_hand).unwrap();
        assert_eq!(ev.eval_at(&base, &[(e4, 60.0)]), direct);
        assert!((0.0..=1.0).contains(&direct));
        // A design of another family is refused, and a rejected design gives NaN.
        let wrist = Design::of(&device("wrist-cdwp").model).unwrap();
        assert_eq!(
            ev.try_eval(&wrist).unwrap_err(),
            DesignError::Mismatch(Quantity::Coverage)
        );
        let r = Param::Shao(ShaoParam::BaseRadius);
        assert!(ev.eval_at(&base, &[(r, -1.0)]).is_nan());
    }

    #[test]
    fn min_mfi_is_zero_when_no_inner_design_covers_the_workspace() {
        let d = device("shao-config1");
        let base = Design::of(&d.model).unwrap();
        let e1 = Param::Shao(ShaoParam::E1);
        let ev = evaluator(&d, Quantity::MinMfi, &QuantityOptions::default()).unwrap();
        // Without inner designs, the cell itself is the only design scanned.
        let own = ev.try_eval(&base).unwrap();
        let mfi = evaluator(&d, Quantity::Mfi, &QuantityOptions::default())
            .unwrap()
            .try_eval(&base)
            .unwrap();
        assert!(own == mfi || (own == 0.0 && mfi.is_nan()), "{own} {mfi}");
        // e1 = 0 pulls every base anchor onto the arm's side: no full coverage.
        let ev = ev.with_inner(vec![Sweep {
            param: e1,
            lo: 0.0,
            hi: 0.0,
            step: Some(1.0),
        }]);
        assert_eq!(ev.try_eval(&base).unwrap(), 0.0);
    }
}
