//! The controller process: the PC/104 emulation. It runs the controller crate's low level
//! and high level on every sensor message, and answers with motor commands.

use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use cdpr_core::CableRobot;
use cdpr_core::solve::{Bounds, Objective};
use controller::high::{self, AdaptiveConfig, Assistance, Basis, HighLevel, TunnelConfig};
use controller::low::{self, Command, Fault, Input, LowLevel, Request};
use nalgebra::SVector;
use tension::device::{Device, Model, Workspace};

use super::bus::{Bus, TOPICS, drain, send};
use super::msg::{CommandMsg, ControlMsg, MAX_CABLES, MAX_DOF, SensorMsg, StatusMsg, TargetMsg, pad};
use super::{ControllerKind, Mode, RoleArgs};

/// Basis functions of the adaptive controller (a 5 × 5 grid).
const K: usize = 25;
/// Parameter sets (movement-specific variant; shared models use set 0).
const P: usize = 16;
/// HMI silence after which the high level stops assisting (s).
const HMI_TIMEOUT: f64 = 0.5;

/// Fault code for [`StatusMsg::fault`].
fn fault_code(f: Option<Fault>) -> u8 {
    match f {
        None => 0,
        Some(Fault::EmergencyStop) => 1,
        Some(Fault::StaleEncoders) => 2,
        Some(Fault::EncoderJump { .. }) => 3,
        Some(Fault::NonFiniteCommand) => 4,
        Some(Fault::Kinematics { .. }) => 5,
        Some(Fault::Workspace { .. }) => 6,
        Some(Fault::Overspeed) => 7,
        Some(Fault::Distribution(_)) => 8,
        Some(Fault::TensionBounds { .. }) => 9,
        Some(Fault::Watchdog) => 10,
    }
}

/// Workspace box in pose coordinates, the margin, the speed limit and the gain scale for a
/// device (planar: m; angular devices: rad).
fn limits(d: &Device) -> (Vec<f64>, Vec<f64>, f64, f64) {
    match &d.workspace {
        Workspace::Planar { x, y } => (vec![x[0], y[0]], vec![x[1], y[1]], 0.03, 1.5),
        Workspace::Spherical { horizontal, side } => {
            let a = 0.5 * horizontal.max(*side);
            (vec![-a, -std::f64::consts::PI, -1.0], vec![a, std::f64::consts::PI, 1.0], 0.35, 6.0)
        }
        Workspace::Wrist { theta_x, theta_y } => {
            (vec![theta_x[0], theta_y[0]], vec![theta_x[1], theta_y[1]], 0.2, 8.0)
        }
    }
}

/// Gains per family: (kp, kd, lambda, gamma, forgetting, max_param, tunnel stiffness,
/// tunnel half-width, max wrench).
fn gains(d: &Device) -> [f64; 9] {
    match d.model {
        Model::Planar3(_) | Model::Planar4(_) => [150.0, 8.0, 10.0, 400.0, 0.1, 400.0, 500.0, 0.01, 60.0],
        Model::Shao(_) => [1.0, 0.1, 5.0, 5.0, 0.1, 5.0, 3.0, 0.05, 2.0],
        Model::Wrist(_) => [0.5, 0.02, 5.0, 2.0, 0.1, 2.0, 1.0, 0.05, 1.5],
    }
}

/// Runs the controller role until told to stop.
pub fn run(args: &RoleArgs) -> Result<()> {
    let scenario = super::load_scenario(args)?;
    let d = scenario.device.clone();
    match d.model {
        Model::Planar4(r) => run_with::<_, 2, 4>(args, &scenario, r),
        Model::Planar3(r) => run_with::<_, 2, 3>(args, &scenario, r),
        Model::Shao(r) => run_with::<_, 3, 4>(args, &scenario, r),
        Model::Wrist(r) => run_with::<_, 2, 3>(args, &scenario, r),
    }
}

