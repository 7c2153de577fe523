//! Force and transmission indices of the three papers, plus a capacity margin.
//!
//! * [`zonotope_margin`]: the signed distance from a wrench to the boundary of the
//!   available-wrench zonotope `{W f : f_min ≤ f ≤ f_max}`, computed exactly from its
//!   facets. Sophia's isotropic force i_F ([`isotropic_force`]) is this distance from the
//!   holding wrench (zero on a flat table), and the capacity margin ([`capacity_margin`]) is
//!   the same quantity for any required wrench.
//! * Shao's LAFI (eq 12), MFI and AFI (eq 13): [`ShaoEvaluator`] (fast path used by the
//!   atlases) and [`shao_lafi`] (generic path through `CableRobot`).
//! * Sanjuan's APLTI (eqs 8–20) and GAPTI (eq 21): [`aplti`], [`wrist_aplti`], [`gapti`].
//! * Planar designs: [`PlanarDesign`] names the Sophia layouts' dimensions (trapezoid
//!   bases and height; upper spread, guide y and travel) for atlases and optimisation, and
//!   [`PlanarEvaluator`] gives the i_F statistics and wrench-feasible coverage of a design.

use cdpr_core::nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use cdpr_core::shao::{ShaoExo, ShaoParams, base_rotation, ee_rotation};
use cdpr_core::solve::{Bounds, Objective, SolveError};
use cdpr_core::wrist::Wrist;
use cdpr_core::{CableRobot, ModelError};
use serde::Serialize;

use cdpr_device::sampling::SampleGrid;

/// Why an index could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IndexError {
    /// The device model rejected a parameter or a pose.
    #[error("model: {0}")]
    Model(#[from] ModelError),
    /// A tension problem was malformed (infeasibility is not an error: it is counted).
    #[error("tension solver: {0}")]
    Solve(SolveError),
    /// The zonotope facets are only enumerated for 2 and 3 degrees of freedom.
    #[error("zonotope facets are implemented for 2 and 3 degrees of freedom, not {0}")]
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

// ---------------------------------------------------------------------------------------
// Zonotope facets: i_F and capacity margin.
// ---------------------------------------------------------------------------------------

/// The signed distance from `c` to the boundary of the zonotope
/// `Z = {W f : lo ≤ f ≤ hi}` (positive inside), and the facet that attains it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margin<const N: usize> {
    /// `min over facets n of (h_Z(n) − n·c)` with unit outward facet normals `n`, where
    /// `h_Z(n) = Σ_i max(lo_i n·w_i, hi_i n·w_i)` is the support function (in W's units).
    pub distance: f64,
    /// The unit outward normal of the nearest facet.
    pub normal: SVector<f64, N>,
}

/// Exact distance from `c` to the boundary of the available-wrench zonotope, from its
/// facets (no sampling of directions).
///
/// The facet normals of a zonotope in ℝᴺ are the unit normals of the hyperplanes spanned by
/// `N − 1` of its generators (the columns of W): for N = 2 the perpendiculars of the
/// columns, for N = 3 the cross products of pairs of columns (each with both signs). A
/// point is inside iff it is below every facet's support value, and for an interior point
/// the nearest boundary point lies on the facet with the smallest slack, so the minimum
/// slack is the exact distance. Generators that are (numerically) zero or parallel give no
/// facet; if W does not span ℝᴺ the zonotope is flat and the distance is ≤ 0.
pub fn zonotope_margin<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    lo: &SVector<f64, M>,
    hi: &SVector<f64, M>,
    c: &SVector<f64, N>,
) -> Result<Margin<N>, IndexError> {
    let scale = structure.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let eps = 1e-12 * scale.max(f64::MIN_POSITIVE) * scale.max(f64::MIN_POSITIVE);
    let mut best = Margin {
        distance: f64::INFINITY,
        normal: SVector::<f64, N>::zeros(),
    };
    let mut consider = |n: SVector<f64, N>| {
        let len = n.norm();
        if len <= eps {
            return;
        }
        let n = n / len;
        for sign in [1.0, -1.0] {
            let n = n * sign;
            let mut support = 0.0;
            for (i, w) in structure.column_iter().enumerate() {
                let p = n.dot(&w);
                support += (lo[i] * p).max(hi[i] * p);
            }
            let slack = support - n.dot(c);
            if slack < best.distance {
                best = Margin {
                    distance: slack,
                    normal: n,
                };
            }
        }
    };
    match N {
        2 => {
            for w in structure.column_iter() {
                let mut n = SVector::<f64, N>::zeros();
                n[0] = -w[1];
                n[1] = w[0];
                consider(n);
            }
        }
        3 => {
            for j in 0..M {
                for k in (j + 1)..M {
                    let a = structure.column(j);
                    let b = structure.column(k);
                    let mut n = SVector::<f64, N>::zeros();
                    n[0] = a[1] * b[2] - a[2] * b[1];
                    n[1] = a[2] * b[0] - a[0] * b[2];
                    n[2] = a[0] * b[1] - a[1] * b[0];
                    consider(n);
                }
            }
        }
        n => return Err(IndexError::Dimension(n)),
    }
    if !best.distance.is_finite() {
        // Every generator is zero or all are parallel (N = 3): no facet; the zonotope is at
        // most a segment, so no point is interior.
        best.distance = 0.0_f64.min(-c.norm());
    }
    Ok(best)
}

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

