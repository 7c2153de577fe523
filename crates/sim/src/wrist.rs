//! The universal-joint wrist plant (Sanjuan et al.'s 3-cable 3SPU-U prosthesis).
//!
//! * State: the two joint angles `q = (θx, θy)` and their rates, with the model's
//!   rotation `R = R(y,θy)·R(x,θx)`. The joint axes are `a₁ = R(y,θy) x̂` and `a₂ = ŷ`, so
//!   `ω = A q̇` with `A = [a₁ a₂]`, and the generalized forces are `Aᵀ τ` (the rows of W).
//! * Dynamics (Newton–Euler projected on the joint axes; the joint's reaction torque is
//!   along `a₁ × a₂`, orthogonal to both): `Aᵀ I_w A q̈ = Aᵀ (τ − I_w Ȧq̇ − ω × I_w ω)`,
//!   `I_w = R I Rᵀ`, `Ȧq̇ = θ̇x θ̇y (ŷ × a₁)`; `τ` holds `Σ rᵢ × (Tᵢ sᵢ)` about the joint
//!   centre, gravity on the load (the model's `gravity_wrench`) and joint damping; the
//!   patient adds a generalized torque directly.
//! * Inertia: unless given, the load (mass m at distance c along the platform normal) is
//!   a sphere of radius 40 mm: `I = diag(m(c² + 0.4ρ²), m(c² + 0.4ρ²), 0.4 m ρ²)`, plus
//!   1e-6 kg·m² on each axis for the platform itself.

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{Matrix3, SVector, Vector3};
use cdpr_core::planar::G0;
use cdpr_core::wrist::Wrist;
use cdpr_device::device::{Device, Model};
use cdpr_device::scenario::PlantOptions;

use crate::actuator::{Actuation, Drums, WinchParams};
use crate::error::{SimError, check};
use crate::integrate::{OdeState, Rates, check_dt, rk4, substeps};
use crate::patient::Patient;
use crate::plant::{Plant, PlantInfo};
use crate::types::{Command, Initial, Sensors, TrueState};

/// Radius of gyration-defining sphere of the default hand/terminal-device inertia (m).
pub const DEFAULT_LOAD_RADIUS: f64 = 0.04;

#[derive(Clone, Copy, Debug, PartialEq)]
struct State {
    q: [f64; 2],
    qd: [f64; 2],
    drums: Drums<3>,
}

