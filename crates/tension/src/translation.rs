//! Translation workspaces of the general families (point mass, planar body, spatial body):
//! over a grid of positions at a fixed orientation, whether each pose is wrench-feasible
//! (the device's gravity wrench held with `f_min ≤ f ≤ f_max`), optionally whether it is in
//! the wrench-closure workspace, its capacity margin, and the share of a set of
//! orientations that is wrench-feasible at each position.
//!
//! Every pose calls the allocation-free core solver (`cdpr_core::solve::solve`, minimum
//! norm) directly, in parallel with rayon; the results do not depend on the number of
//! threads.

use std::sync::atomic::{AtomicUsize, Ordering};

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{SMatrix, SVector};
use cdpr_core::solve::{Bounds, Objective, SolveError, solve};
use cdpr_device::device::General;
use rayon::prelude::*;

use crate::indices::{IndexError, zonotope_margin};

/// Tension of the wrench-closure test (N): W has full rank and some `f ≥ 1 N` (no upper
/// bound) has `W f = 0`, i.e. ker W holds a strictly positive vector (scale-free).
pub const CLOSURE_F_MIN: f64 = 1.0;

/// Positions per task handed to a worker (and between progress reports).
const CHUNK: usize = 512;

/// A grid of positions: the translation coordinates `axes` (indices into the pose) take
/// every combination of their `values`, row-major (the last axis fastest); the other
/// coordinates are the `base` pose's.
#[derive(Clone, Debug, PartialEq)]
pub struct TranslationGrid {
    /// Pose index of each grid axis.
    pub axes: Vec<usize>,
    /// Values of each axis (SI).
    pub values: Vec<Vec<f64>>,
    /// The pose whose remaining coordinates (the orientation) every grid pose shares (SI).
    pub base: Vec<f64>,
}

impl TranslationGrid {
    /// Number of positions.
    pub fn len(&self) -> usize {
        if self.values.is_empty() {
            return 0;
        }
        self.values.iter().map(Vec::len).product()
    }

    /// Whether the grid has no positions.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The index along each axis of position `i`.
    pub fn indices(&self, mut i: usize) -> Vec<usize> {
        let mut out = vec![0; self.values.len()];
        for (k, v) in self.values.iter().enumerate().rev() {
            let n = v.len().max(1);
            out[k] = i % n;
            i /= n;
        }
        out
    }

    /// Writes the coordinates of position `i` into `q` (which holds the base pose).
    fn place(&self, mut i: usize, q: &mut [f64]) {
        for (axis, v) in self.axes.iter().zip(&self.values).rev() {
            let n = v.len().max(1);
            if let (Some(slot), Some(x)) = (q.get_mut(*axis), v.get(i % n)) {
                *slot = *x;
            }
            i /= n;
        }
    }
}

/// What to compute at each position besides wrench feasibility.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GridOptions {
    /// Test wrench closure too.
    pub closure: bool,
    /// Compute the capacity margin of the gravity wrench (the zonotope's facets).
    pub margin: bool,
    /// Full poses whose orientation coordinates (every coordinate that is not a grid axis)
    /// form the orientation set of [`GridPoint::share`]; empty: no share.
    pub orientations: Vec<Vec<f64>>,
}

/// The result at one position.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GridPoint {
    /// The gravity wrench is held with `f_min ≤ f ≤ f_max` at the grid's orientation.
    pub feasible: bool,
    /// In the wrench-closure workspace (`None` unless asked for).
    pub closure: Option<bool>,
    /// Capacity margin of the gravity wrench (W's units; `None` unless asked for or where
    /// the kinematics fails).
    pub margin: Option<f64>,
    /// Share (0..=1) of the orientation set that is wrench-feasible here (`None` without a
    /// set).
    pub share: Option<f64>,
}

