//! The device designer's design space: the parameters that atlases and optimisers vary,
//! per family, and the evaluation of a design's quantity beside the indices.
//!
//! * [`Design`]: one design of a family (Shao's shoulder exoskeleton, Sanjuan's wrist, a
//!   Sophia planar layout), and [`Param`], one of its parameters, resolved from its name
//!   ([`Design::param`]; [`ShaoParam`] and [`WristParam`] parse with `FromStr`, the planar
//!   layouts carry their own table, [`PlanarDesign::params`]).
//! * [`Quantity`]: what an atlas maps or an optimisation optimises, and [`Evaluator`],
//!   which computes it for a design.
//! * [`atlas()`] maps a quantity over a 1-D or 2-D grid of designs; [`optimise()`] searches
//!   box bounds by grid, GA, Nelder–Mead or GA then Nelder–Mead.
//!
//! Units: a parameter's value is in its [`Param::unit`], the unit of the paper's tables: m
//! for lengths, ° for angles (the planar tilt is named `tilt_deg`). [`Design`] holds SI
//! values (radians); the conversion happens in [`Design::get`] and [`Design::set`].

use cdpr_core::ModelError;
use cdpr_core::shao::ShaoParams;
use cdpr_core::wrist::WristParams;

use crate::indices::IndexError;
use cdpr_device::device::Model;

pub mod atlas;
pub mod evaluator;
pub mod optimise;
pub mod planar;
pub mod quantity;
pub mod shao;
pub mod wrist;

pub use atlas::atlas;
pub use evaluator::{Evaluator, QuantityOptions, Sweep, Tie};
pub use optimise::{DesignOptimum, FreeParam, Method, OptimiseSettings, optimise};
pub use planar::{GUIDED_PARAMS, PlanarDesign, PlanarDim, PlanarParam, TRAPEZOID_PARAMS};
pub use quantity::Quantity;
pub use shao::{SHAO_ALLOWED, ShaoParam};
pub use wrist::{WRIST_ALLOWED, WristParam};

/// A named design parameter that is unknown, out of range, or a layout that the planar
/// design parameters do not describe.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignParamError {
    /// No parameter of that name.
    #[error("unknown {layout} parameter `{name}`; allowed: {allowed}")]
    Unknown {
        /// The layout's name.
        layout: &'static str,
        /// The name given.
        name: String,
        /// The allowed names with their ranges.
        allowed: String,
    },
    /// A value outside the parameter's range.
    #[error("{name} = {value} is out of range; allowed: [{lo}, {hi}] {unit}")]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        lo: f64,
        /// Largest allowed value.
        hi: f64,
        /// Unit of the value and the range.
        unit: &'static str,
    },
    /// The device's exits are not a layout the parameters describe.
    #[error("{0}")]
    Layout(String),
    /// A parameter of one family used on a design of another.
    #[error("`{name}` is not a parameter of a {family} design")]
    Family {
        /// The parameter.
        name: &'static str,
        /// The design's family.
        family: &'static str,
    },
}

/// Why a design could not be evaluated, or an atlas or optimisation set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// A parameter is unknown or its value out of range.
    #[error(transparent)]
    Param(#[from] DesignParamError),
    /// An index could not be computed.
    #[error(transparent)]
    Index(#[from] IndexError),
    /// The device model rejected the design.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// An optimisation could not start.
    #[error(transparent)]
    Optimise(#[from] crate::optimize::OptimizeError),
    /// A planar quantity asked of a device of another family.
    #[error("quantity {quantity:?} needs a planar device; {device} is {family}")]
    NeedsPlanar {
        /// The quantity.
        quantity: Quantity,
        /// The device's name.
        device: String,
        /// The device's family.
        family: &'static str,
    },
    /// [`Quantity::IfShare`] without its threshold.
    #[error("quantity {0:?} needs an i_F threshold (N)")]
    MissingThreshold(Quantity),
    /// A threshold that is not a finite force ≥ 0 N.
    #[error("threshold {0} N is out of range; allowed: a force ≥ 0 N")]
    Threshold(f64),
    /// A threshold or required wrenches given for a quantity that is not planar.
    #[error("a threshold and required wrenches apply to the planar quantities only")]
    PlanarOptions,
    /// A quantity of another family than the device's.
    #[error(
        "quantity {quantity:?} does not apply to {device} ({family}): shoulder devices take coverage, mfi, afi, min-mfi, mean-afi; wrist devices take gapti; planar devices take if-share, if-mean, if-min, wrench-coverage"
    )]
    Family {
        /// The quantity.
        quantity: Quantity,
        /// The device's name.
        device: String,
        /// The device's family.
        family: &'static str,
    },
    /// The design is not of the evaluator's family.
    #[error("quantity {0:?} does not apply to this design")]
    Mismatch(Quantity),
}

