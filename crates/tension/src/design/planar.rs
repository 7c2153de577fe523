//! Sophia's planar layouts as named design parameters: the Sophia-4 trapezoid (base widths,
//! height, tilt) and the Sophia-3 guided layout (upper spread and height, guide height,
//! travel, tilt), read from and written back to a device model.

use cdpr_core::ModelError;
use serde::Serialize;

use super::DesignParamError;

/// One named parameter of a planar layout, in the unit of its name's suffix (`_m`: m,
/// `_deg`: degrees).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PlanarParam {
    /// Name, e.g. `"lower_m"`.
    pub name: &'static str,
    /// Unit (`"m"` or `"°"`).
    pub unit: &'static str,
    /// Smallest allowed value.
    pub lo: f64,
    /// Largest allowed value.
    pub hi: f64,
    /// What it is.
    pub doc: &'static str,
    /// Which dimension of the layout it sets.
    pub dim: PlanarDim,
}

/// The dimensions of the planar layouts that [`PlanarParam`]s name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanarDim {
    /// Sophia-4: the lower base's width (m).
    Lower,
    /// Sophia-4: the upper base's width; Sophia-3: the upper exits' spread (m).
    Upper,
    /// Sophia-4: the distance between the bases (m).
    Height,
    /// Sophia-3: y of the upper exits (m).
    UpperY,
    /// Sophia-3: y of the block's guide (m).
    GuideY,
    /// Sophia-3: the block's travel (m).
    Travel,
    /// Both: the table's tilt (°).
    Tilt,
}

const MAX_SPAN: f64 = 10.0;

/// The parameters of the Sophia-4 trapezoid ([`PlanarDesign::Trapezoid`]).
pub const TRAPEZOID_PARAMS: [PlanarParam; 4] = [
    PlanarParam {
        name: "lower_m",
        unit: "m",
        lo: 0.0,
        hi: MAX_SPAN,
        doc: "width of the lower base (distance M1-M2)",
        dim: PlanarDim::Lower,
    },
    PlanarParam {
        name: "upper_m",
        unit: "m",
        lo: 0.0,
        hi: MAX_SPAN,
        doc: "width of the upper base (distance M4-M3)",
        dim: PlanarDim::Upper,
    },
    PlanarParam {
        name: "height_m",
        unit: "m",
        lo: 0.01,
        hi: MAX_SPAN,
        doc: "height of the trapezoid (distance between the two bases)",
        dim: PlanarDim::Height,
    },
    PlanarParam {
        name: "tilt_deg",
        unit: "°",
        lo: 0.0,
        hi: 60.0,
        doc: "table tilt",
        dim: PlanarDim::Tilt,
    },
];

/// The parameters of the Sophia-3 layout ([`PlanarDesign::Guided`]).
pub const GUIDED_PARAMS: [PlanarParam; 5] = [
    PlanarParam {
        name: "upper_m",
        unit: "m",
        lo: 0.01,
        hi: MAX_SPAN,
        doc: "spread of the two fixed upper exits",
        dim: PlanarDim::Upper,
    },
    PlanarParam {
        name: "upper_y_m",
        unit: "m",
        lo: -MAX_SPAN,
        hi: MAX_SPAN,
        doc: "y of the upper exits",
        dim: PlanarDim::UpperY,
    },
    PlanarParam {
        name: "guide_y_m",
        unit: "m",
        lo: -MAX_SPAN,
        hi: MAX_SPAN,
        doc: "y of the linear guide of the moving block",
        dim: PlanarDim::GuideY,
    },
    PlanarParam {
        name: "travel_m",
        unit: "m",
        lo: 0.0,
        hi: MAX_SPAN,
        doc: "travel of the moving block, centred where the device file centres it",
        dim: PlanarDim::Travel,
    },
    PlanarParam {
        name: "tilt_deg",
        unit: "°",
        lo: 0.0,
        hi: 60.0,
        doc: "table tilt",
        dim: PlanarDim::Tilt,
    },
];

