//! The one driver of the kernel solvers: the full wrench, and force scaling.
//!
//! Each solver writes its solutions as `f = f_b + s·f_p + N z` over a kernel of W: the
//! kernel line ([`KernelLine`](super::line::KernelLine), m = n + 1), the kernel plane
//! ([`KernelPlane`](super::polygon::KernelPlane), m = n + 2) or the general kernel space
//! ([`KernelSpace`](super::general::KernelSpace)), each a [`SolutionSet`]. The driver is
//! the same for all three:
//!
//! * [`solve`]: the optimum at `s = 1`;
//! * [`solve_scaled`], [`solve_scaled_on`]: the full wrench first, exactly as [`solve`]
//!   computes it (the same rounding: whenever `solve` answers, force scaling answers the
//!   same), and only if its set is empty the largest feasible `s` and the optimum there.
//!
//! Every answer goes through [`super::finish`], and through [`super::rounding_within`] where
//! the kernel comes from Householder reflections.

use nalgebra::{SMatrix, SVector};

use super::{Bounds, CableSet, Method, Objective, Solution, SolveError, finish, rounding_within};
use crate::math::Real;

/// What a closed form without the kernel found: the answer, an empty set (no tension meets
/// the bounds; [`SolutionSet::why_empty`] gives the reason), or nothing it can vouch for
/// (the kernel decides).
pub(crate) enum Fast<S> {
    Found(S),
    Empty,
    Unknown,
}

/// The largest feasible force-scaling factor of a problem whose full wrench is out of reach.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Largest<T> {
    /// `s ∈ [0, 1]`.
    pub(crate) s: T,
    /// The feasibility tolerance of the wrench exerted at `s` (`tol_at(s)`).
    pub(crate) tol: T,
    /// The bounds (lower, upper cable sets) of the certificate that sets `s`, if known
    /// (empty otherwise).
    pub(crate) binding: (CableSet, CableSet),
}

/// The solutions `f = f_b + s·f_p + N z` of one problem, for every force-scaling factor `s`
/// (`f_b = 0` without a base load), as the driver asks for them.
pub(crate) trait SolutionSet<const M: usize, T: Real>: Sized {
    /// The answer at `s = 1` without the kernel, where a closed form has one; by default
    /// nothing ([`Fast::Unknown`]).
    #[inline(always)]
    fn fast<const N: usize>(
        _structure: &SMatrix<T, N, M>,
        _wrench: &SVector<T, N>,
        _bounds: &Bounds<M, T>,
        _objective: Objective,
    ) -> Fast<Solution<M, T>> {
        Fast::Unknown
    }

    /// Decomposes W and the wrench `w` (and the base load), validating them and the bounds.
    fn decompose<const N: usize>(
        structure: &SMatrix<T, N, M>,
        wrench: &SVector<T, N>,
        bounds: &Bounds<M, T>,
        base: Option<&SVector<T, N>>,
    ) -> Result<Self, SolveError>;

    /// Whether the kernel of an N × M W comes from Householder reflections, whose rounding
    /// (`M ε max|f|`) spreads over every cable and is checked by [`rounding_within`]
    /// (cofactor kernels are accurate cable by cable).
    fn householder<const N: usize>() -> bool;

    /// The method that answers with `objective`.
    fn method(objective: Objective) -> Method;

    /// The feasibility tolerance (N) of the full wrench.
    fn full_tol(&self) -> T;

    /// The optimal tensions at `s = 1`, within [`SolutionSet::full_tol`]; an
    /// [`SolveError::Infeasible`] error when the set is empty, whose reason may be left out
    /// (as [`super::Infeasibility::Borderline`]) unless `explain`.
    fn optimum(
        &self,
        bounds: &Bounds<M, T>,
        objective: Objective,
        explain: bool,
    ) -> Result<[T; M], SolveError>;

    /// Why the set at `s = 1` is empty, once [`SolutionSet::fast`] found it so (never asked
    /// with the default `fast`).
    #[inline(always)]
    fn why_empty(&self, _bounds: &Bounds<M, T>) -> SolveError {
        super::Infeasibility::Borderline.into()
    }

    /// The largest feasible `s ∈ [0, 1]` (the full wrench being out of reach), or the reason
    /// why none is (with a base load: why `s = 0` is not).
    fn largest(&self, bounds: &Bounds<M, T>) -> Result<Largest<T>, SolveError>;

    /// The optimal tensions at the largest `s`, and the tolerance they are held to (at
    /// least `at.tol`).
    fn at_largest(
        &self,
        bounds: &Bounds<M, T>,
        objective: Objective,
        at: &Largest<T>,
    ) -> Result<([T; M], T), SolveError>;
}

