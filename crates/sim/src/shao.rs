//! The spherical-joint upper-arm plant (Shao et al.'s 4-cable shoulder exoskeleton).
//!
//! * State: the arm's orientation `ᴳR_P` as a unit quaternion and its body angular
//!   velocity `ω_b` (arm frame), integrated by RK4 and renormalised after each substep.
//! * Dynamics: `I ω̇_b + ω_b × I ω_b = ᴳR_Pᵀ τ`, with `τ = Σ Pᵢ × (Tᵢ sᵢ)` about the joint
//!   centre (the same as `W·f` of the model), gravity `t × [0, 0, −load]` at the cuff
//!   (the model's `gravity_wrench`), the patient's torque and optional joint damping.
//! * Inertia: unless given, the load is a mass `m = load / g₀` at the cuff; the arm is a
//!   ring of that mass and the cuff radius r at distance h: `I = diag(½ m r², m h² + ¼ m r²,
//!   m h² + ¼ m r²)` in the arm frame (x along the arm).
//! * The reported pose (α, β, γ) inverts [`cdpr_core::shao::ee_rotation`]
//!   ([`pose_from_rotation`]), choosing the branch nearest the previous pose.
//! * The patient intends the geodesic from the rotation where a reach starts to the
//!   target's, `R_mj(t) = exp(s(t)·Ξ)·R₀` with `Ξ = log(R₁R₀ᵀ)` and `s` the minimum-jerk
//!   progress; the impedance error is the rotation vector `log(R_mj R_Pᵀ)` (global frame)
//!   and its velocity error `ṡ·Ξ − ω`; the patient's force is a torque (N·m).

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::{Matrix3, SVector, Vector3};
use cdpr_core::shao::{ShaoExo, ee_rotation};
use cdpr_device::device::{Device, Model};
use cdpr_device::scenario::PlantOptions;

use crate::actuator::{Actuation, Drums, WinchParams};
use crate::error::{SimError, check};
use crate::integrate::{OdeState, Rates, check_dt, rk4, substeps};
use crate::patient::Patient;
use crate::plant::{Plant, PlantInfo};
use crate::types::{Command, Initial, Sensors, TrueState};

pub use cdpr_core::shao::{SINGULAR_SIN_ALPHA, exp_rotation, pose_from_rotation, rotation_vector};

fn quat_to_matrix(q: &[f64; 4]) -> Matrix3<f64> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (w, x, y, z) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

