//! Adaptive assist-as-needed control with a forgetting term (Wolbrecht et al. 2008, as
//! described in Rosati et al. eq 5), with the two variants of Rosati, Bobrow and
//! Reinkensmeyer (2008): movement-specific parameter vectors and time-based basis functions.
//!
//! `F = Y(x)·â − Kp·e − Kd·ė`, with `e = x ⊖ x_d` (the twist from the desired pose to the
//! current one: `x − x_d` for vector poses, the rotation vector of `R Rᵈᵀ` on the shoulder).
//! Each row of `Y` holds Gaussian radial basis functions `g_k`, so `Y·â = A·g` with `A` the
//! N × K matrix of parameters. The update is the sliding-surface law with forgetting:
//! `Ȧ = −ρ·A − γ·s·gᵀ`, `s = ė + λ·e`. Without error the parameters decay as `e^{−ρt}`:
//! assistance fades when it is no longer needed.
//!
//! With `P > 1` models, each serves one movement (the high level keys them by the
//! movement's start and end targets, so that repetitions of a movement share one model).

use nalgebra::{SMatrix, SVector};

/// What the radial basis functions are functions of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Basis {
    /// Gaussians of position (the original model, Wolbrecht et al.).
    Position,
    /// Gaussians of the normalised movement time `t/T` (Rosati et al. 2008).
    Time,
}

/// Gains and basis of the adaptive controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveConfig<const N: usize, const K: usize> {
    /// Basis type.
    pub basis: Basis,
    /// Centres of the Gaussians: positions in the chart about `origin` (for
    /// [`Basis::Position`]) or, in the first coordinate, normalised times in [0, 1] (for
    /// [`Basis::Time`]).
    pub centres: [SVector<f64, N>; K],
    /// The pose whose chart the position basis lives in (`difference(origin, x)` is the
    /// basis coordinate of pose `x`): the zero pose for vector poses, home for the shoulder.
    pub origin: SVector<f64, N>,
    /// Standard deviation of each Gaussian (m, or fraction of the movement time).
    pub width: f64,
    /// Proportional gain Kp (N/m).
    pub kp: f64,
    /// Derivative gain Kd (N·s/m).
    pub kd: f64,
    /// Sliding-surface slope λ (1/s).
    pub lambda: f64,
    /// Adaptation gain γ (N per m/s of sliding error per unit basis).
    pub gamma: f64,
    /// Forgetting rate ρ (1/s).
    pub forgetting: f64,
    /// Largest Frobenius norm of each parameter matrix `A` (N): the update is projected
    /// back onto this ball, so a learned model stays bounded whatever the patient does.
    pub max_param: f64,
}

/// The adaptive controller with `P` parameter sets (`P = 1`: one shared model;
/// `P > 1`: movement-specific models, one per slot, `slot` modulo `P`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptive<const N: usize, const K: usize, const P: usize> {
    cfg: AdaptiveConfig<N, K>,
    params: [SMatrix<f64, N, K>; P],
}

/// One step's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveForce<const N: usize> {
    /// Total assistance `Y·â − Kp·e − Kd·ė`.
    pub force: SVector<f64, N>,
    /// The learned part `Y·â`.
    pub learned: SVector<f64, N>,
}

impl<const N: usize, const K: usize, const P: usize> Adaptive<N, K, P> {
    /// A controller with all parameters at zero.
    pub fn new(cfg: AdaptiveConfig<N, K>) -> Self {
        Self {
            cfg,
            params: [SMatrix::zeros(); P],
        }
    }

    /// The configuration.
    pub fn config(&self) -> &AdaptiveConfig<N, K> {
        &self.cfg
    }

    /// Parameters of the model in `slot` (`None` only when `P = 0`).
    pub fn params(&self, slot: usize) -> Option<&SMatrix<f64, N, K>> {
        self.params.get(slot.checked_rem(P).unwrap_or(0))
    }

    /// Basis values at position `x` (chart coordinates) and phase `phase` (t/T).
    pub fn basis(&self, x: &SVector<f64, N>, phase: f64) -> SVector<f64, K> {
        let two_s2 = 2.0 * self.cfg.width * self.cfg.width;
        let mut g = SVector::<f64, K>::zeros();
        for (gk, c) in g.iter_mut().zip(self.cfg.centres.iter()) {
            let d2 = match self.cfg.basis {
                Basis::Position => (x - c).norm_squared(),
                Basis::Time => (phase - c[0]) * (phase - c[0]),
            };
            *gk = if two_s2 > 0.0 {
                libm::exp(-d2 / two_s2)
            } else {
                0.0
            };
        }
        g
    }

    /// Assistance at position `x`, velocity `v`, against the nominal `xd`, `vd` at `phase`,
    /// with the model in `slot`; then adapts that model over `dt` (vector poses).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        xd: &SVector<f64, N>,
        vd: &SVector<f64, N>,
        phase: f64,
        slot: usize,
        dt: f64,
    ) -> AdaptiveForce<N> {
        self.step_error(
            &(x - self.cfg.origin),
            &(x - xd),
            &(v - vd),
            phase,
            slot,
            dt,
        )
    }

    /// Assistance for the basis coordinate `at` (chart about `origin`), the error twist `e`
    /// and its rate `ed`, at `phase`, with the model in `slot`; then adapts that model over
    /// `dt`.
    pub fn step_error(
        &mut self,
        at: &SVector<f64, N>,
        e: &SVector<f64, N>,
        ed: &SVector<f64, N>,
        phase: f64,
        slot: usize,
        dt: f64,
    ) -> AdaptiveForce<N> {
        let g = self.basis(at, phase);
        let cfg = self.cfg;
        let i = slot.checked_rem(P).unwrap_or(0);
        let Some(a) = self.params.get_mut(i) else {
            return AdaptiveForce {
                force: SVector::zeros(),
                learned: SVector::zeros(),
            };
        };
        let learned = *a * g;
        let force = learned - e * cfg.kp - ed * cfg.kd;
        let s = ed + e * cfg.lambda;
        *a += (*a * (-cfg.forgetting) - s * g.transpose() * cfg.gamma) * dt;
        let n = a.norm();
        if n > cfg.max_param && n > 0.0 {
            *a *= cfg.max_param / n;
        }
        AdaptiveForce { force, learned }
    }

    /// Resets the model in `slot` to zero (a slot given to a new movement).
    pub fn reset_slot(&mut self, slot: usize) {
        if let Some(a) = self.params.get_mut(slot.checked_rem(P).unwrap_or(0)) {
            *a = SMatrix::zeros();
        }
    }

    /// Resets every model to zero.
    pub fn reset(&mut self) {
        self.params = [SMatrix::zeros(); P];
    }
}