/// A planar layout described by design parameters. The centres of the device file are
/// kept: changing a width moves both exits of that base symmetrically about the base's
/// midpoint, changing the height moves both bases symmetrically about their mid-line, and
/// changing the travel moves both ends of the guide about its midpoint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "layout", rename_all = "kebab-case")]
pub enum PlanarDesign {
    /// Sophia-4: exits M1 `(lower_cx − lower/2, cy − height/2)`, M2 `(lower_cx + lower/2,
    /// cy − height/2)`, M3 `(upper_cx + upper/2, cy + height/2)`, M4 `(upper_cx − upper/2,
    /// cy + height/2)` (counter-clockwise from lower left, as in devices/sophia4.toml).
    Trapezoid {
        /// Lower base width (m).
        lower: f64,
        /// Upper base width (m).
        upper: f64,
        /// Height (m).
        height: f64,
        /// x of the lower base's midpoint (m).
        lower_cx: f64,
        /// x of the upper base's midpoint (m).
        upper_cx: f64,
        /// y of the mid-line between the bases (m).
        cy: f64,
        /// Moving mass (kg).
        mass: f64,
        /// Table tilt (rad).
        tilt: f64,
    },
    /// Sophia-3: fixed exits `(upper_cx ∓ upper/2, upper_y)` (left, right) and a block on the
    /// guide `y = guide_y` over `[guide_cx − travel/2, guide_cx + travel/2]`.
    Guided {
        /// Spread of the upper exits (m).
        upper: f64,
        /// y of the upper exits (m).
        upper_y: f64,
        /// x of the upper exits' midpoint (m).
        upper_cx: f64,
        /// y of the guide (m).
        guide_y: f64,
        /// Travel of the block (m).
        travel: f64,
        /// x of the middle of the travel (m).
        guide_cx: f64,
        /// Moving mass (kg).
        mass: f64,
        /// Table tilt (rad).
        tilt: f64,
    },
}