fn matrix_to_quat(m: &Matrix3<f64>) -> [f64; 4] {
    // Shepperd's method: pick the largest of w², x², y², z².
    let tr = m.trace();
    let cand = [tr, m[(0, 0)], m[(1, 1)], m[(2, 2)]];
    let k = (0..4).fold(0, |k, i| if cand[i] > cand[k] { i } else { k });
    let q = match k {
        0 => {
            let s = 2.0 * (1.0 + tr).sqrt();
            [
                0.25 * s,
                (m[(2, 1)] - m[(1, 2)]) / s,
                (m[(0, 2)] - m[(2, 0)]) / s,
                (m[(1, 0)] - m[(0, 1)]) / s,
            ]
        }
        1 => {
            let s = 2.0 * (1.0 + m[(0, 0)] - m[(1, 1)] - m[(2, 2)]).sqrt();
            [
                (m[(2, 1)] - m[(1, 2)]) / s,
                0.25 * s,
                (m[(0, 1)] + m[(1, 0)]) / s,
                (m[(0, 2)] + m[(2, 0)]) / s,
            ]
        }
        2 => {
            let s = 2.0 * (1.0 + m[(1, 1)] - m[(0, 0)] - m[(2, 2)]).sqrt();
            [
                (m[(0, 2)] - m[(2, 0)]) / s,
                (m[(0, 1)] + m[(1, 0)]) / s,
                0.25 * s,
                (m[(1, 2)] + m[(2, 1)]) / s,
            ]
        }
        _ => {
            let s = 2.0 * (1.0 + m[(2, 2)] - m[(0, 0)] - m[(1, 1)]).sqrt();
            [
                (m[(1, 0)] - m[(0, 1)]) / s,
                (m[(0, 2)] + m[(2, 0)]) / s,
                (m[(1, 2)] + m[(2, 1)]) / s,
                0.25 * s,
            ]
        }
    };
    if q[0] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct State {
    q: [f64; 4],
    w: [f64; 3],
    drums: Drums<4>,
}

impl OdeState for State {
    #[inline]
    fn axpy(&self, a: f64, d: &Self) -> Self {
        let mut o = *self;
        for i in 0..4 {
            o.q[i] += a * d.q[i];
        }
        for i in 0..3 {
            o.w[i] += a * d.w[i];
        }
        o.drums = self.drums.axpy(a, &d.drums);
        o
    }
}

#[derive(Clone, Copy, Debug)]
struct Aux {
    tension: [f64; 4],
    slack: [bool; 4],
    length: [f64; 4],
    patient: [f64; 3],
    deficit: [f64; 3],
}

/// The shoulder-exoskeleton plant.
#[derive(Clone, Debug, PartialEq)]
pub struct ShaoPlant {
    exo: ShaoExo,
    act: Actuation<4>,
    base: [Vector3<f64>; 4],
    local: [Vector3<f64>; 4],
    rb: Matrix3<f64>,
    cuff: Vector3<f64>,
    load: f64,
    inertia: [f64; 3],
    options: PlantOptions,
    patient: Option<Patient<3>>,
    x: State,
    hint: [f64; 3],
    time: f64,
    steps: u64,
    last_substeps: u32,
}

impl ShaoPlant {
    /// From a device file's data (the device must be of the `shao` family).
    pub fn from_device(
        device: &Device,
        init: &Initial<3, 4>,
        options: PlantOptions,
        patient: Option<Patient<3>>,
    ) -> Result<Self, SimError> {
        match device.model {
            Model::Shao(exo) => Self::new(
                exo,
                &WinchParams::from_device(&device.winch, &device.cable)?,
                init,
                options,
                patient,
            ),
            _ => Err(SimError::WrongDevice {
                expected: "shao",
                found: device.model.family().to_string(),
            }),
        }
    }

    /// Builds the plant at `init` (pose α, β, γ; velocity = angular velocity in the global
    /// frame, rad/s).
    pub fn new(
        exo: ShaoExo,
        winch: &WinchParams,
        init: &Initial<3, 4>,
        options: PlantOptions,
        patient: Option<Patient<3>>,
    ) -> Result<Self, SimError> {
        crate::plant::validate_options(&options)?;
        for v in init.velocity {
            check(
                "initial angular velocity",
                v,
                -1e3,
                1e3,
                "[-1000, 1000] rad/s",
            )?;
        }
        let p = *exo.params();
        // Geometry from the model itself: at q = 0 the arm frame is the base frame.
        let k0 = exo.kinematics(&SVector::<f64, 3>::zeros())?;
        let rb = exo.base_rotation();
        let local = k0.platform_points.map(|pp| rb.transpose() * pp);
        let q0 = SVector::<f64, 3>::from(init.pose);
        let k = exo.kinematics(&q0)?;
        let mut lengths = [0.0; 4];
        for (l, kl) in lengths.iter_mut().zip(k.lengths.iter()) {
            *l = *kl;
        }
        let m = (p.load / cdpr_core::planar::G0).max(1e-6);
        let (h, r) = (p.cuff_distance, p.cuff_radius);
        let inertia = options.body_inertia.unwrap_or([
            0.5 * m * r * r,
            m * h * h + 0.25 * m * r * r,
            m * h * h + 0.25 * m * r * r,
        ]);
        let (act, drums) = Actuation::new(
            *winch,
            &lengths,
            &init.tension,
            inertia[1] / (h * h),
            options.tension_sensor,
            options.seed,
            options.detach_cables,
        )?;
        let rg = rb * ee_rotation(init.pose[0], init.pose[1], init.pose[2]);
        let w0 = rg.transpose() * Vector3::from(init.velocity);
        Ok(Self {
            exo,
            act,
            base: k0.base_points,
            local,
            rb,
            cuff: Vector3::new(h, 0.0, 0.0),
            load: p.load,
            inertia,
            options,
            patient,
            x: State {
                q: matrix_to_quat(&rg),
                w: [w0.x, w0.y, w0.z],
                drums,
            },
            hint: init.pose,
            time: 0.0,
            steps: 0,
            last_substeps: 0,
        })
    }

    /// The device model.
    pub fn exo(&self) -> &ShaoExo {
        &self.exo
    }

    /// The arm's orientation `ᴳR_P` now.
    pub fn rotation(&self) -> Matrix3<f64> {
        quat_to_matrix(&self.x.q)
    }

    /// The arm's principal inertia (arm frame, kg·m²).
    pub fn inertia(&self) -> [f64; 3] {
        self.inertia
    }

    /// Cuff centre in the global frame (m).
    pub fn cuff_position(&self) -> Vector3<f64> {
        self.rotation() * self.cuff
    }

    /// The pose (α, β, γ) now, on the branch nearest the last reported pose.
    pub fn pose(&self) -> [f64; 3] {
        pose_from_rotation(&(self.rb.transpose() * self.rotation()), &self.hint)
    }

    fn eval(&self, x: &State, t: f64) -> (State, Aux) {
        let r = quat_to_matrix(&x.q);
        let wb = Vector3::from(x.w);
        let wg = r * wb;
        let mut tau = Vector3::zeros();
        let mut aux = Aux {
            tension: [0.0; 4],
            slack: [false; 4],
            length: [0.0; 4],
            patient: [0.0; 3],
            deficit: [0.0; 3],
        };
        for i in 0..4 {
            let p = r * self.local[i];
            let d = self.base[i] - p;
            let len = d.norm();
            let s = if len > 1e-12 {
                d / len
            } else {
                Vector3::zeros()
            };
            let ldot = -s.dot(&wg.cross(&p));
            let (t_i, slack) = self
                .act
                .tension(i, len, ldot, x.drums.theta[i], x.drums.omega[i]);
            tau += p.cross(&s) * t_i;
            aux.tension[i] = t_i;
            aux.slack[i] = slack;
            aux.length[i] = len;
        }
        tau += (r * self.cuff).cross(&Vector3::new(0.0, 0.0, -self.load));
        tau -= wg * self.options.joint_damping;
        if let Some(pt) = &self.patient {
            // The intended reach is the geodesic from the start rotation to the target's
            // (free of the (α, β) singularity at α = 0), timed by the minimum-jerk progress.
            let (start, target, s, sd) = pt.intended_progress(t);
            let r0 = self.rb * ee_rotation(start[0], start[1], start[2]);
            let r1 = self.rb * ee_rotation(target[0], target[1], target[2]);
            let xi = rotation_vector(&(r1 * r0.transpose()));
            let r_mj = exp_rotation(&(xi * s)) * r0;
            let err = rotation_vector(&(r_mj * r.transpose()));
            let derr = xi * sd - wg;
            let (e, de, v) = (
                [err.x, err.y, err.z],
                [derr.x, derr.y, derr.z],
                [wg.x, wg.y, wg.z],
            );
            let f = pt.force(&e, &de, &v);
            tau += Vector3::from(f);
            aux.patient = f;
            aux.deficit = pt.deficit(&e, &de, &v);
        }
        let tb = r.transpose() * tau;
        let i = &self.inertia;
        let iw = Vector3::new(i[0] * wb.x, i[1] * wb.y, i[2] * wb.z);
        let gyro = wb.cross(&iw);
        let dw = [
            (tb.x - gyro.x) / i[0],
            (tb.y - gyro.y) / i[1],
            (tb.z - gyro.z) / i[2],
        ];
        let q = &x.q;
        // q̇ = ½ q ⊗ (0, ω_b)
        let dq = [
            -0.5 * (q[1] * wb.x + q[2] * wb.y + q[3] * wb.z),
            0.5 * (q[0] * wb.x + q[2] * wb.z - q[3] * wb.y),
            0.5 * (q[0] * wb.y + q[3] * wb.x - q[1] * wb.z),
            0.5 * (q[0] * wb.z + q[1] * wb.y - q[2] * wb.x),
        ];
        let d = State {
            q: dq,
            w: dw,
            drums: self.act.drum_rates(&x.drums, &aux.tension),
        };
        (d, aux)
    }

    fn rates(&self) -> Rates {
        let i_min = self.inertia.iter().copied().fold(f64::INFINITY, f64::min);
        let m_min = crate::actuator::smallest_effective_mass(&self.inertia, &self.local);
        let mut r = self.act.rates(self.act.min_paid_out(&self.x.drums), m_min);
        let w = self.x.w;
        r.osc += (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        r.decay += self.options.joint_damping / i_min;
        if let Some(p) = &self.patient {
            let pp = p.params();
            r.osc += (pp.stiffness / i_min).sqrt();
            r.decay += (pp.damping + pp.passive_damping) / i_min;
        }
        r
    }

    /// The pose the patient intends now (on the geodesic of the current reach); NaN without
    /// a patient.
    fn intended_pose(&self) -> [f64; 3] {
        let Some(pt) = &self.patient else {
            return [f64::NAN; 3];
        };
        let (start, target, s, _) = pt.intended_progress(self.time);
        let r0 = ee_rotation(start[0], start[1], start[2]);
        let r1 = ee_rotation(target[0], target[1], target[2]);
        let xi = rotation_vector(&(r1 * r0.transpose()));
        pose_from_rotation(&(exp_rotation(&(xi * s)) * r0), &self.hint)
    }

    /// Mechanical energy of the arm: `½ ω_bᵀ I ω_b + load · z_cuff` (J).
    pub fn mechanical_energy(&self) -> f64 {
        let (w, i) = (self.x.w, self.inertia);
        0.5 * (i[0] * w[0] * w[0] + i[1] * w[1] * w[1] + i[2] * w[2] * w[2])
            + self.load * self.cuff_position().z
    }
}

impl Plant<3, 4> for ShaoPlant {
    fn step(&mut self, cmd: &Command<4>, dt: f64) -> Result<Sensors<4>, SimError> {
        check_dt(dt)?;
        self.act.latch(&cmd.motor_torque);
        let t0 = self.time;
        let pose = self.pose();
        if let Some(p) = &mut self.patient {
            p.begin_step(t0, dt, pose);
        }
        let n = substeps(dt, self.rates(), self.options.substeps);
        let h = dt / f64::from(n);
        let mut x = self.x;
        for k in 0..n {
            let t = t0 + f64::from(k) * h;
            x = rk4(&x, t, h, |s, t| self.eval(s, t).0);
            let qn = (x.q[0] * x.q[0] + x.q[1] * x.q[1] + x.q[2] * x.q[2] + x.q[3] * x.q[3]).sqrt();
            for v in x.q.iter_mut() {
                *v /= qn;
            }
        }
        let finite = x.q.iter().chain(x.w.iter()).all(|v| v.is_finite()) && x.drums.all_finite();
        if !finite {
            return Err(SimError::Diverged {
                time: t0 + dt,
                what: "arm state",
            });
        }
        self.x = x;
        self.time = t0 + dt;
        self.steps += 1;
        self.last_substeps = n;
        self.hint = self.pose();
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

    fn true_state(&self) -> TrueState<3, 4> {
        let aux = self.eval(&self.x, self.time).1;
        let d = &self.x.drums;
        let mut paid_out = [0.0; 4];
        for (i, u) in paid_out.iter_mut().enumerate() {
            *u = self.act.paid_out(i, d.theta[i]);
        }
        let wg = self.rotation() * Vector3::from(self.x.w);
        TrueState {
            time: self.time,
            pose: self.pose(),
            velocity: [wg.x, wg.y, wg.z],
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
            patient_target: self.patient.as_ref().map_or([f64::NAN; 3], |p| p.target()),
            patient_intended: self.intended_pose(),
            energy: self.mechanical_energy(),
            substeps: self.last_substeps,
        }
    }

    fn info(&self) -> PlantInfo<4> {
        self.act.plant_info(f64::NAN)
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn patient_mut(&mut self) -> Option<&mut Patient<3>> {
        self.patient.as_mut()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_core::math;

    #[test]
    fn quaternion_round_trip() {
        for (a, b, c) in [
            (0.3, -1.2, 2.0),
            (3.0, 0.1, -0.2),
            (0.0, 0.0, 3.1),
            (1.5, 2.9, 0.0),
        ] {
            let m = math::rot_z(a) * math::rot_y(b) * math::rot_x(c);
            let m2 = quat_to_matrix(&matrix_to_quat(&m));
            assert!((m - m2).norm() < 1e-14);
            let v = rotation_vector(&m);
            let back = cdpr_core::nalgebra::Rotation3::from_scaled_axis(v).into_inner();
            assert!((m - back).norm() < 1e-9, "{m} vs {back}");
        }
    }
}
