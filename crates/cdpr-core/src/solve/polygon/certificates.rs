//! Farkas certificates of the kernel polygon: `y ≥ 0` with `yᵀA = 0` over the bounds'
//! half-planes `A z ≤ b0 + s g`, each giving a linear `α + s β ≥ 0` (in tension units) that
//! every feasible `s` meets; and the point where the binding certificate's edge lines meet.

use super::nearest::{Poly, vertex};
use super::plane::{KernelPlane, Plane};
use crate::math::Real;
use crate::solve::{Bounds, CableSet, cross};

/// [`certificates`] without building the planes, for the common case: when no cable is
/// missed by the kernel and no two of a triple's normals are parallel (within
/// [`PARALLEL`](super::PARALLEL) of the triple's largest cross product), each triple of cables has exactly
/// two certificates. With σ = ±1 for the upper/lower plane of a cable (normal σ n), the
/// cofactors are (σ_j σ_k X_jk, σ_k σ_i X_ki, σ_i σ_j X_ij), X_ab = n_a × n_b. Flipping every
/// σ leaves them as they are, and of the four other sign classes exactly one gives them one
/// sign: σ_i = 1, S = sgn(X_ij X_jk X_ki), σ_j = S sgn X_ij, σ_k = S sgn X_ki. The
/// normalised multipliers are then (|X_jk|, |X_ki|, |X_ij|) / Σ for both. Anything
/// degenerate is left to [`certificates`], which tries every combination; the visits come
/// in the same order as there.
#[cfg_attr(not(target_os = "none"), inline(always))]
pub(super) fn fast_certificates<T: Real, const M: usize>(
    kp: &KernelPlane<M, T>,
    bounds: &Bounds<M, T>,
    mut visit: impl FnMut(T, T, CableSet, CableSet),
) {
    let zero = T::zero();
    let [b0, b1] = &kp.basis;
    // Fixed-size views (nalgebra's iterators cost more here than the arithmetic).
    let [lo] = &bounds.min.data.0;
    let [hi] = &bounds.max.data.0;
    // Per cable: its normal, and (b0, g) of its lower and upper planes (the upper one only
    // with a finite bound).
    let mut n = [[zero; 2]; M];
    let mut sides = [[(zero, zero); 2]; M];
    let mut upper_live = [false; M];
    let mut degenerate = false;
    for (i, ((((ni, side), live), (x, y)), (lo, hi))) in n
        .iter_mut()
        .zip(sides.iter_mut())
        .zip(upper_live.iter_mut())
        .zip(b0.iter().zip(b1.iter()))
        .zip(lo.iter().zip(hi.iter()))
        .enumerate()
    {
        *ni = [*x, *y];
        degenerate |= !(*x * *x + *y * *y > T::ZERO_KERNEL * T::ZERO_KERNEL);
        let p = kp.particular.get(i).copied().unwrap_or(zero);
        let fb = kp
            .base
            .as_ref()
            .and_then(|b| b.get(i).copied())
            .unwrap_or(zero);
        *side = [(fb - *lo, p), (*hi - fb, -p)];
        *live = hi.is_finite();
    }
    // X_ij = n_i × n_j, and the test of every triple at once: a pair within PARALLEL of the
    // largest cross product of all may be degenerate in some triple (the triple's own
    // largest is no larger), so it sends the whole case to the full enumeration.
    let mut xt = [[zero; M]; M];
    let mut largest = zero;
    let mut smallest = T::INFINITY;
    for i in 0..M {
        for j in (i + 1)..M {
            let x = cross(
                &n.get(i).copied().unwrap_or([zero; 2]),
                &n.get(j).copied().unwrap_or([zero; 2]),
            );
            if let Some(v) = xt.get_mut(i).and_then(|row| row.get_mut(j)) {
                *v = x;
            }
            let a = x.abs();
            largest = if a > largest { a } else { largest };
            smallest = if a < smallest { a } else { smallest };
        }
    }
    let x = |i: usize, j: usize| {
        xt.get(i)
            .and_then(|row| row.get(j))
            .copied()
            .unwrap_or(zero)
    };
    degenerate |= !(smallest > T::PARALLEL * largest);
    if degenerate {
        certificates(&kp.planes_unchecked(bounds, zero), visit);
        return;
    }
    let side = |c: usize, u: usize| {
        let live = u == 0 || upper_live.get(c).copied().unwrap_or(false);
        live.then(|| sides.get(c).and_then(|s| s.get(u)).copied())
            .flatten()
    };
    for i in 0..M {
        for j in (i + 1)..M {
            for k in (j + 1)..M {
                let (xij, xjk, xki) = (x(i, j), x(j, k), -x(i, k));
                // S > 0 iff an even number of the X are negative.
                let negative = [xij, xjk, xki].iter().filter(|v| **v < zero).count();
                let s_pos = negative % 2 == 0;
                let uj = usize::from(s_pos == (xij > zero));
                let uk = usize::from(s_pos == (xki > zero));
                let y = [xjk.abs(), xki.abs(), xij.abs()];
                let inv = T::one() / (y[0] + y[1] + y[2]);
                // The lower plane of cable i first, as in the scan of `certificates`.
                for (ui, uj, uk) in [(0, 1 - uj, 1 - uk), (1, uj, uk)] {
                    let (Some(p), Some(q), Some(r)) = (side(i, ui), side(j, uj), side(k, uk))
                    else {
                        continue;
                    };
                    let alpha = (y[0] * p.0 + y[1] * q.0 + y[2] * r.0) * inv;
                    let beta = (y[0] * p.1 + y[1] * q.1 + y[2] * r.1) * inv;
                    let (mut lower, mut upper) = (CableSet::EMPTY, CableSet::EMPTY);
                    for (c, u) in [(i, ui), (j, uj), (k, uk)] {
                        if u == 1 {
                            upper = upper.with(c);
                        } else {
                            lower = lower.with(c);
                        }
                    }
                    visit(alpha, beta, lower, upper);
                }
            }
        }
    }
}