fn fixed_xy(e: &cdpr_core::planar::Exit) -> Option<(f64, f64)> {
    match *e {
        cdpr_core::planar::Exit::Fixed { x, y } => Some((x, y)),
        cdpr_core::planar::Exit::Slider { .. } => None,
    }
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

impl PlanarDesign {
    /// The design parameters of a planar device model (`Model::Planar3` or `Planar4`).
    pub fn from_model(model: &cdpr_device::device::Model) -> Result<Self, DesignParamError> {
        use cdpr_device::device::Model;
        match model {
            Model::Planar4(r) => {
                let e = r.exits();
                let pts: Option<Vec<(f64, f64)>> = e.iter().map(fixed_xy).collect();
                let p = pts.unwrap_or_default();
                let ok = p.len() == 4
                    && same(p[0].1, p[1].1)
                    && same(p[2].1, p[3].1)
                    && p[2].1 > p[0].1
                    && p[1].0 >= p[0].0
                    && p[2].0 >= p[3].0;
                if !ok {
                    return Err(DesignParamError::Layout(
                        "the Sophia-4 design parameters need four fixed exits M1..M4 counter-clockwise from lower left: M1, M2 on one horizontal line, M3, M4 on another above it".into(),
                    ));
                }
                Ok(PlanarDesign::Trapezoid {
                    lower: p[1].0 - p[0].0,
                    upper: p[2].0 - p[3].0,
                    height: p[2].1 - p[0].1,
                    lower_cx: 0.5 * (p[0].0 + p[1].0),
                    upper_cx: 0.5 * (p[2].0 + p[3].0),
                    cy: 0.5 * (p[0].1 + p[2].1),
                    mass: r.mass(),
                    tilt: r.tilt(),
                })
            }
            Model::Planar3(r) => {
                let e = r.exits();
                let layout = match (fixed_xy(&e[0]), fixed_xy(&e[1]), e[2]) {
                    (Some(a), Some(b), cdpr_core::planar::Exit::Slider { y, x_min, x_max })
                        if same(a.1, b.1) && b.0 > a.0 =>
                    {
                        Some(PlanarDesign::Guided {
                            upper: b.0 - a.0,
                            upper_y: a.1,
                            upper_cx: 0.5 * (a.0 + b.0),
                            guide_y: y,
                            travel: x_max - x_min,
                            guide_cx: 0.5 * (x_min + x_max),
                            mass: r.mass(),
                            tilt: r.tilt(),
                        })
                    }
                    _ => None,
                };
                layout.ok_or_else(|| {
                    DesignParamError::Layout(
                        "the Sophia-3 design parameters need exits [upper left, upper right, moving block]: two fixed exits on one horizontal line, left first, then an exit on a linear guide".into(),
                    )
                })
            }
            _ => Err(DesignParamError::Layout(format!(
                "planar design parameters need a planar device, not a {} device",
                model.family()
            ))),
        }
    }

    /// The layout's name (`"Sophia-4 trapezoid"`, `"Sophia-3 guided"`).
    pub fn layout(&self) -> &'static str {
        match self {
            PlanarDesign::Trapezoid { .. } => "Sophia-4 trapezoid",
            PlanarDesign::Guided { .. } => "Sophia-3 guided",
        }
    }

    /// The parameters of this layout.
    pub fn params(&self) -> &'static [PlanarParam] {
        match self {
            PlanarDesign::Trapezoid { .. } => &TRAPEZOID_PARAMS,
            PlanarDesign::Guided { .. } => &GUIDED_PARAMS,
        }
    }

    /// The parameters as `name [lo, hi] unit`, comma-separated (for messages).
    pub fn allowed(&self) -> String {
        self.params()
            .iter()
            .map(|p| format!("{} [{}, {}] {}", p.name, p.lo, p.hi, p.unit))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The parameter `name`, with its range.
    pub fn param(&self, name: &str) -> Result<PlanarParam, DesignParamError> {
        self.params()
            .iter()
            .find(|p| p.name == name)
            .copied()
            .ok_or_else(|| DesignParamError::Unknown {
                layout: self.layout(),
                name: name.to_string(),
                allowed: self.allowed(),
            })
    }

    /// The value of parameter `name` (in its unit: m or °).
    pub fn get(&self, name: &str) -> Result<f64, DesignParamError> {
        self.value(self.param(name)?)
    }

    /// Sets parameter `name` to `v` (in its unit: m or °), checking its range.
    pub fn set(&mut self, name: &str, v: f64) -> Result<(), DesignParamError> {
        self.set_value(self.param(name)?, v)
    }

    /// This layout's parameter for `p`'s dimension: `p` itself, or, for a parameter of the
    /// other layout, the entry of this layout's table with the same dimension (`Err` when
    /// this layout has none).
    fn own(&self, p: PlanarParam) -> Result<PlanarParam, DesignParamError> {
        self.params()
            .iter()
            .find(|q| q.dim == p.dim)
            .copied()
            .ok_or_else(|| DesignParamError::Unknown {
                layout: self.layout(),
                name: p.name.to_string(),
                allowed: self.allowed(),
            })
    }

    /// The value of `p` (in its unit: m or °).
    pub fn value(&self, p: PlanarParam) -> Result<f64, DesignParamError> {
        let p = self.own(p)?;
        match (*self, p.dim) {
            (PlanarDesign::Trapezoid { lower, .. }, PlanarDim::Lower) => Ok(lower),
            (
                PlanarDesign::Trapezoid { upper, .. } | PlanarDesign::Guided { upper, .. },
                PlanarDim::Upper,
            ) => Ok(upper),
            (PlanarDesign::Trapezoid { height, .. }, PlanarDim::Height) => Ok(height),
            (PlanarDesign::Guided { upper_y, .. }, PlanarDim::UpperY) => Ok(upper_y),
            (PlanarDesign::Guided { guide_y, .. }, PlanarDim::GuideY) => Ok(guide_y),
            (PlanarDesign::Guided { travel, .. }, PlanarDim::Travel) => Ok(travel),
            (
                PlanarDesign::Trapezoid { tilt, .. } | PlanarDesign::Guided { tilt, .. },
                PlanarDim::Tilt,
            ) => Ok(tilt.to_degrees()),
            _ => Err(DesignParamError::Unknown {
                layout: self.layout(),
                name: p.name.to_string(),
                allowed: self.allowed(),
            }),
        }
    }

    /// Sets `p` to `v` (in its unit: m or °), checking it against this layout's range of
    /// `p`'s dimension; the tilt is capped at `cdpr_core::planar::MAX_TILT`.
    pub fn set_value(&mut self, p: PlanarParam, v: f64) -> Result<(), DesignParamError> {
        let p = self.own(p)?;
        if !(v.is_finite() && v >= p.lo && v <= p.hi) {
            return Err(DesignParamError::OutOfRange {
                name: p.name,
                value: v,
                lo: p.lo,
                hi: p.hi,
                unit: p.unit,
            });
        }
        let layout = self.layout();
        match (&mut *self, p.dim) {
            (PlanarDesign::Trapezoid { lower, .. }, PlanarDim::Lower) => *lower = v,
            (
                PlanarDesign::Trapezoid { upper, .. } | PlanarDesign::Guided { upper, .. },
                PlanarDim::Upper,
            ) => *upper = v,
            (PlanarDesign::Trapezoid { height, .. }, PlanarDim::Height) => *height = v,
            (PlanarDesign::Guided { upper_y, .. }, PlanarDim::UpperY) => *upper_y = v,
            (PlanarDesign::Guided { guide_y, .. }, PlanarDim::GuideY) => *guide_y = v,
            (PlanarDesign::Guided { travel, .. }, PlanarDim::Travel) => *travel = v,
            (
                PlanarDesign::Trapezoid { tilt, .. } | PlanarDesign::Guided { tilt, .. },
                PlanarDim::Tilt,
            ) => {
                *tilt = v.to_radians().min(cdpr_core::planar::MAX_TILT);
            }
            _ => {
                return Err(DesignParamError::Unknown {
                    layout,
                    name: p.name.to_string(),
                    allowed: self.allowed(),
                });
            }
        }
        Ok(())
    }

    /// The exits of this design.
    pub fn exits(&self) -> Vec<cdpr_core::planar::Exit> {
        use cdpr_core::planar::Exit;
        match *self {
            PlanarDesign::Trapezoid {
                lower,
                upper,
                height,
                lower_cx,
                upper_cx,
                cy,
                ..
            } => {
                let (yl, yu) = (cy - 0.5 * height, cy + 0.5 * height);
                vec![
                    Exit::Fixed {
                        x: lower_cx - 0.5 * lower,
                        y: yl,
                    },
                    Exit::Fixed {
                        x: lower_cx + 0.5 * lower,
                        y: yl,
                    },
                    Exit::Fixed {
                        x: upper_cx + 0.5 * upper,
                        y: yu,
                    },
                    Exit::Fixed {
                        x: upper_cx - 0.5 * upper,
                        y: yu,
                    },
                ]
            }
            PlanarDesign::Guided {
                upper,
                upper_y,
                upper_cx,
                guide_y,
                travel,
                guide_cx,
                ..
            } => vec![
                Exit::Fixed {
                    x: upper_cx - 0.5 * upper,
                    y: upper_y,
                },
                Exit::Fixed {
                    x: upper_cx + 0.5 * upper,
                    y: upper_y,
                },
                Exit::Slider {
                    y: guide_y,
                    x_min: guide_cx - 0.5 * travel,
                    x_max: guide_cx + 0.5 * travel,
                },
            ],
        }
    }

    /// The device model of this design (`Err` for a degenerate layout, e.g. all exits on
    /// one line).
    pub fn model(&self) -> Result<cdpr_device::device::Model, ModelError> {
        use cdpr_core::planar::PlanarRobot;
        use cdpr_device::device::Model;
        let e = self.exits();
        Ok(match *self {
            PlanarDesign::Trapezoid { mass, tilt, .. } => {
                Model::Planar4(PlanarRobot::new([e[0], e[1], e[2], e[3]], mass, tilt)?)
            }
            PlanarDesign::Guided { mass, tilt, .. } => {
                Model::Planar3(PlanarRobot::new([e[0], e[1], e[2]], mass, tilt)?)
            }
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn trapezoid() -> PlanarDesign {
        PlanarDesign::Trapezoid {
            lower: 0.4,
            upper: 0.9,
            height: 0.6,
            lower_cx: 0.0,
            upper_cx: 0.0,
            cy: 0.0,
            mass: 1.0,
            tilt: 0.0,
        }
    }

    #[test]
    fn parameters_are_found_by_dimension_in_the_layouts_own_table() {
        let mut t = trapezoid();
        for p in t.params() {
            assert_eq!(t.value(*p).unwrap(), t.get(p.name).unwrap());
        }
        // Sophia-3's upper_m is the trapezoid's upper width, with the trapezoid's range.
        let guided_upper = GUIDED_PARAMS[0];
        assert_eq!(guided_upper.dim, PlanarDim::Upper);
        t.set_value(guided_upper, 0.0).unwrap();
        assert_eq!(t.get("upper_m").unwrap(), 0.0);
        // The trapezoid has no travel.
        let travel = GUIDED_PARAMS[3];
        let e = t.value(travel).unwrap_err().to_string();
        assert!(
            e.contains("unknown Sophia-4 trapezoid parameter `travel_m`"),
            "{e}"
        );
        let e = t.set("height_m", 0.0).unwrap_err().to_string();
        assert_eq!(e, "height_m = 0 is out of range; allowed: [0.01, 10] m");
        t.set("tilt_deg", 30.0).unwrap();
        assert!((t.get("tilt_deg").unwrap() - 30.0).abs() < 1e-12);
    }
}
