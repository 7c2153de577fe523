//! The design parameters of Shao et al.'s shoulder exoskeleton: the anchor angles e1..e4,
//! the base rotation θ, φ (in °), and the radii R, r and the cuff distance h (in m).

use core::fmt;
use core::str::FromStr;

use cdpr_core::shao::ShaoParams;

use super::DesignParamError;

/// The shoulder parameters with their ranges, for messages.
pub const SHAO_ALLOWED: &str =
    "e1, e2, e3, e4 [0, 180] °, R, r, h [1e-6, 10] m, theta, phi [-180, 180] °";

/// One parameter of [`ShaoParams`], named as in the paper (`e1`..`e4`, `theta`, `phi`, `R`,
/// `r`, `h`). Angles are in ° at this interface and in rad in [`ShaoParams`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShaoParam {
    /// e1 (°): angle of O'B1 and O'B4 from +z'.
    E1,
    /// e2 (°): angle of O'B2 and O'B3 from +z'.
    E2,
    /// e3 (°): angle of oP2 and oP3 from +z.
    E3,
    /// e4 (°): angle of oP1 and oP4 from +z.
    E4,
    /// R (m): the shoulder cuff's radius.
    BaseRadius,
    /// r (m): the arm cuff's radius.
    CuffRadius,
    /// h (m): the arm cuff's distance from the joint centre.
    CuffDistance,
    /// θ (°): the base's rotation about Y (eq 1).
    Theta,
    /// φ (°): the base's rotation about Z (eq 1).
    Phi,
}

impl ShaoParam {
    /// Every parameter, in the order of [`SHAO_ALLOWED`].
    pub const ALL: [ShaoParam; 9] = [
        ShaoParam::E1,
        ShaoParam::E2,
        ShaoParam::E3,
        ShaoParam::E4,
        ShaoParam::BaseRadius,
        ShaoParam::CuffRadius,
        ShaoParam::CuffDistance,
        ShaoParam::Theta,
        ShaoParam::Phi,
    ];

    /// The name (`"e1"`, …, `"R"`, `"r"`, `"h"`, `"theta"`, `"phi"`).
    pub fn name(self) -> &'static str {
        match self {
            ShaoParam::E1 => "e1",
            ShaoParam::E2 => "e2",
            ShaoParam::E3 => "e3",
            ShaoParam::E4 => "e4",
            ShaoParam::BaseRadius => "R",
            ShaoParam::CuffRadius => "r",
            ShaoParam::CuffDistance => "h",
            ShaoParam::Theta => "theta",
            ShaoParam::Phi => "phi",
        }
    }

    /// Whether it is an angle (in ° at this interface).
    pub fn is_angle(self) -> bool {
        !matches!(
            self,
            ShaoParam::BaseRadius | ShaoParam::CuffRadius | ShaoParam::CuffDistance
        )
    }

    /// `"°"` for the angles, `"m"` for the lengths.
    pub fn unit(self) -> &'static str {
        if self.is_angle() { "°" } else { "m" }
    }

    /// The allowed range, inclusive, in [`ShaoParam::unit`]: e1..e4 in [0, 180] °, θ and φ
    /// in [−180, 180] °, the lengths in [1e-6, 10] m.
    pub fn range(self) -> (f64, f64) {
        match self {
            ShaoParam::E1 | ShaoParam::E2 | ShaoParam::E3 | ShaoParam::E4 => (0.0, 180.0),
            ShaoParam::Theta | ShaoParam::Phi => (-180.0, 180.0),
            ShaoParam::BaseRadius | ShaoParam::CuffRadius | ShaoParam::CuffDistance => (1e-6, 10.0),
        }
    }

    /// The value in `p`, in [`ShaoParam::unit`].
    pub fn get(self, p: &ShaoParams) -> f64 {
        match self {
            ShaoParam::E1 => p.e1.to_degrees(),
            ShaoParam::E2 => p.e2.to_degrees(),
            ShaoParam::E3 => p.e3.to_degrees(),
            ShaoParam::E4 => p.e4.to_degrees(),
            ShaoParam::BaseRadius => p.base_radius,
            ShaoParam::CuffRadius => p.cuff_radius,
            ShaoParam::CuffDistance => p.cuff_distance,
            ShaoParam::Theta => p.theta.to_degrees(),
            ShaoParam::Phi => p.phi.to_degrees(),
        }
    }

    /// Sets the value in `p` from `v` in [`ShaoParam::unit`] (no range check:
    /// `ShaoExo::new` checks the parameters it is built from).
    pub fn set(self, p: &mut ShaoParams, v: f64) {
        match self {
            ShaoParam::E1 => p.e1 = v.to_radians(),
            ShaoParam::E2 => p.e2 = v.to_radians(),
            ShaoParam::E3 => p.e3 = v.to_radians(),
            ShaoParam::E4 => p.e4 = v.to_radians(),
            ShaoParam::BaseRadius => p.base_radius = v,
            ShaoParam::CuffRadius => p.cuff_radius = v,
            ShaoParam::CuffDistance => p.cuff_distance = v,
            ShaoParam::Theta => p.theta = v.to_radians(),
            ShaoParam::Phi => p.phi = v.to_radians(),
        }
    }
}

impl FromStr for ShaoParam {
    type Err = DesignParamError;

    /// The parameter of that name (case-sensitive: `R` and `r` differ); an unknown name is
    /// an error that lists [`SHAO_ALLOWED`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ShaoParam::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| DesignParamError::Unknown {
                layout: "shoulder",
                name: s.to_string(),
                allowed: SHAO_ALLOWED.to_string(),
            })
    }
}

impl fmt::Display for ShaoParam {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `R=… r=… e1=…° … e4=…°`: a shoulder design in one line.
pub fn label(p: &ShaoParams) -> String {
    format!(
        "R={} r={} e1={:.0}° e2={:.0}° e3={:.0}° e4={:.0}°",
        p.base_radius,
        p.cuff_radius,
        p.e1.to_degrees(),
        p.e2.to_degrees(),
        p.e3.to_degrees(),
        p.e4.to_degrees()
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_allowed_ones() {
        for p in ShaoParam::ALL {
            assert_eq!(p.name().parse::<ShaoParam>().unwrap(), p);
        }
        let e = "e9".parse::<ShaoParam>().unwrap_err().to_string();
        assert!(e.contains("`e9`") && e.contains(SHAO_ALLOWED), "{e}");
    }

    #[test]
    fn angles_are_degrees_here_and_radians_in_the_params() {
        let mut p = ShaoParams::config_i();
        ShaoParam::E1.set(&mut p, 90.0);
        assert!((p.e1 - core::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((ShaoParam::E1.get(&p) - 90.0).abs() < 1e-12);
        ShaoParam::BaseRadius.set(&mut p, 0.5);
        assert_eq!(p.base_radius, 0.5);
    }
}
