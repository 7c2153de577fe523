//! The controller tuned for a device and scenario, and an in-process closed loop (plant +
//! low level + high level, no IPC) that the tests and the session share.
//!
//! The session's controller process builds its loops with [`low_config`] and
//! [`high_config`]; the closed-loop tests drive the same loops through [`Rig`].

use cdpr_core::CableRobot;
use cdpr_core::solve::{Bounds, Objective};
use controller::high::{self, AdaptiveConfig, Assistance, Basis, HighLevel, TunnelConfig};
use controller::low::{self, Command, Input, LowLevel, Request};
use nalgebra::SVector;
use sim::scenario::Scenario;
use sim::{Plant, TrueState};
use tension::device::{Device, Model, Workspace};

/// Basis functions of the adaptive controller (a 5 × 5 grid, or 25 phases).
pub const K: usize = 25;
/// Parameter sets of the adaptive controller (movement-specific variants).
pub const P: usize = 16;

/// Which assistance the high level gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Assist {
    /// Adaptive assist-as-needed over position, one shared model.
    Adaptive,
    /// Adaptive, one model per movement.
    AdaptiveMovement,
    /// Adaptive with time-based basis functions, one model per movement.
    AdaptiveTime,
    /// Impedance tunnel with help on lack of progress.
    Tunnel,
    /// None (gravity compensation only).
    None,
}

impl Assist {
    /// The parameter set a movement uses.
    pub fn slot(self, movement: usize) -> usize {
        match self {
            Assist::AdaptiveMovement | Assist::AdaptiveTime => movement,
            _ => 0,
        }
    }
}

/// Limits in pose coordinates: (workspace min, max, margin, speed limit).
pub fn limits(d: &Device) -> (Vec<f64>, Vec<f64>, f64, f64) {
    match &d.workspace {
        Workspace::Planar { x, y } => (vec![x[0], y[0]], vec![x[1], y[1]], 0.03, 1.5),
        Workspace::Spherical { horizontal, side } => {
            let a = 0.5 * horizontal.max(*side);
            (
                vec![-a, -std::f64::consts::PI, -1.0],
                vec![a, std::f64::consts::PI, 1.0],
                0.35,
                6.0,
            )
        }
        Workspace::Wrist { theta_x, theta_y } => (
            vec![theta_x[0], theta_y[0]],
            vec![theta_x[1], theta_y[1]],
            0.2,
            8.0,
        ),
    }
}

/// Gains per family.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Kp (N/m or N·m/rad).
    pub kp: f64,
    /// Kd (N·s/m or N·m·s/rad).
    pub kd: f64,
    /// Sliding-surface slope λ (1/s).
    pub lambda: f64,
    /// Adaptation gain γ.
    pub gamma: f64,
    /// Forgetting rate ρ (1/s).
    pub forgetting: f64,
    /// Parameter-norm bound.
    pub max_param: f64,
    /// Tunnel wall stiffness.
    pub tunnel_stiffness: f64,
    /// Tunnel half-width (m or rad).
    pub tunnel_half_width: f64,
    /// Largest requested assistance (N or N·m).
    pub max_wrench: f64,
}

/// The default gains of a device family.
pub fn gains(d: &Device) -> Gains {
    let g = |kp, kd, lambda, gamma, forgetting, max_param, ts, tw, mw| Gains {
        kp,
        kd,
        lambda,
        gamma,
        forgetting,
        max_param,
        tunnel_stiffness: ts,
        tunnel_half_width: tw,
        max_wrench: mw,
    };
    match d.model {
        Model::Planar3(_) | Model::Planar4(_) => {
            g(150.0, 20.0, 10.0, 400.0, 0.1, 400.0, 500.0, 0.01, 60.0)
        }
        Model::Shao(_) => g(3.0, 0.3, 5.0, 5.0, 0.1, 10.0, 3.0, 0.05, 3.0),
        Model::Wrist(_) => g(0.5, 0.01, 5.0, 0.5, 0.1, 0.3, 1.0, 0.05, 0.5),
    }
}

