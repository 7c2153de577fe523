//! m = n + 2 (Sophia-4): the kernel of W is a plane.
//!
//! Every solution is `f = s·f_p + N z` with `f_p = W⁺ w`, `N` (M × 2) an orthonormal kernel
//! basis and `z ∈ R²`. Since `f_p ⟂ ker W`, `‖f‖² = s²‖f_p‖² + ‖z‖²`. Each bound is a
//! half-plane in z:
//!
//! * `f_i ≥ f_min,i`  ⇔  `−n_iᵀ z ≤ s f_p,i − f_min,i`,
//! * `f_i ≤ f_max,i`  ⇔  ` n_iᵀ z ≤ f_max,i − s f_p,i`,
//!
//! where `n_i` is row i of N. Their intersection is the *kernel polygon*.
//!
//! * **Minimum norm** = the point of the polygon nearest the origin. It is exact and found
//!   in fixed-size loops: (1) the origin, if it is inside; otherwise (2) the projection of
//!   the origin on each violated edge line, accepted if inside (it then satisfies the KKT
//!   conditions with one active bound); otherwise (3) each vertex (intersection of two edge
//!   lines) that is inside and has non-negative KKT multipliers. The optimum of a strictly
//!   convex problem is unique and one of these, so it depends continuously on W and w —
//!   the continuous "geometric" algorithm of the Sophia paper, unlike the nearest-pair
//!   decomposition it rejects.
//! * **Minimum sum**: `Σ f = s Σ f_p + cᵀ z` with `c = Nᵀ 1`; the optimum is a vertex of
//!   the polygon (which has no lines since N has rank 2). Ties (c normal to an edge) go to
//!   the vertex nearest the origin.
//! * **Emptiness** is certified by Farkas' lemma: the polygon `{A z ≤ b}` is empty iff some
//!   `y ≥ 0` with `yᵀA = 0` has `yᵀb < 0`; in the plane the extreme such `y` have at most
//!   three non-zeros (the 2 × 2 cofactors of a triple of normals, or an antiparallel pair),
//!   so checking every triple is exact. The same certificates, linear in `s`, give the
//!   exact largest feasible force-scaling factor.

use nalgebra::{SMatrix, SVector};

use super::kernel::{Kernel, decompose};
use super::line::{ScaleRange, ZERO_KERNEL, ZERO_SUM};
use super::{
    Bounds, CableSet, Infeasibility, Method, Objective, Solution, SolveError, finish, magnitude,
    tolerance, validate,
};

/// Two edge lines whose unit normals have a cross product below this are parallel.
pub const PARALLEL: f64 = 1e-13;

/// One bound as a half-plane `aᵀ z ≤ b0 + s g` in kernel coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Outward normal (`±n_i`).
    pub a: [f64; 2],
    /// `‖a‖²`.
    pub nn: f64,
    /// Offset at s = 0.
    pub b0: f64,
    /// Offset per unit of s.
    pub g: f64,
    /// Offset at the current s.
    pub b: f64,
    /// The cable (0-based).
    pub cable: usize,
    /// Whether this is the cable's upper bound.
    pub upper: bool,
    /// Whether the half-plane takes part (finite bound and the kernel reaches the cable).
    pub live: bool,
    /// Whether the kernel misses the cable (`n_i ≈ 0`): the bound is then a constant test.
    pub constant: bool,
}

const DEAD: Plane = Plane {
    a: [0.0; 2],
    nn: 0.0,
    b0: 0.0,
    g: 0.0,
    b: 0.0,
    cable: 0,
    upper: false,
    live: false,
    constant: false,
};

