//! Workspaces of a design: the static workspace, the wrench-feasible workspace and the
//! ratio of a required workspace (a [`SampleGrid`] of `cdpr_device::sampling`) that a
//! design covers.

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_core::solve::{Bounds, Objective, Solution, SolveError};
use cdpr_device::sampling::{Sample, SampleGrid};

/// Tensions that hold the device's own load at `q` with `f ≥ f_min` (no upper bound),
/// minimising `Σ f`: the static-workspace test of Shao et al. (rank-3 W and non-negative
/// minimum-sum tensions, eq 14, with `f_min = 0`). `Err` when the pose is outside the
/// static workspace (rank deficient W, or no tensions `≥ f_min` balance the load).
pub fn static_tensions<R, const N: usize, const M: usize>(
    robot: &R,
    q: &SVector<f64, N>,
    f_min: f64,
) -> Result<Solution<M>, SolveError>
where
    R: CableRobot<N, M> + ?Sized,
{
    let bounds = Bounds::lower(f_min)?;
    cdpr_core::solve::solve_robot(
        robot,
        q,
        None,
        &bounds,
        Objective::MinSum,
        cdpr_core::solve::Scaling::Off,
    )
}

/// Whether every wrench of `wrenches` (plus the device's own load) can be exerted at `q`
/// with tensions within `[f_min, f_max]`: membership of the wrench-feasible workspace.
///
/// `wrenches` are the external wrenches the cables must add to the holding wrench (use a
/// zero wrench for the load alone). For a convex set of wrenches it is enough to pass its
/// vertices. Model errors (a zero-length cable) count as infeasible.
pub fn wrench_feasible<R, const N: usize, const M: usize>(
    robot: &R,
    q: &SVector<f64, N>,
    wrenches: &[SVector<f64, N>],
    f_min: f64,
    f_max: f64,
) -> Result<bool, SolveError>
where
    R: CableRobot<N, M> + ?Sized,
{
    let bounds = Bounds::uniform(f_min, f_max)?;
    let Ok(k) = robot.kinematics(q) else {
        return Ok(false);
    };
    let Ok(hold) = robot.holding_wrench(q) else {
        return Ok(false);
    };
    for w in wrenches {
        let total = hold + w;
        if cdpr_core::solve::solve(&k.structure, &total, &bounds, Objective::MinNorm).is_err() {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The ratio (0..=1) of a required workspace that a design covers: the weighted share of
/// the grid's nodes for which `inside` holds.
pub fn coverage_ratio(grid: &SampleGrid, inside: impl Fn(&Sample) -> bool) -> f64 {
    let total = grid.total_weight();
    if total <= 0.0 {
        return 0.0;
    }
    grid.samples
        .iter()
        .filter(|s| inside(s))
        .map(|s| s.weight)
        .sum::<f64>()
        / total
}
