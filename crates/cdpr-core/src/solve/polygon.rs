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

#[inline]
fn at<const N: usize, const M: usize>(w: &SMatrix<f64, N, M>, r: usize, c: usize) -> f64 {
    w.get((r, c)).copied().unwrap_or(0.0)
}

/// 2 × 4 in closed form (two square roots, no loops): with (i, j) the pair of columns of
/// largest |det|, each other column k gives the kernel vector
/// `d e_k − det(c_k, c_j) e_i − det(c_i, c_k) e_j` (`d = det(c_i, c_j)`); the two are
/// orthonormalised (Gram–Schmidt). `f_p = Wᵀ (W Wᵀ)⁻¹ w` with the explicit 2 × 2 inverse.
fn closed_form_2x4<const N: usize, const M: usize>(
    w: &SMatrix<f64, N, M>,
    f: &SVector<f64, N>,
) -> Result<Kernel<M, 2>, SolveError> {
    let c = [0, 1, 2, 3].map(|j| [at(w, 0, j), at(w, 1, j)]);
    let (f0, f1) = (
        f.get(0).copied().unwrap_or(0.0),
        f.get(1).copied().unwrap_or(0.0),
    );
    // Gram matrix G = W Wᵀ and its determinant (= Σ over column pairs of det², Cauchy–Binet).
    let (mut g00, mut g01, mut g11) = (0.0, 0.0, 0.0);
    for col in &c {
        g00 += col[0] * col[0];
        g01 += col[0] * col[1];
        g11 += col[1] * col[1];
    }
    let gdet = g00 * g11 - g01 * g01;
    if !(gdet > super::RANK_TOL * super::RANK_TOL * g00 * g11) {
        return Err(SolveError::RankDeficient);
    }
    // f_p = Wᵀ y, G y = w.
    let y0 = (g11 * f0 - g01 * f1) / gdet;
    let y1 = (g00 * f1 - g01 * f0) / gdet;
    let mut particular = [0.0; M];
    for (p, col) in particular.iter_mut().zip(c.iter()) {
        *p = col[0] * y0 + col[1] * y1;
    }
    // The best-conditioned column pair.
    const PAIRS: [(usize, usize, usize, usize); 6] = [
        (0, 1, 2, 3),
        (0, 2, 1, 3),
        (0, 3, 1, 2),
        (1, 2, 0, 3),
        (1, 3, 0, 2),
        (2, 3, 0, 1),
    ];
    let col = |k: usize| c.get(k).copied().unwrap_or([0.0; 2]);
    let mut best = (0.0_f64, PAIRS[0]);
    for pr in PAIRS {
        let d = cross(&col(pr.0), &col(pr.1));
        if d.abs() > best.0.abs() || best.0 == 0.0 {
            best = (d, pr);
        }
    }
    let (d, (i, j, k, l)) = best;
    let (ci, cj) = (col(i), col(j));
    let kernel_of = |k: usize| {
        let ck = col(k);
        let mut u = [0.0; M];
        for (t, v) in u.iter_mut().enumerate() {
            *v = if t == k {
                d
            } else if t == i {
                -cross(&ck, &cj)
            } else if t == j {
                -cross(&ci, &ck)
            } else {
                0.0
            };
        }
        u
    };
    let mut n0 = kernel_of(k);
    let mut n1 = kernel_of(l);
    // Gram–Schmidt with both normalisations at the end (independent, so they overlap).
    let d0: f64 = n0.iter().map(|v| v * v).sum();
    let proj = n0.iter().zip(n1.iter()).map(|(a, b)| a * b).sum::<f64>() / d0;
    for (v, a) in n1.iter_mut().zip(n0.iter()) {
        *v -= proj * a;
    }
    let d1: f64 = n1.iter().map(|v| v * v).sum();
    let inv0 = 1.0 / crate::math::sqrt(d0);
    let inv1 = 1.0 / crate::math::sqrt(d1);
    if !(inv0.is_finite() && inv1.is_finite()) {
        return Err(SolveError::RankDeficient);
    }
    for (a, b) in n0.iter_mut().zip(n1.iter_mut()) {
        *a *= inv0;
        *b *= inv1;
    }
    Ok(Kernel {
        particular,
        basis: [n0, n1],
    })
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
        let k: Kernel<M, 2> = if N == 2 && M == 4 {
            closed_form_2x4(structure, wrench)?
        } else {
            decompose(structure, wrench)?
        };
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

    /// The optimal z on the polygon of the wrench `s·w`: `Ok(None)` if no candidate point is
    /// inside (within `tol`), an error if a cable the kernel does not reach is out of bounds.
    pub fn optimize(
        &self,
        bounds: &Bounds<M>,
        s: f64,
        objective: Objective,
        tol: f64,
    ) -> Result<Option<[f64; 2]>, SolveError> {
        let poly = Poly::new(self, bounds, s, tol)?;
        Ok(match objective {
            Objective::MinNorm => poly.nearest(),
            Objective::MinSum => {
                let c = self.sum_gradient();
                if dot2(&c, &c) <= ZERO_SUM * ZERO_SUM {
                    poly.nearest()
                } else {
                    poly.lowest(&c)
                }
            }
        })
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

/// One edge line `aᵀ z = b` of the polygon (the bound of `cable`, `aᵀ z ≤ b` inside).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Edge {
    a: [f64; 2],
    nn: f64,
    b: f64,
    cable: usize,
}

/// The kernel polygon at one scale, as the optimisers see it: per cable,
/// `f_min − tol ≤ s p_i + n_iᵀ z ≤ f_max + tol`. Edges are computed on the fly.
struct Poly<'a, const M: usize> {
    kp: &'a KernelPlane<M>,
    lo: &'a [f64],
    hi: &'a [f64],
    s: f64,
    tol: f64,
    /// The bounds the origin violates (at most one per cable).
    violated: [Option<Edge>; M],
}

