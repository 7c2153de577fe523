//! Maps of one device over a workspace sampling, for any family: static and wrench-feasible
//! membership with the capacity margin of the load ([`workspace_map`]), the capacity margin
//! alone ([`margin_map`]) and, for the planar devices, the isotropic force
//! ([`isotropic_force_map`]). Shares are area-weighted with the sampling's weights.

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::SVector;

use super::{IndexError, capacity_margin, isotropic_force};
use crate::workspace::{static_tensions, wrench_feasible};
use cdpr_device::device::Model;
use cdpr_device::sampling::SampleGrid;

/// Static and wrench-feasible membership and the capacity margin at every node.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkspaceMap {
    /// Whether the load is held with `f ≥ f_min` (no upper bound), per node.
    pub static_in: Vec<bool>,
    /// Whether the load plus every required wrench is exerted with `f_min ≤ f ≤ f_max`.
    pub feasible_in: Vec<bool>,
    /// The capacity margin of the load (N or N·m; 2 and 3 degrees of freedom), `None`
    /// where it cannot be computed.
    pub margins: Vec<Option<f64>>,
    /// Area-weighted share (0..=1) of the static nodes.
    pub static_ratio: f64,
    /// Area-weighted share (0..=1) of the wrench-feasible nodes.
    pub feasible_ratio: f64,
}

/// The workspace map of `model` over `grid` with tensions in `[f_min, f_max]` and the
/// extra wrenches (the device's wrench units; empty: the load alone). Errors for a wrench
/// or a pose with the wrong number of coordinates, and for invalid tension bounds.
pub fn workspace_map(
    model: &Model,
    grid: &SampleGrid,
    wrenches: &[Vec<f64>],
    f_min: f64,
    f_max: f64,
) -> Result<WorkspaceMap, IndexError> {
    let mut static_in = Vec::with_capacity(grid.len());
    let mut feasible_in = Vec::with_capacity(grid.len());
    let mut margins = Vec::with_capacity(grid.len());
    for s in &grid.samples {
        let (st, fe, m) = match model {
            Model::Planar3(r) => node(r, &s.pose, wrenches, f_min, f_max)?,
            Model::Planar4(r) => node(r, &s.pose, wrenches, f_min, f_max)?,
            Model::Shao(r) => node(r, &s.pose, wrenches, f_min, f_max)?,
            Model::Wrist(r) => node(r, &s.pose, wrenches, f_min, f_max)?,
            Model::General(g) => {
                cdpr_device::with_general!(g, r => node(r, &s.pose, wrenches, f_min, f_max)?)
            }
        };
        static_in.push(st);
        feasible_in.push(fe);
        margins.push(m);
    }
    Ok(WorkspaceMap {
        static_ratio: weighted_share(grid, &static_in),
        feasible_ratio: weighted_share(grid, &feasible_in),
        static_in,
        feasible_in,
        margins,
    })
}

/// The area-weighted share of the nodes flagged in `inside` (grid order).
pub fn weighted_share(grid: &SampleGrid, inside: &[bool]) -> f64 {
    grid.samples
        .iter()
        .zip(inside)
        .filter(|(_, inside)| **inside)
        .map(|(s, _)| s.weight)
        .sum::<f64>()
        / grid.total_weight()
}

fn vector<const N: usize>(v: &[f64]) -> Result<SVector<f64, N>, IndexError> {
    if v.len() == N {
        Ok(SVector::<f64, N>::from_iterator(v.iter().copied()))
    } else {
        Err(IndexError::Dimension(v.len()))
    }
}

