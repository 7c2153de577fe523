//! The patient acting on the end effector.
//!
//! The patient works in the pose coordinates `q` of the device (planar: x, y; wrist:
//! θx, θy; Shao: α, β, γ, with the impedance error taken as a rotation vector). For each
//! target the patient plans a minimum-jerk reach `q_mj(t)` from where the hand is when
//! the target appears to the target, over `reach_time`. The generalized force is
//!
//! ```text
//! F = s · sat( K (q_mj − q) + B (q̇_mj − q̇), max_force ) − B_p q̇ − B_s q̇ + tremor(t) + noise(t)
//! ```
//!
//! * `K`, `B`: the hand/arm impedance about the point the patient intends (`q_mj`);
//! * `s = 1 − impairment`: the voluntary strength (impairment 0 is a healthy subject who
//!   follows the minimum-jerk reach, 1 produces no voluntary force at all);
//! * `B_p`: passive damping of the relaxed limb (present whatever the impairment);
//! * `B_s`: spasticity, a velocity-dependent resistance the impaired limb opposes to any
//!   movement (part of the impairment, absent in a healthy subject);
//! * tremor: `A sin(2π f t + φ_k)` per coordinate, phases from the seed, evaluated at the
//!   middle of each control step and held over it;
//! * noise: first-order low-pass filtered Gaussian noise (std `noise_std`, corner
//!   `noise_bandwidth`), sampled once per control step from the seed and held over it.
//!
//! The patient's **force deficit** is what the impaired patient lacks against the same
//! patient healthy (strength 1, no spasticity) in the same state:
//! `D = (1 − s) · sat(K e + B ė, max_force) + B_s q̇` ([`Patient::deficit`]); the plants
//! report it in `TrueState::patient_deficit`, so tests can check what an adaptive
//! controller learned against what the patient really lacks.
//!
//! Targets come from the scenario's exercise: each is shown for `reach_time + dwell`, and
//! the last one is held. [`Patient::set_target`] switches to targets given at run time
//! (e.g. by an HMI).

use cdpr_device::scenario::PatientParams;

use crate::error::{SimError, check};
use crate::rng::Rng;

/// Checks every range of `p` (the scenario parser gives file-level messages; this is for
/// values built in code).
fn validate(p: &PatientParams) -> Result<(), SimError> {
    check("patient.impairment", p.impairment, 0.0, 1.0, "[0, 1]")?;
    check("patient.stiffness", p.stiffness, 0.0, 1e5, "[0, 1e5]")?;
    check("patient.damping", p.damping, 0.0, 1e4, "[0, 1e4]")?;
    check(
        "patient.passive_damping",
        p.passive_damping,
        0.0,
        1e4,
        "[0, 1e4]",
    )?;
    check("patient.spasticity", p.spasticity, 0.0, 1e4, "[0, 1e4]")?;
    check("patient.max_force", p.max_force, 0.0, 1e4, "[0, 1e4]")?;
    check(
        "patient.reach_time",
        p.reach_time,
        1e-3,
        600.0,
        "[0.001, 600] s",
    )?;
    check("patient.dwell", p.dwell, 0.0, 600.0, "[0, 600] s")?;
    check(
        "patient.tremor_amplitude",
        p.tremor_amplitude,
        0.0,
        1e3,
        "[0, 1e3]",
    )?;
    check(
        "patient.tremor_frequency",
        p.tremor_frequency,
        0.0,
        100.0,
        "[0, 100] Hz",
    )?;
    check("patient.noise_std", p.noise_std, 0.0, 1e3, "[0, 1e3]")?;
    check(
        "patient.noise_bandwidth",
        p.noise_bandwidth,
        1e-3,
        1e4,
        "[0.001, 1e4] Hz",
    )?;
    Ok(())
}

/// Minimum-jerk position and velocity from `a` to `b` over `duration`, `tau` s after start.
pub fn min_jerk<const N: usize>(
    a: &[f64; N],
    b: &[f64; N],
    duration: f64,
    tau: f64,
) -> ([f64; N], [f64; N]) {
    let s = (tau / duration).clamp(0.0, 1.0);
    let (s2, s3) = (s * s, s * s * s);
    let p = s3 * (10.0 - 15.0 * s + 6.0 * s2);
    let v = if tau > 0.0 && tau < duration {
        30.0 * s2 * (1.0 - 2.0 * s + s2) / duration
    } else {
        0.0
    };
    let mut q = [0.0; N];
    let mut qd = [0.0; N];
    for i in 0..N {
        let d = b[i] - a[i];
        q[i] = a[i] + d * p;
        qd[i] = d * v;
    }
    (q, qd)
}