impl<'a, const M: usize> Poly<'a, M> {
    fn new(
        kp: &'a KernelPlane<M>,
        bounds: &'a Bounds<M>,
        s: f64,
        tol: f64,
    ) -> Result<Self, SolveError> {
        let mut poly = Self {
            kp,
            lo: bounds.min.as_slice(),
            hi: bounds.max.as_slice(),
            s,
            tol,
            violated: [None; M],
        };
        let mut violated = [None; M];
        for (i, v) in violated.iter_mut().enumerate() {
            let (p, _, nn) = poly.cable(i);
            let (lo, hi) = poly.bounds(i);
            if nn == 0.0 {
                // The equilibrium fixes this tension.
                if p < lo - tol || p > hi + tol {
                    return Err(Infeasibility::FixedCable { cable: i }.into());
                }
            } else if p < lo - tol {
                *v = poly.edge(i, false);
            } else if p > hi + tol {
                *v = poly.edge(i, true);
            }
        }
        poly.violated = violated;
        Ok(poly)
    }

    /// `(s p_i, n_i, ‖n_i‖²)`, with `n_i = 0` for a cable the kernel does not reach.
    #[inline]
    fn cable(&self, i: usize) -> (f64, [f64; 2], f64) {
        let [b0, b1] = &self.kp.basis;
        let p = self.s * self.kp.particular.get(i).copied().unwrap_or(0.0);
        let n = [
            b0.get(i).copied().unwrap_or(0.0),
            b1.get(i).copied().unwrap_or(0.0),
        ];
        let nn = n[0] * n[0] + n[1] * n[1];
        if nn <= ZERO_KERNEL * ZERO_KERNEL {
            (p, [0.0; 2], 0.0)
        } else {
            (p, n, nn)
        }
    }

    #[inline]
    fn bounds(&self, i: usize) -> (f64, f64) {
        (
            self.lo.get(i).copied().unwrap_or(f64::NEG_INFINITY),
            self.hi.get(i).copied().unwrap_or(f64::INFINITY),
        )
    }