/// The low level's configuration for a scenario at `rate` Hz.
pub fn low_config<const N: usize, const M: usize>(
    s: &Scenario,
    rate: f64,
) -> Result<low::Config<N, M>, String> {
    let d = &s.device;
    let dt = 1.0 / rate;
    let (lo, hi, margin, max_speed) = limits(d);
    let lpc = d.winch.length_per_count();
    Ok(low::Config {
        dt,
        // A cable at zero tension goes slack and its encoder no longer measures the
        // geometry, so the controller keeps every cable at least at the scenario's
        // pretension even where the device's f_min is 0 (Shao's static-workspace condition).
        bounds: Bounds::uniform(d.tension.f_min.max(s.pretension), d.tension.f_max)
            .map_err(|e| format!("tension bounds: {e}"))?,
        drum_radius: d.winch.drum_radius,
        length_per_count: lpc,
        cable_compliance: 1.0 / d.cable.axial_stiffness,
        home: SVector::from_iterator(s.start.iter().copied()),
        watchdog_periods: 3,
        stale_encoder_periods: 50,
        max_encoder_step: (max_speed.max(1.0) * 4.0 * dt / lpc).ceil() as i64 + 50,
        workspace_min: SVector::from_iterator(lo.iter().copied()),
        workspace_max: SVector::from_iterator(hi.iter().copied()),
        workspace_margin: margin,
        max_speed,
        // Encoder steps differentiate into velocity noise (the wrist: ~0.8 rad/s per count
        // at 1 kHz), so coarser sensors get a lower cut-off.
        velocity_cutoff_hz: match d.model {
            Model::Planar3(_) | Model::Planar4(_) => 25.0,
            Model::Shao(_) => 15.0,
            Model::Wrist(_) => 8.0,
        },
        fk_iterations: 6,
        // Stretch is compensated with the commanded (not measured) tensions, so the fit can
        // be off by Δf·L/(E·A), a few mm on nylon; the check is for gross failures (a
        // slipping or broken cable), so 10 mm.
        fk_tolerance: (20.0 * lpc).max(1e-2),
        gravity_compensation: true,
        force_scaling: true,
        objective: Objective::MinNorm,
    })
}

/// The high level's configuration for a scenario.
pub fn high_config<const N: usize>(s: &Scenario, assist: Assist) -> high::Config<N, K> {
    let d = &s.device;
    let (lo, hi, _, _) = limits(d);
    let g = gains(d);
    let time = assist == Assist::AdaptiveTime;
    let centres: [SVector<f64, N>; K] = std::array::from_fn(|k| {
        let mut c = SVector::<f64, N>::zeros();
        if time {
            // Phases 0..1.2: the reach and the start of the dwell after it.
            if let Some(v) = c.get_mut(0) {
                *v = 1.2 * k as f64 / (K - 1) as f64;
            }
            return c;
        }
        for (axis, idx) in [(0usize, k % 5), (1usize, k / 5)] {
            if let (Some(v), Some(a), Some(b)) = (c.get_mut(axis), lo.get(axis), hi.get(axis)) {
                *v = a + (b - a) * idx as f64 / 4.0;
            }
        }
        c
    });
    let spacing =
        ((hi.first().copied().unwrap_or(1.0) - lo.first().copied().unwrap_or(0.0)) / 4.0).abs();
    high::Config {
        assistance: match assist {
            Assist::None => Assistance::None,
            Assist::Tunnel => Assistance::Tunnel,
            _ => Assistance::Adaptive,
        },
        move_duration: s.patient.reach_time,
        tunnel: TunnelConfig {
            stiffness: g.tunnel_stiffness,
            half_width: g.tunnel_half_width,
            ..TunnelConfig::default()
        },
        adaptive: AdaptiveConfig {
            basis: if time { Basis::Time } else { Basis::Position },
            centres,
            width: if time { 0.06 } else { 0.7 * spacing },
            kp: g.kp,
            kd: g.kd,
            lambda: g.lambda,
            gamma: g.gamma,
            forgetting: g.forgetting,
            max_param: g.max_param,
        },
        wall: None,
        max_wrench: g.max_wrench,
    }
}

/// One closed-loop period's record.
#[derive(Clone, Copy, Debug)]
pub struct Record<const N: usize, const M: usize> {
    /// The low level's output.
    pub low: low::Output<N, M>,
    /// The high level's output, when it ran.
    pub high: Option<high::Output<N>>,
    /// The plant's true state after the step.
    pub truth: TrueState<N, M>,
}

/// Plant + low level + high level in one process, at a fixed rate.
pub struct Rig<Pl, R, const N: usize, const M: usize> {
    /// The plant.
    pub plant: Pl,
    /// The low level.
    pub low: LowLevel<R, N, M>,
    /// The high level.
    pub high: HighLevel<N, K, P>,
    /// Which assistance.
    pub assist: Assist,
    /// Control period (s).
    pub dt: f64,
    sensors: sim::Sensors<M>,
    step: u64,
    command: Command<N>,
    /// Extra wrench added to the high level's command (tests: push the request past f_max).
    pub extra: SVector<f64, N>,
    /// Whether the high level sends fresh commands (tests: stop it for the watchdog).
    pub high_alive: bool,
}