#[inline]
fn cross(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn dot2(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The solution set `f = s·f_p + N z` of one m = n + 2 problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelPlane<const M: usize> {
    /// `f_p = W⁺ w`.
    pub particular: [f64; M],
    /// The two orthonormal kernel vectors (columns of N).
    pub basis: [[f64; M]; 2],
    /// Feasibility tolerance (N).
    pub tol: f64,
}

impl<const M: usize> KernelPlane<M> {
    /// Decomposes W and w (validating them and the bounds).
    pub fn new<const N: usize>(
        structure: &SMatrix<f64, N, M>,
        wrench: &SVector<f64, N>,
        bounds: &Bounds<M>,
    ) -> Result<Self, SolveError> {
        validate(structure, wrench, bounds)?;
        let k: Kernel<M, 2> = decompose(structure, wrench)?;
        let tol = tolerance(magnitude(bounds, &k.particular));
        Ok(Self {
            particular: k.particular,
            basis: k.basis,
            tol,
        })
    }

    /// The half-planes of the bounds for the wrench `s·w`. Errors when a cable the kernel
    /// does not reach has its (fixed) tension outside its bounds.
    pub fn planes(&self, bounds: &Bounds<M>, s: f64) -> Result<[[Plane; 2]; M], SolveError> {
        let planes = self.planes_unchecked(bounds, s);
        for p in planes.as_flattened() {
            if p.constant && p.b < -self.tol {
                return Err(Infeasibility::FixedCable { cable: p.cable }.into());
            }
        }
        Ok(planes)
    }

    /// The half-planes, without the fixed-cable test.
    pub fn planes_unchecked(&self, bounds: &Bounds<M>, s: f64) -> [[Plane; 2]; M] {
        let mut planes = [[DEAD; 2]; M];
        let [n0, n1] = &self.basis;
        for (i, (((pl, p), (x, y)), (fmin, fmax))) in planes
            .iter_mut()
            .zip(self.particular.iter())
            .zip(n0.iter().zip(n1.iter()))
            .zip(bounds.min.iter().zip(bounds.max.iter()))
            .enumerate()
        {
            let nn = x * x + y * y;
            let constant = nn <= ZERO_KERNEL * ZERO_KERNEL;
            let (a, nn) = if constant {
                ([0.0; 2], 0.0)
            } else {
                ([*x, *y], nn)
            };
            pl[0] = Plane {
                a: [-a[0], -a[1]],
                nn,
                b0: -fmin,
                g: *p,
                b: s * p - fmin,
                cable: i,
                upper: false,
                live: !constant,
                constant,
            };
            pl[1] = Plane {
                a,
                nn,
                b0: *fmax,
                g: -p,
                b: fmax - s * p,
                cable: i,
                upper: true,
                live: !constant && fmax.is_finite(),
                constant: constant && fmax.is_finite(),
            };
        }
        planes
    }

    /// `s·f_p + N z`.
    pub fn point(&self, s: f64, z: [f64; 2]) -> [f64; M] {
        let mut f = [0.0; M];
        let [n0, n1] = &self.basis;
        for (((fi, p), x), y) in f
            .iter_mut()
            .zip(self.particular.iter())
            .zip(n0.iter())
            .zip(n1.iter())
        {
            *fi = s * p + z[0] * x + z[1] * y;
        }
        f
    }

    /// `c = Nᵀ 1`: the gradient of `Σ f` in kernel coordinates.
    pub fn sum_gradient(&self) -> [f64; 2] {
        let [n0, n1] = &self.basis;
        [n0.iter().sum(), n1.iter().sum()]
    }

    /// The optimal z on the polygon, or `None` if no candidate point is inside (within `tol`).
    pub fn optimize(
        &self,
        planes: &[[Plane; 2]; M],
        objective: Objective,
        tol: f64,
    ) -> Option<[f64; 2]> {
        match objective {
            Objective::MinNorm => nearest(planes, tol),
            Objective::MinSum => {
                let c = self.sum_gradient();
                if dot2(&c, &c) <= ZERO_SUM * ZERO_SUM {
                    nearest(planes, tol)
                } else {
                    lowest(planes, &c, tol)
                }
            }
        }
    }

    /// The largest `s ∈ [0, 1]` for which the polygon is non-empty (exact, from the Farkas
    /// certificates, each linear in s).
    pub fn max_scale(&self, bounds: &Bounds<M>) -> Result<f64, SolveError> {
        // A cable the kernel does not reach is handled by its own certificate.
        let planes = self.planes_unchecked(bounds, 0.0);
        let mut range = ScaleRange::new(self.tol);
        certificates(&planes, |alpha, beta, lower, upper| {
            range.add(alpha, beta, lower, upper)
        });
        range.largest()
    }

    /// Why the polygon of `planes` (built at scale `s`) is empty: the most violated
    /// certificate, or [`Infeasibility::Borderline`] if none is violated beyond `tol`.
    pub fn conflict(&self, planes: &[[Plane; 2]; M], s: f64) -> Infeasibility {
        let mut worst = -self.tol;
        let mut why = Infeasibility::Borderline;
        certificates(planes, |alpha, beta, lower, upper| {
            let v = alpha + s * beta;
            if v < worst {
                worst = v;
                why = Infeasibility::BoundsConflict { lower, upper };
            }
        });
        why
    }
}

#[inline]
fn inside<const M: usize>(planes: &[[Plane; 2]; M], z: &[f64; 2], tol: f64) -> bool {
    planes
        .as_flattened()
        .iter()
        .all(|p| !p.live || dot2(&p.a, z) <= p.b + tol)
}

/// Intersection of the edge lines of two planes, if they are not parallel.
#[inline]
fn vertex(p: &Plane, q: &Plane) -> Option<([f64; 2], f64)> {
    let det = cross(&p.a, &q.a);
    if !(det.abs() > PARALLEL * crate::math::sqrt(p.nn * q.nn)) {
        return None;
    }
    let z = [
        (p.b * q.a[1] - p.a[1] * q.b) / det,
        (p.a[0] * q.b - p.b * q.a[0]) / det,
    ];
    Some((z, det))
}

/// The point of the polygon nearest the origin.
fn nearest<const M: usize>(planes: &[[Plane; 2]; M], tol: f64) -> Option<[f64; 2]> {
    let flat = planes.as_flattened();
    // (1) The origin.
    if flat.iter().all(|p| !p.live || p.b >= -tol) {
        return Some([0.0; 2]);
    }
    // (2) Projections on the violated edge lines: z = a b / ‖a‖² (KKT with one active bound,
    // multiplier −b/‖a‖² > 0).
    for p in flat.iter().filter(|p| p.live && p.b < -tol) {
        let t = p.b / p.nn;
        let z = [p.a[0] * t, p.a[1] * t];
        if inside(planes, &z, tol) {
            return Some(z);
        }
    }
    // (3) Vertices with non-negative multipliers: z + μ_p a_p + μ_q a_q = 0.
    let mut best: Option<([f64; 2], f64)> = None;
    for (k, p) in flat.iter().enumerate() {
        if !p.live {
            continue;
        }
        for q in flat.iter().skip(k + 1) {
            if !q.live || q.cable == p.cable {
                continue;
            }
            let Some((z, det)) = vertex(p, q) else {
                continue;
            };
            if !inside(planes, &z, tol) {
                continue;
            }
            let mu_p = (q.a[0] * z[1] - z[0] * q.a[1]) / det;
            let mu_q = (z[0] * p.a[1] - p.a[0] * z[1]) / det;
            if mu_p >= -tol && mu_q >= -tol {
                return Some(z);
            }
            let n = dot2(&z, &z);
            if best.is_none_or(|(_, bn)| n < bn) {
                best = Some((z, n));
            }
        }
    }
    best.map(|(z, _)| z)
}

/// The vertex of the polygon minimising `cᵀ z` (ties: the one nearest the origin).
fn lowest<const M: usize>(planes: &[[Plane; 2]; M], c: &[f64; 2], tol: f64) -> Option<[f64; 2]> {
    let flat = planes.as_flattened();
    let tie = tol * crate::math::sqrt(dot2(c, c));
    let mut best: Option<([f64; 2], f64, f64)> = None;
    for (k, p) in flat.iter().enumerate() {
        if !p.live {
            continue;
        }
        for q in flat.iter().skip(k + 1) {
            if !q.live || q.cable == p.cable {
                continue;
            }
            let Some((z, _)) = vertex(p, q) else {
                continue;
            };
            if !inside(planes, &z, tol) {
                continue;
            }
            let obj = dot2(c, &z);
            let n = dot2(&z, &z);
            let better = match best {
                None => true,
                Some((_, bo, bn)) => obj < bo - tie || (obj <= bo + tie && n < bn),
            };
            if better {
                best = Some((z, obj, n));
            }
        }
    }
    best.map(|(z, _, _)| z)
}

/// Visits every Farkas certificate `α + s β ≥ 0` of the polygon (normalised so that its
/// multipliers sum to 1, hence in tension units), with the cables whose lower and upper
/// bounds it combines.
fn certificates<const M: usize>(
    planes: &[[Plane; 2]; M],
    mut visit: impl FnMut(f64, f64, CableSet, CableSet),
) {
    let flat = planes.as_flattened();
    let add = |p: &Plane, (lo, up): (CableSet, CableSet)| {
        if p.upper {
            (lo, up.with(p.cable))
        } else {
            (lo.with(p.cable), up)
        }
    };
    let none = (CableSet::EMPTY, CableSet::EMPTY);
    // Bounds on cables the kernel does not reach: 0 ≤ b0 + s g.
    for p in flat.iter().filter(|p| p.constant) {
        let (lo, up) = add(p, none);
        visit(p.b0, p.g, lo, up);
    }
    // Triples (which include antiparallel pairs as a zero cofactor).
    for (i, p) in flat.iter().enumerate() {
        if !p.live {
            continue;
        }
        for (j, q) in flat.iter().enumerate().skip(i + 1) {
            if !q.live || q.cable == p.cable {
                continue;
            }
            for r in flat.iter().skip(j + 1) {
                if !r.live || r.cable == p.cable || r.cable == q.cable {
                    continue;
                }
                let mut y = [cross(&q.a, &r.a), cross(&r.a, &p.a), cross(&p.a, &q.a)];
                let big = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                if !(big > 0.0) {
                    continue;
                }
                let eps = PARALLEL * big;
                let sign = if y.iter().all(|v| *v >= -eps) {
                    1.0
                } else if y.iter().all(|v| *v <= eps) {
                    -1.0
                } else {
                    continue;
                };
                for v in y.iter_mut() {
                    *v = (sign * *v).max(0.0);
                }
                let n = y[0] + y[1] + y[2];
                let alpha = (y[0] * p.b0 + y[1] * q.b0 + y[2] * r.b0) / n;
                let beta = (y[0] * p.g + y[1] * q.g + y[2] * r.g) / n;
                let mut why = none;
                for (yk, pk) in y.iter().zip([p, q, r]) {
                    if *yk > 0.0 {
                        why = add(pk, why);
                    }
                }
                visit(alpha, beta, why.0, why.1);
            }
        }
    }
}

fn method(objective: Objective) -> Method {
    match objective {
        Objective::MinNorm => Method::PolygonMinNorm,
        Objective::MinSum => Method::PolygonMinSum,
    }
}

/// Solves at scale `s` on a polygon known (or expected) to be non-empty.
fn solve_at<const M: usize>(
    kp: &KernelPlane<M>,
    bounds: &Bounds<M>,
    s: f64,
    objective: Objective,
) -> Result<Solution<M>, SolveError> {
    let planes = kp.planes(bounds, s)?;
    match kp.optimize(&planes, objective, kp.tol) {
        Some(z) => finish(kp.point(s, z), bounds, kp.tol, method(objective), s),
        None => Err(kp.conflict(&planes, s).into()),
    }
}

/// Solves an m = n + 2 problem for the full wrench.
pub fn solve<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    wrench: &SVector<f64, N>,
    bounds: &Bounds<M>,
    objective: Objective,
) -> Result<Solution<M>, SolveError> {
    let kp = KernelPlane::new(structure, wrench, bounds)?;
    solve_at(&kp, bounds, 1.0, objective)
}

/// Solves an m = n + 2 problem with force scaling: the largest feasible `s·w`, `s ∈ [0, 1]`.
pub fn solve_scaled<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    wrench: &SVector<f64, N>,
    bounds: &Bounds<M>,
    objective: Objective,
) -> Result<Solution<M>, SolveError> {
    let kp = KernelPlane::new(structure, wrench, bounds)?;
    match solve_at(&kp, bounds, 1.0, objective) {
        Err(SolveError::Infeasible(_)) => {}
        done => return done,
    }
    let s = kp.max_scale(bounds)?;
    let planes = kp.planes(bounds, s)?;
    // At the largest s the polygon has shrunk to a point or a segment; allow a little more
    // slack than usual for the rounding in s before declaring it borderline.
    for tol in [kp.tol, 1e2 * kp.tol] {
        if let Some(z) = kp.optimize(&planes, objective, tol) {
            return finish(kp.point(s, z), bounds, tol, method(objective), s);
        }
    }
    Err(Infeasibility::Borderline.into())
}
