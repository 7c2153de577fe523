//! Winches, cables, encoders and tension sensors, shared by every plant.
//!
//! * **Motor:** first-order current loop, `τ̇ = (sat(τ_cmd) − τ) / τ_c`, with the command
//!   saturated at ± the rated torque.
//! * **Drum:** `J θ̈ = r T − τ − b θ̇`, θ positive paying out; the paid-out (unstretched)
//!   length is `u = u₀ + r θ`.
//! * **Cable:** unilateral spring-damper on the stretch `δ = L − u` between the geometric
//!   length `L` and the paid-out length: `T = max(0, k δ + c δ̇)` for `δ > 0`, with
//!   `k = E·A / u` and `c = 2 ζ √(k m_red)`, and `T = 0` (slack) for `δ ≤ 0`. It pulls and
//!   never pushes. `m_red` is the reduced mass of the drum's reflected inertia `J / r²` and
//!   the plant's typical effective mass along a cable, so ζ is the damping ratio of the
//!   cable's longitudinal mode, as in the device file.
//! * **Encoder:** `floor(θ · ppr / 2π)` counts.
//! * **Tension sensor (optional):** true tension + bias + Gaussian noise.

use cdpr_device::device::{Cable, Winch};
use cdpr_device::scenario::TensionSensor;

use crate::error::{SimError, check};
use crate::integrate::OdeState;
use crate::rng::Rng;

/// Shortest paid-out length used in the stiffness `E·A / u` (m): a cable wound in beyond
/// this does not become infinitely stiff.
pub const MIN_FREE_LENGTH: f64 = 0.01;

/// The smallest mass a cable attachment can show along any body axis: `min_k I_k / d_k²`,
/// with `d_k` the largest distance of an attachment point (body frame, about the joint
/// centre) from principal axis k. Used only to bound the fastest cable mode.
pub(crate) fn smallest_effective_mass(
    inertia: &[f64; 3],
    points: &[cdpr_core::nalgebra::Vector3<f64>],
) -> f64 {
    (0..3)
        .map(|k| {
            let d2 = points
                .iter()
                .map(|p| p.norm_squared() - p[k] * p[k])
                .fold(1e-12, f64::max);
            inertia[k] / d2
        })
        .fold(f64::INFINITY, f64::min)
}

/// Winch and cable data of one device, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WinchParams {
    /// Drum radius r (m).
    pub radius: f64,
    /// Rotor + drum inertia J (kg·m²).
    pub inertia: f64,
    /// Viscous friction at the drum b (N·m·s/rad).
    pub viscous: f64,
    /// Rated torque: the saturation of the torque command (N·m).
    pub rated_torque: f64,
    /// Current-loop time constant τ_c (s).
    pub current_loop_tau: f64,
    /// Encoder pulses per drum revolution.
    pub encoder_ppr: u32,
    /// Cable axial rigidity E·A (N).
    pub axial_stiffness: f64,
    /// Damping ratio of the cable's longitudinal mode.
    pub damping_ratio: f64,
}

impl WinchParams {
    /// From the device file's winch and cable sections.
    pub fn from_device(w: &Winch, c: &Cable) -> Result<Self, SimError> {
        let p = Self {
            radius: w.drum_radius,
            inertia: w.inertia,
            viscous: w.viscous_friction,
            rated_torque: w.rated_torque,
            current_loop_tau: w.current_loop_tau,
            encoder_ppr: w.encoder_ppr,
            axial_stiffness: c.axial_stiffness,
            damping_ratio: c.damping_ratio,
        };
        p.validate()?;
        Ok(p)
    }

    pub(crate) fn validate(&self) -> Result<(), SimError> {
        check("winch.drum_radius", self.radius, 1e-6, 1.0, "(0, 1] m")?;
        check("winch.inertia", self.inertia, 1e-12, 10.0, "(0, 10] kg·m²")?;
        check(
            "winch.viscous_friction",
            self.viscous,
            0.0,
            100.0,
            "[0, 100] N·m·s/rad",
        )?;
        check(
            "winch.rated_torque",
            self.rated_torque,
            1e-9,
            1e4,
            "(0, 1e4] N·m",
        )?;
        check(
            "winch.current_loop_tau",
            self.current_loop_tau,
            1e-7,
            1.0,
            "(0, 1] s",
        )?;
        check(
            "winch.encoder_ppr",
            f64::from(self.encoder_ppr),
            1.0,
            16_777_216.0,
            "[1, 2^24]",
        )?;
        check(
            "cable.axial_stiffness",
            self.axial_stiffness,
            1e-3,
            1e9,
            "(0, 1e9] N",
        )?;
        check(
            "cable.damping_ratio",
            self.damping_ratio,
            0.0,
            10.0,
            "[0, 10]",
        )?;
        Ok(())
    }

