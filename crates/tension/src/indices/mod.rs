//! Force and transmission indices of the three papers, plus a capacity margin.
//!
//! * [`zonotope`]: the signed distance from a wrench to the boundary of the available-wrench
//!   zonotope `{W f : f_min ≤ f ≤ f_max}`, computed exactly from its facets
//!   ([`zonotope_margin`]), and the capacity margin of any required wrench
//!   ([`capacity_margin`]).
//! * [`sophia`] (Rosati et al., Sophia-3/4): the isotropic force i_F ([`isotropic_force`]),
//!   the capacity margin of the holding wrench (zero on a flat table), and
//!   [`PlanarEvaluator`], the i_F statistics and wrench-feasible coverage of a planar design.
//! * [`shao`] (Shao et al.'s shoulder exoskeleton): LAFI (eq 12), MFI and AFI (eq 13):
//!   [`ShaoEvaluator`] (fast path used by the atlases) and [`shao_lafi`] (generic path
//!   through `CableRobot`).
//! * [`wrist`] (Sanjuan et al.'s wrist prosthesis): APLTI (eqs 8–20) and GAPTI (eq 21):
//!   [`aplti`], [`wrist_aplti`], [`gapti`].
//! * [`maps`]: one device's static and wrench-feasible membership, capacity margin and i_F
//!   at every node of a workspace sampling, for any family.
//!
//! Every item is re-exported here, so `cdpr_tension::indices::NAME` names each of them.

use cdpr_core::ModelError;
use cdpr_core::solve::SolveError;

pub mod maps;
pub mod shao;
pub mod sophia;
pub mod wrist;
pub mod zonotope;

pub use maps::{
    WorkspaceMap, isotropic_force_map, margin_at, margin_map, share_above, weighted_share,
    workspace_map,
};
pub use shao::{Backend, LafiMap, LafiSign, ShaoEvaluator, ShaoNodeResult, ShaoStats, shao_lafi};
pub use sophia::{PlanarEvaluator, PlanarStats, isotropic_force};
pub use wrist::{
    ApltiMap, WristAxes, WristLever, WristReading, antiparallel_part, aplti, gapti, psi,
    wrist_aplti,
};
pub use zonotope::{Margin, capacity_margin, zonotope_margin};

/// Why an index could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IndexError {
    /// The device model rejected a parameter or a pose.
    #[error("model: {0}")]
    Model(#[from] ModelError),
    /// A tension problem was malformed (infeasibility is not an error: it is counted).
    #[error("tension solver: {0}")]
    Solve(SolveError),
    /// The zonotope facets are only enumerated for 2 to 6 degrees of freedom.
    #[error("zonotope facets are implemented for 2 to 6 degrees of freedom, not {0}")]
    Dimension(usize),
    /// The workspace sampling has no nodes.
    #[error("the workspace sampling is empty")]
    EmptyGrid,
    /// The Clarabel reference solver could not be set up.
    #[error("reference solver: {0}")]
    Reference(String),
}

impl From<SolveError> for IndexError {
    fn from(e: SolveError) -> Self {
        IndexError::Solve(e)
    }
}