/// The solution at `f` (tensions of `s·w`, or `base + s·w`): with a Householder kernel,
/// only if its rounding is within `tol` ([`rounding_within`]); then [`finish`].
#[cfg_attr(not(target_os = "none"), inline(always))]
pub(crate) fn answer<T: Real, const M: usize>(
    f: [T; M],
    bounds: &Bounds<M, T>,
    tol: T,
    method: Method,
    s: T,
    householder: bool,
) -> Result<Solution<M, T>, SolveError> {
    if householder {
        rounding_within(&f, tol)?;
    }
    finish(f, bounds, tol, method, s)
}

/// The tensions for the full wrench (`s = 1`).
pub(crate) fn solve<K, T, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError>
where
    K: SolutionSet<M, T>,
    T: Real,
{
    let fast = K::fast(structure, wrench, bounds, objective);
    if let Fast::Found(sol) = fast {
        return Ok(sol);
    }
    let k = K::decompose(structure, wrench, bounds, None)?;
    if matches!(fast, Fast::Empty) {
        return Err(k.why_empty(bounds));
    }
    let f = k.optimum(bounds, objective, true)?;
    let one = T::one();
    answer(
        f,
        bounds,
        k.full_tol(),
        K::method(objective),
        one,
        K::householder::<N>(),
    )
}

/// The tensions for the largest feasible `s·w`, `s ∈ [0, 1]`.
pub(crate) fn solve_scaled<K, T, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError>
where
    K: SolutionSet<M, T>,
    T: Real,
{
    // The full wrench first, exactly as `solve` computes it; an empty set goes straight to
    // the largest s.
    let fast = K::fast(structure, wrench, bounds, objective);
    if let Fast::Found(sol) = fast {
        return Ok(sol);
    }
    let k = K::decompose(structure, wrench, bounds, None)?;
    let householder = K::householder::<N>();
    if !matches!(fast, Fast::Empty)
        && let Some(sol) = full(&k, bounds, objective, householder)
    {
        return sol;
    }
    scale_down(&k, bounds, objective, householder)
}

/// The tensions for `base + s·w` with the largest feasible `s ∈ [0, 1]`
/// ([`super::solve_scaled_on`]).
pub(crate) fn solve_scaled_on<K, T, const N: usize, const M: usize>(
    structure: &SMatrix<T, N, M>,
    base: &SVector<T, N>,
    wrench: &SVector<T, N>,
    bounds: &Bounds<M, T>,
    objective: Objective,
) -> Result<Solution<M, T>, SolveError>
where
    K: SolutionSet<M, T>,
    T: Real,
{
    // The full wrench first, exactly as `solve(base + w)` computes it; an empty set needs
    // no kernel of the full wrench and goes straight to the largest s.
    let total = base + wrench;
    let fast = K::fast(structure, &total, bounds, objective);
    if let Fast::Found(sol) = fast {
        return Ok(sol);
    }
    let householder = K::householder::<N>();
    if !matches!(fast, Fast::Empty)
        && let Some(sol) = full(
            &K::decompose(structure, &total, bounds, None)?,
            bounds,
            objective,
            householder,
        )
    {
        return sol;
    }
    let k = K::decompose(structure, wrench, bounds, Some(base))?;
    scale_down(&k, bounds, objective, householder)
}

/// The solution at `s = 1` if its set is non-empty (`finish` may still reject it), `None`
/// if it is empty; other errors are errors (`Some(Err)`).
fn full<K, T, const M: usize>(
    k: &K,
    bounds: &Bounds<M, T>,
    objective: Objective,
    householder: bool,
) -> Option<Result<Solution<M, T>, SolveError>>
where
    K: SolutionSet<M, T>,
    T: Real,
{
    // Exactly as `solve` optimises (the kernel plane's last resort for rounding included):
    // whenever `solve` answers, force scaling answers the same (fuzz/fuzz_targets/
    // core_solvers.rs found a 3 × 5 problem with tensions of 1e188 N that `solve` answered
    // within the tolerance, and the certificates called infeasible).
    match k.optimum(bounds, objective, false) {
        Ok(f) => Some(answer(
            f,
            bounds,
            k.full_tol(),
            K::method(objective),
            T::one(),
            householder,
        )),
        Err(SolveError::Infeasible(_)) => None,
        Err(e) => Some(Err(e)),
    }
}

/// The largest feasible `s` (the full wrench being out of reach) and the tensions there.
fn scale_down<K, T, const M: usize>(
    k: &K,
    bounds: &Bounds<M, T>,
    objective: Objective,
    householder: bool,
) -> Result<Solution<M, T>, SolveError>
where
    K: SolutionSet<M, T>,
    T: Real,
{
    let at = k.largest(bounds)?;
    let (f, tol) = k.at_largest(bounds, objective, &at)?;
    answer(f, bounds, tol, K::method(objective), at.s, householder)
}