/// A design that atlases and optimisers vary (SI values).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Design {
    /// Shao's shoulder exoskeleton.
    Shao(ShaoParams),
    /// Sanjuan's wrist prosthesis.
    Wrist(WristParams),
    /// A Sophia planar layout.
    Planar(PlanarDesign),
}

/// One parameter of a [`Design`], of the design's family.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Param {
    /// A shoulder parameter.
    Shao(ShaoParam),
    /// A wrist parameter.
    Wrist(WristParam),
    /// A planar layout's parameter (an entry of [`TRAPEZOID_PARAMS`] or [`GUIDED_PARAMS`]).
    Planar(PlanarParam),
}

impl Param {
    /// The name, as given on the command line (`e1`, `R`, `ra`, `lower_m`, …).
    pub fn name(&self) -> &'static str {
        match self {
            Param::Shao(p) => p.name(),
            Param::Wrist(p) => p.name(),
            Param::Planar(p) => p.name,
        }
    }

    /// The unit of its values: `"m"` or `"°"`.
    pub fn unit(&self) -> &'static str {
        match self {
            Param::Shao(p) => p.unit(),
            Param::Wrist(_) => "m",
            Param::Planar(p) => p.unit,
        }
    }

    /// The allowed range `(lo, hi)`, inclusive, in [`Param::unit`].
    pub fn range(&self) -> (f64, f64) {
        match self {
            Param::Shao(p) => p.range(),
            Param::Wrist(p) => p.range(),
            Param::Planar(p) => (p.lo, p.hi),
        }
    }

    /// `Ok` when `v` lies in [`Param::range`]; otherwise the error names the parameter,
    /// the value and the range.
    pub fn check(&self, v: f64) -> Result<(), DesignParamError> {
        let (lo, hi) = self.range();
        if v >= lo && v <= hi {
            Ok(())
        } else {
            Err(DesignParamError::OutOfRange {
                name: self.name(),
                value: v,
                lo,
                hi,
                unit: self.unit(),
            })
        }
    }
}

impl Design {
    /// The design of a device model (planar models: [`PlanarDesign::from_model`]).
    pub fn of(model: &Model) -> Result<Self, DesignParamError> {
        match model {
            Model::Shao(e) => Ok(Design::Shao(*e.params())),
            Model::Wrist(w) => Ok(Design::Wrist(*w.params())),
            Model::Planar3(_) | Model::Planar4(_) => {
                Ok(Design::Planar(PlanarDesign::from_model(model)?))
            }
            Model::General(_) => Err(DesignParamError::Layout(format!(
                "a {} device has no design parameters yet (the designer covers the planar, shao and wrist families)",
                model.family()
            ))),
        }
    }