/// The patient model (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Patient<const N: usize> {
    params: PatientParams,
    schedule: Vec<[f64; N]>,
    manual: bool,
    current: Option<usize>,
    target: [f64; N],
    start: [f64; N],
    t0: f64,
    noise: [f64; N],
    tremor: [f64; N],
    phase: [f64; N],
    rng: Rng,
}

impl<const N: usize> Patient<N> {
    /// A patient who visits `targets` in turn (each for `reach_time + dwell`), with noise
    /// and tremor from `seed`. With no targets the patient holds the starting pose.
    pub fn new(params: PatientParams, targets: Vec<[f64; N]>, seed: u64) -> Result<Self, SimError> {
        validate(&params)?;
        for t in &targets {
            for v in t {
                check("patient target", *v, -1e3, 1e3, "finite, |v| ≤ 1e3")?;
            }
        }
        let mut rng = Rng::stream(seed, 1);
        let mut phase = [0.0; N];
        for p in phase.iter_mut() {
            *p = core::f64::consts::TAU * rng.uniform();
        }
        let mut noise = [0.0; N];
        for n in noise.iter_mut() {
            *n = params.noise_std * rng.normal();
        }
        Ok(Self {
            params,
            schedule: targets,
            manual: false,
            current: None,
            target: [f64::NAN; N],
            start: [f64::NAN; N],
            t0: 0.0,
            noise,
            tremor: [0.0; N],
            phase,
            rng,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &PatientParams {
        &self.params
    }

    /// Changes the voluntary strength at run time (`impairment` in [0, 1]).
    pub fn set_impairment(&mut self, impairment: f64) -> Result<(), SimError> {
        self.params.impairment = check("patient.impairment", impairment, 0.0, 1.0, "[0, 1]")?;
        Ok(())
    }

    /// Shows a new target at time `t` when the hand is at `pose`; from now on the schedule
    /// of the scenario is no longer followed.
    pub fn set_target(&mut self, target: [f64; N], t: f64, pose: [f64; N]) {
        self.manual = true;
        self.begin_reach(target, t, pose);
    }

    fn begin_reach(&mut self, target: [f64; N], t: f64, pose: [f64; N]) {
        self.target = target;
        self.start = pose;
        self.t0 = t;
    }

    /// The current target (NaN before the first step).
    pub fn target(&self) -> [f64; N] {
        self.target
    }

    /// Index of the scheduled target being shown, if any.
    pub fn target_index(&self) -> Option<usize> {
        self.current
    }

    /// Start of a control step at time `t` (s) of length `dt` with the hand at `pose`:
    /// advances the schedule and samples this step's noise.
    pub(crate) fn begin_step(&mut self, t: f64, dt: f64, pose: [f64; N]) {
        if !self.manual {
            let period = self.params.reach_time + self.params.dwell;
            let k = if self.schedule.is_empty() {
                None
            } else {
                let k = (t / period).floor();
                Some(if k.is_finite() && k >= 0.0 {
                    (k as usize).min(self.schedule.len() - 1)
                } else {
                    0
                })
            };
            match k {
                None if self.current.is_none() && self.target[0].is_nan() => {
                    self.begin_reach(pose, t, pose)
                }
                Some(k) if self.current != Some(k) => {
                    self.current = Some(k);
                    self.begin_reach(self.schedule[k], t, pose);
                }
                _ => {}
            }
        }
        let a = (-core::f64::consts::TAU * self.params.noise_bandwidth * dt).exp();
        let b = (1.0 - a * a).max(0.0).sqrt() * self.params.noise_std;
        for n in self.noise.iter_mut() {
            *n = a * *n + b * self.rng.normal();
        }
        let w = core::f64::consts::TAU * self.params.tremor_frequency;
        let tm = t + 0.5 * dt;
        for (tr, ph) in self.tremor.iter_mut().zip(self.phase.iter()) {
            *tr = self.params.tremor_amplitude * cdpr_core::math::sin(w * tm + ph);
        }
    }

    /// The reach the patient intends at time `t`: its start, its target, and the
    /// minimum-jerk progress `s ∈ [0, 1]` and its rate `ṡ` (1/s). Plants whose pose is not
    /// a vector space (the shoulder) interpolate the rotation along its geodesic with it.
    pub fn intended_progress(&self, t: f64) -> ([f64; N], [f64; N], f64, f64) {
        let (p, v) = min_jerk(&[0.0], &[1.0], self.params.reach_time, t - self.t0);
        (self.start, self.target, p[0], v[0])
    }

    /// The point (and velocity) the patient intends at time `t`.
    pub fn intended(&self, t: f64) -> ([f64; N], [f64; N]) {
        min_jerk(
            &self.start,
            &self.target,
            self.params.reach_time,
            t - self.t0,
        )
    }

    /// The healthy voluntary force `sat(K err + B derr, max_force)`.
    fn voluntary(&self, err: &[f64; N], derr: &[f64; N]) -> [f64; N] {
        let p = &self.params;
        let mut vol = [0.0; N];
        let mut n2 = 0.0;
        for i in 0..N {
            vol[i] = p.stiffness * err[i] + p.damping * derr[i];
            n2 += vol[i] * vol[i];
        }
        let n = n2.sqrt();
        if n > p.max_force {
            for v in vol.iter_mut() {
                *v *= p.max_force / n;
            }
        }
        vol
    }

    /// Generalized force for the impedance error `err = q_mj − q`, its rate `derr` and the
    /// velocity `vel` (the tremor and noise of the current step are held).
    pub fn force(&self, err: &[f64; N], derr: &[f64; N], vel: &[f64; N]) -> [f64; N] {
        let p = &self.params;
        let vol = self.voluntary(err, derr);
        let s = p.strength();
        let mut f = [0.0; N];
        for i in 0..N {
            f[i] = s * vol[i] - (p.passive_damping + p.spasticity) * vel[i]
                + self.tremor[i]
                + self.noise[i];
        }
        f
    }

    /// The force deficit in the same state: what this patient lacks against the same
    /// patient healthy, `(1 − s) · sat(K err + B derr) + B_s vel` (see the module docs).
    pub fn deficit(&self, err: &[f64; N], derr: &[f64; N], vel: &[f64; N]) -> [f64; N] {
        let p = &self.params;
        let vol = self.voluntary(err, derr);
        let mut d = [0.0; N];
        for i in 0..N {
            d[i] = p.impairment * vol[i] + p.spasticity * vel[i];
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_ends_and_midpoint() {
        let (a, b) = ([0.0, 1.0], [1.0, 3.0]);
        let (q0, v0) = min_jerk(&a, &b, 2.0, 0.0);
        let (qm, vm) = min_jerk(&a, &b, 2.0, 1.0);
        let (q1, v1) = min_jerk(&a, &b, 2.0, 2.5);
        assert_eq!(q0, a);
        assert_eq!(v0, [0.0, 0.0]);
        assert!((qm[0] - 0.5).abs() < 1e-15 && (qm[1] - 2.0).abs() < 1e-15);
        // peak speed 1.875 · distance / duration
        assert!((vm[0] - 1.875 / 2.0).abs() < 1e-12);
        assert_eq!(q1, b);
        assert_eq!(v1, [0.0, 0.0]);
    }

    #[test]
    fn strength_scales_voluntary_force_and_saturates() {
        let mut p = PatientParams::healthy_planar();
        p.passive_damping = 0.0;
        let mut pat = Patient::<2>::new(p, vec![[0.1, 0.0]], 1).expect("patient");
        pat.begin_step(0.0, 1e-3, [0.0, 0.0]);
        let f = pat.force(&[0.01, 0.0], &[0.0, 0.0], &[0.0, 0.0]);
        assert!((f[0] - 3.0).abs() < 1e-12);
        pat.set_impairment(0.7).expect("ok");
        let f = pat.force(&[0.01, 0.0], &[0.0, 0.0], &[0.0, 0.0]);
        assert!((f[0] - 0.9).abs() < 1e-12);
        let f = pat.force(&[1.0, 0.0], &[0.0, 0.0], &[0.0, 0.0]);
        assert!((f[0] - 0.3 * 30.0).abs() < 1e-12);
        assert!(pat.set_impairment(1.5).is_err());
    }
}