/// The point where the edge lines of the binding certificate's three bounds meet at scale
/// `s` (two of them intersected: the pair with the largest cross product), if the
/// certificate has three bounds of three cables and the point is inside the polygon
/// within `tol`.
#[cfg_attr(not(target_os = "none"), inline(always))]
pub(super) fn binding_point<T: Real, const M: usize>(
    kp: &KernelPlane<M, T>,
    bounds: &Bounds<M, T>,
    (lower, upper): (CableSet, CableSet),
    s: T,
    tol: T,
) -> Option<[T; 2]> {
    if lower.len() + upper.len() != 3 || lower.0 & upper.0 != 0 {
        return None;
    }
    let poly = Poly::new(kp, bounds, s, tol).ok()?;
    // The three edges, in cable order.
    let mut edges = [None; 3];
    let mut k = 0;
    for i in 0..M {
        let up = upper.contains(i);
        if (up || lower.contains(i))
            && let Some(slot) = edges.get_mut(k)
        {
            *slot = poly.edge(i, up);
            k += 1;
        }
    }
    let [Some(a), Some(b), Some(c)] = edges else {
        return None;
    };
    let (ab, bc, ca) = (
        cross(&a.a, &b.a).abs(),
        cross(&b.a, &c.a).abs(),
        cross(&c.a, &a.a).abs(),
    );
    let (p, q) = if ab >= bc && ab >= ca {
        (a, b)
    } else if bc >= ca {
        (b, c)
    } else {
        (c, a)
    };
    let (z, _) = vertex(&p, &q)?;
    poly.inside(&z).then_some(z)
}

/// Visits every Farkas certificate `α + s β ≥ 0` of the polygon (normalised so that its
/// multipliers sum to 1, hence in tension units), with the cables whose lower and upper
/// bounds it combines.
fn certificates<T: Real, const M: usize>(
    planes: &[[Plane<T>; 2]; M],
    mut visit: impl FnMut(T, T, CableSet, CableSet),
) {
    let zero = T::zero();
    let flat = planes.as_flattened();
    let add = |p: &Plane<T>, (lo, up): (CableSet, CableSet)| {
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
    // Triples (which include antiparallel pairs as a zero cofactor), in the order of the
    // flat plane list, of three different cables. The normals are ±n_i, so every cofactor
    // is ± a cross product n_i × n_j of two cables: those are computed once (negation and
    // the antisymmetry of × are exact, so the values are those of the triple's own crosses).
    let normal = |i: usize| planes.get(i).map_or([zero; 2], |pl| pl[1].a);
    let mut xt = [[zero; M]; M];
    for i in 0..M {
        for j in (i + 1)..M {
            let x = cross(&normal(i), &normal(j));
            if let Some(v) = xt.get_mut(i).and_then(|row| row.get_mut(j)) {
                *v = x;
            }
            if let Some(v) = xt.get_mut(j).and_then(|row| row.get_mut(i)) {
                *v = -x;
            }
        }
    }
    // `a_p × a_q` for the planes (cable i, upper ui) and (cable j, upper uj): a lower bound's
    // normal is −n.
    let x = |i: usize, ui: bool, j: usize, uj: bool| {
        let v = xt
            .get(i)
            .and_then(|row| row.get(j))
            .copied()
            .unwrap_or(zero);
        if ui == uj { v } else { -v }
    };
    let plane = |c: usize, u: usize| planes.get(c).and_then(|pl| pl.get(u)).filter(|p| p.live);
    for ci in 0..M {
        for ui in 0..2 {
            let Some(p) = plane(ci, ui) else { continue };
            for cj in (ci + 1)..M {
                for uj in 0..2 {
                    let Some(q) = plane(cj, uj) else { continue };
                    let y2 = x(ci, p.upper, cj, q.upper);
                    for ck in (cj + 1)..M {
                        for uk in 0..2 {
                            let Some(r) = plane(ck, uk) else { continue };
                            let mut y =
                                [x(cj, q.upper, ck, r.upper), x(ck, r.upper, ci, p.upper), y2];
                            let big = y.iter().fold(zero, |m, v| m.fmax(v.abs()));
                            if !(big > zero) {
                                continue;
                            }
                            let eps = T::PARALLEL * big;
                            let sign = if y.iter().all(|v| *v >= -eps) {
                                T::one()
                            } else if y.iter().all(|v| *v <= eps) {
                                -T::one()
                            } else {
                                continue;
                            };
                            for v in y.iter_mut() {
                                *v = (sign * *v).fmax(zero);
                            }
                            let n = y[0] + y[1] + y[2];
                            let alpha = (y[0] * p.b0 + y[1] * q.b0 + y[2] * r.b0) / n;
                            let beta = (y[0] * p.g + y[1] * q.g + y[2] * r.g) / n;
                            let mut why = none;
                            for (yk, pk) in y.iter().zip([p, q, r]) {
                                if *yk > zero {
                                    why = add(pk, why);
                                }
                            }
                            visit(alpha, beta, why.0, why.1);
                        }
                    }
                }
            }
        }
    }
}
