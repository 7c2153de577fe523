//! Sampling of a device's required workspace: an `na × nb` grid of nodes ([`SampleGrid`])
//! in a chart `(a, b)` of the workspace, each node with its pose, an integration weight
//! (area on the unit sphere for Shao's spherical surface, `dx·dy` or `dθx·dθy` for the
//! boxes) and plot coordinates. Integrals (AFI, coverage ratios) are weighted sums over the
//! nodes; maxima (MFI) are taken over the nodes, which include the boundary of the region.
//!
//! ## Shao's main workspace
//! "A spherical surface. Central angles of its horizontal and side projections are 120°."
//! The readings are [`ShaoReading`]; the default, [`ShaoReading::Cap`], is derived in
//! `docs/SHAO_WORKSPACE.md`. Every reading is a set of arm directions `u`
//! expressed in the base frame {B} (whose x′ axis is the arm direction at the initial pose,
//! "the middle of the main workspace"); the horizontal projection angle of `u` is
//! `atan2(u_y′, u_x′)` and the side projection angle `atan2(u_z′, u_x′)` (positive = arm
//! raised, as seen from the side).

use cdpr_core::nalgebra::Vector3;
use serde::Serialize;

use crate::device::Workspace;

/// Which reading of Shao's "spherical surface whose horizontal and side projections have
/// central angles of 120°" to use (see `docs/SHAO_WORKSPACE.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShaoReading {
    /// The default, and the reading that reproduces the paper's MFI values (1.527 and
    /// 1.168): the spherical cap of arm directions within half the central angle of the
    /// initial arm direction x′ (for H = S = 120°, polar angle α ≤ 60° of eq 2, any β). When
    /// the two angles differ it is the elliptical cone
    /// `(tan a_h / tan(H/2))² + (tan a_s / tan(S/2))² ≤ 1`. Both projections are exactly the
    /// two sectors.
    #[default]
    Cap,
    /// The arm directions whose horizontal projection angle lies within ±H/2 and whose
    /// side projection angle lies within ±S/2: a spherical "rectangle" bounded by four great
    /// circles. Its projections are also exactly the two sectors, but it adds the four
    /// "corners" outside the cap (up to 67.8° from x′).
    ProjectionRectangle,
    /// The Euler-angle box `α ∈ ±H/2`, `β ∈ ±S/2` of eq 2's angles (the provisional grid of
    /// `Workspace::grid`). Its horizontal projection is narrower than the stated angle
    /// (±56.3° for 120°), so it does not satisfy the sentence.
    EulerBox,
}

impl ShaoReading {
    /// All readings, default first.
    pub const ALL: [ShaoReading; 3] = [
        ShaoReading::Cap,
        ShaoReading::ProjectionRectangle,
        ShaoReading::EulerBox,
    ];

    /// Short kebab-case name (CLI, JSON).
    pub fn name(self) -> &'static str {
        match self {
            ShaoReading::ProjectionRectangle => "projection-rectangle",
            ShaoReading::Cap => "cap",
            ShaoReading::EulerBox => "euler-box",
        }
    }

    /// Parses [`ShaoReading::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == s)
    }
}

/// One node of a [`SampleGrid`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Pose in SI (planar x, y in m; Shao α, β, γ in rad; wrist θx, θy in rad).
    pub pose: Vec<f64>,
    /// Integration weight (sr for the spherical surface; m² or rad² for the boxes).
    pub weight: f64,
    /// Plot coordinates (planar: x, y in m; Shao: horizontal and side projection angles in
    /// rad; wrist: θx, θy in rad).
    pub plot: [f64; 2],
}

