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
/// slack is the exact distance. For N = 4 to 6 ([`MAX_DOF`]) the normals are those of every
/// `N − 1` independent generators (the hyperplane-shifting method: at most C(12, 5) = 792
/// subsets for 6 × 12). Generators that are (numerically) zero or parallel give no facet; if
/// W does not span ℝᴺ the zonotope is flat and the distance is ≤ 0.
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
        // Both signs of the normal from one pass: for −n each projection changes sign, so
        // its support term is −min(lo p, hi p) (exactly: negation is exact).
        let (mut up, mut down) = (0.0, 0.0);
        for (i, w) in structure.column_iter().enumerate() {
            let p = n.dot(&w);
            let (a, b) = (lo[i] * p, hi[i] * p);
            up += a.max(b);
            down += -(a.min(b));
        }
        let nc = n.dot(c);
        for (slack, normal) in [(up - nc, n), (down + nc, -n)] {
            if slack < best.distance {
                best = Margin {
                    distance: slack,
                    normal,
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
        n if (4..=MAX_DOF).contains(&n) && M >= n - 1 => {
            // Every (N − 1)-subset of the generators, in lexicographic order, without
            // allocating: `idx[..k]` is the current subset.
            let k = n - 1;
            let mut idx = [0usize; MAX_DOF];
            for (i, v) in idx.iter_mut().enumerate().take(k) {
                *v = i;
            }
            loop {
                if let Some(normal) = null_vector(structure, &idx[..k]) {
                    consider(normal);
                }
                // Next subset: the rightmost index that can still move moves on by one.
                let Some(t) = (0..k).rev().find(|&t| idx[t] < M - k + t) else {
                    break;
                };
                idx[t] += 1;
                for u in (t + 1)..k {
                    idx[u] = idx[u - 1] + 1;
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

/// Most degrees of freedom of the facet enumeration (a spatial rigid body).
pub const MAX_DOF: usize = 6;

/// The unit normal of the hyperplane spanned by the generators `cols` of `structure`
/// (`N − 1` of them), or `None` when they are linearly dependent: the null vector of the
/// `(N − 1) × N` matrix of the unit generators (as rows), by Gaussian elimination with full
/// pivoting. A pivot below 1e-10 (the generators are scaled to unit length) counts as
/// dependence; the facets of a zonotope are spanned by independent generators, so a
/// dependent subset gives no facet that another subset misses.
fn null_vector<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    cols: &[usize],
) -> Option<SVector<f64, N>> {
    let k = cols.len();
    if k + 1 != N || N > MAX_DOF {
        return None;
    }
    // a[r][c]: row r = generator cols[r] / |·|; perm[c]: the pose column at position c.
    let mut a = [[0.0_f64; MAX_DOF]; MAX_DOF];
    for (r, &j) in cols.iter().enumerate() {
        let col = structure.column(j);
        let len = col.norm();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        for c in 0..N {
            a[r][c] = col[c] / len;
        }
    }
    let mut perm = [0usize; MAX_DOF];
    for (c, p) in perm.iter_mut().enumerate() {
        *p = c;
    }
    for step in 0..k {
        // Full pivoting over the remaining block.
        let (mut br, mut bc, mut bv) = (step, step, 0.0_f64);
        for (r, row) in a.iter().enumerate().take(k).skip(step) {
            for (c, v) in row.iter().enumerate().take(N).skip(step) {
                if v.abs() > bv {
                    (br, bc, bv) = (r, c, v.abs());
                }
            }
        }
        if bv <= 1e-10 {
            // Also every entry NaN: `bv` stays 0.
            return None;
        }
        a.swap(step, br);
        if bc != step {
            for row in a.iter_mut() {
                row.swap(step, bc);
            }
            perm.swap(step, bc);
        }
        let pivot_row = a[step];
        let pivot = pivot_row[step];
        for row in a.iter_mut().take(k).skip(step + 1) {
            let f = row[step] / pivot;
            if f != 0.0 {
                for (x, p) in row.iter_mut().zip(pivot_row.iter()).take(N).skip(step) {
                    *x -= f * p;
                }
            }
        }
    }
    // Back substitution with the last (free) position set to 1.
    let mut y = [0.0_f64; MAX_DOF];
    y[k] = 1.0;
    for r in (0..k).rev() {
        let mut s = 0.0;
        for c in (r + 1)..N {
            s += a[r][c] * y[c];
        }
        y[r] = -s / a[r][r];
    }
    let mut n = SVector::<f64, N>::zeros();
    for c in 0..N {
        n[perm[c]] = y[c];
    }
    Some(n)
}

/// The capacity margin at `q`: the signed distance (in W's units: N or N·m) from the
/// required wrench (`None`: the holding wrench, `−gravity`) to the boundary of the
/// available-wrench set `{W f : f_min ≤ f ≤ f_max}`. Positive: the wrench can be exerted,
/// and so can any wrench within this distance of it. Exact (zonotope facets), N = 2 to 6.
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

    /// The hypercube `[−2, 2]⁶` from twelve cables along ±e_i with tensions in [1, 3]:
    /// the margin at c is `2 − max |c_i|`, and negative outside.
    #[test]
    fn six_dimensional_cube_margin() {
        let mut w = SMatrix::<f64, 6, 12>::zeros();
        for i in 0..6 {
            w[(i, 2 * i)] = 1.0;
            w[(i, 2 * i + 1)] = -1.0;
        }
        let (lo, hi) = (SVector::repeat(1.0), SVector::repeat(3.0));
        for (c, want) in [
            ([0.0; 6], 2.0),
            ([1.5, 0.0, 0.0, 0.0, 0.0, 0.0], 0.5),
            ([0.0, 0.0, 0.0, 0.0, -1.0, 0.3], 1.0),
            ([0.0, 0.0, 2.5, 0.0, 0.0, 0.0], -0.5),
        ] {
            let m = zonotope_margin(&w, &lo, &hi, &SVector::from(c)).unwrap();
            assert!((m.distance - want).abs() < 1e-12, "{c:?}: {m:?}");
        }
    }

    /// Deterministic pseudo-random numbers in [−1, 1).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// An independent oracle in 4-D to 6-D: the support function of Z in a direction n is
    /// `Σ max(lo n·w_i, hi n·w_i)`, so the margin (the minimum over unit n of the support
    /// minus n·c) is below the value at every direction; random directions never go below
    /// it, and the facet found attains it.
    fn check_random<const N: usize, const M: usize>(seed: u64) {
        let mut s = seed;
        for _ in 0..20 {
            let w = SMatrix::<f64, N, M>::from_fn(|_, _| lcg(&mut s));
            let (lo, hi) = (
                SVector::<f64, M>::repeat(0.5),
                SVector::<f64, M>::repeat(2.0),
            );
            let c = w * SVector::<f64, M>::from_fn(|_, _| 1.25 + 0.5 * lcg(&mut s));
            let m = zonotope_margin(&w, &lo, &hi, &c).unwrap();
            let slack = |n: &SVector<f64, N>| {
                let n = n / n.norm();
                let h: f64 = w
                    .column_iter()
                    .enumerate()
                    .map(|(i, col)| (lo[i] * n.dot(&col)).max(hi[i] * n.dot(&col)))
                    .sum();
                h - n.dot(&c)
            };
            assert!(m.distance > 0.0, "{m:?}");
            assert!((slack(&m.normal) - m.distance).abs() < 1e-9);
            for _ in 0..2000 {
                let n = SVector::<f64, N>::from_fn(|_, _| lcg(&mut s));
                assert!(
                    slack(&n) >= m.distance - 1e-9,
                    "{} < {}",
                    slack(&n),
                    m.distance
                );
            }
            // A point pushed out along the facet normal by twice the margin is outside by it.
            let out = c + m.normal * (2.0 * m.distance);
            let m2 = zonotope_margin(&w, &lo, &hi, &out).unwrap();
            assert!(m2.distance <= -m.distance + 1e-9, "{m2:?} vs {m:?}");
        }
    }

    #[test]
    fn higher_dimensional_margins_match_the_support_function() {
        check_random::<4, 6>(1);
        check_random::<5, 8>(2);
        check_random::<6, 8>(3);
        check_random::<6, 12>(4);
    }
}
