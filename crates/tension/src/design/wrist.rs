//! The design parameters of Sanjuan et al.'s wrist prosthesis: the anchor triangles'
//! circumradii Ra, Rb, the joint centre's distance h and the distal anchors' distance hb (in
//! m), and the bounds of the paper's optimisation (Table 1).

use core::fmt;
use core::str::FromStr;

use cdpr_core::wrist::WristParams;

use super::DesignParamError;

/// The wrist parameters with their ranges, for messages.
pub const WRIST_ALLOWED: &str = "ra, rb, h [1e-6, 1] m, hb [0, 1] m";

/// One parameter of [`WristParams`] (m).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WristParam {
    /// Ra: circumradius of the proximal anchor triangle.
    Ra,
    /// Rb: circumradius of the distal anchor triangle.
    Rb,
    /// h: distance from the base origin A_o to the joint centre B_o.
    H,
    /// hb: distance from the joint centre to the distal anchor plane.
    Hb,
}

impl WristParam {
    /// Every parameter.
    pub const ALL: [WristParam; 4] = [
        WristParam::Ra,
        WristParam::Rb,
        WristParam::H,
        WristParam::Hb,
    ];

    /// Sanjuan's Table 1: the bounds of the GA over the four parameters (m).
    pub const TABLE_1: [(WristParam, f64, f64); 4] = [
        (WristParam::Ra, 0.022, 0.042),
        (WristParam::Rb, 0.019, 0.040),
        (WristParam::H, 0.050, 0.120),
        (WristParam::Hb, 0.013, 0.022),
    ];

    /// The name (`"ra"`, `"rb"`, `"h"`, `"hb"`).
    pub fn name(self) -> &'static str {
        match self {
            WristParam::Ra => "ra",
            WristParam::Rb => "rb",
            WristParam::H => "h",
            WristParam::Hb => "hb",
        }
    }

    /// The allowed range (m), inclusive: [1e-6, 1] for ra, rb and h, [0, 1] for hb (as
    /// `Wrist::new` checks them).
    pub fn range(self) -> (f64, f64) {
        match self {
            WristParam::Ra | WristParam::Rb | WristParam::H => (1e-6, 1.0),
            WristParam::Hb => (0.0, 1.0),
        }
    }

    /// The value in `p` (m).
    pub fn get(self, p: &WristParams) -> f64 {
        match self {
            WristParam::Ra => p.ra,
            WristParam::Rb => p.rb,
            WristParam::H => p.h,
            WristParam::Hb => p.hb,
        }
    }

    /// Sets the value in `p` (m; no range check: `Wrist::new` checks the parameters it is
    /// built from).
    pub fn set(self, p: &mut WristParams, v: f64) {
        match self {
            WristParam::Ra => p.ra = v,
            WristParam::Rb => p.rb = v,
            WristParam::H => p.h = v,
            WristParam::Hb => p.hb = v,
        }
    }
}

impl FromStr for WristParam {
    type Err = DesignParamError;

    /// The parameter of that name; an unknown name is an error that lists
    /// [`WRIST_ALLOWED`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        WristParam::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| DesignParamError::Unknown {
                layout: "wrist",
                name: s.to_string(),
                allowed: WRIST_ALLOWED.to_string(),
            })
    }
}

impl fmt::Display for WristParam {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `Ra=… Rb=… h=… hb=… mm`: a wrist design in one line.
pub fn label(p: &WristParams) -> String {
    format!(
        "Ra={:.2} Rb={:.2} h={:.1} hb={:.1} mm",
        p.ra * 1e3,
        p.rb * 1e3,
        p.h * 1e3,
        p.hb * 1e3
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn names_round_trip_and_table_1_lies_in_the_ranges() {
        for p in WristParam::ALL {
            assert_eq!(p.name().parse::<WristParam>().unwrap(), p);
        }
        for (p, lo, hi) in WristParam::TABLE_1 {
            let (a, b) = p.range();
            assert!(a <= lo && lo < hi && hi <= b, "{p}");
        }
        let e = "e1".parse::<WristParam>().unwrap_err().to_string();
        assert!(e.contains("unknown wrist parameter `e1`"), "{e}");
    }
}
