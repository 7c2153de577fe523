//! The controller tuned for a device and scenario, and an in-process closed loop (plant +
//! low level + high level, no IPC) that the tests and the session share.
//!
//! The session's controller process builds its loops with [`low_config`] and
//! [`high_config`]; the closed-loop tests drive the same loops through [`Rig`].

use cdpr_controller::high::{
    self, AdaptiveConfig, Assistance, Basis, Chart, HighLevel, Models, TunnelConfig,
};
use cdpr_controller::low::{self, Command, Input, LowLevel, Request, StopConfig};
use cdpr_core::CableRobot;
use cdpr_core::solve::Bounds;
use cdpr_device::device::{Device, Model, Saturation, Workspace};
use cdpr_device::scenario::Scenario;
use cdpr_sim::{Plant, TrueState};
use nalgebra::{SVector, Vector3};

mod any;
pub mod exercise;

pub use any::{AnyRig, LowOverrides, Period};

/// Basis functions of the adaptive controller (a 5 × 5 grid, or 25 phases).
pub const K: usize = GRID * GRID;
/// Side of the position basis's grid.
const GRID: usize = 5;
/// Parameter sets of the adaptive controller (movement-specific variants): one per
/// movement of an 8-target centre-out exercise and its returns.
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
    /// Every assistance, in the order of the comparison tables.
    pub const ALL: [Assist; 5] = [
        Assist::Adaptive,
        Assist::AdaptiveMovement,
        Assist::AdaptiveTime,
        Assist::Tunnel,
        Assist::None,
    ];

    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Assist::Adaptive => "adaptive (position, shared)",
            Assist::AdaptiveMovement => "adaptive (position, per movement)",
            Assist::AdaptiveTime => "adaptive (time, per movement)",
            Assist::Tunnel => "tunnel",
            Assist::None => "none",
        }
    }
}

/// Whether the device's poses are angles (the shoulder, the wrist).
pub fn angular(d: &Device) -> bool {
    !matches!(d.model, Model::Planar3(_) | Model::Planar4(_))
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
        Workspace::PoseBox { lower, upper } => (lower.clone(), upper.clone(), 0.03, 1.5),
    }
}

/// The low level's configuration for a scenario at `rate` Hz (gains and policies from the
/// device file's `[control]` section).
pub fn low_config<const N: usize, const M: usize>(
    s: &Scenario,
    rate: f64,
) -> Result<low::Config<N, M>, String> {
    let d = &s.device;
    let c = &d.control;
    let dt = 1.0 / rate;
    let (lo, hi, margin, max_speed) = limits(d);
    if s.start.len() != N || lo.len() != N || d.model.cables() != M {
        return Err(format!(
            "the controller is built for {N} coordinates and {M} cables; {} has {} and {}",
            d.name,
            s.start.len(),
            d.model.cables()
        ));
    }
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
        // Consecutive periods without a fresh, valid reading (the session makes a period of
        // every refused one) before the sensing counts as failed: 5 ms on a frozen pose.
        stale_encoder_periods: 5,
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
            Model::General(_) => 25.0,
        },
        fk_iterations: 6,
        // Stretch is compensated with the commanded (not measured) tensions, so the fit can
        // be off by Δf·L/(E·A), a few mm on nylon; the check is for gross failures (a
        // slipping or broken cable), so 10 mm.
        fk_tolerance: (20.0 * lpc).max(1e-2),
        gravity_compensation: true,
        saturation: low_saturation(c.saturation),
        objective: c.objective,
        axial_force_limit: c.arm_force_limit.unwrap_or(f64::INFINITY),
        stop: StopConfig {
            damping: c.stop.damping,
            stiffness: c.stop.stiffness,
            rest_speed: c.stop.rest_speed,
            ramp_time: c.stop.ramp_time,
            max_wrench: c.stop.max_wrench,
        },
    })
}

/// The low level's saturation policy for a device file's.
pub fn low_saturation(s: Saturation) -> low::Saturation {
    match s {
        Saturation::ScaleAssistance => low::Saturation::ScaleAssistance,
        Saturation::ScaleAll => low::Saturation::ScaleAll,
        Saturation::Clamp => low::Saturation::Clamp,
    }
}