/// The results over a grid, in the grid's order.
#[derive(Clone, Debug, PartialEq)]
pub struct GridResult {
    /// One per position.
    pub points: Vec<GridPoint>,
    /// Problems the core solver rejected for a reason other than infeasibility or a rank
    /// deficient W (the step bound, say); they count as infeasible.
    pub solver_failures: usize,
}

/// Evaluates `grid` on the general model `g` with tensions in `[f_min, f_max]`. `progress`
/// is called (from worker threads) with the number of finished positions.
pub fn translation_workspace(
    g: &General,
    f_min: f64,
    f_max: f64,
    grid: &TranslationGrid,
    opts: &GridOptions,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<GridResult, IndexError> {
    cdpr_device::with_general!(g, r => run(r, f_min, f_max, grid, opts, progress))
}

/// The number of worker threads the evaluation uses (rayon's pool: one per core unless
/// `RAYON_NUM_THREADS` says otherwise).
pub fn threads() -> usize {
    rayon::current_num_threads()
}

/// The outcome of one wrench-feasibility test: feasible, and whether the solver failed.
fn feasible<const N: usize, const M: usize>(
    r: &(impl CableRobot<N, M> + ?Sized),
    q: &SVector<f64, N>,
    bounds: &Bounds<M>,
) -> (bool, bool) {
    let (Ok(k), Ok(hold)) = (r.kinematics(q), r.holding_wrench(q)) else {
        return (false, false);
    };
    held(&k.structure, &hold, bounds)
}

/// Whether `W f = hold` has tensions within `bounds` (minimum norm), and whether the
/// solver failed for another reason than infeasibility.
fn held<const N: usize, const M: usize>(
    structure: &SMatrix<f64, N, M>,
    hold: &SVector<f64, N>,
    bounds: &Bounds<M>,
) -> (bool, bool) {
    match solve(structure, hold, bounds, Objective::MinNorm) {
        Ok(_) => (true, false),
        Err(SolveError::Infeasible(_) | SolveError::RankDeficient) => (false, false),
        Err(_) => (false, true),
    }
}

fn run<R, const N: usize, const M: usize>(
    r: &R,
    f_min: f64,
    f_max: f64,
    grid: &TranslationGrid,
    opts: &GridOptions,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<GridResult, IndexError>
where
    R: CableRobot<N, M> + Sync,
{
    let dim = |got: usize| {
        if got == N {
            Ok(())
        } else {
            Err(IndexError::Dimension(got))
        }
    };
    dim(grid.base.len())?;
    for o in &opts.orientations {
        dim(o.len())?;
    }
    if grid.axes.iter().any(|a| *a >= N) || grid.axes.len() != grid.values.len() {
        return Err(IndexError::Dimension(grid.axes.len()));
    }
    let bounds = Bounds::<M>::uniform(f_min, f_max)?;
    let closure_bounds = Bounds::<M>::lower(CLOSURE_F_MIN)?;
    let (lo, hi) = (bounds.min, bounds.max);
    let total = grid.len();
    let mut points = vec![GridPoint::default(); total];
    let finished = AtomicUsize::new(0);
    let failures = AtomicUsize::new(0);
    let base = SVector::<f64, N>::from_column_slice(&grid.base);
    let sets: Vec<SVector<f64, N>> = opts
        .orientations
        .iter()
        .map(|o| SVector::<f64, N>::from_column_slice(o))
        .collect();
    points
        .par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            let mut failed = 0;
            let mut q = base;
            let mut qo = base;
            for (j, p) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + j;
                grid.place(i, q.as_mut_slice());
                let k = r.kinematics(&q).ok();
                let hold = r.holding_wrench(&q).ok();
                let (ok, fail) = match (&k, &hold) {
                    (Some(k), Some(hold)) => held(&k.structure, hold, &bounds),
                    _ => (false, false),
                };
                failed += usize::from(fail);
                p.feasible = ok;
                if opts.closure || opts.margin {
                    if opts.closure {
                        p.closure = Some(k.as_ref().is_some_and(|k| {
                            solve(
                                &k.structure,
                                &SVector::zeros(),
                                &closure_bounds,
                                Objective::MinNorm,
                            )
                            .is_ok()
                        }));
                    }
                    if opts.margin {
                        p.margin = k.zip(hold).and_then(|(k, hold)| {
                            zonotope_margin(&k.structure, &lo, &hi, &hold)
                                .ok()
                                .map(|m| m.distance)
                        });
                    }
                }
                if !sets.is_empty() {
                    let mut held = 0usize;
                    for o in &sets {
                        qo.copy_from(o);
                        grid.place(i, qo.as_mut_slice());
                        let (ok, fail) = feasible(r, &qo, &bounds);
                        failed += usize::from(fail);
                        held += usize::from(ok);
                    }
                    p.share = Some(held as f64 / sets.len() as f64);
                }
            }
            failures.fetch_add(failed, Ordering::Relaxed);
            let n = finished.fetch_add(chunk.len(), Ordering::Relaxed) + chunk.len();
            if let Some(f) = progress {
                f(n);
            }
        });
    Ok(GridResult {
        points,
        solver_failures: failures.into_inner(),
    })
}