    /// The edge line of cable i's lower or upper bound (`None`: no such line).
    #[inline]
    fn edge(&self, i: usize, upper: bool) -> Option<Edge> {
        let (p, n, nn) = self.cable(i);
        let (lo, hi) = self.bounds(i);
        if nn == 0.0 {
            None
        } else if upper {
            hi.is_finite().then_some(Edge {
                a: n,
                nn,
                b: hi - p,
                cable: i,
            })
        } else {
            Some(Edge {
                a: [-n[0], -n[1]],
                nn,
                b: p - lo,
                cable: i,
            })
        }
    }

    /// Whether `s p + N z` is within the bounds (± tol).
    #[inline]
    fn inside(&self, z: &[f64; 2]) -> bool {
        let tol = self.tol;
        let [b0, b1] = &self.kp.basis;
        self.kp
            .particular
            .iter()
            .zip(b0.iter().zip(b1.iter()))
            .zip(self.lo.iter().zip(self.hi.iter()))
            .all(|((p, (x, y)), (lo, hi))| {
                let f = self.s * p + x * z[0] + y * z[1];
                f >= lo - tol && f <= hi + tol
            })
    }

    /// Visits every edge line (cable by cable, lower then upper bound).
    #[inline]
    fn for_each_edge(&self, mut visit: impl FnMut(Edge) -> bool) -> bool {
        for i in 0..M {
            for upper in [false, true] {
                if let Some(e) = self.edge(i, upper)
                    && visit(e)
                {
                    return true;
                }
            }
        }
        false
    }

    /// The point of the polygon nearest the origin.
    fn nearest(&self) -> Option<[f64; 2]> {
        let tol = self.tol;
        // (1) The origin.
        if self.violated.iter().all(|v| v.is_none()) {
            return Some([0.0; 2]);
        }
        // (2) Projections on the violated edge lines: z = a b / ‖a‖² (KKT with one active
        // bound, multiplier −b/‖a‖² > 0).
        for e in self.violated.iter().flatten() {
            let t = e.b / e.nn;
            let z = [e.a[0] * t, e.a[1] * t];
            if self.inside(&z) {
                return Some(z);
            }
        }
        // (3) Vertices with non-negative multipliers, z + μ_p a_p + μ_q a_q = 0. At such a
        // vertex at least one of the two bounds is violated by the origin (otherwise
        // ‖z‖² ≤ 0), so p runs over the violated ones only; the cheap multiplier test comes
        // before the inside test.
        let mut found = None;
        for p in self.violated.iter().flatten() {
            let hit = self.for_each_edge(|q| {
                // Pairs of two violated bounds are visited once.
                if q.cable == p.cable || (q.b < -tol && q.cable < p.cable) {
                    return false;
                }
                let Some((z, det)) = vertex(p, &q) else {
                    return false;
                };
                let (mp, mq) = multipliers(p, &q, &z, det);
                if mp >= -tol && mq >= -tol && self.inside(&z) {
                    found = Some(z);
                    return true;
                }
                false
            });
            if hit {
                return found;
            }
        }
        // Rounding only: the nearest vertex that is inside.
        self.best_vertex(|z| dot2(z, z), None)
    }