fn run_with<R, const N: usize, const M: usize>(args: &RoleArgs, scenario: &sim::scenario::Scenario, robot: R) -> Result<()>
where
    R: CableRobot<N, M> + Copy,
{
    let d = &scenario.device;
    let dt = 1.0 / args.rate;
    let (lo, hi, margin, max_speed) = limits(d);
    let home = SVector::<f64, N>::from_iterator(scenario.start.iter().copied());
    let max_counts_per_period = (max_speed.max(1.0) * 4.0 * dt / d.winch.length_per_count()).ceil() as i64 + 50;
    let cfg = low::Config::<N, M> {
        dt,
        bounds: Bounds::uniform(d.tension.f_min, d.tension.f_max).map_err(|e| anyhow::anyhow!("tension bounds: {e}"))?,
        drum_radius: d.winch.drum_radius,
        length_per_count: d.winch.length_per_count(),
        cable_compliance: 1.0 / d.cable.axial_stiffness,
        home,
        watchdog_periods: 3,
        stale_encoder_periods: 50,
        max_encoder_step: max_counts_per_period,
        workspace_min: SVector::from_iterator(lo.iter().copied()),
        workspace_max: SVector::from_iterator(hi.iter().copied()),
        workspace_margin: margin,
        max_speed,
        velocity_cutoff_hz: 25.0,
        fk_iterations: 6,
        // Stretch is compensated with the commanded (not measured) tensions, so the fit can be
        // off by Δf·L/(E·A), a few mm on nylon; the check is for gross failures (a slipping or
        // broken cable), so 10 mm.
        fk_tolerance: (20.0 * d.winch.length_per_count()).max(1e-2),
        gravity_compensation: true,
        force_scaling: true,
        objective: Objective::MinNorm,
    };
    let g = gains(d);
    let centres: [SVector<f64, N>; K] = std::array::from_fn(|k| {
        let mut c = SVector::<f64, N>::zeros();
        let (i, j) = (k % 5, k / 5);
        let (a0, a1) = (lo.first().copied().unwrap_or(0.0), hi.first().copied().unwrap_or(0.0));
        let (b0, b1) = (lo.get(1).copied().unwrap_or(0.0), hi.get(1).copied().unwrap_or(0.0));
        if let Some(v) = c.get_mut(0) {
            *v = a0 + (a1 - a0) * i as f64 / 4.0;
        }
        if let Some(v) = c.get_mut(1) {
            *v = b0 + (b1 - b0) * j as f64 / 4.0;
        }
        if args.controller == ControllerKind::AdaptiveTime {
            // Time basis: centres at phases 0..1.2 (the reach plus the dwell after it).
            c = SVector::zeros();
            c[0] = 1.2 * k as f64 / (K - 1) as f64;
        }
        c
    });
    let spacing = ((hi.first().copied().unwrap_or(1.0) - lo.first().copied().unwrap_or(0.0)) / 4.0).abs();
    let hcfg = high::Config::<N, K> {
        assistance: match args.controller {
            ControllerKind::None => Assistance::None,
            ControllerKind::Tunnel => Assistance::Tunnel,
            _ => Assistance::Adaptive,
        },
        move_duration: scenario.patient.reach_time,
        tunnel: TunnelConfig { stiffness: g[6], half_width: g[7], ..TunnelConfig::default() },
        adaptive: AdaptiveConfig {
            basis: if args.controller == ControllerKind::AdaptiveTime { Basis::Time } else { Basis::Position },
            centres,
            width: if args.controller == ControllerKind::AdaptiveTime { 0.06 } else { 0.7 * spacing },
            kp: g[0],
            kd: g[1],
            lambda: g[2],
            gamma: g[3],
            forgetting: g[4],
            max_param: g[5],
        },
        wall: None,
        max_wrench: g[8],
    };
    let mut lowl = LowLevel::new(robot, cfg);
    let mut highl: HighLevel<N, K, P> = HighLevel::new(hcfg);

    let bus = Bus::new(&args.prefix, "controller")?;
    let sensors = bus.subscriber::<SensorMsg>(TOPICS[0])?;
    let targets = bus.subscriber::<TargetMsg>(TOPICS[4])?;
    let control = bus.subscriber::<ControlMsg>(TOPICS[5])?;
    let cmd_pub = bus.publisher::<CommandMsg>(TOPICS[2])?;
    let status_pub = bus.publisher::<StatusMsg>(TOPICS[3])?;

    let max_counts = (1e3 / d.winch.length_per_count()) as i64;
    let mut last_sensor: Option<u64> = None;
    let mut last_target_seq: Option<u64> = None;
    let mut pending_targets: Vec<TargetMsg> = Vec::new();
    let mut hmi_done = false;
    let mut last_hmi = Instant::now();
    let mut target = home;
    let mut movement = 0u32;
    let mut armed = false;
    let mut rejected = 0u64;
    let started = Instant::now();
    let mut last_msg = Instant::now();
    let mut high_cmd = Command { seq: 0, wrench: SVector::<f64, N>::zeros() };
    let mut request = Request::None;

    'run: while bus.alive() {
        if drain(&control)?.iter().any(|c| c.stop) {
            break;
        }
        for t in drain(&targets)? {
            match t.validate(N, last_target_seq) {
                Ok(()) => {
                    last_target_seq = Some(t.seq);
                    last_hmi = Instant::now();
                    pending_targets.push(t);
                }
                Err(e) => {
                    rejected += 1;
                    eprintln!("controller: rejected an HMI message: {e}");
                }
            }
        }
        let Some(s) = super::bus::next(&sensors)? else {
            if last_msg.elapsed() > Duration::from_secs_f64(args.peer_timeout) && last_sensor.is_some() {
                eprintln!("controller: no sensor message for {:.1} s; the plant is gone, stopping", args.peer_timeout);
                break;
            }
            if last_sensor.is_none() && started.elapsed() > Duration::from_secs(30) {
                bail!("controller: no sensor message within 30 s of starting (is the plant running under prefix {}?)", args.prefix);
            }
            if args.mode == Mode::Lockstep {
                std::thread::yield_now();
            } else {
                std::thread::sleep(Duration::from_micros(20));
            }
            continue;
        };
        last_msg = Instant::now();
        if let Err(e) = s.validate(M, last_sensor, max_counts) {
            rejected += 1;
            eprintln!("controller: rejected a sensor message: {e}");
            continue;
        }
        last_sensor = Some(s.seq);
        // Lockstep: at HMI boundaries wait for the HMI's message for this step.
        if args.mode == Mode::Lockstep && s.seq % args.hmi_div == 0 && !hmi_done {
            let wait_start = Instant::now();
            while !pending_targets.iter().any(|t| t.for_step >= s.seq) && !hmi_done {
                for t in drain(&targets)? {
                    if t.validate(N, last_target_seq).is_ok() {
                        last_target_seq = Some(t.seq);
                        pending_targets.push(t);
                    }
                }
                if drain(&control)?.iter().any(|c| c.stop) {
                    break 'run;
                }
                if wait_start.elapsed() > Duration::from_secs_f64(args.peer_timeout) {
                    eprintln!("controller: the HMI is silent; assistance stops");
                    hmi_done = true;
                }
                std::thread::yield_now();
            }
            last_hmi = Instant::now();
        }
        // Apply HMI messages that are due.
        let mut keep = Vec::new();
        let mut finish = false;
        for t in pending_targets.drain(..) {
            if t.for_step <= s.seq {
                if t.done {
                    hmi_done = true;
                    finish = true;
                }
                request = match t.request {
                    1 => Request::Arm,
                    2 => Request::Disarm,
                    3 => Request::Reset,
                    _ => request,
                };
                let tq = SVector::<f64, N>::from_iterator(t.target.iter().copied().take(N));
                if t.movement != movement || tq != target {
                    movement = t.movement;
                    target = tq;
                    let from = lowl.pose();
                    let slot = match args.controller {
                        ControllerKind::AdaptiveMovement | ControllerKind::AdaptiveTime => movement as usize,
                        _ => 0,
                    };
                    highl.set_target(slot, from, target);
                }
            } else {
                keep.push(t);
            }
        }
        pending_targets = keep;
        if !armed {
            request = Request::Arm;
            armed = true;
        }
        // The high level speaks while the HMI does; in realtime a silent HMI stops it.
        let hmi_alive = match args.mode {
            Mode::Lockstep => !hmi_done,
            Mode::Realtime => !hmi_done && last_hmi.elapsed().as_secs_f64() < HMI_TIMEOUT,
        };
        let pose = lowl.pose();
        let vel = lowl.velocity();
        // The high level assists (and learns) only while the low level runs.
        let running = matches!(lowl.state(), low::State::Running | low::State::Armed);
        let h = if hmi_alive && running { Some(highl.step(&pose, &vel, dt)) } else { None };
        if let Some(h) = &h {
            high_cmd = h.command;
        }
        let input = Input::<N, M> {
            encoder_counts: std::array::from_fn(|i| s.encoder_counts.get(i).copied().unwrap_or(0)),
            encoder_seq: s.seq as u32,
            command: high_cmd,
            estop: false,
            request,
        };
        request = Request::None;
        let out = lowl.step(&input);
        let slider = out.pose.get(0).copied().unwrap_or(0.0);
        send(
            &cmd_pub,
            CommandMsg {
                seq: s.seq,
                t_ns: s.t_ns,
                echo_ns: s.sent_ns,
                cables: M as u32,
                motor_torque: pad::<MAX_CABLES>(out.motor_torques.as_slice()),
                slider_position: slider,
                enabled: out.motors_enabled,
            },
        )?;
        let (desired, phase, learned, assistance) =
            h.map_or((pose, 1.0, 0.0, 0.0), |h| (h.desired, h.phase, h.learned, h.assistance));
        send(
            &status_pub,
            StatusMsg {
                seq: s.seq,
                t_ns: s.t_ns,
                dof: N as u32,
                cables: M as u32,
                state: out.state.code(),
                fault: fault_code(out.fault),
                transitions: out.transitions,
                pose: pad::<MAX_DOF>(out.pose.as_slice()),
                velocity: pad::<MAX_DOF>(out.velocity.as_slice()),
                tension: pad::<MAX_CABLES>(out.tensions.as_slice()),
                scale: out.scale,
                requested: pad::<MAX_DOF>(out.requested.as_slice()),
                exerted: pad::<MAX_DOF>(out.exerted.as_slice()),
                desired: pad::<MAX_DOF>(desired.as_slice()),
                target: pad::<MAX_DOF>(target.as_slice()),
                movement,
                phase,
                target_error: (out.pose - target).norm(),
                assistance,
                learned,
                fk_residual: out.fk_residual,
            },
        )?;
        if finish {
            // The plant takes this as its last step too.
            break;
        }
        if let Some(t) = out.transition {
            eprintln!(
                "controller: t = {:.3} s: {} -> {}{}",
                s.t_ns as f64 * 1e-9,
                t.from.name(),
                t.to.name(),
                t.reason.map_or(String::new(), |r| format!(" ({r:?})"))
            );
        }
    }
    if rejected > 0 {
        eprintln!("controller: {rejected} messages rejected by validation");
    }
    Ok(())
}