impl<Pl: Plant<N, M>, R: CableRobot<N, M> + Copy, const N: usize, const M: usize> Rig<Pl, R, N, M> {
    /// Builds the loops for `scenario` around `plant` and arms the low level.
    pub fn new(
        scenario: &Scenario,
        plant: Pl,
        robot: R,
        assist: Assist,
        rate: f64,
    ) -> Result<Self, String> {
        Self::with_configs(
            scenario,
            plant,
            robot,
            assist,
            low_config::<N, M>(scenario, rate)?,
            high_config::<N>(scenario, assist),
        )
    }

    /// Like [`Rig::new`] with explicit configurations.
    pub fn with_configs(
        scenario: &Scenario,
        plant: Pl,
        robot: R,
        assist: Assist,
        low_cfg: low::Config<N, M>,
        high_cfg: high::Config<N, K>,
    ) -> Result<Self, String> {
        let rate = 1.0 / low_cfg.dt;
        let low = LowLevel::new(robot, low_cfg);
        let high = HighLevel::new(high_cfg);
        let mut rig = Self {
            plant,
            low,
            high,
            assist,
            dt: 1.0 / rate,
            sensors: sim::Sensors {
                step: 0,
                time: 0.0,
                encoder_counts: [0; M],
                tension: [0.0; M],
                tension_valid: false,
                slider_counts: 0,
            },
            step: 0,
            command: Command {
                seq: 0,
                wrench: SVector::zeros(),
            },
            extra: SVector::zeros(),
            high_alive: true,
        };
        rig.sensors = rig
            .plant
            .step(
                &sim::Command::torques([scenario.pretension * rig.low.config().drum_radius; M]),
                rig.dt,
            )
            .map_err(|e| e.to_string())?;
        let out = rig.low.step(&Input {
            encoder_counts: rig.sensors.encoder_counts,
            encoder_seq: 0,
            command: rig.command,
            estop: false,
            request: Request::Arm,
        });
        if out.state != low::State::Armed {
            return Err(format!("the low level did not arm: {:?}", out.fault));
        }
        Ok(rig)
    }

    /// Starts reach `movement` to `target` (for both the high level and the patient).
    pub fn set_target(&mut self, movement: usize, target: SVector<f64, N>) {
        self.high
            .set_target(self.assist.slot(movement), self.low.pose(), target);
        let mut t = [0.0; N];
        for (d, s) in t.iter_mut().zip(target.iter()) {
            *d = *s;
        }
        self.plant.set_patient_target(t);
    }

    /// One control period: high level, low level, plant.
    pub fn step(&mut self) -> Result<Record<N, M>, String> {
        self.step += 1;
        let running = matches!(self.low.state(), low::State::Running | low::State::Armed);
        let high = if self.high_alive && running {
            let h = self
                .high
                .step(&self.low.pose(), &self.low.velocity(), self.dt);
            self.command = Command {
                seq: h.command.seq,
                wrench: h.command.wrench + self.extra,
            };
            Some(h)
        } else {
            None
        };
        let out = self.low.step(&Input {
            encoder_counts: self.sensors.encoder_counts,
            encoder_seq: self.step as u32,
            command: self.command,
            estop: false,
            request: Request::None,
        });
        let slider = out.pose.get(0).copied().unwrap_or(0.0);
        let mut torque = [0.0; M];
        for (d, s) in torque.iter_mut().zip(out.motor_torques.iter()) {
            *d = *s;
        }
        self.sensors = self
            .plant
            .step(
                &sim::Command {
                    motor_torque: torque,
                    slider_position: slider,
                },
                self.dt,
            )
            .map_err(|e| e.to_string())?;
        Ok(Record {
            low: out,
            high,
            truth: self.plant.true_state(),
        })
    }
}

/// One period of the wall test.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct WallSample {
    /// Time (s).
    pub t: f64,
    /// True handle position (m).
    pub pos: [f64; 2],
    /// Tensions the controller commanded (N).
    pub commanded: [f64; 4],
    /// Tensions in the plant's cables (N).
    pub tension: [f64; 4],
    /// Requested force (N).
    pub requested: [f64; 2],
    /// Force the plant's cables exert on the handle (N).
    pub exerted: [f64; 2],
    /// Force-scaling factor.
    pub scale: f64,
}

