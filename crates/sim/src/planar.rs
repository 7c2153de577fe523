//! The planar point-mass plant: Sophia-4 (4 fixed exits) and Sophia-3 (2 fixed exits and a
//! pulley block on a ball-screw guide).
//!
//! * End effector: a point mass `m` (handle + hand, from the device) in the table plane,
//!   `m a = Σ Tᵢ sᵢ + g + F_friction + F_patient`, with the in-plane gravity `g` from the
//!   model (`gravity_wrench`, table tilt 0–60°) and friction
//!   `−μ m g₀ cos(tilt) v/√(|v|² + v_s²) − b v`.
//! * Sophia-3's block: mass `m_b` on the guide at the model's slider line, moved by the
//!   gearmotor's drive, a cascaded servo (position loop 40 rad/s, velocity loop 400 rad/s)
//!   on the commanded set-point, saturated at the screw's maximum speed
//!   `max_speed · lead / 2π` and force `rated_torque · 2π / lead`; the lower cable pulls
//!   the block toward the end effector (`−T sₓ`); inelastic end stops at `x_min`/`x_max`.
//!   The lower cable is computed from the block's *actual* position. The drum-to-block
//!   routing is assumed to keep a constant length (as the model does).
//!
//! Model constants that are not in the device file (the block servo gains) are documented
//! here and are the same for every device.

use cdpr_core::CableRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_core::planar::{Exit, G0, PlanarRobot};
use cdpr_device::device::{Device, Model, SliderDrive};
use cdpr_device::scenario::PlantOptions;

use crate::actuator::{Actuation, Drums, WinchParams};
use crate::error::{SimError, check};
use crate::integrate::{OdeState, Rates, check_dt, rk4, substeps};
use crate::patient::Patient;
use crate::plant::{Plant, PlantInfo};
use crate::types::{Command, Initial, Sensors, TrueState};

/// Position-loop bandwidth of the block drive (rad/s).
pub const SLIDER_POSITION_GAIN: f64 = 40.0;
/// Velocity-loop bandwidth of the block drive (rad/s).
pub const SLIDER_VELOCITY_GAIN: f64 = 400.0;

/// The moving pulley block of Sophia-3.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Slider {
    cable: usize,
    y: f64,
    x_min: f64,
    x_max: f64,
    mass: f64,
    f_max: f64,
    v_max: f64,
    length_per_count: f64,
    target: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct State<const M: usize> {
    p: [f64; 2],
    v: [f64; 2],
    drums: Drums<M>,
    xb: f64,
    vb: f64,
}

impl<const M: usize> OdeState for State<M> {
    #[inline]
    fn axpy(&self, a: f64, d: &Self) -> Self {
        Self {
            p: [self.p[0] + a * d.p[0], self.p[1] + a * d.p[1]],
            v: [self.v[0] + a * d.v[0], self.v[1] + a * d.v[1]],
            drums: self.drums.axpy(a, &d.drums),
            xb: self.xb + a * d.xb,
            vb: self.vb + a * d.vb,
        }
    }
}

/// What one evaluation gives besides the derivative.
#[derive(Clone, Copy, Debug)]
struct Aux<const M: usize> {
    tension: [f64; M],
    slack: [bool; M],
    length: [f64; M],
    patient: [f64; 2],
    deficit: [f64; 2],
    intended: [f64; 2],
}

/// The planar point-mass plant with `M` cables.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarPlant<const M: usize> {
    robot: PlanarRobot<M>,
    act: Actuation<M>,
    exits: [[f64; 2]; M],
    slider: Option<Slider>,
    mass: f64,
    gravity: [f64; 2],
    normal_force: f64,
    options: PlantOptions,
    patient: Option<Patient<2>>,
    x: State<M>,
    time: f64,
    steps: u64,
    last_substeps: u32,
}

/// Sophia-4 plant.
pub type Sophia4Plant = PlanarPlant<4>;
/// Sophia-3 plant.
pub type Sophia3Plant = PlanarPlant<3>;

impl PlanarPlant<4> {
    /// A Sophia-4-type plant (4 cables) from a device file's data.
    pub fn from_device(
        device: &Device,
        init: &Initial<2, 4>,
        options: PlantOptions,
        patient: Option<Patient<2>>,
    ) -> Result<Self, SimError> {
        match device.model {
            Model::Planar4(r) => Self::new(
                r,
                &WinchParams::from_device(&device.winch, &device.cable)?,
                device.slider_drive.as_ref(),
                init,
                options,
                patient,
            ),
            _ => Err(SimError::WrongDevice {
                expected: "planar 4-cable",
                found: format!(
                    "{} with {} cables",
                    device.model.family(),
                    device.model.cables()
                ),
            }),
        }
    }
}

impl PlanarPlant<3> {
    /// A Sophia-3-type plant (3 cables) from a device file's data.
    pub fn from_device(
        device: &Device,
        init: &Initial<2, 3>,
        options: PlantOptions,
        patient: Option<Patient<2>>,
    ) -> Result<Self, SimError> {
        match device.model {
            Model::Planar3(r) => Self::new(
                r,
                &WinchParams::from_device(&device.winch, &device.cable)?,
                device.slider_drive.as_ref(),
                init,
                options,
                patient,
            ),
            _ => Err(SimError::WrongDevice {
                expected: "planar 3-cable",
                found: format!(
                    "{} with {} cables",
                    device.model.family(),
                    device.model.cables()
                ),
            }),
        }
    }
}

