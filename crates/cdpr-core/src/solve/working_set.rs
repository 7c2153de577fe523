//! The orthogonal factorisation of an active set's constraint normals, shared by the dual
//! active-set QP ([`super::dual_qp`]) and the primal simplex ([`super::simplex`]).
//!
//! With `N_A = [n_1 … n_q]` the normals of the `q` active constraints in `R^D`, it keeps an
//! orthogonal `J` (D × D) and an upper-triangular `R` (q × q) with `Jᵀ N_A = [R; 0]`
//! (Goldfarb and Idnani's `J = L⁻ᵀ Q` for the identity Hessian). Then the first `q` columns
//! of `J` span the normals and the others their orthogonal complement, the directions that
//! keep every active constraint active. Adding a constraint costs `D − q` Givens rotations
//! of `J`'s columns, dropping one `q − l` rotations of `R`'s rows and `J`'s columns: no
//! factorisation from scratch, O(D²) each. Storage is fixed: `D ≤ M`, arrays of `M`.

use crate::math::{Real, sqrt};

/// `J`, `R` and the active constraints' ids (in the order of `R`'s columns).
#[derive(Clone, Copy, Debug)]
pub(crate) struct WorkingSet<const M: usize, T: Real> {
    /// Dimension D of the space (≤ M).
    dim: usize,
    /// `j[c]` is column c of J (entries `0..dim`).
    j: [[T; M]; M],
    /// `r[c]` is column c of R (entries `0..=c`).
    r: [[T; M]; M],
    /// Constraint id of each column.
    ids: [usize; M],
    /// Number of active constraints.
    q: usize,
}

/// `a · b` over the first `dim` entries.
#[inline]
pub(crate) fn dot<T: Real, const M: usize>(a: &[T; M], b: &[T; M], dim: usize) -> T {
    let mut s = T::zero();
    for (x, y) in a.iter().zip(b.iter()).take(dim) {
        s += *x * *y;
    }
    s
}

/// The rotation `(c, s)` with `c a + s b = √(a² + b²)`, `−s a + c b = 0`.
#[inline]
fn givens<T: Real>(a: T, b: T) -> (T, T, T) {
    let h = sqrt(a * a + b * b);
    if h > T::zero() {
        (a / h, b / h, h)
    } else {
        (T::one(), T::zero(), T::zero())
    }
}

/// Rotates two vectors: `x ← c x + s y`, `y ← −s x + c y` (first `dim` entries).
#[inline]
fn rotate<T: Real, const M: usize>(x: &mut [T; M], y: &mut [T; M], c: T, s: T, dim: usize) {
    for (a, b) in x.iter_mut().zip(y.iter_mut()).take(dim) {
        let (u, v) = (*a, *b);
        *a = c * u + s * v;
        *b = c * v - s * u;
    }
}

/// Two distinct columns of an `[[T; M]; M]`, mutably (`None` unless `a < b < M`).
#[inline]
fn pair<T, const M: usize>(
    cols: &mut [[T; M]; M],
    a: usize,
    b: usize,
) -> Option<(&mut [T; M], &mut [T; M])> {
    if a >= b {
        return None;
    }
    let (left, right) = cols.split_at_mut(b);
    Some((left.get_mut(a)?, right.first_mut()?))
}

impl<const M: usize, T: Real> WorkingSet<M, T> {
    /// An empty active set in `R^dim` (`dim ≤ M`): `J = I`.
    pub(crate) fn new(dim: usize) -> Self {
        let dim = dim.min(M);
        let mut j = [[T::zero(); M]; M];
        for (c, col) in j.iter_mut().enumerate() {
            if let Some(e) = col.get_mut(c) {
                *e = T::one();
            }
        }
        Self {
            dim,
            j,
            r: [[T::zero(); M]; M],
            ids: [usize::MAX; M],
            q: 0,
        }
    }