    /// The vertex inside the polygon with the smallest `key` (optionally only those whose
    /// multipliers for `-g` are non-negative, within `mu_tol`; one with both strictly
    /// positive is the unique optimum and returned at once), over every pair of edges.
    fn best_vertex(
        &self,
        key: impl Fn(&[f64; 2]) -> f64,
        kkt: Option<(&[f64; 2], f64)>,
    ) -> Option<[f64; 2]> {
        let mut edges = [[None; 2]; M];
        for (i, e) in edges.iter_mut().enumerate() {
            *e = [self.edge(i, false), self.edge(i, true)];
        }
        let mut best: Option<([f64; 2], f64)> = None;
        for (i, ei) in edges.iter().enumerate() {
            for p in ei.iter().flatten() {
                for ej in edges.iter().skip(i + 1) {
                    for q in ej.iter().flatten() {
                        let mut strict = false;
                        if let Some((g, mu_tol)) = kkt {
                            // Multiplier signs first, without dividing: μ = num / det.
                            let det = cross(&p.a, &q.a);
                            let np = q.a[0] * g[1] - g[0] * q.a[1];
                            let nq = g[0] * p.a[1] - p.a[0] * g[1];
                            let (np, nq, d) = if det < 0.0 {
                                (-np, -nq, -det)
                            } else {
                                (np, nq, det)
                            };
                            if np < -mu_tol * d || nq < -mu_tol * d {
                                continue;
                            }
                            strict = np > mu_tol * d && nq > mu_tol * d;
                        }
                        let Some((z, _)) = vertex(p, q) else {
                            continue;
                        };
                        if !self.inside(&z) {
                            continue;
                        }
                        if strict {
                            // Both multipliers strictly positive at two independent active
                            // bounds: the optimum is this vertex alone.
                            return Some(z);
                        }
                        let v = key(&z);
                        if best.is_none_or(|(_, bv)| v < bv) {
                            best = Some((z, v));
                        }
                    }
                }
            }
        }
        best.map(|(z, _)| z)
    }

    /// The vertex of the polygon minimising `cᵀ z` (ties: the one nearest the origin).
    ///
    /// An optimal vertex has multipliers `μ ≥ 0` with `c + μ_p a_p + μ_q a_q = 0`; those
    /// are tested first (cheap), and only such vertices are tested for being inside. Among
    /// them (several only when c is normal to an edge: a tie) the nearest the origin wins.
    fn lowest(&self, c: &[f64; 2]) -> Option<[f64; 2]> {
        // Relative multiplier tolerance: |c| ≤ √M and the normals have |a| ≤ 1.
        let mu_tol = 1e-12 * (c[0].abs() + c[1].abs());
        self.best_vertex(|z| dot2(z, z), Some((c, mu_tol)))
            // Rounding only: the lowest vertex that is inside.
            .or_else(|| self.best_vertex(|z| dot2(c, z), None))
    }
}

/// Intersection of two edge lines, if they are not parallel, with `1 / (a_p × a_q)`.
#[inline]
fn vertex(p: &Edge, q: &Edge) -> Option<([f64; 2], f64)> {
    let det = cross(&p.a, &q.a);
    if !(det * det > PARALLEL * PARALLEL * p.nn * q.nn) {
        return None;
    }
    let inv = 1.0 / det;
    let z = [
        (p.b * q.a[1] - p.a[1] * q.b) * inv,
        (p.a[0] * q.b - p.b * q.a[0]) * inv,
    ];
    Some((z, inv))
}

/// Multipliers `(μ_p, μ_q)` with `μ_p a_p + μ_q a_q = −g` (Cramer, `inv = 1 / (a_p × a_q)`).
#[inline]
fn multipliers(p: &Edge, q: &Edge, g: &[f64; 2], inv: f64) -> (f64, f64) {
    (
        (q.a[0] * g[1] - g[0] * q.a[1]) * inv,
        (g[0] * p.a[1] - p.a[0] * g[1]) * inv,
    )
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
    match kp.optimize(bounds, s, objective, kp.tol)? {
        Some(z) => finish(kp.point(s, z), bounds, kp.tol, method(objective), s),
        None => Err(kp.conflict(&kp.planes(bounds, s)?, s).into()),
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
    // Fast path: the full wrench is feasible.
    if let Ok(Some(z)) = kp.optimize(bounds, 1.0, objective, kp.tol) {
        return finish(kp.point(1.0, z), bounds, kp.tol, method(objective), 1.0);
    }
    let s = kp.max_scale(bounds)?;
    // At the largest s the polygon has shrunk to a point or a segment; allow a little more
    // slack than usual for the rounding in s before declaring it borderline.
    for tol in [kp.tol, 1e2 * kp.tol] {
        if let Some(z) = kp.optimize(bounds, s, objective, tol)? {
            return finish(kp.point(s, z), bounds, tol, method(objective), s);
        }
    }
    Err(Infeasibility::Borderline.into())
}
