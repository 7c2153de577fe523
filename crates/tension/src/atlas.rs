//! Design atlases: any scalar (an index, a workspace ratio) over a 1-D or 2-D grid of design
//! parameters, evaluated in parallel with rayon, with progress reports and a cooperative
//! cancel that keeps every cell already computed.
//!
//! The library stays free of terminal and signal handling: the caller passes a progress
//! callback (the CLI drives an indicatif bar with it) and an [`AtomicBool`] cancel flag (the
//! CLI sets it from a Ctrl-C handler). Results do not depend on the number of threads.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::Serialize;

/// One axis of a design grid.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Axis {
    /// Parameter name with its unit, e.g. `"e1 (°)"`.
    pub name: String,
    /// The values, in the unit of `name`.
    pub values: Vec<f64>,
}

impl Axis {
    /// `n` equally spaced values from `lo` to `hi` inclusive (`n ≥ 1`).
    pub fn linspace(name: impl Into<String>, lo: f64, hi: f64, n: usize) -> Self {
        let n = n.max(1);
        Self {
            name: name.into(),
            values: (0..n)
                .map(|i| cdpr_device::sampling::lin(lo, hi, n, i))
                .collect(),
        }
    }

    /// How many values [`Axis::stepped`] gives for these bounds, as a float: it may be far
    /// beyond what memory holds (`-x e1:0:120:1e-9` asks for 1.2e11, `…:1e-300` for 1.2e302),
    /// so callers check it against their ceiling first. ∞ when it overflows.
    pub fn stepped_len(lo: f64, hi: f64, step: f64) -> f64 {
        if step > 0.0 && hi > lo {
            ((hi - lo) / step + 1e-9).floor() + 1.0
        } else {
            1.0
        }
    }

    /// Values from `lo` to `hi` in steps of `step` (the last one is `hi` when `hi − lo` is a
    /// multiple of `step` within 1e-9 of a step). Check [`Axis::stepped_len`] first: the
    /// values are allocated, and a count beyond `u32::MAX` is cut there.
    pub fn stepped(name: impl Into<String>, lo: f64, hi: f64, step: f64) -> Self {
        let n = Self::stepped_len(lo, hi, step).min(f64::from(u32::MAX)) as usize;
        Self {
            name: name.into(),
            values: (0..n).map(|i| lo + step * i as f64).collect(),
        }
    }

    /// A single value (the second axis of a 1-D atlas).
    pub fn single(name: impl Into<String>, v: f64) -> Self {
        Self {
            name: name.into(),
            values: vec![v],
        }
    }
}

/// How an atlas run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Every cell was evaluated.
    Complete,
    /// The cancel flag was raised; the cells not yet started are `None`.
    Cancelled,
}

/// The result of an atlas run: `values[i·ny + j]` is the value at `(x[i], y[j])`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Atlas {
    /// What was computed, with its unit (e.g. `"workspace ratio"`, `"MFI (N per N of gravity)"`).
    pub quantity: String,
    /// First design parameter.
    pub x: Axis,
    /// Second design parameter (a single value for a 1-D atlas).
    pub y: Axis,
    /// The values; `None` for cells not evaluated because of a cancel. An evaluation that
    /// fails (invalid design) gives `Some(NaN)`.
    pub values: Vec<Option<f64>>,
    /// How the run ended.
    pub status: Status,
}

impl Atlas {
    /// The value at `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        self.values
            .get(i * self.y.values.len() + j)
            .copied()
            .flatten()
    }

    /// Number of evaluated cells.
    pub fn done(&self) -> usize {
        self.values.iter().filter(|v| v.is_some()).count()
    }
}

/// Options of an atlas run.
#[derive(Clone, Copy, Default)]
pub struct RunOptions<'a> {
    /// Raised (by a Ctrl-C handler, say) to stop: cells already running finish, the others
    /// are skipped.
    pub cancel: Option<&'a AtomicBool>,
    /// Called with the number of finished cells after each cell (from worker threads).
    pub progress: Option<&'a (dyn Fn(usize) + Sync)>,
}

impl std::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("cancel", &self.cancel.map(|c| c.load(Ordering::Relaxed)))
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

/// Evaluates `eval(x, y)` over the grid `x × y` in parallel.
pub fn run<F>(quantity: impl Into<String>, x: Axis, y: Axis, eval: F, opts: RunOptions<'_>) -> Atlas
where
    F: Fn(f64, f64) -> f64 + Sync,
{
    let cells: Vec<(f64, f64)> = x
        .values
        .iter()
        .flat_map(|a| y.values.iter().map(move |b| (*a, *b)))
        .collect();
    let finished = AtomicUsize::new(0);
    let values: Vec<Option<f64>> = cells
        .par_iter()
        .with_max_len(1)
        .map(|(a, b)| {
            if opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return None;
            }
            let v = eval(*a, *b);
            let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = opts.progress {
                p(n);
            }
            Some(v)
        })
        .collect();
    let status = if values.iter().all(Option::is_some) {
        Status::Complete
    } else {
        Status::Cancelled
    };
    Atlas {
        quantity: quantity.into(),
        x,
        y,
        values,
        status,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn stepped_counts_do_not_overflow() {
        assert_eq!(Axis::stepped_len(0.0, 120.0, 1.0), 121.0);
        assert_eq!(Axis::stepped("x", 0.0, 120.0, 1.0).values.len(), 121);
        assert_eq!(Axis::stepped_len(0.0, 120.0, 1e-9), 120_000_000_001.0);
        assert!(Axis::stepped_len(0.0, 120.0, 1e-300) > 1e300);
        assert_eq!(Axis::stepped_len(0.0, 1e308, 1e-308), f64::INFINITY);
        assert_eq!(Axis::stepped_len(1.0, 1.0, 0.5), 1.0);
    }

    #[test]
    fn grid_order_and_cancel() {
        let a = run(
            "x+10y",
            Axis::linspace("x", 0.0, 2.0, 3),
            Axis::linspace("y", 0.0, 1.0, 2),
            |x, y| x + 10.0 * y,
            RunOptions::default(),
        );
        assert_eq!(a.status, Status::Complete);
        assert_eq!(a.get(2, 1), Some(12.0));
        assert_eq!(a.get(1, 0), Some(1.0));
        let stop = AtomicBool::new(false);
        let calls = AtomicUsize::new(0);
        let a = run(
            "x",
            Axis::linspace("x", 0.0, 1.0, 400),
            Axis::single("y", 0.0),
            |x, _| {
                if calls.fetch_add(1, Ordering::SeqCst) == 10 {
                    stop.store(true, Ordering::SeqCst);
                }
                x
            },
            RunOptions {
                cancel: Some(&stop),
                progress: None,
            },
        );
        assert_eq!(a.status, Status::Cancelled);
        assert!(a.done() >= 11 && a.done() < 400, "{}", a.done());
        // What was computed is kept and correct.
        for (i, v) in a.values.iter().enumerate() {
            if let Some(v) = v {
                assert_eq!(*v, a.x.values[i]);
            }
        }
    }
}