    /// Number of active constraints.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.q
    }

    /// The active constraints' ids.
    #[inline]
    pub(crate) fn ids(&self) -> &[usize] {
        self.ids.get(..self.q).unwrap_or(&[])
    }

    /// Whether constraint `id` is active.
    #[inline]
    pub(crate) fn contains(&self, id: usize) -> bool {
        self.ids().contains(&id)
    }

    /// `d = Jᵀ v`.
    #[inline]
    pub(crate) fn coordinates(&self, v: &[T; M]) -> [T; M] {
        let mut d = [T::zero(); M];
        for (di, col) in d.iter_mut().zip(self.j.iter()).take(self.dim) {
            *di = dot(col, v, self.dim);
        }
        d
    }

    /// `Σ_{c ≥ q} d_c J_c`: the part of the vector with coordinates `d` that keeps the
    /// active constraints active, and its squared norm.
    #[inline]
    pub(crate) fn free_part(&self, d: &[T; M]) -> ([T; M], T) {
        let mut v = [T::zero(); M];
        let mut nn = T::zero();
        for (dc, col) in d.iter().zip(self.j.iter()).take(self.dim).skip(self.q) {
            nn += *dc * *dc;
            for (vi, ji) in v.iter_mut().zip(col.iter()).take(self.dim) {
                *vi += *dc * *ji;
            }
        }
        (v, nn)
    }

    /// `u = R⁻¹ d[..q]` (back substitution): the multipliers with `N_A u = J₁ d[..q]`.
    pub(crate) fn solve_r(&self, d: &[T; M]) -> [T; M] {
        let mut u = [T::zero(); M];
        for c in (0..self.q).rev() {
            let mut acc = d.get(c).copied().unwrap_or_else(T::zero);
            for k in (c + 1)..self.q {
                let rck = self
                    .r
                    .get(k)
                    .and_then(|col| col.get(c))
                    .copied()
                    .unwrap_or_else(T::zero);
                acc -= rck * u.get(k).copied().unwrap_or_else(T::zero);
            }
            let diag = self
                .r
                .get(c)
                .and_then(|col| col.get(c))
                .copied()
                .unwrap_or_else(T::one);
            if let Some(uc) = u.get_mut(c) {
                *uc = acc / diag;
            }
        }
        u
    }

    /// The point `x` that satisfies every active constraint `n_cᵀ x = rhs_c` exactly (to
    /// rounding), keeping the free part of `x0`: `x = J₁ R⁻ᵀ rhs + J₂ J₂ᵀ x0`.
    pub(crate) fn project(&self, rhs: &[T; M], x0: &[T; M]) -> [T; M] {
        // Rᵀ y = rhs by forward substitution.
        let mut y = [T::zero(); M];
        for c in 0..self.q {
            let mut acc = rhs.get(c).copied().unwrap_or_else(T::zero);
            if let Some(col) = self.r.get(c) {
                for (rkc, yk) in col.iter().zip(y.iter()).take(c) {
                    acc -= *rkc * *yk;
                }
                let diag = col.get(c).copied().unwrap_or_else(T::one);
                if let Some(yc) = y.get_mut(c) {
                    *yc = acc / diag;
                }
            }
        }
        let d = self.coordinates(x0);
        let (mut x, _) = self.free_part(&d);
        for (yc, col) in y.iter().zip(self.j.iter()).take(self.q) {
            for (xi, ji) in x.iter_mut().zip(col.iter()).take(self.dim) {
                *xi += *yc * *ji;
            }
        }
        x
    }

    /// Adds the constraint `id` with normal `n`, whose coordinates `d = Jᵀ n` the caller
    /// has (from [`WorkingSet::coordinates`]). Refuses (`false`, nothing changed in `R`)
    /// a normal within `RANK_TOL·‖n‖` of the span of the active ones, or a full set.
    pub(crate) fn add(&mut self, id: usize, mut d: [T; M], norm: T) -> bool {
        let q = self.q;
        if q >= self.dim {
            return false;
        }
        // Zero d[q+1..dim] from the bottom up, rotating J's columns alike.
        for c in ((q + 1)..self.dim).rev() {
            let (a, b) = (
                d.get(c - 1).copied().unwrap_or_else(T::zero),
                d.get(c).copied().unwrap_or_else(T::zero),
            );
            if b == T::zero() {
                continue;
            }
            let (cs, sn, h) = givens(a, b);
            if let Some(x) = d.get_mut(c - 1) {
                *x = h;
            }
            if let Some(x) = d.get_mut(c) {
                *x = T::zero();
            }
            if let Some((x, y)) = pair(&mut self.j, c - 1, c) {
                rotate(x, y, cs, sn, self.dim);
            }
        }
        let diag = d.get(q).copied().unwrap_or_else(T::zero);
        if !(diag.abs() > T::RANK_TOL * norm) {
            return false;
        }
        if let Some(col) = self.r.get_mut(q) {
            for (k, (rk, dk)) in col.iter_mut().zip(d.iter()).enumerate() {
                *rk = if k <= q { *dk } else { T::zero() };
            }
        }
        if let Some(slot) = self.ids.get_mut(q) {
            *slot = id;
        }
        self.q += 1;
        true
    }

    /// Drops the active constraint in column `l` and restores the triangle.
    pub(crate) fn drop(&mut self, l: usize) {
        if l >= self.q {
            return;
        }
        for c in l..(self.q - 1) {
            if let (Some(next), Some(nid)) =
                (self.r.get(c + 1).copied(), self.ids.get(c + 1).copied())
            {
                if let Some(col) = self.r.get_mut(c) {
                    *col = next;
                }
                if let Some(id) = self.ids.get_mut(c) {
                    *id = nid;
                }
            }
        }
        self.q -= 1;
        if let Some(col) = self.r.get_mut(self.q) {
            *col = [T::zero(); M];
        }
        if let Some(id) = self.ids.get_mut(self.q) {
            *id = usize::MAX;
        }
        // Columns l..q now carry a subdiagonal entry r[c][c + 1]: rotate rows c, c + 1.
        for c in l..self.q {
            let col = self.r.get(c).copied().unwrap_or([T::zero(); M]);
            let (a, b) = (
                col.get(c).copied().unwrap_or_else(T::zero),
                col.get(c + 1).copied().unwrap_or_else(T::zero),
            );
            if b == T::zero() {
                continue;
            }
            let (cs, sn, _) = givens(a, b);
            for rc in self.r.iter_mut().take(self.q).skip(c) {
                if let (Some(x), Some(y)) = (rc.get(c).copied(), rc.get(c + 1).copied()) {
                    if let Some(v) = rc.get_mut(c) {
                        *v = cs * x + sn * y;
                    }
                    if let Some(v) = rc.get_mut(c + 1) {
                        *v = cs * y - sn * x;
                    }
                }
            }
            if let Some(v) = self.r.get_mut(c).and_then(|col| col.get_mut(c + 1)) {
                *v = T::zero();
            }
            if let Some((x, y)) = pair(&mut self.j, c, c + 1) {
                rotate(x, y, cs, sn, self.dim);
            }
        }
    }
}