    /// Cable length per encoder count (m).
    pub fn length_per_count(&self) -> f64 {
        core::f64::consts::TAU * self.radius / f64::from(self.encoder_ppr)
    }

    /// Encoder counts at drum angle `theta` (rad): `floor(θ · ppr / 2π)`.
    pub fn counts(&self, theta: f64) -> i64 {
        let c = (theta * f64::from(self.encoder_ppr) / core::f64::consts::TAU).floor();
        if c.is_finite() { c as i64 } else { 0 }
    }

    /// The drum's reflected inertia as a mass at the cable (kg).
    pub fn reflected_mass(&self) -> f64 {
        self.inertia / (self.radius * self.radius)
    }

    /// The motor torque command after saturation (non-finite → 0).
    pub fn saturate(&self, torque: f64) -> f64 {
        if torque.is_finite() {
            torque.clamp(-self.rated_torque, self.rated_torque)
        } else {
            0.0
        }
    }
}

/// The drum states (integrated).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Drums<const M: usize> {
    /// Angle from zero, positive paying out (rad).
    pub theta: [f64; M],
    /// Speed (rad/s).
    pub omega: [f64; M],
    /// Motor torque after the current loop (N·m).
    pub torque: [f64; M],
}

impl<const M: usize> OdeState for Drums<M> {
    #[inline]
    fn axpy(&self, a: f64, d: &Self) -> Self {
        let mut o = *self;
        for i in 0..M {
            o.theta[i] += a * d.theta[i];
            o.omega[i] += a * d.omega[i];
            o.torque[i] += a * d.torque[i];
        }
        o
    }
}

impl<const M: usize> Drums<M> {
    pub(crate) fn all_finite(&self) -> bool {
        self.theta
            .iter()
            .chain(self.omega.iter())
            .chain(self.torque.iter())
            .all(|v| v.is_finite())
    }
}

/// The winches of one plant: parameters, zero lengths, latched command, sensors.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Actuation<const M: usize> {
    pub w: WinchParams,
    /// Paid-out length at θ = 0 (m).
    pub u0: [f64; M],
    /// Reduced mass for the cable damping (kg).
    pub m_red: f64,
    /// Saturated torque command of this step (N·m).
    pub cmd: [f64; M],
    pub sensor: Option<TensionSensor>,
    pub rng: Rng,
    /// Cables cut (for tests that need a free body).
    pub detached: bool,
}

impl<const M: usize> Actuation<M> {
    /// Winches whose cables have geometric lengths `lengths` and pretensions `tension`, with
    /// the current loops settled at `r · tension`.
    pub fn new(
        w: WinchParams,
        lengths: &[f64; M],
        tension: &[f64; M],
        m_plant: f64,
        sensor: Option<TensionSensor>,
        seed: u64,
        detached: bool,
    ) -> Result<(Self, Drums<M>), SimError> {
        w.validate()?;
        if let Some(s) = sensor {
            check(
                "tension_sensor.noise_std",
                s.noise_std,
                0.0,
                1e4,
                "[0, 1e4] N",
            )?;
            check("tension_sensor.bias", s.bias, -1e4, 1e4, "[-1e4, 1e4] N")?;
        }
        let mut u0 = [0.0; M];
        let mut torque = [0.0; M];
        for i in 0..M {
            let t = check("initial tension", tension[i], 0.0, 1e6, "[0, 1e6] N")?;
            let l = check(
                "initial cable length",
                lengths[i],
                MIN_FREE_LENGTH,
                1e3,
                "[0.01, 1e3] m",
            )?;
            // T = E·A (L − u) / u  ⇒  u = E·A·L / (E·A + T)
            u0[i] = w.axial_stiffness * l / (w.axial_stiffness + t);
            torque[i] = w.saturate(w.radius * t);
        }
        let mr = w.reflected_mass();
        let m_red = mr * m_plant / (mr + m_plant);
        Ok((
            Self {
                w,
                u0,
                m_red,
                cmd: torque,
                sensor,
                rng: Rng::stream(seed, 2),
                detached,
            },
            Drums {
                theta: [0.0; M],
                omega: [0.0; M],
                torque,
            },
        ))
    }