/// The Sophia paper's wall test (figs 6 to 8) on the Sophia-4 plant.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WallTrace {
    /// Whether force scaling was on (otherwise each cable is clamped at f_max).
    pub force_scaling: bool,
    /// Every period.
    pub samples: Vec<WallSample>,
    /// Periods with a cable at f_max.
    pub saturated_periods: usize,
    /// Largest angle between exerted and requested force once saturated (deg).
    pub worst_direction_error_deg: f64,
    /// Largest |fx| once saturated (N): the paper's unwanted x force.
    pub max_unwanted_fx: f64,
}

impl WallTrace {
    /// The samples as CSV.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "t_s,x_m,y_m,f1_n,f2_n,f3_n,f4_n,cmd1_n,cmd2_n,cmd3_n,cmd4_n,fx_req_n,fy_req_n,fx_n,fy_n,scale\n",
        );
        for p in &self.samples {
            s.push_str(&format!(
                "{:.4},{:.6},{:.6},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.4}\n",
                p.t, p.pos[0], p.pos[1], p.tension[0], p.tension[1], p.tension[2], p.tension[3],
                p.commanded[0], p.commanded[1], p.commanded[2], p.commanded[3],
                p.requested[0], p.requested[1], p.exerted[0], p.exerted[1], p.scale
            ));
        }
        s
    }
}

/// Drives the handle of a Sophia-4 scenario straight up into the paper's wall (3 N/mm at
/// y = 150 mm, fig. 6), off the symmetry axis so that one cable saturates first, with a
/// strong and slow patient. Measures the force the plant's cables really exert.
pub fn wall_trace(base: &Scenario, force_scaling: bool) -> Result<WallTrace, String> {
    let mut s = base.clone();
    let Model::Planar4(robot) = s.device.model else {
        return Err("the wall test needs a Sophia-4 scenario".into());
    };
    s.start = vec![0.08, 0.10];
    s.patient.impairment = 0.0;
    s.patient.max_force = 350.0;
    s.patient.stiffness = 20_000.0;
    s.patient.damping = 400.0;
    s.patient.reach_time = 6.0;
    s.patient.tremor_amplitude = 0.0;
    s.patient.noise_std = 0.0;
    s.options.tension_sensor = None;
    let plant = match sim::AnyPlant::from_scenario(&s).map_err(|e| e.to_string())? {
        sim::AnyPlant::Sophia4(p) => p,
        _ => return Err("not a Sophia-4 plant".into()),
    };
    let mut low = low_config::<2, 4>(&s, 1000.0)?;
    low.force_scaling = force_scaling;
    let mut high = high_config::<2>(&s, Assist::None);
    high.wall = Some(controller::high::VirtualWall::new(
        SVector::<f64, 2>::new(0.0, 1.0),
        0.150,
        3000.0,
    ));
    high.max_wrench = 1e4;
    let mut rig = Rig::with_configs(&s, plant, robot, Assist::None, low, high)?;
    rig.set_target(0, SVector::<f64, 2>::new(0.08, 0.22));
    let f_max = s.device.tension.f_max;
    let mut out = WallTrace {
        force_scaling,
        samples: Vec::new(),
        saturated_periods: 0,
        worst_direction_error_deg: 0.0,
        max_unwanted_fx: 0.0,
    };
    for k in 0..7000 {
        let rec = rig.step()?;
        if rec.low.state != low::State::Running {
            return Err(format!(
                "the controller left Running at t = {} s: {:?}",
                k as f64 * rig.dt,
                rec.low.fault
            ));
        }
        let q = SVector::<f64, 2>::from(rec.truth.pose);
        let w = robot.kinematics(&q).map_err(|e| e.to_string())?.structure;
        let exerted = w * SVector::<f64, 4>::from(rec.truth.tension);
        let req = rec.low.requested;
        if rec.low.tensions.iter().any(|t| *t >= f_max - 1e-6) && req.norm() > 10.0 {
            out.saturated_periods += 1;
            let err = (exerted.x.atan2(-exerted.y) - req.x.atan2(-req.y))
                .abs()
                .to_degrees();
            out.worst_direction_error_deg = out.worst_direction_error_deg.max(err);
            out.max_unwanted_fx = out.max_unwanted_fx.max(exerted.x.abs());
        }
        out.samples.push(WallSample {
            t: k as f64 * rig.dt,
            pos: rec.truth.pose,
            commanded: [
                rec.low.tensions[0],
                rec.low.tensions[1],
                rec.low.tensions[2],
                rec.low.tensions[3],
            ],
            tension: rec.truth.tension,
            requested: [req.x, req.y],
            exerted: [exerted.x, exerted.y],
            scale: rec.low.scale,
        });
    }
    Ok(out)
}
