//! What an atlas maps or an optimisation optimises: one number per design.

use core::fmt;
use core::str::FromStr;

/// A quantity of a design over its required workspace.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Shoulder: ratio (0..1) of the main workspace inside the static workspace (figs 8, 9).
    Coverage,
    /// Shoulder: MFI (N per N of gravity); NaN unless the whole main workspace is static.
    Mfi,
    /// Shoulder: AFI (N per N of gravity); NaN unless the whole main workspace is static.
    Afi,
    /// Shoulder: the minimum MFI over the inner designs with full coverage (figs 11, 13);
    /// 0 when none has full coverage, as in the paper.
    MinMfi,
    /// Shoulder: the mean AFI over the inner designs with full coverage (figs 10, 12); 0
    /// when none.
    MeanAfi,
    /// Wrist: GAPTI (eq 21), dimensionless.
    Gapti,
    /// Planar: area share (0..1) of the workspace with i_F ≥ the threshold (N).
    IfShare,
    /// Planar: area-weighted mean i_F over the workspace (N).
    IfMean,
    /// Planar: smallest i_F over the workspace (N).
    IfMin,
    /// Planar: area share (0..1) of the workspace that is wrench-feasible for the load plus
    /// every required wrench (f_min ≤ f ≤ f_max).
    WrenchCoverage,
}

impl Quantity {
    /// Every quantity.
    pub const ALL: [Quantity; 10] = [
        Quantity::Coverage,
        Quantity::Mfi,
        Quantity::Afi,
        Quantity::MinMfi,
        Quantity::MeanAfi,
        Quantity::Gapti,
        Quantity::IfShare,
        Quantity::IfMean,
        Quantity::IfMin,
        Quantity::WrenchCoverage,
    ];

    /// The name on the command line (`coverage`, `min-mfi`, `if-share`, …).
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Coverage => "coverage",
            Quantity::Mfi => "mfi",
            Quantity::Afi => "afi",
            Quantity::MinMfi => "min-mfi",
            Quantity::MeanAfi => "mean-afi",
            Quantity::Gapti => "gapti",
            Quantity::IfShare => "if-share",
            Quantity::IfMean => "if-mean",
            Quantity::IfMin => "if-min",
            Quantity::WrenchCoverage => "wrench-coverage",
        }
    }

    /// What it is, with its unit (the label of plots and summaries).
    pub fn label(self) -> &'static str {
        match self {
            Quantity::Coverage => "workspace ratio (0..1)",
            Quantity::Mfi => "MFI (N per N of gravity)",
            Quantity::Afi => "AFI (N per N of gravity)",
            Quantity::MinMfi => "minimum MFI (N per N of gravity)",
            Quantity::MeanAfi => "average AFI (N per N of gravity)",
            Quantity::Gapti => "GAPTI (dimensionless)",
            Quantity::IfShare => "share of the workspace with i_F ≥ threshold (0..1)",
            Quantity::IfMean => "mean isotropic force i_F (N)",
            Quantity::IfMin => "minimum isotropic force i_F (N)",
            Quantity::WrenchCoverage => "wrench-feasible workspace ratio (0..1)",
        }
    }

    /// Whether it is one of the shoulder's.
    pub fn shoulder(self) -> bool {
        matches!(
            self,
            Quantity::Coverage
                | Quantity::Mfi
                | Quantity::Afi
                | Quantity::MinMfi
                | Quantity::MeanAfi
        )
    }

    /// Whether it is one of the planar layouts'.
    pub fn planar(self) -> bool {
        matches!(
            self,
            Quantity::IfShare | Quantity::IfMean | Quantity::IfMin | Quantity::WrenchCoverage
        )
    }

    /// Whether it scans inner designs in each cell ([`Quantity::MinMfi`],
    /// [`Quantity::MeanAfi`]).
    pub fn uses_inner(self) -> bool {
        matches!(self, Quantity::MinMfi | Quantity::MeanAfi)
    }

    /// Whether optimisation maximises it (otherwise it is minimised).
    pub fn maximised(self) -> bool {
        !matches!(
            self,
            Quantity::Mfi | Quantity::Afi | Quantity::MinMfi | Quantity::MeanAfi
        )
    }
}

/// An unknown quantity name; the message lists the known ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown quantity `{0}`; allowed: coverage, mfi, afi, min-mfi, mean-afi, gapti, if-share, if-mean, if-min, wrench-coverage"
)]
pub struct UnknownQuantity(pub String);

impl FromStr for Quantity {
    type Err = UnknownQuantity;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Quantity::ALL
            .into_iter()
            .find(|q| q.name() == s)
            .ok_or_else(|| UnknownQuantity(s.to_string()))
    }
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn names_round_trip_and_each_quantity_has_one_family() {
        for q in Quantity::ALL {
            assert_eq!(q.name().parse::<Quantity>().unwrap(), q);
            let families = [q.shoulder(), q.planar(), q == Quantity::Gapti];
            assert_eq!(families.iter().filter(|f| **f).count(), 1, "{q}");
        }
        assert!("mfj".parse::<Quantity>().is_err());
    }
}
