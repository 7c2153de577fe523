//! The available-wrench zonotope `{W f : f_min ≤ f ≤ f_max}`: the exact distance from a
//! wrench to its boundary ([`zonotope_margin`]) and the capacity margin of a required
//! wrench ([`capacity_margin`]). Sophia's isotropic force ([`super::isotropic_force`]) is
//! the capacity margin of the holding wrench.

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{SMatrix, SVector};

use super::IndexError;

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
#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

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
}
