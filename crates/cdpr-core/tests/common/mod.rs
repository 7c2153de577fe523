//! Helpers shared by the core's integration tests.

/// The property tests' fixed seed and failure persistence (shared with the workspace's).
#[path = "../../../../tests/common/seed.rs"]
pub mod seed;

/// The counting allocator of the allocation tests.
pub mod alloc;

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{SMatrix, SVector};

/// Central finite differences of the cable lengths at `q` with the step `step`, M × N.
#[allow(dead_code)] // not every test binary differentiates
pub fn fd_lengths<const N: usize, const M: usize, R: CableRobot<N, M>>(
    r: &R,
    q: &SVector<f64, N>,
    step: f64,
) -> SMatrix<f64, M, N> {
    let mut j = SMatrix::<f64, M, N>::zeros();
    for k in 0..N {
        let (mut qp, mut qm) = (*q, *q);
        qp[k] += step;
        qm[k] -= step;
        let lp = r.kinematics(&qp).unwrap().lengths;
        let lm = r.kinematics(&qm).unwrap().lengths;
        j.set_column(k, &((lp - lm) / (2.0 * step)));
    }
    j
}