/// A set of `k` orientations in the box `[lower, upper]` of `d` coordinates: its centre, its
/// 2^d corners while they fit, then a Halton sequence (bases 2, 3, 5) scaled into the box.
/// Deterministic.
pub fn orientation_set(lower: &[f64], upper: &[f64], k: usize) -> Vec<Vec<f64>> {
    const PRIMES: [u64; 6] = [2, 3, 5, 7, 11, 13];
    let d = lower.len().min(upper.len()).min(PRIMES.len());
    let at = |u: &[f64]| -> Vec<f64> {
        u.iter()
            .zip(lower.iter().zip(upper))
            .map(|(t, (lo, hi))| lo + (hi - lo) * t)
            .collect()
    };
    let mut out = Vec::with_capacity(k);
    if k == 0 {
        return out;
    }
    out.push(at(&vec![0.5; d]));
    for c in 0..(1usize << d) {
        if out.len() >= k {
            break;
        }
        let u: Vec<f64> = (0..d)
            .map(|b| if (c >> b) & 1 == 1 { 1.0 } else { 0.0 })
            .collect();
        out.push(at(&u));
    }
    let mut index = 1u64;
    while out.len() < k {
        let u: Vec<f64> = PRIMES[..d]
            .iter()
            .map(|b| radical_inverse(index, *b))
            .collect();
        out.push(at(&u));
        index += 1;
    }
    out
}