impl<const M: usize> PlanarPlant<M> {
    /// Builds the plant at the initial condition `init` (the block, if any, starts at its
    /// ideal position `clamp(x, x_min, x_max)` and is commanded to stay there).
    ///
    /// Errors when an exit is on a guide but `slider` is `None`, or a value is out of range.
    pub fn new(
        robot: PlanarRobot<M>,
        winch: &WinchParams,
        slider: Option<&SliderDrive>,
        init: &Initial<2, M>,
        options: PlantOptions,
        patient: Option<Patient<2>>,
    ) -> Result<Self, SimError> {
        crate::plant::validate_options(&options)?;
        let q0 = SVector::<f64, 2>::from(init.pose);
        let k = robot.kinematics(&q0)?;
        let g = robot.gravity_wrench(&q0)?;
        for v in init.velocity {
            check("initial velocity", v, -100.0, 100.0, "[-100, 100] m/s")?;
        }
        let mut exits = [[0.0; 2]; M];
        let mut sl = None;
        for (i, (e, ex)) in robot.exits().iter().zip(exits.iter_mut()).enumerate() {
            match *e {
                Exit::Fixed { x, y } => *ex = [x, y],
                Exit::Slider { y, x_min, x_max } => {
                    let d = slider.ok_or(SimError::WrongDevice {
                        expected: "planar device with a [slider_drive] for its exit on a guide",
                        found: "no slider drive".to_string(),
                    })?;
                    *ex = [f64::NAN, y];
                    let x0 = init.pose[0].clamp(x_min, x_max);
                    sl = Some(Slider {
                        cable: i,
                        y,
                        x_min,
                        x_max,
                        mass: d.block_mass,
                        f_max: d.rated_torque * core::f64::consts::TAU / d.screw_lead,
                        v_max: d.max_speed * d.screw_lead / core::f64::consts::TAU,
                        length_per_count: d.screw_lead / f64::from(winch.encoder_ppr),
                        target: x0,
                    });
                }
            }
        }
        let mut lengths = [0.0; M];
        for (l, kl) in lengths.iter_mut().zip(k.lengths.iter()) {
            *l = *kl;
        }
        let mass = robot.mass();
        let (act, drums) = Actuation::new(
            *winch,
            &lengths,
            &init.tension,
            mass,
            options.tension_sensor,
            options.seed,
            options.detach_cables,
        )?;
        let xb = sl.map_or(f64::NAN, |s| s.target);
        Ok(Self {
            robot,
            act,
            exits,
            slider: sl,
            mass,
            gravity: [g[0], g[1]],
            normal_force: mass * G0 * robot.tilt().cos(),
            options,
            patient,
            x: State {
                p: init.pose,
                v: init.velocity,
                drums,
                xb,
                vb: if sl.is_some() { 0.0 } else { f64::NAN },
            },
            time: 0.0,
            steps: 0,
            last_substeps: 0,
        })
    }

    /// The device model.
    pub fn robot(&self) -> &PlanarRobot<M> {
        &self.robot
    }