    /// The family's name in messages (`"shoulder"`, `"wrist"`, or the planar layout's).
    pub fn family(&self) -> &'static str {
        match self {
            Design::Shao(_) => "shoulder",
            Design::Wrist(_) => "wrist",
            Design::Planar(p) => p.layout(),
        }
    }

    /// The parameter called `name` in this design's family; an unknown name is an error
    /// that lists the allowed names with their ranges.
    pub fn param(&self, name: &str) -> Result<Param, DesignParamError> {
        match self {
            Design::Shao(_) => name.parse().map(Param::Shao),
            Design::Wrist(_) => name.parse().map(Param::Wrist),
            Design::Planar(p) => p.param(name).map(Param::Planar),
        }
    }

    /// The allowed parameters with their ranges, for messages.
    pub fn allowed(&self) -> String {
        match self {
            Design::Shao(_) => SHAO_ALLOWED.to_string(),
            Design::Wrist(_) => WRIST_ALLOWED.to_string(),
            Design::Planar(p) => p.allowed(),
        }
    }

    /// The value of `p` in its unit (° for angles). Errors when `p` is of another family.
    pub fn get(&self, p: Param) -> Result<f64, DesignParamError> {
        match (self, p) {
            (Design::Shao(d), Param::Shao(q)) => Ok(q.get(d)),
            (Design::Wrist(d), Param::Wrist(q)) => Ok(q.get(d)),
            (Design::Planar(d), Param::Planar(q)) => d.value(q),
            _ => Err(self.foreign(p)),
        }
    }

    /// Sets `p` to `v` (in its unit, ° for angles). The planar layouts check the range
    /// ([`PlanarDesign::set`]); the shoulder and wrist models check theirs when the design
    /// is evaluated (validate input with [`Param::check`] first). Errors when `p` is of
    /// another family.
    pub fn set(&mut self, p: Param, v: f64) -> Result<(), DesignParamError> {
        match (&mut *self, p) {
            (Design::Shao(d), Param::Shao(q)) => {
                q.set(d, v);
                Ok(())
            }
            (Design::Wrist(d), Param::Wrist(q)) => {
                q.set(d, v);
                Ok(())
            }
            (Design::Planar(d), Param::Planar(q)) => d.set_value(q, v),
            _ => Err(self.foreign(p)),
        }
    }

    fn foreign(&self, p: Param) -> DesignParamError {
        DesignParamError::Family {
            name: p.name(),
            family: self.family(),
        }
    }

    /// A one-line description of the design, for titles and summaries.
    pub fn label(&self) -> String {
        match self {
            Design::Shao(p) => shao::label(p),
            Design::Wrist(p) => wrist::label(p),
            Design::Planar(p) => p
                .params()
                .iter()
                .map(|q| format!("{}={:.3}", q.name, p.value(*q).unwrap_or(f64::NAN)))
                .collect::<Vec<_>>()
                .join(" "),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use cdpr_core::wrist::WristParams;

    #[test]
    fn parameters_resolve_per_family_and_errors_name_value_and_range() {
        let shao = Design::Shao(ShaoParams::config_i());
        let p = shao.param("e1").unwrap();
        assert_eq!((p.name(), p.unit(), p.range()), ("e1", "°", (0.0, 180.0)));
        assert!((shao.get(p).unwrap() - 100.0).abs() < 1e-9);
        let e = p.check(200.0).unwrap_err().to_string();
        assert_eq!(e, "e1 = 200 is out of range; allowed: [0, 180] °");
        let e = shao.param("ra").unwrap_err().to_string();
        assert!(e.starts_with("unknown shoulder parameter `ra`"), "{e}");
        // A parameter of another family is refused by get and set.
        let mut wrist = Design::Wrist(WristParams {
            ra: 0.03,
            rb: 0.03,
            h: 0.08,
            hb: 0.015,
            load_mass: 0.0,
            load_com: 0.0,
            gravity_dir: [0.0, 0.0, -1.0],
        });
        let e1 = Param::Shao(ShaoParam::E1);
        assert!(matches!(
            wrist.get(e1),
            Err(DesignParamError::Family { .. })
        ));
        assert!(wrist.set(e1, 1.0).is_err());
        let hb = wrist.param("hb").unwrap();
        wrist.set(hb, 0.02).unwrap();
        assert_eq!(wrist.get(hb).unwrap(), 0.02);
    }
}
