//! Sanjuan et al.'s wrist prosthesis (CDWP): the antiparallel parts and Ψ of unit torques
//! (eqs 10–13), APLTI (eqs 16–20) and GAPTI (eq 21).

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{SVector, Vector3};
use cdpr_core::wrist::Wrist;
use serde::Serialize;

use super::IndexError;
use cdpr_device::sampling::SampleGrid;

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
#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn aplti_of_symmetric_torques() {
        // Two opposite unit torques about x: Ψx = (1 + 1)/2 = 1; none about y: Ψy = 0.
        let v = [Vector3::x(), -Vector3::x()];
        assert_eq!(psi(&v, &Vector3::x()), 1.0);
        assert_eq!(psi(&v, &Vector3::y()), 0.0);
        assert_eq!(aplti(&v, &[Vector3::x(), Vector3::y()]), 0.0);
    }
}
