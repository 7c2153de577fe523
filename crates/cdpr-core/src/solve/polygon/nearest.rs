//! The optimisers on the kernel polygon at one scale: the point nearest the origin (the
//! origin, the projections on the violated edge lines, the vertices with non-negative KKT
//! multipliers) and the vertex of least `cᵀz`.

use super::dot2;
use super::plane::KernelPlane;
use crate::math::{Real, finite};
use crate::solve::{Bounds, Infeasibility, SolveError, cross};

/// One edge line `aᵀ z = b` of the polygon (the bound of `cable`, `aᵀ z ≤ b` inside).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Edge<T> {
    pub(super) a: [T; 2],
    pub(super) nn: T,
    pub(super) b: T,
    pub(super) cable: usize,
}

/// The kernel polygon at one scale, as the optimisers see it: per cable,
/// `f_min − tol ≤ s p_i + n_iᵀ z ≤ f_max + tol`. Edges are computed on the fly.
pub(super) struct Poly<'a, const M: usize, T: Real> {
    kp: &'a KernelPlane<M, T>,
    lo: &'a [T; M],
    hi: &'a [T; M],
    tol: T,
    /// Per cable `(s p_i, n_i, ‖n_i‖²)` (`f_b,i + s p_i` with a base), with `n_i = 0` where
    /// the kernel misses the cable (computed once: every optimiser reads them many times).
    cables: [(T, [T; 2], T); M],
}

impl<'a, const M: usize, T: Real> Poly<'a, M, T> {
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub(super) fn new(
        kp: &'a KernelPlane<M, T>,
        bounds: &'a Bounds<M, T>,
        s: T,
        tol: T,
    ) -> Result<Self, SolveError> {
        let zero = T::zero();
        // Fixed-size views (slices would hide M from the optimiser).
        let [lo] = &bounds.min.data.0;
        let [hi] = &bounds.max.data.0;
        let [b0, b1] = &kp.basis;
        let mut cables = [(zero, [zero; 2], zero); M];
        for (c, ((p, x), y)) in cables
            .iter_mut()
            .zip(kp.offsets(s).iter().zip(b0.iter()).zip(b1.iter()))
        {
            let (p, x, y) = (*p, *x, *y);
            let nn = x * x + y * y;
            *c = if nn <= T::ZERO_KERNEL * T::ZERO_KERNEL {
                (p, [zero; 2], zero)
            } else {
                (p, [x, y], nn)
            };
        }
        for (i, ((p, _, nn), (lo, hi))) in cables.iter().zip(lo.iter().zip(hi.iter())).enumerate() {
            // The equilibrium fixes the tension of a cable the kernel does not reach.
            if *nn == zero && (*p < *lo - tol || *p > *hi + tol) {
                return Err(Infeasibility::FixedCable { cable: i }.into());
            }
        }
        Ok(Self {
            kp,
            lo,
            hi,
            tol,
            cables,
        })
    }

    /// `(s p_i, n_i, ‖n_i‖²)`, with `n_i = 0` for a cable the kernel does not reach.
    #[inline]
    fn cable(&self, i: usize) -> (T, [T; 2], T) {
        let zero = T::zero();
        self.cables
            .get(i)
            .copied()
            .unwrap_or((zero, [zero; 2], zero))
    }

    #[inline]
    fn bounds(&self, i: usize) -> (T, T) {
        (
            self.lo.get(i).copied().unwrap_or(T::NEG_INFINITY),
            self.hi.get(i).copied().unwrap_or(T::INFINITY),
        )
    }