fn node<R, const N: usize, const M: usize>(
    r: &R,
    pose: &[f64],
    wrenches: &[Vec<f64>],
    f_min: f64,
    f_max: f64,
) -> Result<(bool, bool, Option<f64>), IndexError>
where
    R: CableRobot<N, M>,
{
    let q = vector::<N>(pose)?;
    let st = static_tensions(r, &q, f_min).is_ok();
    let ws: Vec<SVector<f64, N>> = if wrenches.is_empty() {
        vec![SVector::zeros()]
    } else {
        wrenches
            .iter()
            .map(|w| vector::<N>(w))
            .collect::<Result<_, _>>()?
    };
    let fe = wrench_feasible(r, &q, &ws, f_min, f_max)?;
    let m = if N <= 3 {
        capacity_margin(r, &q, None, f_min, f_max).ok()
    } else {
        None
    };
    Ok((st, fe, m))
}

/// The capacity margin of the holding wrench at every node (N or N·m), `None` where it
/// cannot be computed (a model error, or more than 3 degrees of freedom).
pub fn margin_map(model: &Model, grid: &SampleGrid, f_min: f64, f_max: f64) -> Vec<Option<f64>> {
    fn at<R: CableRobot<N, M>, const N: usize, const M: usize>(
        r: &R,
        pose: &[f64],
        lo: f64,
        hi: f64,
    ) -> Option<f64> {
        let q = vector::<N>(pose).ok()?;
        capacity_margin(r, &q, None, lo, hi).ok()
    }
    grid.samples
        .iter()
        .map(|s| match model {
            Model::Planar3(r) => at(r, &s.pose, f_min, f_max),
            Model::Planar4(r) => at(r, &s.pose, f_min, f_max),
            Model::Shao(r) => at(r, &s.pose, f_min, f_max),
            Model::Wrist(r) => at(r, &s.pose, f_min, f_max),
            Model::General(g) => cdpr_device::with_general!(g, r => at(r, &s.pose, f_min, f_max)),
        })
        .collect()
}

/// The capacity margin of the holding wrench at one pose `q` (SI) of any device, in W's
/// units (N, N·m; a spatial body's rows mix both), exact from the zonotope's facets (2 to 6
/// degrees of freedom). Errors for a pose of the wrong length or one the model rejects.
pub fn margin_at(model: &Model, q: &[f64], f_min: f64, f_max: f64) -> Result<f64, IndexError> {
    fn at<R: CableRobot<N, M>, const N: usize, const M: usize>(
        r: &R,
        pose: &[f64],
        lo: f64,
        hi: f64,
    ) -> Result<f64, IndexError> {
        let q = vector::<N>(pose)?;
        capacity_margin(r, &q, None, lo, hi)
    }
    match model {
        Model::Planar3(r) => at(r, q, f_min, f_max),
        Model::Planar4(r) => at(r, q, f_min, f_max),
        Model::Shao(r) => at(r, q, f_min, f_max),
        Model::Wrist(r) => at(r, q, f_min, f_max),
        Model::General(g) => cdpr_device::with_general!(g, r => at(r, q, f_min, f_max)),
    }
}

/// Sophia's isotropic force i_F (N) at every node of a planar device, `None` where it
/// cannot be computed (the hand on an exit). Errors for a device that is not planar.
pub fn isotropic_force_map(
    model: &Model,
    grid: &SampleGrid,
    f_min: f64,
    f_max: f64,
) -> Result<Vec<Option<f64>>, IndexError> {
    grid.samples
        .iter()
        .map(|s| {
            let q = vector::<2>(&s.pose)?;
            Ok(match model {
                Model::Planar3(r) => isotropic_force(r, &q, f_min, f_max).ok(),
                Model::Planar4(r) => isotropic_force(r, &q, f_min, f_max).ok(),
                other => return Err(IndexError::Dimension(other.dof())),
            })
        })
        .collect()
}

/// The area-weighted share of the nodes where `values` exceeds `t` (`None` never does).
pub fn share_above(grid: &SampleGrid, values: &[Option<f64>], t: f64) -> f64 {
    grid.samples
        .iter()
        .zip(values.iter())
        .filter(|(_, v)| v.is_some_and(|v| v > t))
        .map(|(s, _)| s.weight)
        .sum::<f64>()
        / grid.total_weight()
}