    /// Moving mass (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    fn eval(&self, x: &State<M>, t: f64) -> (State<M>, Aux<M>) {
        let [px, py] = x.p;
        let [vx, vy] = x.v;
        let mut f = self.gravity;
        let mut aux = Aux {
            tension: [0.0; M],
            slack: [false; M],
            length: [0.0; M],
            patient: [0.0; 2],
            deficit: [0.0; 2],
            intended: [f64::NAN; 2],
        };
        let mut block_cable = 0.0;
        for i in 0..M {
            let (ex, ey, evx) = match self.slider {
                Some(s) if s.cable == i => (x.xb, s.y, x.vb),
                _ => (self.exits[i][0], self.exits[i][1], 0.0),
            };
            let (dx, dy) = (ex - px, ey - py);
            let len = (dx * dx + dy * dy).sqrt();
            let (sx, sy) = if len > 1e-12 {
                (dx / len, dy / len)
            } else {
                (0.0, 0.0)
            };
            let ldot = sx * (evx - vx) - sy * vy;
            let (t_i, slack) = self
                .act
                .tension(i, len, ldot, x.drums.theta[i], x.drums.omega[i]);
            f[0] += t_i * sx;
            f[1] += t_i * sy;
            if matches!(self.slider, Some(s) if s.cable == i) {
                block_cable = -t_i * sx;
            }
            aux.tension[i] = t_i;
            aux.slack[i] = slack;
            aux.length[i] = len;
        }
        let speed2 = vx * vx + vy * vy;
        let vs = self.options.stiction_velocity;
        let fr = self.options.coulomb_friction * self.normal_force / (speed2 + vs * vs).sqrt()
            + self.options.viscous_friction;
        f[0] -= fr * vx;
        f[1] -= fr * vy;
        if let Some(p) = &self.patient {
            let (qi, vi) = p.intended(t);
            let (e, de) = ([qi[0] - px, qi[1] - py], [vi[0] - vx, vi[1] - vy]);
            let fp = p.force(&e, &de, &x.v);
            f[0] += fp[0];
            f[1] += fp[1];
            aux.patient = fp;
            aux.deficit = p.deficit(&e, &de, &x.v);
            aux.intended = qi;
        }
        let (dxb, dvb) = match self.slider {
            Some(s) => {
                let v_ref = (SLIDER_POSITION_GAIN * (s.target - x.xb)).clamp(-s.v_max, s.v_max);
                let drive =
                    (s.mass * SLIDER_VELOCITY_GAIN * (v_ref - x.vb)).clamp(-s.f_max, s.f_max);
                (x.vb, (drive + block_cable) / s.mass)
            }
            None => (0.0, 0.0),
        };
        let d = State {
            p: x.v,
            v: [f[0] / self.mass, f[1] / self.mass],
            drums: self.act.drum_rates(&x.drums, &aux.tension),
            xb: dxb,
            vb: dvb,
        };
        (d, aux)
    }

    fn rates(&self) -> Rates {
        let o = &self.options;
        let mut r = self
            .act
            .rates(self.act.min_paid_out(&self.x.drums), self.mass);
        r.decay += (o.coulomb_friction * self.normal_force / o.stiction_velocity
            + o.viscous_friction)
            / self.mass;
        if let Some(p) = &self.patient {
            let pp = p.params();
            r.osc += (pp.stiffness / self.mass).sqrt();
            r.decay += (pp.damping + pp.passive_damping) / self.mass;
        }
        if self.slider.is_some() {
            r.decay += SLIDER_VELOCITY_GAIN;
            r.osc += SLIDER_POSITION_GAIN;
        }
        r
    }

    /// Mechanical energy of the end effector: `½ m |v|² − g·p` (J).
    pub fn mechanical_energy(&self) -> f64 {
        let [vx, vy] = self.x.v;
        0.5 * self.mass * (vx * vx + vy * vy)
            - (self.gravity[0] * self.x.p[0] + self.gravity[1] * self.x.p[1])
    }
}

impl<const M: usize> Plant<2, M> for PlanarPlant<M> {
    fn step(&mut self, cmd: &Command<M>, dt: f64) -> Result<Sensors<M>, SimError> {
        check_dt(dt)?;
        self.act.latch(&cmd.motor_torque);
        if let Some(s) = &mut self.slider
            && cmd.slider_position.is_finite()
        {
            s.target = cmd.slider_position.clamp(s.x_min, s.x_max);
        }
        let t0 = self.time;
        if let Some(p) = &mut self.patient {
            p.begin_step(t0, dt, self.x.p);
        }
        let n = substeps(dt, self.rates(), self.options.substeps);
        let h = dt / f64::from(n);
        let mut x = self.x;
        for k in 0..n {
            let t = t0 + f64::from(k) * h;
            x = rk4(&x, t, h, |s, t| self.eval(s, t).0);
            if let Some(s) = &self.slider {
                if x.xb < s.x_min {
                    x.xb = s.x_min;
                    x.vb = x.vb.max(0.0);
                } else if x.xb > s.x_max {
                    x.xb = s.x_max;
                    x.vb = x.vb.min(0.0);
                }
            }
        }
        let finite = x.p.iter().chain(x.v.iter()).all(|v| v.is_finite()) && x.drums.all_finite();
        if !finite {
            return Err(SimError::Diverged {
                time: t0 + dt,
                what: "planar state",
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
            slider_counts: self.slider.map_or(0, |s| {
                let c = (self.x.xb / s.length_per_count).floor();
                if c.is_finite() { c as i64 } else { 0 }
            }),
        })
    }

    fn true_state(&self) -> TrueState<2, M> {
        let aux = self.eval(&self.x, self.time).1;
        let d = &self.x.drums;
        let mut paid_out = [0.0; M];
        for (i, u) in paid_out.iter_mut().enumerate() {
            *u = self.act.paid_out(i, d.theta[i]);
        }
        TrueState {
            time: self.time,
            pose: self.x.p,
            velocity: self.x.v,
            tension: aux.tension,
            slack: aux.slack,
            motor_torque: d.torque,
            drum_angle: d.theta,
            drum_speed: d.omega,
            paid_out,
            cable_length: aux.length,
            slider_position: self.x.xb,
            slider_velocity: self.x.vb,
            patient_force: aux.patient,
            patient_deficit: aux.deficit,
            patient_target: self.patient.as_ref().map_or([f64::NAN; 2], |p| p.target()),
            patient_intended: aux.intended,
            energy: self.mechanical_energy(),
            substeps: self.last_substeps,
        }
    }

    fn info(&self) -> PlantInfo<M> {
        self.act
            .plant_info(self.slider.map_or(f64::NAN, |s| s.length_per_count))
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn patient_mut(&mut self) -> Option<&mut Patient<2>> {
        self.patient.as_mut()
    }
}