/// The capacity margin at `q`: the signed distance (in W's units: N or N·m) from the
/// required wrench (`None`: the holding wrench, `−gravity`) to the boundary of the
/// available-wrench set `{W f : f_min ≤ f ≤ f_max}`. Positive: the wrench can be exerted,
/// and so can any wrench within this distance of it. Exact (zonotope facets), N = 2 or 3.
pub fn capacity_margin<R, const N: usize, const M: usize>(
    robot: &R,
    q: &SVector<f64, N>,
    required: Option<&SVector<f64, N>>,
    f_min: f64,
    f_max: f64,
) -> Result<f64, IndexError>
where
    R: CableRobot<N, M> + ?Sized,
{
    let k = robot.kinematics(q)?;
    let c = match required {
        Some(w) => *w,
        None => robot.holding_wrench(q)?,
    };
    let m = zonotope_margin(
        &k.structure,
        &SVector::repeat(f_min),
        &SVector::repeat(f_max),
        &c,
    )?;
    Ok(m.distance)
}

// ---------------------------------------------------------------------------------------
// Shao: LAFI, MFI, AFI.
// ---------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------
// Sanjuan: APLTI, GAPTI.
// ---------------------------------------------------------------------------------------

/// `T↑x̂` (eq 10) or `T↓x̂` (eq 11): the norm of the positive (`positive = true`) or negative
/// parts of the projections `v_i·x̂`, capped at 1, and 0 when the opposite side is empty
/// (no antagonist: the direction cannot be controlled).
pub fn antiparallel_part(vectors: &[Vector3<f64>], axis: &Vector3<f64>, positive: bool) -> f64 {
    let mut pos = 0.0;
    let mut neg = 0.0;
    for v in vectors {
        let p = v.dot(axis);
        if p > 0.0 {
            pos += p * p;
        } else {
            neg += p * p;
        }
    }
    let (this, other) = if positive { (pos, neg) } else { (neg, pos) };
    if other.sqrt() == 0.0 {
        0.0
    } else {
        this.sqrt().min(1.0)
    }
}

/// `Ψ_x̂ = (τ↑x̂ + τ↓x̂)/2` (eq 13) for unit torques `vectors` about `axis`.
pub fn psi(vectors: &[Vector3<f64>], axis: &Vector3<f64>) -> f64 {
    0.5 * (antiparallel_part(vectors, axis, true) + antiparallel_part(vectors, axis, false))
}

/// APLTI (eq 16 restricted to the given axes): `min_k Ψ_axis_k`.
pub fn aplti(vectors: &[Vector3<f64>], axes: &[Vector3<f64>]) -> f64 {
    axes.iter()
        .map(|a| psi(vectors, a))
        .fold(f64::INFINITY, f64::min)
}

/// The readings of eqs 17–20 for the wrist (see `docs/REPRODUCTIONS.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize)]
pub struct WristReading {
    /// Which torque axes x̂, ŷ the Ψ are taken about.
    pub axes: WristAxes,
    /// Which lever arm r_i the unit torques use.
    pub lever: WristLever,
}

/// Torque axes of eq 20.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WristAxes {
    /// The default: the fixed base-frame x̂ and ŷ (eq 16 speaks of "the x̂ and ŷ directions").
    #[default]
    Base,
    /// The universal joint's two axes: `R(y,θy)·x̂` (θx axis) and ŷ (θy axis).
    Joint,
    /// The moving platform's own axes `R·x̂_b`, `R·ŷ_b` (eq 3's "rotations about the x̂_b
    /// and ŷ_b axes of the moving platform").
    Platform,
}

impl WristAxes {
    /// All readings, default first.
    pub const ALL: [WristAxes; 3] = [WristAxes::Base, WristAxes::Joint, WristAxes::Platform];
}