/// The radical inverse of `i` in base `b` (a Halton coordinate), in [0, 1).
fn radical_inverse(mut i: u64, b: u64) -> f64 {
    let (mut r, mut f) = (0.0, 1.0 / b as f64);
    while i > 0 {
        r += f * (i % b) as f64;
        i /= b;
        f /= b as f64;
    }
    r
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use cdpr_device::Device;

    fn device(name: &str) -> Device {
        Device::load(format!(
            "{}/../../devices/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
    }

    fn grid_of(d: &Device, n: usize, axes: &[usize]) -> TranslationGrid {
        let cdpr_device::device::Workspace::PoseBox { lower, upper } = &d.workspace else {
            panic!("not a pose box")
        };
        TranslationGrid {
            axes: axes.to_vec(),
            values: axes
                .iter()
                .map(|a| {
                    (0..n)
                        .map(|i| cdpr_device::sampling::lin(lower[*a], upper[*a], n, i))
                        .collect()
                })
                .collect(),
            base: d.workspace.centre(),
        }
    }

    #[test]
    fn grid_order_is_row_major() {
        let g = TranslationGrid {
            axes: vec![0, 1, 2],
            values: vec![vec![0.0, 1.0], vec![10.0, 20.0, 30.0], vec![100.0, 200.0]],
            base: vec![0.0; 6],
        };
        assert_eq!(g.len(), 12);
        let mut q = vec![7.0; 6];
        g.place(7, &mut q);
        // 7 = (1·3 + 0)·2 + 1.
        assert_eq!(q, vec![1.0, 10.0, 200.0, 7.0, 7.0, 7.0]);
        assert_eq!(g.indices(7), vec![1, 0, 1]);
    }

    /// Each grid pose agrees with the dispatcher's core solve (the path of `cdpr solve`),
    /// the margin is positive exactly where the pose is feasible (away from the boundary),
    /// and the share of the one-orientation set equals the feasibility.
    #[test]
    fn agrees_with_the_dispatcher_and_the_margin() {
        let d = device("suspended-8");
        let g = d.model.general().unwrap();
        let mut grid = grid_of(&d, 5, &[0, 1, 2]);
        grid.base[3] = 20f64.to_radians();
        let opts = GridOptions {
            closure: true,
            margin: true,
            orientations: vec![grid.base.clone()],
        };
        let (lo, hi) = (d.tension.f_min, d.tension.f_max);
        let r = translation_workspace(g, lo, hi, &grid, &opts, None).unwrap();
        assert_eq!(r.points.len(), 125);
        assert_eq!(r.solver_failures, 0);
        let mut dispatcher = crate::dispatch::Dispatcher::new();
        let mut q = grid.base.clone();
        let (mut yes, mut no) = (0, 0);
        for (i, p) in r.points.iter().enumerate() {
            grid.place(i, &mut q);
            let rep = dispatcher
                .solve_model(
                    &d.model,
                    &q,
                    None,
                    lo,
                    hi,
                    crate::dispatch::Method::MinNorm,
                    cdpr_core::solve::Scaling::Off,
                )
                .unwrap();
            assert_eq!(rep.feasible, p.feasible, "{q:?}");
            let m = p.margin.unwrap();
            if m.abs() > 1e-6 {
                assert_eq!(m > 0.0, p.feasible, "{q:?}: margin {m}");
            }
            assert_eq!(p.share, Some(if p.feasible { 1.0 } else { 0.0 }));
            // Suspended: every cable pulls up, so no positive kernel vector.
            assert_eq!(p.closure, Some(false));
            if p.feasible {
                yes += 1;
            } else {
                no += 1;
            }
        }
        assert!(yes > 0 && no > 0, "{yes} feasible, {no} not");
    }

    /// The planar body on a horizontal table: fully constrained, so wrench closure holds
    /// somewhere, and every closure pose holds the (zero) load with f within the bounds.
    #[test]
    fn planar_body_closure() {
        let d = device("planar-4");
        let g = d.model.general().unwrap();
        let grid = grid_of(&d, 9, &[0, 1]);
        let opts = GridOptions {
            closure: true,
            ..GridOptions::default()
        };
        let r =
            translation_workspace(g, d.tension.f_min, d.tension.f_max, &grid, &opts, None).unwrap();
        let closure = r.points.iter().filter(|p| p.closure == Some(true)).count();
        assert!(closure > 0);
        for p in &r.points {
            if p.feasible {
                assert_eq!(p.closure, Some(true), "feasible without closure: {p:?}");
            }
        }
    }

    #[test]
    fn orientation_sets_start_with_centre_and_corners() {
        let s = orientation_set(&[-1.0, -2.0, -3.0], &[1.0, 2.0, 3.0], 12);
        assert_eq!(s.len(), 12);
        assert_eq!(s[0], vec![0.0, 0.0, 0.0]);
        assert_eq!(s[1], vec![-1.0, -2.0, -3.0]);
        assert_eq!(s[8], vec![1.0, 2.0, 3.0]);
        assert!(
            s[9..]
                .iter()
                .all(|o| o.iter().zip([1.0, 2.0, 3.0]).all(|(v, h)| v.abs() < h))
        );
        assert_eq!(orientation_set(&[-1.0], &[1.0], 1), vec![vec![0.0]]);
    }
}
