//! Shao, Tang and Yi's shoulder exoskeleton: LAFI (eq 12), MFI and AFI (eq 13), by the fast
//! path of the atlases ([`ShaoEvaluator`]) and by the generic `CableRobot` path
//! ([`shao_lafi`]).

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use cdpr_core::shao::{ShaoExo, ShaoParams, base_rotation, ee_rotation};
use cdpr_core::solve::{Bounds, Objective, SolveError};
use serde::Serialize;

use super::IndexError;
use cdpr_device::sampling::SampleGrid;

/// Sign convention of LAFI (eq 12). With `s_i` pointing from `P_i` to `B_i` (eq 7), every
/// term `τ_i s_i · ᴳt` is negative (the cables pull the cuff back toward the shoulder), so
/// the sum as printed is negative, while the paper reports positive MFI values. See
/// `docs/REPRODUCTIONS.md`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LafiSign {
    /// The default: `F = −Σ τ_i s_i·ᴳt`, the force that presses the arm toward the shoulder
    /// (positive when the cables compress the arm).
    #[default]
    Compressive,
    /// Eq 12 as printed: `F = Σ τ_i s_i·ᴳt` (negative). MFI = max F is then the *smallest*
    /// compression, which is not what the paper's text describes.
    AsPrinted,
    /// `F = Σ |τ_i s_i·ᴳt|` (equal to `Compressive` whenever every cable points back toward
    /// the shoulder, which holds in all the paper's designs).
    Absolute,
}

impl LafiSign {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            LafiSign::Compressive => "compressive",
            LafiSign::AsPrinted => "as-printed",
            LafiSign::Absolute => "absolute",
        }
    }
}

/// LAFI over a workspace sampling, and its MFI / AFI.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LafiMap {
    /// LAFI at each node of the grid (same order); `None` outside the static workspace.
    pub values: Vec<Option<f64>>,
    /// MFI: the largest LAFI over the feasible nodes (`NaN` when none is feasible).
    pub mfi: f64,
    /// AFI: the area-weighted mean LAFI over the feasible nodes (`NaN` when none).
    pub afi: f64,
    /// Index of the node where the MFI is attained.
    pub argmax: Option<usize>,
    /// Number of nodes.
    pub samples: usize,
    /// Nodes outside the static workspace.
    pub infeasible: usize,
    /// Area-weighted share of the required workspace inside the static workspace.
    pub coverage: f64,
}

/// Summary statistics of one Shao design over a workspace sampling (no per-node values).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ShaoStats {
    /// Area-weighted share (0..=1) of the required workspace inside the static workspace.
    pub coverage: f64,
    /// MFI over the feasible nodes (`NaN` when none).
    pub mfi: f64,
    /// AFI over the feasible nodes (`NaN` when none).
    pub afi: f64,
    /// Nodes outside the static workspace.
    pub infeasible: usize,
    /// Number of nodes.
    pub samples: usize,
}

/// Which tension solver the Shao indices use for eq 14's minimum-sum tensions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// The allocation-free kernel-line solver of `cdpr_core::solve::line` (exact).
    #[default]
    Kernel,
    /// The Clarabel LP `min Σ f` of [`crate::reference`] (interior point; the baseline).
    Clarabel,
}

/// One precomputed node of the fast Shao path.
#[derive(Clone, Copy, Debug)]
struct ShaoNode {
    /// `ᴮR_P` at this node.
    rp: Matrix3<f64>,
    weight: f64,
}

/// The fast path for Shao's indices over a fixed workspace sampling: the end-effector
/// rotations of every node are computed once, so a design costs one 3 × 4 structure matrix
/// and one kernel-line min-sum solve (eq 14) per node. Gives the same W, gravity torque and
/// tensions as [`ShaoExo`]'s `CableRobot` implementation (tested).
#[derive(Clone, Debug)]
pub struct ShaoEvaluator {
    nodes: Vec<ShaoNode>,
    total_weight: f64,
    sign: LafiSign,
}

/// Per-node result of [`ShaoEvaluator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShaoNodeResult {
    /// LAFI (under the evaluator's sign convention); `None` outside the static workspace.
    pub lafi: Option<f64>,
    /// Min-sum tensions (N) when feasible.
    pub tensions: Option<[f64; 4]>,
}