    /// The edge line of cable i's lower or upper bound (`None`: no such line).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub(super) fn edge(&self, i: usize, upper: bool) -> Option<Edge<T>> {
        let (p, n, nn) = self.cable(i);
        let (lo, hi) = self.bounds(i);
        if nn == T::zero() {
            None
        } else if upper {
            finite(hi).then_some(Edge {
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
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub(super) fn inside(&self, z: &[T; 2]) -> bool {
        let tol = self.tol;
        let [b0, b1] = &self.kp.basis;
        // Every cable, without an early exit (the compiler leaves `all` out of line, and M is
        // small).
        let mut ok = true;
        for (((p, _, _), (x, y)), (lo, hi)) in self
            .cables
            .iter()
            .zip(b0.iter().zip(b1.iter()))
            .zip(self.lo.iter().zip(self.hi.iter()))
        {
            let f = *p + *x * z[0] + *y * z[1];
            ok &= (f >= *lo - tol) & (f <= *hi + tol);
        }
        ok
    }

    /// Visits every edge line (cable by cable, lower then upper bound).
    #[cfg_attr(not(target_os = "none"), inline(always))]
    fn for_each_edge(&self, mut visit: impl FnMut(Edge<T>) -> bool) -> bool {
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
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub(super) fn nearest(&self) -> Option<[T; 2]> {
        let tol = self.tol;
        let zero = T::zero();
        // (1) The origin (no bound violated).
        if self
            .cables
            .iter()
            .zip(self.lo.iter().zip(self.hi.iter()))
            .all(|((p, _, nn), (lo, hi))| *nn == zero || !(*p < *lo - tol || *p > *hi + tol))
        {
            return Some([zero; 2]);
        }
        // The bounds the origin violates (at most one per cable).
        let mut violated = [None; M];
        for (i, (v, (p, _, nn))) in violated.iter_mut().zip(self.cables.iter()).enumerate() {
            let (lo, hi) = self.bounds(i);
            if *nn == zero {
                continue;
            } else if *p < lo - tol {
                *v = self.edge(i, false);
            } else if *p > hi + tol {
                *v = self.edge(i, true);
            }
        }
        // (2) Projections on the violated edge lines: z = a b / ‖a‖² (KKT with one active
        // bound, multiplier −b/‖a‖² > 0).
        for e in violated.iter().flatten() {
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
        for p in violated.iter().flatten() {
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
        self.best_vertex(None, None)
    }

    /// The vertex inside the polygon with the smallest key, `‖z‖²` or (with `sum = Some(c)`)
    /// `cᵀz` (optionally only those whose multipliers for `-g` are non-negative, within
    /// `mu_tol`; one with both strictly positive is the unique optimum and returned at
    /// once), over every pair of edges. One instance for every caller (the flash).
    fn best_vertex(&self, sum: Option<&[T; 2]>, kkt: Option<(&[T; 2], T)>) -> Option<[T; 2]> {
        let zero = T::zero();
        let mut edges = [[None; 2]; M];
        for (i, e) in edges.iter_mut().enumerate() {
            *e = [self.edge(i, false), self.edge(i, true)];
        }
        let mut best: Option<([T; 2], T)> = None;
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
                            let (np, nq, d) = if det < zero {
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
                        let v = sum.map_or(dot2(&z, &z), |c| dot2(c, &z));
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
    /// An optimal vertex has multipliers `μ ≥ 0` with `c + μ_p a_p + μ_q a_q = 0`: those are
    /// tested first (cheap), and only such vertices are tested for being inside. Among them
    /// (several only when c is normal to an edge: a tie) the nearest the origin wins. (The
    /// clean 2 × 4 case never gets here: [`min_sum_dual`](super::fast::min_sum_dual) answers it by LP duality; a second
    /// scan of the cable pairs by duality here would not fit the motor board's flash.)
    #[cfg_attr(not(target_os = "none"), inline(always))]
    pub(super) fn lowest(&self, c: &[T; 2]) -> Option<[T; 2]> {
        // Relative multiplier tolerance: |c| ≤ √M and the normals have |a| ≤ 1.
        let mu_tol = T::MULTIPLIER_TOL * (c[0].abs() + c[1].abs());
        self.best_vertex(None, Some((c, mu_tol)))
            // Rounding only: the lowest vertex that is inside.
            .or_else(|| self.best_vertex(Some(c), None))
    }
}

/// Intersection of two edge lines, if they are not parallel, with `1 / (a_p × a_q)`.
#[inline]
pub(super) fn vertex<T: Real>(p: &Edge<T>, q: &Edge<T>) -> Option<([T; 2], T)> {
    let det = cross(&p.a, &q.a);
    if !(det * det > T::PARALLEL * T::PARALLEL * p.nn * q.nn) {
        return None;
    }
    let inv = T::one() / det;
    let z = [
        (p.b * q.a[1] - p.a[1] * q.b) * inv,
        (p.a[0] * q.b - p.b * q.a[0]) * inv,
    ];
    Some((z, inv))
}

/// Multipliers `(μ_p, μ_q)` with `μ_p a_p + μ_q a_q = −g` (Cramer, `inv = 1 / (a_p × a_q)`).
#[inline]
fn multipliers<T: Real>(p: &Edge<T>, q: &Edge<T>, g: &[T; 2], inv: T) -> (T, T) {
    (
        (q.a[0] * g[1] - g[0] * q.a[1]) * inv,
        (g[0] * p.a[1] - p.a[0] * g[1]) * inv,
    )
}