/// Lever arm of eq 17.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WristLever {
    /// The default: `r_i = R·ᵇB_i`, from the joint centre B_o to the distal anchor, so that
    /// `‖r_i‖ = √(Rb² + hb²)` as eq 19 states.
    #[default]
    JointCentre,
    /// `r_i = ᵒB_i` literally (eq 17 with eq 4: from the base origin A_o), normalised by its
    /// own norm. Contradicts eq 19 (‖ᵒB_i‖ ≠ √(Rb² + hb²)).
    BaseOrigin,
    /// `r_i = ᵒB_i` (from A_o) normalised by eq 19's `√(Rb² + hb²)`: eqs 17 and 19 taken
    /// together literally.
    BaseOriginEq19,
}

impl WristLever {
    /// All readings, default first.
    pub const ALL: [WristLever; 3] = [
        WristLever::JointCentre,
        WristLever::BaseOrigin,
        WristLever::BaseOriginEq19,
    ];
}

/// APLTI of the wrist at `q = (θx, θy)` (eq 20) under `reading`.
pub fn wrist_aplti(
    wrist: &Wrist,
    q: &SVector<f64, 2>,
    reading: WristReading,
) -> Result<f64, IndexError> {
    let k = wrist.kinematics(q)?;
    let h = Vector3::new(0.0, 0.0, wrist.params().h);
    let mut t = [Vector3::zeros(); 3];
    for ((ti, p), s) in t
        .iter_mut()
        .zip(k.platform_points.iter())
        .zip(k.directions.iter())
    {
        let (r, n) = match reading.lever {
            WristLever::JointCentre => (p - h, (p - h).norm()),
            WristLever::BaseOrigin => (*p, p.norm()),
            WristLever::BaseOriginEq19 => (*p, (p - h).norm()),
        };
        *ti = if n > 0.0 {
            r.cross(s) / n
        } else {
            Vector3::zeros()
        };
    }
    let axes = match reading.axes {
        WristAxes::Base => [Vector3::x(), Vector3::y()],
        WristAxes::Joint => [cdpr_core::math::rot_y(q[1]) * Vector3::x(), Vector3::y()],
        WristAxes::Platform => {
            let r = Wrist::rotation(q[0], q[1]);
            [r * Vector3::x(), r * Vector3::y()]
        }
    };
    Ok(aplti(&t, &axes))
}

/// APLTI over a grid, and GAPTI (eq 21: the plain mean over the `u × v` nodes).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ApltiMap {
    /// APLTI at each node (grid order).
    pub values: Vec<f64>,
    /// GAPTI: the mean of `values` (eq 21).
    pub gapti: f64,
    /// Largest APLTI and its node.
    pub max: (f64, usize),
    /// Smallest APLTI and its node.
    pub min: (f64, usize),
}

/// APLTI at every node of `grid` (poses θx, θy) and GAPTI.
pub fn gapti(
    wrist: &Wrist,
    grid: &SampleGrid,
    reading: WristReading,
) -> Result<ApltiMap, IndexError> {
    if grid.is_empty() {
        return Err(IndexError::EmptyGrid);
    }
    let mut values = Vec::with_capacity(grid.len());
    for s in &grid.samples {
        let q = SVector::<f64, 2>::from_iterator(s.pose.iter().copied());
        values.push(wrist_aplti(wrist, &q, reading)?);
    }
    let mut max = (f64::NEG_INFINITY, 0);
    let mut min = (f64::INFINITY, 0);
    for (i, v) in values.iter().enumerate() {
        if *v > max.0 {
            max = (*v, i);
        }
        if *v < min.0 {
            min = (*v, i);
        }
    }
    let gapti = values.iter().sum::<f64>() / values.len() as f64;
    Ok(ApltiMap {
        values,
        gapti,
        max,
        min,
    })
}