/// Centres of the position basis in the chart about the zero pose: a 5 × 5 grid over the
/// workspace (planar: x, y; wrist: θx, θy; shoulder: the swing rotation vectors about the
/// base's y′ and z′ axes, over the main workspace's central angles).
fn position_centres<const N: usize>(d: &Device) -> ([SVector<f64, N>; K], f64) {
    let (lo, hi, _, _) = limits(d);
    let (a0, a1, b0, b1, rb) = match (&d.workspace, &d.model) {
        (Workspace::Spherical { horizontal, side }, Model::Shao(exo)) => (
            -0.5 * horizontal,
            0.5 * horizontal,
            -0.5 * side,
            0.5 * side,
            Some(exo.base_rotation()),
        ),
        _ => (
            lo.first().copied().unwrap_or(0.0),
            hi.first().copied().unwrap_or(1.0),
            lo.get(1).copied().unwrap_or(0.0),
            hi.get(1).copied().unwrap_or(1.0),
            None,
        ),
    };
    let centres = std::array::from_fn(|k| {
        let (u, v) = (
            a0 + (a1 - a0) * (k % GRID) as f64 / (GRID - 1) as f64,
            b0 + (b1 - b0) * (k / GRID) as f64 / (GRID - 1) as f64,
        );
        let mut c = SVector::<f64, N>::zeros();
        match rb {
            Some(r) => {
                let w = r * Vector3::new(0.0, u, v);
                for (ci, wi) in c.iter_mut().zip(w.iter()) {
                    *ci = *wi;
                }
            }
            None => {
                for (ci, x) in c.iter_mut().zip([u, v]) {
                    *ci = x;
                }
            }
        }
        c
    });
    (centres, ((a1 - a0) / (GRID - 1) as f64).abs())
}

/// The high level's configuration for a scenario (gains from the device file).
pub fn high_config<const N: usize>(s: &Scenario, assist: Assist) -> high::Config<N, K> {
    let d = &s.device;
    let c = &d.control;
    let time = assist == Assist::AdaptiveTime;
    let (centres, spacing) = if time {
        // Phases 0..1, where the trajectory's phase lives (it is clamped to 1 after the reach).
        let centres = std::array::from_fn(|k| {
            let mut c = SVector::<f64, N>::zeros();
            if let Some(v) = c.get_mut(0) {
                *v = k as f64 / (K - 1) as f64;
            }
            c
        });
        (centres, 1.0 / (K - 1) as f64)
    } else {
        position_centres::<N>(d)
    };
    let t = c.tunnel;
    let a = c.adaptive;
    high::Config {
        assistance: match assist {
            Assist::None => Assistance::None,
            Assist::Tunnel => Assistance::Tunnel,
            _ => Assistance::Adaptive,
        },
        move_duration: s.patient.reach_time,
        tunnel: TunnelConfig {
            half_width: t.half_width,
            stiffness: t.stiffness,
            damping: t.damping,
            help_rate: t.help_rate,
            help_max: t.help_max,
            stall_time: t.stall_time,
            // Less than half the plan's mean pace (1 / reach time) is a lack of progress.
            progress_eps: (0.5 * t.stall_time / s.patient.reach_time).min(0.5),
        },
        adaptive: AdaptiveConfig {
            basis: if time { Basis::Time } else { Basis::Position },
            centres,
            origin: SVector::zeros(),
            // Neighbouring Gaussians overlap at about 1/e of their peak.
            width: if time { 1.5 * spacing } else { 0.7 * spacing },
            kp: a.kp,
            kd: a.kd,
            lambda: a.lambda,
            gamma: a.gamma,
            forgetting: a.forgetting,
            max_param: a.max_param,
        },
        models: match assist {
            Assist::AdaptiveMovement | Assist::AdaptiveTime => Models::PerMovement,
            _ => Models::Shared,
        },
        same_target: if angular(d) {
            0.5f64.to_radians()
        } else {
            1e-3
        },
        wall: None,
        max_wrench: c.max_assistance,
    }
}