impl OdeState for State {
    #[inline]
    fn axpy(&self, a: f64, d: &Self) -> Self {
        Self {
            q: [self.q[0] + a * d.q[0], self.q[1] + a * d.q[1]],
            qd: [self.qd[0] + a * d.qd[0], self.qd[1] + a * d.qd[1]],
            drums: self.drums.axpy(a, &d.drums),
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Aux {
    tension: [f64; 3],
    slack: [bool; 3],
    length: [f64; 3],
    patient: [f64; 2],
    deficit: [f64; 2],
    intended: [f64; 2],
}

/// The wrist plant.
#[derive(Clone, Debug, PartialEq)]
pub struct WristPlant {
    wrist: Wrist,
    act: Actuation<3>,
    base: [Vector3<f64>; 3],
    levers: [Vector3<f64>; 3],
    h: f64,
    com: f64,
    weight: Vector3<f64>,
    inertia: [f64; 3],
    options: PlantOptions,
    patient: Option<Patient<2>>,
    x: State,
    time: f64,
    steps: u64,
    last_substeps: u32,
}

impl WristPlant {
    /// From a device file's data (the device must be of the `wrist` family).
    pub fn from_device(
        device: &Device,
        init: &Initial<2, 3>,
        options: PlantOptions,
        patient: Option<Patient<2>>,
    ) -> Result<Self, SimError> {
        match device.model {
            Model::Wrist(w) => Self::new(
                w,
                &WinchParams::from_device(&device.winch, &device.cable)?,
                init,
                options,
                patient,
            ),
            _ => Err(SimError::WrongDevice {
                expected: "wrist",
                found: device.model.family().to_string(),
            }),
        }
    }

    /// Builds the plant at `init` (pose θx, θy; velocity θ̇x, θ̇y).
    pub fn new(
        wrist: Wrist,
        winch: &WinchParams,
        init: &Initial<2, 3>,
        options: PlantOptions,
        patient: Option<Patient<2>>,
    ) -> Result<Self, SimError> {
        crate::plant::validate_options(&options)?;
        for v in init.velocity {
            check("initial joint rate", v, -1e3, 1e3, "[-1000, 1000] rad/s")?;
        }
        let p = *wrist.params();
        let k0 = wrist.kinematics(&SVector::<f64, 2>::zeros())?;
        let hz = Vector3::new(0.0, 0.0, p.h);
        let levers = k0.platform_points.map(|pp| pp - hz);
        let k = wrist.kinematics(&SVector::<f64, 2>::from(init.pose))?;
        let mut lengths = [0.0; 3];
        for (l, kl) in lengths.iter_mut().zip(k.lengths.iter()) {
            *l = *kl;
        }
        let (m, c, rho) = (p.load_mass, p.load_com, DEFAULT_LOAD_RADIUS);
        let inertia = options.body_inertia.unwrap_or([
            m * (c * c + 0.4 * rho * rho) + 1e-6,
            m * (c * c + 0.4 * rho * rho) + 1e-6,
            0.4 * m * rho * rho + 1e-6,
        ]);
        let lever = levers.iter().map(|l| l.norm()).fold(0.0, f64::max);
        let (act, drums) = Actuation::new(
            *winch,
            &lengths,
            &init.tension,
            inertia[0] / (lever * lever),
            options.tension_sensor,
            options.seed,
            options.detach_cables,
        )?;
        let g = Vector3::from(p.gravity_dir);
        let weight = g / g.norm() * (m * G0);
        Ok(Self {
            wrist,
            act,
            base: k0.base_points,
            levers,
            h: p.h,
            com: c,
            weight,
            inertia,
            options,
            patient,
            x: State {
                q: init.pose,
                qd: init.velocity,
                drums,
            },
            time: 0.0,
            steps: 0,
            last_substeps: 0,
        })
    }

    /// The device model.
    pub fn wrist(&self) -> &Wrist {
        &self.wrist
    }

    /// The hand's principal inertia (platform frame, kg·m²).
    pub fn inertia(&self) -> [f64; 3] {
        self.inertia
    }

    fn world_inertia(&self, r: &Matrix3<f64>) -> Matrix3<f64> {
        let i = &self.inertia;
        r * Matrix3::from_diagonal(&Vector3::new(i[0], i[1], i[2])) * r.transpose()
    }

    fn eval(&self, x: &State, t: f64) -> (State, Aux) {
        let [tx, ty] = x.q;
        let [dtx, dty] = x.qd;
        let r = Wrist::rotation(tx, ty);
        let (sy, cy) = ty.sin_cos();
        let a1 = Vector3::new(cy, 0.0, -sy);
        let a2 = Vector3::y();
        let w = a1 * dtx + a2 * dty;
        let hz = Vector3::new(0.0, 0.0, self.h);
        let mut tau = Vector3::zeros();
        let mut aux = Aux {
            tension: [0.0; 3],
            slack: [false; 3],
            length: [0.0; 3],
            patient: [0.0; 2],
            deficit: [0.0; 2],
            intended: [f64::NAN; 2],
        };
        for i in 0..3 {
            let lever = r * self.levers[i];
            let d = self.base[i] - (lever + hz);
            let len = d.norm();
            let s = if len > 1e-12 {
                d / len
            } else {
                Vector3::zeros()
            };
            let ldot = -s.dot(&w.cross(&lever));
            let (t_i, slack) = self
                .act
                .tension(i, len, ldot, x.drums.theta[i], x.drums.omega[i]);
            tau += lever.cross(&s) * t_i;
            aux.tension[i] = t_i;
            aux.slack[i] = slack;
            aux.length[i] = len;
        }
        tau += (r * Vector3::new(0.0, 0.0, self.com)).cross(&self.weight);
        let mut q_gen = [a1.dot(&tau), a2.dot(&tau)];
        q_gen[0] -= self.options.joint_damping * dtx;
        q_gen[1] -= self.options.joint_damping * dty;
        if let Some(p) = &self.patient {
            let (qi, vi) = p.intended(t);
            let (e, de) = ([qi[0] - tx, qi[1] - ty], [vi[0] - dtx, vi[1] - dty]);
            let f = p.force(&e, &de, &x.qd);
            q_gen[0] += f[0];
            q_gen[1] += f[1];
            aux.patient = f;
            aux.deficit = p.deficit(&e, &de, &x.qd);
            aux.intended = qi;
        }
        let iw = self.world_inertia(&r);
        let adot_qd = Vector3::new(-sy, 0.0, -cy) * (dtx * dty);
        let b = iw * adot_qd + w.cross(&(iw * w));
        let rhs = [q_gen[0] - a1.dot(&b), q_gen[1] - a2.dot(&b)];
        let (ia1, ia2) = (iw * a1, iw * a2);
        let (m11, m12, m22) = (a1.dot(&ia1), a1.dot(&ia2), a2.dot(&ia2));
        let det = m11 * m22 - m12 * m12;
        let qdd = [
            (m22 * rhs[0] - m12 * rhs[1]) / det,
            (m11 * rhs[1] - m12 * rhs[0]) / det,
        ];
        let d = State {
            q: x.qd,
            qd: qdd,
            drums: self.act.drum_rates(&x.drums, &aux.tension),
        };
        (d, aux)
    }

    fn rates(&self) -> Rates {
        let i_min = self.inertia.iter().copied().fold(f64::INFINITY, f64::min);
        let m_min = crate::actuator::smallest_effective_mass(&self.inertia, &self.levers);
        let mut r = self.act.rates(self.act.min_paid_out(&self.x.drums), m_min);
        r.osc += self.x.qd[0].abs() + self.x.qd[1].abs();
        r.decay += self.options.joint_damping / i_min;
        if let Some(p) = &self.patient {
            let pp = p.params();
            r.osc += (pp.stiffness / i_min).sqrt();
            r.decay += (pp.damping + pp.passive_damping) / i_min;
        }
        r
    }

    /// Mechanical energy of the hand: `½ ωᵀ I_w ω − m g·c` (J).
    pub fn mechanical_energy(&self) -> f64 {
        let [tx, ty] = self.x.q;
        let r = Wrist::rotation(tx, ty);
        let a1 = Vector3::new(ty.cos(), 0.0, -ty.sin());
        let w = a1 * self.x.qd[0] + Vector3::y() * self.x.qd[1];
        let ke = 0.5 * w.dot(&(self.world_inertia(&r) * w));
        ke - self.weight.dot(&(r * Vector3::new(0.0, 0.0, self.com)))
    }
}

impl Plant<2, 3> for WristPlant {
    fn step(&mut self, cmd: &Command<3>, dt: f64) -> Result<Sensors<3>, SimError> {
        check_dt(dt)?;
        self.act.latch(&cmd.motor_torque);
        let t0 = self.time;
        if let Some(p) = &mut self.patient {
            p.begin_step(t0, dt, self.x.q);
        }
        let n = substeps(dt, self.rates(), self.options.substeps);
        let h = dt / f64::from(n);
        let mut x = self.x;
        for k in 0..n {
            let t = t0 + f64::from(k) * h;
            x = rk4(&x, t, h, |s, t| self.eval(s, t).0);
        }
        let finite = x.q.iter().chain(x.qd.iter()).all(|v| v.is_finite()) && x.drums.all_finite();
        if !finite {
            return Err(SimError::Diverged {
                time: t0 + dt,
                what: "wrist state",
            });
        }
        self.x = x;
        self.time = t0 + dt;
        self.steps += 1;
        self.last_substeps = n;
        let aux = self.eval(&self.x, self.time).1;
        let (encoder_counts, tension, tension_valid) = self.act.read(&self.x.drums, &aux.tension);
        Ok(Sensors {
            step: self.steps,
            time: self.time,
            encoder_counts,
            tension,
            tension_valid,
            slider_counts: 0,
        })
    }

    fn true_state(&self) -> TrueState<2, 3> {
        let aux = self.eval(&self.x, self.time).1;
        let d = &self.x.drums;
        let mut paid_out = [0.0; 3];
        for (i, u) in paid_out.iter_mut().enumerate() {
            *u = self.act.paid_out(i, d.theta[i]);
        }
        TrueState {
            time: self.time,
            pose: self.x.q,
            velocity: self.x.qd,
            tension: aux.tension,
            slack: aux.slack,
            motor_torque: d.torque,
            drum_angle: d.theta,
            drum_speed: d.omega,
            paid_out,
            cable_length: aux.length,
            slider_position: f64::NAN,
            slider_velocity: f64::NAN,
            patient_force: aux.patient,
            patient_deficit: aux.deficit,
            patient_target: self.patient.as_ref().map_or([f64::NAN; 2], |p| p.target()),
            patient_intended: aux.intended,
            energy: self.mechanical_energy(),
            substeps: self.last_substeps,
        }
    }

    fn info(&self) -> PlantInfo<3> {
        self.act.plant_info(f64::NAN)
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn patient_mut(&mut self) -> Option<&mut Patient<2>> {
        self.patient.as_mut()
    }
}