// ---------------------------------------------------------------------------------------
// Planar designs: the Sophia layouts as named design parameters, and their i_F statistics.
// ---------------------------------------------------------------------------------------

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
}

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
    },
    PlanarParam {
        name: "upper_m",
        unit: "m",
        lo: 0.0,
        hi: MAX_SPAN,
        doc: "width of the upper base (distance M4-M3)",
    },
    PlanarParam {
        name: "height_m",
        unit: "m",
        lo: 0.01,
        hi: MAX_SPAN,
        doc: "height of the trapezoid (distance between the two bases)",
    },
    PlanarParam {
        name: "tilt_deg",
        unit: "°",
        lo: 0.0,
        hi: 60.0,
        doc: "table tilt",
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
    },
    PlanarParam {
        name: "upper_y_m",
        unit: "m",
        lo: -MAX_SPAN,
        hi: MAX_SPAN,
        doc: "y of the upper exits",
    },
    PlanarParam {
        name: "guide_y_m",
        unit: "m",
        lo: -MAX_SPAN,
        hi: MAX_SPAN,
        doc: "y of the linear guide of the moving block",
    },
    PlanarParam {
        name: "travel_m",
        unit: "m",
        lo: 0.0,
        hi: MAX_SPAN,
        doc: "travel of the moving block, centred where the device file centres it",
    },
    PlanarParam {
        name: "tilt_deg",
        unit: "°",
        lo: 0.0,
        hi: 60.0,
        doc: "table tilt",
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
    pub fn from_model(model: &cdpr_device::Model) -> Result<Self, DesignParamError> {
        use cdpr_device::Model;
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
        let p = self.param(name)?;
        Ok(match (*self, p.name) {
            (PlanarDesign::Trapezoid { lower, .. }, "lower_m") => lower,
            (PlanarDesign::Trapezoid { upper, .. }, "upper_m") => upper,
            (PlanarDesign::Trapezoid { height, .. }, "height_m") => height,
            (PlanarDesign::Guided { upper, .. }, "upper_m") => upper,
            (PlanarDesign::Guided { upper_y, .. }, "upper_y_m") => upper_y,
            (PlanarDesign::Guided { guide_y, .. }, "guide_y_m") => guide_y,
            (PlanarDesign::Guided { travel, .. }, "travel_m") => travel,
            (PlanarDesign::Trapezoid { tilt, .. } | PlanarDesign::Guided { tilt, .. }, _) => {
                tilt.to_degrees()
            }
        })
    }

    /// Sets parameter `name` to `v` (in its unit: m or °), checking its range.
    pub fn set(&mut self, name: &str, v: f64) -> Result<(), DesignParamError> {
        let p = self.param(name)?;
        if !(v.is_finite() && v >= p.lo && v <= p.hi) {
            return Err(DesignParamError::OutOfRange {
                name: p.name,
                value: v,
                lo: p.lo,
                hi: p.hi,
                unit: p.unit,
            });
        }
        match (self, p.name) {
            (PlanarDesign::Trapezoid { lower, .. }, "lower_m") => *lower = v,
            (PlanarDesign::Trapezoid { upper, .. }, "upper_m") => *upper = v,
            (PlanarDesign::Trapezoid { height, .. }, "height_m") => *height = v,
            (PlanarDesign::Guided { upper, .. }, "upper_m") => *upper = v,
            (PlanarDesign::Guided { upper_y, .. }, "upper_y_m") => *upper_y = v,
            (PlanarDesign::Guided { guide_y, .. }, "guide_y_m") => *guide_y = v,
            (PlanarDesign::Guided { travel, .. }, "travel_m") => *travel = v,
            (PlanarDesign::Trapezoid { tilt, .. } | PlanarDesign::Guided { tilt, .. }, _) => {
                *tilt = v.to_radians().min(cdpr_core::planar::MAX_TILT);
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
    pub fn model(&self) -> Result<cdpr_device::Model, ModelError> {
        use cdpr_core::planar::PlanarRobot;
        use cdpr_device::Model;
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
        model: &cdpr_device::Model,
    ) -> Result<Vec<Option<(f64, bool)>>, IndexError> {
        use cdpr_device::Model;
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
        model: &cdpr_device::Model,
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

    #[test]
    fn square_zonotope_margin() {
        // Four cables along ±x, ±y with tensions in [1, 3]: Z = [−2, 2]², margin at 0 is 2.
        let w = SMatrix::<f64, 2, 4>::new(1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0);
        let m = zonotope_margin(
            &w,
            &SVector::repeat(1.0),
            &SVector::repeat(3.0),
            &SVector::zeros(),
        )
        .unwrap();
        assert!((m.distance - 2.0).abs() < 1e-12);
        let m = zonotope_margin(
            &w,
            &SVector::repeat(1.0),
            &SVector::repeat(3.0),
            &SVector::<f64, 2>::new(1.5, 0.0),
        )
        .unwrap();
        assert!((m.distance - 0.5).abs() < 1e-12);
    }

    #[test]
    fn aplti_of_symmetric_torques() {
        // Two opposite unit torques about x: Ψx = (1 + 1)/2 = 1; none about y: Ψy = 0.
        let v = [Vector3::x(), -Vector3::x()];
        assert_eq!(psi(&v, &Vector3::x()), 1.0);
        assert_eq!(psi(&v, &Vector3::y()), 0.0);
        assert_eq!(aplti(&v, &[Vector3::x(), Vector3::y()]), 0.0);
    }
}
