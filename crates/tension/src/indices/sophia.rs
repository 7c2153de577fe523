//! Rosati et al.'s Sophia-3 and Sophia-4 (planar, table-top): the isotropic force i_F, and
//! its statistics over the workspace for a planar design ([`PlanarEvaluator`]).

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_core::solve::Bounds;
use serde::Serialize;

use super::{IndexError, capacity_margin};
use crate::design::PlanarDesign;
use cdpr_device::sampling::SampleGrid;

/// Sophia's isotropic force i_F (N) at pose `q`: the largest force magnitude the cables can
/// exert on the hand in every direction with `f_min ≤ f ≤ f_max`, after holding the device's
/// own load (the in-plane gravity of a tilted table). Exact, from the facets of the
/// available-force polygon; 0 where even the load cannot be held.
pub fn isotropic_force<R, const M: usize>(
    robot: &R,
    q: &SVector<f64, 2>,
    f_min: f64,
    f_max: f64,
) -> Result<f64, IndexError>
where
    R: CableRobot<2, M> + ?Sized,
{
    Ok(capacity_margin(robot, q, None, f_min, f_max)?.max(0.0))
}

/// Statistics of a planar design over a workspace sampling.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanarStats {
    /// Number of nodes.
    pub samples: usize,
    /// Area-weighted share (0..1) of the workspace with `i_F ≥ t`, one per threshold `t`.
    pub shares: Vec<f64>,
    /// Area-weighted mean i_F (N).
    pub mean_if: f64,
    /// Smallest i_F over the nodes (N).
    pub min_if: f64,
    /// Largest i_F over the nodes (N).
    pub max_if: f64,
    /// Area-weighted share (0..1) of the wrench-feasible nodes (the load plus every
    /// required wrench, with `f_min ≤ f ≤ f_max`).
    pub coverage: f64,
    /// Nodes where the model failed (a cable of zero length: the hand on an exit); they
    /// count as i_F = 0 and not wrench-feasible.
    pub failures: usize,
}

/// The planar design indices over a fixed workspace sampling: i_F (exact, zonotope facets)
/// and wrench-feasible coverage at every node.
#[derive(Clone, Debug)]
pub struct PlanarEvaluator {
    poses: Vec<SVector<f64, 2>>,
    weights: Vec<f64>,
    f_min: f64,
    f_max: f64,
    wrenches: Vec<SVector<f64, 2>>,
}

impl PlanarEvaluator {
    /// An evaluator over `grid` (planar poses), with tension bounds `[f_min, f_max]` and the
    /// extra wrenches (N) that wrench-feasible coverage requires on top of the load (empty:
    /// the load alone).
    pub fn new(
        grid: &SampleGrid,
        f_min: f64,
        f_max: f64,
        wrenches: &[[f64; 2]],
    ) -> Result<Self, IndexError> {
        if grid.is_empty() {
            return Err(IndexError::EmptyGrid);
        }
        if let Some(s) = grid.samples.iter().find(|s| s.pose.len() != 2) {
            return Err(IndexError::Dimension(s.pose.len()));
        }
        Bounds::<3>::uniform(f_min, f_max)?;
        Ok(Self {
            poses: grid
                .samples
                .iter()
                .map(|s| SVector::<f64, 2>::new(s.pose[0], s.pose[1]))
                .collect(),
            weights: grid.samples.iter().map(|s| s.weight).collect(),
            f_min,
            f_max,
            wrenches: if wrenches.is_empty() {
                vec![SVector::zeros()]
            } else {
                wrenches.iter().map(|w| SVector::from(*w)).collect()
            },
        })
    }

    /// i_F (N) and wrench feasibility at every node for a device model; `None` where the
    /// model fails.
    pub fn nodes(
        &self,
        model: &cdpr_device::device::Model,
    ) -> Result<Vec<Option<(f64, bool)>>, IndexError> {
        use cdpr_device::device::Model;
        match model {
            Model::Planar3(r) => self.nodes_of(r),
            Model::Planar4(r) => self.nodes_of(r),
            other => Err(IndexError::Dimension(other.dof())),
        }
    }

    fn nodes_of<R: CableRobot<2, M>, const M: usize>(
        &self,
        r: &R,
    ) -> Result<Vec<Option<(f64, bool)>>, IndexError> {
        self.poses
            .iter()
            .map(|q| match isotropic_force(r, q, self.f_min, self.f_max) {
                Ok(v) => {
                    let fe = crate::workspace::wrench_feasible(
                        r,
                        q,
                        &self.wrenches,
                        self.f_min,
                        self.f_max,
                    )?;
                    Ok(Some((v, fe)))
                }
                Err(IndexError::Model(_)) => Ok(None),
                Err(e) => Err(e),
            })
            .collect()
    }

    /// Statistics of a device model.
    pub fn stats_of_model(
        &self,
        model: &cdpr_device::device::Model,
        thresholds: &[f64],
    ) -> Result<PlanarStats, IndexError> {
        let nodes = self.nodes(model)?;
        let total: f64 = self.weights.iter().sum();
        let total = if total > 0.0 { total } else { 1.0 };
        let mut shares = vec![0.0; thresholds.len()];
        let (mut mean, mut cov) = (0.0, 0.0);
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut failures = 0;
        for (n, w) in nodes.iter().zip(self.weights.iter()) {
            let (v, fe) = n.unwrap_or_else(|| {
                failures += 1;
                (0.0, false)
            });
            for (s, t) in shares.iter_mut().zip(thresholds) {
                if v >= *t {
                    *s += w;
                }
            }
            mean += w * v;
            if fe {
                cov += w;
            }
            min = min.min(v);
            max = max.max(v);
        }
        Ok(PlanarStats {
            samples: nodes.len(),
            shares: shares.into_iter().map(|s| s / total).collect(),
            mean_if: mean / total,
            min_if: min,
            max_if: max,
            coverage: cov / total,
            failures,
        })
    }

    /// Statistics of a design.
    pub fn stats(
        &self,
        design: &PlanarDesign,
        thresholds: &[f64],
    ) -> Result<PlanarStats, IndexError> {
        self.stats_of_model(&design.model()?, thresholds)
    }
}