/// An `na × nb` grid of workspace samples, row-major (`index = i·nb + j`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SampleGrid {
    /// Nodes along the first chart coordinate.
    pub na: usize,
    /// Nodes along the second chart coordinate.
    pub nb: usize,
    /// Whether the second coordinate wraps around (the cap's azimuth): cell `(i, nb−1)`
    /// then joins node `(i, 0)`.
    pub periodic_b: bool,
    /// The nodes.
    pub samples: Vec<Sample>,
    /// Names of the plot axes with units, for plots and CSV headers.
    pub plot_axes: [&'static str; 2],
}

impl SampleGrid {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether the grid has no nodes.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Sum of the weights (the measure of the region: sr, m² or rad²).
    pub fn total_weight(&self) -> f64 {
        self.samples.iter().map(|s| s.weight).sum()
    }

    /// Sampling of a device's required workspace with `n × n` nodes (`n ≥ 2`); Shao's
    /// spherical workspace uses `reading`.
    pub fn for_workspace(ws: &Workspace, n: usize, reading: ShaoReading) -> Self {
        let n = n.max(2);
        match ws {
            Workspace::Planar { x, y } => Self::boxed(*x, *y, n, false, ["x (m)", "y (m)"]),
            Workspace::Wrist { theta_x, theta_y } => {
                Self::boxed(*theta_x, *theta_y, n, true, ["θx (°)", "θy (°)"])
            }
            Workspace::Spherical { horizontal, side } => {
                shao_grid(*horizontal, *side, n, n, reading)
            }
            Workspace::PoseBox { lower, upper } => Self::pose_box(lower, upper, n),
        }
    }

    /// A box of d pose coordinates, `n × n` poses: its centre, then its 2^d corners while
    /// they fit, then the points of a Halton sequence (bases 2, 3, 5, 7, 11, 13, …) scaled
    /// into the box: deterministic and spread over the whole box, not a tensor grid (a box
    /// of 6 coordinates has no n × n grid). Each pose has the weight volume / n² (a
    /// quasi-Monte Carlo rule); the plot coordinates are the first two pose coordinates.
    fn pose_box(lower: &[f64], upper: &[f64], n: usize) -> Self {
        const PRIMES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
        let d = lower.len().min(upper.len()).min(PRIMES.len());
        let total = n.saturating_mul(n);
        let volume: f64 = (0..d).map(|c| upper[c] - lower[c]).product();
        let weight = if total > 0 {
            volume / total as f64
        } else {
            0.0
        };
        let at = |u: &[f64]| -> Vec<f64> {
            u.iter()
                .zip(lower.iter().zip(upper))
                .map(|(t, (lo, hi))| lo + (hi - lo) * t)
                .collect()
        };
        let mut units: Vec<Vec<f64>> = Vec::with_capacity(total);
        units.push(vec![0.5; d]);
        let corners = 1usize.checked_shl(u32::try_from(d).unwrap_or(u32::MAX));
        for c in 0..corners.unwrap_or(usize::MAX) {
            if units.len() >= total {
                break;
            }
            units.push(
                (0..d)
                    .map(|k| if (c >> k) & 1 == 1 { 1.0 } else { 0.0 })
                    .collect(),
            );
        }
        let mut index = 1u64;
        while units.len() < total {
            units.push(
                PRIMES[..d]
                    .iter()
                    .map(|b| radical_inverse(index, *b))
                    .collect(),
            );
            index += 1;
        }
        units.truncate(total);
        let samples = units
            .iter()
            .map(|u| {
                let pose = at(u);
                let plot = [
                    pose.first().copied().unwrap_or(0.0),
                    pose.get(1).copied().unwrap_or(0.0),
                ];
                Sample { pose, weight, plot }
            })
            .collect();
        Self {
            na: n,
            nb: n,
            periodic_b: false,
            samples,
            plot_axes: ["x (m)", "y (m)"],
        }
    }