impl ShaoEvaluator {
    /// Precomputes the rotations of the grid's poses (α, β, γ).
    pub fn new(grid: &SampleGrid, sign: LafiSign) -> Self {
        let nodes = grid
            .samples
            .iter()
            .map(|s| {
                let g = |i: usize| s.pose.get(i).copied().unwrap_or(0.0);
                ShaoNode {
                    rp: ee_rotation(g(0), g(1), g(2)),
                    weight: s.weight,
                }
            })
            .collect();
        Self {
            nodes,
            total_weight: grid.total_weight(),
            sign,
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Calls `visit(node index, weight, result)` for every node, for design `params`,
    /// with the kernel-line solver.
    pub fn for_each(
        &self,
        params: &ShaoParams,
        visit: impl FnMut(usize, f64, ShaoNodeResult),
    ) -> Result<(), IndexError> {
        self.for_each_with(params, Backend::Kernel, visit)
    }

    /// [`ShaoEvaluator::for_each`] with a chosen solver. With [`Backend::Clarabel`] a node
    /// whose LP Clarabel cannot solve (neither solved nor certified infeasible) counts as
    /// outside the static workspace; W's rank is not checked separately.
    pub fn for_each_with(
        &self,
        params: &ShaoParams,
        backend: Backend,
        mut visit: impl FnMut(usize, f64, ShaoNodeResult),
    ) -> Result<(), IndexError> {
        let mut clarabel = match backend {
            Backend::Kernel => None,
            Backend::Clarabel => Some(
                crate::reference::ReferenceSolver::new(
                    3,
                    4,
                    crate::reference::Problem::MinSum,
                    false,
                )
                .map_err(|e| IndexError::Reference(e.to_string()))?,
            ),
        };
        // Validates the parameters (ranges) exactly as the model does.
        ShaoExo::new(*params)?;
        let rb = base_rotation(params.theta, params.phi);
        let ring =
            |rad: f64, e: f64, side: f64| Vector3::new(0.0, side * rad * e.sin(), rad * e.cos());
        let (big, small) = (params.base_radius, params.cuff_radius);
        let b = [
            rb * ring(big, params.e1, 1.0),
            rb * ring(big, params.e2, 1.0),
            rb * ring(big, params.e2, -1.0),
            rb * ring(big, params.e1, -1.0),
        ];
        let p = [
            ring(small, params.e4, 1.0),
            ring(small, params.e3, 1.0),
            ring(small, params.e3, -1.0),
            ring(small, params.e4, -1.0),
        ];
        let bounds = Bounds::<4>::lower(0.0)?;
        let gvec = Vector3::new(0.0, 0.0, -params.load);
        for (idx, node) in self.nodes.iter().enumerate() {
            let rg = rb * node.rp;
            let t = rg.column(0) * params.cuff_distance;
            let mut w_mat = SMatrix::<f64, 3, 4>::zeros();
            let mut s_dot_t = [0.0; 4];
            let mut ok = true;
            for i in 0..4 {
                let pi = t + rg * p[i];
                let sv = b[i] - pi;
                let len = sv.norm();
                if len <= cdpr_core::model::MIN_CABLE_LENGTH || !len.is_finite() {
                    ok = false;
                    break;
                }
                let s = sv / len;
                w_mat.set_column(i, &pi.cross(&s));
                s_dot_t[i] = s.dot(&t);
            }
            let result = if ok {
                let wrench = -(t.cross(&gvec));
                let solved = match clarabel.as_mut() {
                    None => {
                        cdpr_core::solve::line::solve(&w_mat, &wrench, &bounds, Objective::MinSum)
                            .map(|s| s.tensions.into())
                    }
                    Some(solver) => match solver.solve_static(&w_mat, &wrench, &bounds) {
                        Ok(crate::reference::Outcome::Solved(s)) => {
                            let mut f = [0.0; 4];
                            for (d, v) in f.iter_mut().zip(s.tensions.iter()) {
                                *d = *v;
                            }
                            Ok(f)
                        }
                        _ => Err(SolveError::Infeasible(
                            cdpr_core::solve::Infeasibility::Borderline,
                        )),
                    },
                };
                match solved {
                    Ok(f) => {
                        let lafi = lafi_value(&f, &s_dot_t, self.sign);
                        ShaoNodeResult {
                            lafi: Some(lafi),
                            tensions: Some(f),
                        }
                    }
                    Err(SolveError::Infeasible(_) | SolveError::RankDeficient) => ShaoNodeResult {
                        lafi: None,
                        tensions: None,
                    },
                    Err(e) => return Err(e.into()),
                }
            } else {
                ShaoNodeResult {
                    lafi: None,
                    tensions: None,
                }
            };
            visit(idx, node.weight, result);
        }
        Ok(())
    }

    /// Coverage, MFI and AFI of one design.
    pub fn stats(&self, params: &ShaoParams) -> Result<ShaoStats, IndexError> {
        self.stats_with(params, Backend::Kernel)
    }

    /// [`ShaoEvaluator::stats`] with a chosen solver.
    pub fn stats_with(
        &self,
        params: &ShaoParams,
        backend: Backend,
    ) -> Result<ShaoStats, IndexError> {
        let mut acc = Accumulator::default();
        self.for_each_with(params, backend, |_, w, r| acc.add(w, r.lafi))?;
        Ok(acc.finish(self.total_weight, self.nodes.len()))
    }

    /// The area-weighted share of the required workspace inside the static workspace.
    pub fn coverage(&self, params: &ShaoParams) -> Result<f64, IndexError> {
        Ok(self.stats(params)?.coverage)
    }

    /// The full LAFI map of one design.
    pub fn map(&self, params: &ShaoParams) -> Result<LafiMap, IndexError> {
        let mut values = vec![None; self.nodes.len()];
        let mut acc = Accumulator::default();
        self.for_each(params, |i, w, r| {
            acc.add(w, r.lafi);
            if let Some(v) = values.get_mut(i) {
                *v = r.lafi;
            }
        })?;
        let s = acc.finish(self.total_weight, self.nodes.len());
        Ok(LafiMap {
            values,
            mfi: s.mfi,
            afi: s.afi,
            argmax: acc.argmax,
            samples: s.samples,
            infeasible: s.infeasible,
            coverage: s.coverage,
        })
    }
}

#[derive(Default)]
struct Accumulator {
    count: usize,
    infeasible: usize,
    feasible_weight: f64,
    weighted_sum: f64,
    max: Option<f64>,
    argmax: Option<usize>,
}

impl Accumulator {
    fn add(&mut self, w: f64, v: Option<f64>) {
        let idx = self.count;
        self.count += 1;
        match v {
            Some(v) => {
                self.feasible_weight += w;
                self.weighted_sum += w * v;
                if self.max.is_none_or(|m| v > m) {
                    self.max = Some(v);
                    self.argmax = Some(idx);
                }
            }
            None => self.infeasible += 1,
        }
    }

    fn finish(&self, total_weight: f64, samples: usize) -> ShaoStats {
        let (mfi, afi) = if self.infeasible == samples {
            (f64::NAN, f64::NAN)
        } else {
            let afi = if self.feasible_weight > 0.0 {
                self.weighted_sum / self.feasible_weight
            } else {
                f64::NAN
            };
            (self.max.unwrap_or(f64::NAN), afi)
        };
        ShaoStats {
            coverage: if total_weight > 0.0 {
                self.feasible_weight / total_weight
            } else {
                0.0
            },
            mfi,
            afi,
            infeasible: self.infeasible,
            samples,
        }
    }
}

fn lafi_value(f: &[f64; 4], s_dot_t: &[f64; 4], sign: LafiSign) -> f64 {
    let terms = f.iter().zip(s_dot_t.iter()).map(|(f, d)| f * d);
    match sign {
        LafiSign::Compressive => -terms.sum::<f64>(),
        LafiSign::AsPrinted => terms.sum::<f64>(),
        LafiSign::Absolute => terms.map(f64::abs).sum::<f64>(),
    }
}

/// LAFI (eq 12) at pose `q` through the generic `CableRobot` path: the minimum-sum
/// non-negative tensions that hold unit gravity (eq 14), then `Σ τ_i s_i·ᴳt` with the given
/// sign convention. `Ok(None)` outside the static workspace.
pub fn shao_lafi(
    exo: &ShaoExo,
    q: &SVector<f64, 3>,
    sign: LafiSign,
) -> Result<Option<f64>, IndexError> {
    let k = exo.kinematics(q)?;
    let t = exo.cuff_centre(q)?;
    let sol = match crate::workspace::static_tensions(exo, q, 0.0) {
        Ok(s) => s,
        Err(SolveError::Infeasible(_) | SolveError::RankDeficient) => return Ok(None),
        Err(e) => return Err(e.into()),
    };
    let f: [f64; 4] = sol.tensions.into();
    let d = k.directions.map(|s| s.dot(&t));
    Ok(Some(lafi_value(&f, &d, sign)))
}
#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use cdpr_device::sampling::{ShaoReading, shao_grid};

    #[test]
    fn fast_path_matches_generic_path() {
        let p = ShaoParams::config_i();
        let exo = ShaoExo::new(p).unwrap();
        let d = 120f64.to_radians();
        let grid = shao_grid(d, d, 9, 9, ShaoReading::ProjectionRectangle);
        let ev = ShaoEvaluator::new(&grid, LafiSign::Compressive);
        let map = ev.map(&p).unwrap();
        for (s, v) in grid.samples.iter().zip(map.values.iter()) {
            let q = SVector::<f64, 3>::from_iterator(s.pose.iter().copied());
            let g = shao_lafi(&exo, &q, LafiSign::Compressive).unwrap();
            match (v, g) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{a} {b}"),
                (None, None) => {}
                other => panic!("{other:?}"),
            }
        }
    }
}