/// A fault the closed loop injects from a given time on (tests of the protective stop).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Injection {
    /// The emergency-stop input is held active.
    EmergencyStop,
    /// One non-finite command from the high level.
    NonFiniteCommand,
    /// The high level goes silent (the watchdog's SafeHold).
    SilentHighLevel,
    /// The encoder readings stop refreshing (a dead sensor bus: stale encoders).
    FrozenEncoders,
    /// One cable's encoder jumps by `counts` and stays offset.
    EncoderJump {
        /// The cable (0-based).
        cable: usize,
        /// The jump (counts).
        counts: i64,
    },
    /// One cable slips on its drum: its encoder drifts by `counts_per_period` each period
    /// until the fit no longer matches the geometry (a kinematics fault).
    CableSlip {
        /// The cable (0-based).
        cable: usize,
        /// Drift per period (counts).
        counts_per_period: i64,
    },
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
    pub high: HighLevel<N, K, P, Chart<R, M>>,
    /// Which assistance.
    pub assist: Assist,
    /// Control period (s).
    pub dt: f64,
    sensors: cdpr_sim::Sensors<M>,
    step: u64,
    command: Command<N>,
    /// Extra wrench added to the high level's command (tests: push the request past f_max).
    pub extra: SVector<f64, N>,
    /// Whether the high level sends fresh commands (tests: stop it for the watchdog).
    pub high_alive: bool,
    /// A fault injected from `.0` s on (tests of the protective stop).
    pub injection: Option<(f64, Injection)>,
    frozen: Option<([i64; M], u32)>,
    slip: i64,
    injected_once: bool,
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
        let high = HighLevel::with_geometry(high_cfg, Chart::new(robot));
        let mut rig = Self {
            plant,
            low,
            high,
            assist,
            dt: 1.0 / rate,
            sensors: cdpr_sim::Sensors {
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
            injection: None,
            frozen: None,
            slip: 0,
            injected_once: false,
        };
        rig.sensors = rig
            .plant
            .step(
                &cdpr_sim::Command::torques(
                    [scenario.pretension * rig.low.config().drum_radius; M],
                ),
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

    /// Starts a reach to `target` (for both the high level and the patient).
    pub fn set_target(&mut self, target: SVector<f64, N>) {
        self.high.set_target(self.low.pose(), target);
        let mut t = [0.0; N];
        for (d, s) in t.iter_mut().zip(target.iter()) {
            *d = *s;
        }
        self.plant.set_patient_target(t);
    }

    /// Simulated time of the next step (s).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// One control period: high level, low level, plant.
    pub fn step(&mut self) -> Result<Record<N, M>, String> {
        self.step += 1;
        let now = self.step as f64 * self.dt;
        let inject = self.injection.filter(|(t, _)| now >= *t).map(|(_, i)| i);
        let running = matches!(self.low.state(), low::State::Running | low::State::Armed);
        let silent = inject == Some(Injection::SilentHighLevel);
        let high = if self.high_alive && running && !silent {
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
        let mut input = Input {
            encoder_counts: self.sensors.encoder_counts,
            encoder_seq: self.step as u32,
            command: self.command,
            estop: false,
            request: Request::None,
        };
        match inject {
            Some(Injection::EmergencyStop) => input.estop = true,
            Some(Injection::NonFiniteCommand) if !self.injected_once => {
                input.command.wrench = SVector::repeat(f64::NAN);
                self.injected_once = true;
            }
            Some(Injection::FrozenEncoders) => {
                let f = *self
                    .frozen
                    .get_or_insert((input.encoder_counts, input.encoder_seq));
                (input.encoder_counts, input.encoder_seq) = f;
            }
            Some(Injection::EncoderJump { cable, counts }) => {
                if let Some(c) = input.encoder_counts.get_mut(cable) {
                    *c = c.saturating_add(counts);
                }
            }
            Some(Injection::CableSlip {
                cable,
                counts_per_period,
            }) => {
                self.slip = self.slip.saturating_add(counts_per_period);
                if let Some(c) = input.encoder_counts.get_mut(cable) {
                    *c = c.saturating_add(self.slip);
                }
            }
            _ => {}
        }
        let out = self.low.step(&input);
        let slider = out.pose.get(0).copied().unwrap_or(0.0);
        let mut torque = [0.0; M];
        for (d, s) in torque.iter_mut().zip(out.motor_torques.iter()) {
            *d = *s;
        }
        self.sensors = self
            .plant
            .step(
                &cdpr_sim::Command {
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
    /// The saturation policy (`scale-assistance`, `scale-all` or `clamp`).
    pub saturation: &'static str,
    /// Every period.
    pub samples: Vec<WallSample>,
    /// Periods with a cable at f_max.
    pub saturated_periods: usize,
    /// The handle's y when a cable first reached f_max or the request was first scaled (m).
    pub saturation_starts_y: Option<f64>,
    /// Largest angle between exerted and requested force once saturated (deg).
    pub worst_direction_error_deg: f64,
    /// Largest |fx| once saturated (N): the paper's unwanted x force.
    pub max_unwanted_fx: f64,
    /// Smallest commanded tension (N): below f_max the paper's scaling can only keep f_min by
    /// holding a cable there.
    pub min_commanded: f64,
}

/// The name of a saturation policy, as in device files.
pub fn saturation_name(s: low::Saturation) -> &'static str {
    match s {
        low::Saturation::ScaleAssistance => Saturation::ScaleAssistance.name(),
        low::Saturation::ScaleAll => Saturation::ScaleAll.name(),
        low::Saturation::Clamp => Saturation::Clamp.name(),
    }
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
/// strong and slow patient, under the saturation policy `saturation`. Measures the force
/// the plant's cables really exert.
pub fn wall_trace(base: &Scenario, saturation: low::Saturation) -> Result<WallTrace, String> {
    let mut s = base.clone();
    let Model::Planar4(robot) = s.device.model else {
        return Err("the wall test needs a Sophia-4 scenario".into());
    };
    s.start = vec![0.08, 0.10];
    s.patient.impairment = 0.0;
    s.patient.spasticity = 0.0;
    s.patient.max_force = 350.0;
    s.patient.stiffness = 20_000.0;
    s.patient.damping = 400.0;
    s.patient.reach_time = 6.0;
    s.patient.tremor_amplitude = 0.0;
    s.patient.noise_std = 0.0;
    s.options.tension_sensor = None;
    let plant = match cdpr_sim::AnyPlant::from_scenario(&s).map_err(|e| e.to_string())? {
        cdpr_sim::AnyPlant::Sophia4(p) => p,
        _ => return Err("not a Sophia-4 plant".into()),
    };
    let mut low = low_config::<2, 4>(&s, 1000.0)?;
    low.saturation = saturation;
    let mut high = high_config::<2>(&s, Assist::None);
    high.wall = Some(cdpr_controller::high::VirtualWall::new(
        SVector::<f64, 2>::new(0.0, 1.0),
        0.150,
        3000.0,
    ));
    high.max_wrench = 1e4;
    let mut rig = Rig::with_configs(&s, plant, robot, Assist::None, low, high)?;
    rig.set_target(SVector::<f64, 2>::new(0.08, 0.22));
    let f_max = s.device.tension.f_max;
    let mut out = WallTrace {
        saturation: saturation_name(saturation),
        samples: Vec::new(),
        saturated_periods: 0,
        saturation_starts_y: None,
        worst_direction_error_deg: 0.0,
        max_unwanted_fx: 0.0,
        min_commanded: f64::INFINITY,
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
        let at_max = rec.low.tensions.iter().any(|t| *t >= f_max - 1e-6);
        if (at_max || rec.low.scale < 1.0 - 1e-9) && out.saturation_starts_y.is_none() {
            out.saturation_starts_y = Some(rec.low.pose[1]);
        }
        out.min_commanded = rec
            .low
            .tensions
            .iter()
            .fold(out.min_commanded, |a, t| a.min(*t));
        if at_max && req.norm() > 10.0 {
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