    /// Latches and saturates this step's command.
    pub fn latch(&mut self, torque: &[f64; M]) {
        for (c, t) in self.cmd.iter_mut().zip(torque.iter()) {
            *c = self.w.saturate(*t);
        }
    }

    /// Paid-out length of cable `i` at drum angle `theta` (m).
    #[inline]
    pub fn paid_out(&self, i: usize, theta: f64) -> f64 {
        self.u0[i] + self.w.radius * theta
    }

    /// Tension (N) and slack flag of cable `i` with geometric length `len`, its rate `ldot`
    /// and the drum state.
    #[inline]
    pub fn tension(&self, i: usize, len: f64, ldot: f64, theta: f64, omega: f64) -> (f64, bool) {
        if self.detached {
            return (0.0, true);
        }
        let u = self.paid_out(i, theta);
        let stretch = len - u;
        if stretch <= 0.0 {
            return (0.0, true);
        }
        let k = self.w.axial_stiffness / u.max(MIN_FREE_LENGTH);
        let c = 2.0 * self.w.damping_ratio * (k * self.m_red).sqrt();
        let t = k * stretch + c * (ldot - self.w.radius * omega);
        (t.max(0.0), false)
    }

    /// Drum and current-loop derivatives for the given tensions.
    #[inline]
    pub fn drum_rates(&self, d: &Drums<M>, tension: &[f64; M]) -> Drums<M> {
        let w = &self.w;
        let mut o = Drums {
            theta: d.omega,
            omega: [0.0; M],
            torque: [0.0; M],
        };
        for (i, t) in tension.iter().enumerate() {
            o.omega[i] = (w.radius * t - d.torque[i] - w.viscous * d.omega[i]) / w.inertia;
            o.torque[i] = (self.cmd[i] - d.torque[i]) / w.current_loop_tau;
        }
        o
    }

    /// Bounds on the fastest rates of the winch-cable system when the shortest paid-out
    /// length is `u_min` and the plant's smallest effective mass is `m_min`.
    pub fn rates(&self, u_min: f64, m_min: f64) -> crate::integrate::Rates {
        let k = self.w.axial_stiffness / u_min.max(MIN_FREE_LENGTH);
        let inv_m = 1.0 / self.w.reflected_mass() + M as f64 / m_min;
        let wn = (k * inv_m).sqrt();
        crate::integrate::Rates {
            osc: wn,
            decay: 2.0 * self.w.damping_ratio * wn
                + 1.0 / self.w.current_loop_tau
                + self.w.viscous / self.w.inertia,
        }
    }

    /// Shortest paid-out length over the cables (m).
    pub fn min_paid_out(&self, d: &Drums<M>) -> f64 {
        (0..M)
            .map(|i| self.paid_out(i, d.theta[i]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Encoder counts and (noisy) tension readings.
    pub fn read(&mut self, d: &Drums<M>, tension: &[f64; M]) -> ([i64; M], [f64; M], bool) {
        let mut counts = [0i64; M];
        for (c, th) in counts.iter_mut().zip(d.theta.iter()) {
            *c = self.w.counts(*th);
        }
        let mut meas = [0.0; M];
        let valid = match self.sensor {
            Some(s) => {
                for (m, t) in meas.iter_mut().zip(tension.iter()) {
                    *m = t + s.bias + s.noise_std * self.rng.normal();
                }
                true
            }
            None => false,
        };
        (counts, meas, valid)
    }

    /// Encoder zero lengths (m).
    pub fn zero_lengths(&self) -> [f64; M] {
        self.u0
    }

    /// The plant information these winches define; `slider_length_per_count` is NaN for a
    /// plant without Sophia-3's moving block.
    pub fn plant_info(&self, slider_length_per_count: f64) -> crate::plant::PlantInfo<M> {
        crate::plant::PlantInfo {
            encoder_zero_lengths: self.zero_lengths(),
            length_per_count: self.w.length_per_count(),
            slider_length_per_count,
            rated_torque: self.w.rated_torque,
            drum_radius: self.w.radius,
        }
    }
}
