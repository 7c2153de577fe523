//! The fixed-step integrator: classic RK4 over one substep, and the substep rule.

/// A state that RK4 can integrate: `x + a · d` for a derivative `d` of the same shape.
pub(crate) trait OdeState: Copy {
    /// `self + a · d`.
    fn axpy(&self, a: f64, d: &Self) -> Self;
}

/// One RK4 step of size `h` from `(x, t)`.
#[inline]
pub(crate) fn rk4<S: OdeState>(x: &S, t: f64, h: f64, f: impl Fn(&S, f64) -> S) -> S {
    let k1 = f(x, t);
    let k2 = f(&x.axpy(0.5 * h, &k1), t + 0.5 * h);
    let k3 = f(&x.axpy(0.5 * h, &k2), t + 0.5 * h);
    let k4 = f(&x.axpy(h, &k3), t + h);
    x.axpy(h / 6.0, &k1)
        .axpy(h / 3.0, &k2)
        .axpy(h / 3.0, &k3)
        .axpy(h / 6.0, &k4)
}

/// Largest `ω·h` the substep rule allows for oscillatory modes (cable modes, patient
/// stiffness, rotation): RK4 is stable up to about 2.8 on the imaginary axis; 0.5 keeps
/// the numerical damping of the fastest mode below 0.02 % per substep.
pub(crate) const MAX_OSC_STEP: f64 = 0.5;
/// Largest `λ·h` for real decay rates (friction regularisation, current loop, dampers):
/// RK4's error on `e^{−λh}` is below 2 % of a step's decay at 1.
pub(crate) const MAX_DECAY_STEP: f64 = 1.0;
/// Upper limit on substeps per step (a guard, never reached with device-file values).
pub(crate) const MAX_SUBSTEPS: u32 = 100_000;

/// Bounds on the fastest rates of a plant (1/s).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Rates {
    /// Oscillatory (imaginary-axis) rates, rad/s.
    pub osc: f64,
    /// Real decay rates, 1/s.
    pub decay: f64,
}

/// Substeps for a step `dt`: at least `min`, and enough for both rate limits.
pub(crate) fn substeps(dt: f64, rates: Rates, min: u32) -> u32 {
    let need = (dt * rates.osc / MAX_OSC_STEP)
        .max(dt * rates.decay / MAX_DECAY_STEP)
        .ceil();
    let need = if need.is_finite() && need > 0.0 {
        need.min(f64::from(MAX_SUBSTEPS)) as u32
    } else {
        1
    };
    need.max(min).clamp(1, MAX_SUBSTEPS)
}

/// Step size check shared by every plant.
pub(crate) fn check_dt(dt: f64) -> Result<(), crate::SimError> {
    if dt.is_finite() && dt > 0.0 && dt <= 0.1 {
        Ok(())
    } else {
        Err(crate::SimError::BadStep { dt })
    }
}

impl OdeState for [f64; 2] {
    fn axpy(&self, a: f64, d: &Self) -> Self {
        [self[0] + a * d[0], self[1] + a * d[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_exact_for_constant_acceleration_and_substeps_follow_rate() {
        // x = [position, velocity], a = 2: exact x(1) = 1.
        let mut x = [0.0, 0.0];
        for i in 0..10 {
            x = rk4(&x, i as f64 * 0.1, 0.1, |s, _| [s[1], 2.0]);
        }
        assert!((x[0] - 1.0).abs() < 1e-14 && (x[1] - 2.0).abs() < 1e-14);
        let r = |osc, decay| Rates { osc, decay };
        assert_eq!(substeps(1e-3, r(100.0, 100.0), 10), 10);
        assert_eq!(substeps(1e-3, r(1e5, 0.0), 10), 200);
        assert_eq!(substeps(1e-3, r(0.0, 1e5), 10), 100);
        assert_eq!(substeps(1e-3, r(f64::NAN, 0.0), 3), 3);
    }
}