    fn boxed(x: [f64; 2], y: [f64; 2], n: usize, _angles: bool, axes: [&'static str; 2]) -> Self {
        let wx = trapezoid(n, x[1] - x[0]);
        let wy = trapezoid(n, y[1] - y[0]);
        let mut samples = Vec::with_capacity(n * n);
        for (i, wxi) in wx.iter().enumerate() {
            for (j, wyj) in wy.iter().enumerate() {
                let a = lin(x[0], x[1], n, i);
                let b = lin(y[0], y[1], n, j);
                samples.push(Sample {
                    pose: vec![a, b],
                    weight: wxi * wyj,
                    plot: [a, b],
                });
            }
        }
        Self {
            na: n,
            nb: n,
            periodic_b: false,
            samples,
            plot_axes: axes,
        }
    }
}

/// The radical inverse of `i` in base `b` (the Halton sequence's coordinate), in [0, 1).
fn radical_inverse(mut i: u64, b: u64) -> f64 {
    let (mut r, mut f) = (0.0, 1.0 / b as f64);
    while i > 0 {
        r += f * (i % b) as f64;
        i /= b;
        f /= b as f64;
    }
    r
}

/// `lo + (hi − lo)·i/(n − 1)`.
pub fn lin(lo: f64, hi: f64, n: usize, i: usize) -> f64 {
    if n < 2 {
        return 0.5 * (lo + hi);
    }
    lo + (hi - lo) * i as f64 / (n - 1) as f64
}

/// Trapezoid-rule weights of `n` equally spaced nodes over an interval of length `len`.
fn trapezoid(n: usize, len: f64) -> Vec<f64> {
    if n < 2 {
        return vec![len; n];
    }
    let h = len / (n - 1) as f64;
    (0..n)
        .map(|i| if i == 0 || i == n - 1 { 0.5 * h } else { h })
        .collect()
}

/// Horizontal and side projection angles (rad) of an arm direction in the base frame.
pub fn projection_angles(u: &Vector3<f64>) -> [f64; 2] {
    [u.y.atan2(u.x), u.z.atan2(u.x)]
}

/// The zero-twist pose (α, β, γ = 0) of eq 2 whose arm axis is the base-frame direction `u`:
/// `u = (cos α, sin β sin α, −cos β sin α)`.
pub fn pose_of_direction(u: &Vector3<f64>) -> [f64; 3] {
    let n = u.norm();
    let u = u / n;
    let alpha = u.x.clamp(-1.0, 1.0).acos();
    let beta = if alpha.abs() < 1e-15 {
        0.0
    } else {
        u.y.atan2(-u.z)
    };
    [alpha, beta, 0.0]
}

/// Arm direction in the base frame at the zero-twist pose (α, β).
pub fn direction_of_pose(alpha: f64, beta: f64) -> Vector3<f64> {
    Vector3::new(
        alpha.cos(),
        beta.sin() * alpha.sin(),
        -beta.cos() * alpha.sin(),
    )
}

/// The chart of a reading: `(a, b)` → unit arm direction in the base frame.
fn shao_chart(reading: ShaoReading, th: f64, ts: f64, a: f64, b: f64) -> Vector3<f64> {
    match reading {
        // a = horizontal projection angle, b = side projection angle.
        ShaoReading::ProjectionRectangle => Vector3::new(1.0, a.tan(), -b.tan()).normalize(),
        // a = normalised radius ρ ∈ [0, 1], b = azimuth ψ (th, ts = tan of the half-angles).
        ShaoReading::Cap => Vector3::new(1.0, a * th * b.cos(), -a * ts * b.sin()).normalize(),
        // a = α, b = β of eq 2.
        ShaoReading::EulerBox => direction_of_pose(a, b),
    }
}

/// Sampling of Shao's main workspace: `na × nb` chart nodes, with area weights on the unit
/// sphere (trapezoid rule times the chart's area element, which is computed by central
/// differences of the chart).
pub fn shao_grid(
    horizontal: f64,
    side: f64,
    na: usize,
    nb: usize,
    reading: ShaoReading,
) -> SampleGrid {
    let (na, nb) = (na.max(2), nb.max(2));
    let (hh, hs) = (0.5 * horizontal, 0.5 * side);
    let (th, ts) = (hh.tan(), hs.tan());
    // Chart ranges; the cap's azimuth is periodic (nodes at 2πj/nb).
    let (a_rng, b_rng, periodic) = match reading {
        ShaoReading::ProjectionRectangle => ([-hh, hh], [-hs, hs], false),
        ShaoReading::Cap => ([0.0, 1.0], [0.0, 2.0 * core::f64::consts::PI], true),
        ShaoReading::EulerBox => ([-hh, hh], [-hs, hs], false),
    };
    let wa = trapezoid(na, a_rng[1] - a_rng[0]);
    let (b_nodes, wb): (Vec<f64>, Vec<f64>) = if periodic {
        let step = (b_rng[1] - b_rng[0]) / nb as f64;
        (
            (0..nb).map(|j| b_rng[0] + step * j as f64).collect(),
            vec![step; nb],
        )
    } else {
        (
            (0..nb).map(|j| lin(b_rng[0], b_rng[1], nb, j)).collect(),
            trapezoid(nb, b_rng[1] - b_rng[0]),
        )
    };
    let mut samples = Vec::with_capacity(na * nb);
    for (i, wai) in wa.iter().enumerate() {
        let a = lin(a_rng[0], a_rng[1], na, i);
        for (b, wbj) in b_nodes.iter().zip(wb.iter()) {
            let u = shao_chart(reading, th, ts, a, *b);
            let d = 1e-6;
            let ua = (shao_chart(reading, th, ts, a + d, *b)
                - shao_chart(reading, th, ts, a - d, *b))
                / (2.0 * d);
            let ub = (shao_chart(reading, th, ts, a, b + d)
                - shao_chart(reading, th, ts, a, b - d))
                / (2.0 * d);
            let area = ua.cross(&ub).norm();
            samples.push(Sample {
                pose: pose_of_direction(&u).to_vec(),
                weight: area * wai * wbj,
                plot: projection_angles(&u),
            });
        }
    }
    SampleGrid {
        na,
        nb,
        periodic_b: periodic,
        samples,
        plot_axes: [
            "horizontal projection angle (°)",
            "side projection angle (°, + = raised)",
        ],
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn pose_direction_round_trip() {
        for (a, b) in [(0.3, 0.2), (1.0, -2.0), (0.01, 3.0), (1.5, 0.7)] {
            let u = direction_of_pose(a, b);
            let q = pose_of_direction(&u);
            let v = direction_of_pose(q[0], q[1]);
            assert!((u - v).norm() < 1e-12);
        }
    }

    #[test]
    fn areas_match_closed_forms() {
        let d = 120f64.to_radians();
        // Cap of half-angle 60°: 2π(1 − cos 60°) = π.
        let cap = shao_grid(d, d, 201, 200, ShaoReading::Cap);
        assert!((cap.total_weight() - core::f64::consts::PI).abs() < 2e-3);
        // Rectangle bounded by four great circles at ±60°: area = 4·asin(sin²60°)... use
        // the spherical-excess formula for a rectangle with half-widths a, b:
        // A = 4·asin(tan a · tan b / sqrt((1+tan²a)(1+tan²b))).
        let rect = shao_grid(d, d, 201, 201, ShaoReading::ProjectionRectangle);
        let t = 60f64.to_radians().tan();
        let exact = 4.0 * (t * t / (1.0 + t * t)).asin();
        assert!(
            (rect.total_weight() - exact).abs() < 1e-3,
            "{}",
            rect.total_weight()
        );
        // Every node of each reading projects inside the two sectors.
        for r in ShaoReading::ALL {
            for s in &shao_grid(d, d, 21, 21, r).samples {
                assert!(s.plot[0].abs() <= 0.5 * d + 1e-9 && s.plot[1].abs() <= 0.5 * d + 1e-9);
            }
        }
    }
}
