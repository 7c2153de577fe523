//! The plant process: the sim crate as the hardware emulator. It publishes encoder and sensor
//! readings, waits for the controller's motor commands and applies them.
//!
//! Realtime: one step per control period on the wall clock; a command that has not arrived
//! by the end of its period is a deadline miss (the last command is held). Lockstep: the
//! plant waits for every command, so runs are deterministic and as fast as the machine.
//! If the controller falls silent, the drives hold every cable at `f_min` (the safe state).
//!
//! Asked to stop (by the session, a signal, or the loss of the session: `supervise.rs`),
//! the plant runs one last period with the drives in the safe state, so that the log ends
//! on it, and says when it got there on the machine's monotonic clock.

use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use cdpr_core::CableRobot;
use cdpr_device::device::Model;
use cdpr_sim::{AnyPlant, Plant};
use iceoryx2::prelude::*;

use super::bus::{Bus, drain, send, wait_for_logger};
use super::msg::{MAX_CABLES, MAX_DOF, ProgressMsg, SensorMsg, TargetMsg, TruthMsg, pad};
use super::supervise::{Supervision, monotonic_stamp};
use super::{InjectKind, Injection, Mode, RoleArgs};
use crate::topics;

/// Silence after which the plant declares the controller lost and its drives hold the safe
/// state (realtime): 50 ms, i.e. 50 periods at 1 kHz.
const LOST_AFTER_S: f64 = 0.05;

/// Lateness of the plant's own loop beyond which it counts as stalled and skips ahead
/// (realtime): 20 ms, well under [`LOST_AFTER_S`], so catching up never looks like a lost
/// controller.
const STALL_S: f64 = 0.02;

/// Round-trip histogram: 1 µs bins up to 20 ms, fixed memory.
pub struct Histogram {
    bins: Vec<u64>,
    count: u64,
    max_ns: u64,
}

impl Histogram {
    /// An empty histogram.
    pub fn new() -> Self {
        Self {
            bins: vec![0; 20_000],
            count: 0,
            max_ns: 0,
        }
    }

    /// Adds one sample (ns).
    pub fn add(&mut self, ns: u64) {
        let i = ((ns / 1000) as usize).min(self.bins.len() - 1);
        if let Some(b) = self.bins.get_mut(i) {
            *b += 1;
        }
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// The `p`-quantile in µs (upper edge of its bin).
    pub fn quantile_us(&self, p: f64) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        let want = (p * self.count as f64).ceil().max(1.0) as u64;
        let mut acc = 0;
        for (i, b) in self.bins.iter().enumerate() {
            acc += b;
            if acc >= want {
                return (i + 1) as f64;
            }
        }
        self.max_ns as f64 * 1e-3
    }

    /// Largest sample (µs).
    pub fn max_us(&self) -> f64 {
        self.max_ns as f64 * 1e-3
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

/// Applies the plant's fault injections due at simulated time `t` (s) to a reading: what a
/// broken sensor, encoder or driver would send (`--inject`, docs/RELIABILITY.md). Prints each
/// once, when it starts.
fn inject(faults: &[Injection], t: f64, m: &mut SensorMsg, started: &mut [bool]) {
    for (f, started) in faults.iter().zip(started.iter_mut()) {
        // 1 ns of tolerance, so that `@1.0` hits step 1000 at 1 kHz despite rounding.
        if t + 1e-9 < f.at {
            continue;
        }
        match f.kind {
            InjectKind::NanTension => {
                m.tension_valid = true;
                m.tension = [f64::NAN; MAX_CABLES];
            }
            InjectKind::AbsurdCounts => {
                for (i, c) in m.encoder_counts.iter_mut().enumerate() {
                    *c = if i % 2 == 0 { i64::MAX } else { i64::MIN };
                }
            }
            InjectKind::EncoderJump => {
                if let Some(c) = m.encoder_counts.first_mut() {
                    *c = c.saturating_add(f.amount);
                }
            }
            InjectKind::TargetOutside
            | InjectKind::BoardCorrupt
            | InjectKind::BoardStall
            | InjectKind::BoardVersion => continue,
        }
        if !*started {
            *started = true;
            eprintln!("plant: t = {t:.3} s: injecting {f}");
        }
    }
}

/// How long the last (safe) period waits for the controller's answer in lockstep, where a
/// period otherwise waits up to the peer time-out (realtime: until the period's deadline).
const LAST_ANSWER_S: f64 = 1.0;

/// Runs the plant role.
pub fn run(args: &RoleArgs) -> Result<()> {
    super::supervise::adopt(args)?;
    super::tight_timer_slack();
    let scenario = super::load_scenario(args)?;
    let plant = AnyPlant::from_scenario(&scenario)?;
    let m = scenario.device.model;
    match (plant, m) {
        (AnyPlant::Sophia4(p), Model::Planar4(r)) => run_with::<_, _, 2, 4>(args, &scenario, p, r),
        (AnyPlant::Sophia3(p), Model::Planar3(r)) => run_with::<_, _, 2, 3>(args, &scenario, p, r),
        (AnyPlant::Shao(p), Model::Shao(r)) => run_with::<_, _, 3, 4>(args, &scenario, p, r),
        (AnyPlant::Wrist(p), Model::Wrist(r)) => run_with::<_, _, 2, 3>(args, &scenario, p, r),
        _ => Err(Error::PlantMismatch),
    }
}

fn run_with<P, R, const N: usize, const M: usize>(
    args: &RoleArgs,
    scenario: &cdpr_device::scenario::Scenario,
    mut plant: P,
    robot: R,
) -> Result<()>
where
    P: Plant<N, M>,
    R: CableRobot<N, M>,
{
    let d = &scenario.device;
    let dt = 1.0 / args.rate;
    let dt_ns = (1e9 / args.rate).round() as u64;
    let info = plant.info();
    let hold = cdpr_sim::Command::<M>::torques([scenario.pretension * info.drum_radius; M]);
    let safe = cdpr_sim::Command::<M>::torques([d.tension.f_min * info.drum_radius; M]);
    let bus = Bus::new(&args.prefix, "plant")?;
    let sensors_pub = bus.publisher(topics::SENSORS)?;
    let truth_pub = bus.publisher(topics::TRUTH)?;
    let commands = bus.subscriber(topics::COMMAND)?;
    let targets = bus.subscriber(topics::TARGET)?;
    let control = bus.subscriber(topics::CONTROL)?;
    let mut sup = Supervision::new(args, &bus.node)?;
    let sensors_wake = bus.notifier(topics::SENSORS)?;
    let progress = bus.subscriber(topics::PROGRESS)?;
    let mut logged: Option<ProgressMsg> = None;
    let mut logger_gone = false;
    // Whether a logger is on the bus (its progress publisher exists).
    let progress_service =
        ServiceName::new(&format!("{}/{}", args.prefix, topics::PROGRESS.service))
            .ok()
            .and_then(|name| {
                bus.node
                    .service_builder(&name)
                    .publish_subscribe::<ProgressMsg>()
                    .open()
                    .ok()
            });
    let logger_exists = || {
        progress_service
            .as_ref()
            .is_some_and(|s| s.dynamic_config().number_of_publishers() > 0)
    };
    let command_wake = bus.listener(topics::COMMAND)?;
    let steps = (scenario.duration / dt).ceil() as u64 + (2.0 / dt) as u64;

    let mut cmd = hold;
    let mut last_cmd_seq: Option<u64> = None;
    let mut last_target_seq: Option<u64> = None;
    let mut pending: Vec<TargetMsg> = Vec::new();
    let mut hmi_done = false;
    let mut movement: Option<u32> = None;
    let mut strength = scenario.patient.strength();
    let mut misses = 0u64;
    let mut consecutive_misses = 0u64;
    let mut lost = false;
    let mut rejected = 0u64;
    let mut rtt = Histogram::new();
    let epoch = Instant::now();
    // The wall clock of period k is `epoch + slip + k·dt`; `slip` grows when the plant
    // itself stalls (it skips ahead rather than rushing the missed periods).
    let mut slip = Duration::ZERO;
    let mut stalls = 0u64;
    let mut k = 0u64;
    let mut late_steps = 0u64;
    let mut injected = vec![false; args.inject.len()];
    for f in &args.inject {
        if f.kind != InjectKind::TargetOutside {
            eprintln!("plant: FAULT INJECTION (test use only): {f}");
        }
    }

    while k < steps {
        // Set once stopping: this period, run with the drives in the safe state, is the last.
        let last_period = sup.poll(&control)?;
        let period_start = epoch + slip + Duration::from_nanos(k * dt_ns);
        // HMI messages: the patient's target and strength.
        for t in drain(&targets)? {
            if t.validate(N, last_target_seq).is_ok() {
                last_target_seq = Some(t.seq);
                pending.push(t);
            } else {
                rejected += 1;
            }
        }
        let step_no = k + 1;
        if args.mode == Mode::Lockstep
            && step_no.is_multiple_of(args.hmi_div)
            && !hmi_done
            && last_period.is_none()
        {
            let wait = Instant::now();
            while !pending.iter().any(|t| t.for_step >= step_no) && !hmi_done {
                for t in drain(&targets)? {
                    if t.validate(N, last_target_seq).is_ok() {
                        last_target_seq = Some(t.seq);
                        pending.push(t);
                    }
                }
                if sup.poll(&control)?.is_some() {
                    // The next period is the last; the HMI stops too.
                    break;
                }
                if wait.elapsed().as_secs_f64() > args.peer_timeout() {
                    eprintln!("plant: the HMI is silent; the patient keeps its last target");
                    hmi_done = true;
                }
                std::thread::yield_now();
            }
        }
        let mut keep = Vec::new();
        let mut finish = false;
        for t in pending.drain(..) {
            if t.for_step <= step_no {
                hmi_done |= t.done;
                finish |= t.done;
                if movement != Some(t.movement) {
                    movement = Some(t.movement);
                    plant.set_patient_target(std::array::from_fn(|i| {
                        t.target.get(i).copied().unwrap_or(0.0)
                    }));
                }
                if (t.strength - strength).abs() > 1e-12 {
                    strength = t.strength;
                    if let Some(p) = plant.patient_mut() {
                        p.set_impairment(1.0 - strength)
                            .map_err(|e| Error::Patient(e.to_string()))?;
                    }
                }
            } else {
                keep.push(t);
            }
        }
        pending = keep;

        // Physics over one period with the command in force.
        let applied = if lost || last_period.is_some() {
            safe
        } else {
            cmd
        };
        if let Some(why) = last_period {
            eprintln!(
                "plant: t = {:.3} s: stopping ({why}): the drives hold every cable at f_min = {} N (safe state) from {}",
                step_no as f64 * dt,
                d.tension.f_min,
                monotonic_stamp()
            );
        }
        let s = plant.step(&applied, dt).map_err(|e| Error::PlantStep {
            step: step_no,
            detail: e.to_string(),
        })?;
        let sent = Instant::now();
        let mut reading = SensorMsg {
            seq: step_no,
            t_ns: step_no * dt_ns,
            sent_ns: sent.duration_since(epoch).as_nanos() as u64,
            cables: M as u32,
            encoder_counts: std::array::from_fn(|i| s.encoder_counts.get(i).copied().unwrap_or(0)),
            tension: pad::<MAX_CABLES>(&s.tension),
            tension_valid: s.tension_valid,
            slider_counts: s.slider_counts,
        };
        inject(
            &args.inject,
            step_no as f64 * dt,
            &mut reading,
            &mut injected,
        );
        send(&sensors_pub, reading)?;
        super::bus::wake(&sensors_wake);

        // Wait for the answer.
        let deadline = period_start + Duration::from_nanos(dt_ns);
        let mut got = false;
        let mut round_trip = 0u64;
        loop {
            while let Some(c) = super::bus::next(&commands)? {
                match c.validate(M, last_cmd_seq, info.rated_torque) {
                    Ok(()) => {
                        last_cmd_seq = Some(c.seq);
                        if c.seq == step_no {
                            let mut t = [0.0; M];
                            for (d, v) in t.iter_mut().zip(c.motor_torque.iter()) {
                                *d = *v;
                            }
                            cmd = cdpr_sim::Command {
                                motor_torque: t,
                                slider_position: c.slider_position,
                            };
                            got = true;
                            round_trip = sent.elapsed().as_nanos() as u64;
                        }
                    }
                    Err(e) => {
                        rejected += 1;
                        if rejected <= 5 {
                            eprintln!("plant: rejected a command: {e}");
                        }
                    }
                }
            }
            if got {
                break;
            }
            // A stop ends the run after the next period (or this one, if it is the last):
            // the controller still answers until the plant has gone.
            let stopping = sup.poll(&control)?.is_some();
            let patience = match (stopping, lost) {
                (false, _) => args.peer_timeout(),
                (true, false) => LAST_ANSWER_S.min(args.peer_timeout()),
                (true, true) => 0.0,
            };
            match args.mode {
                Mode::Realtime if Instant::now() >= deadline => break,
                Mode::Lockstep if sent.elapsed().as_secs_f64() > patience => break,
                _ => {}
            }
            let left = match args.mode {
                Mode::Realtime => deadline.saturating_duration_since(Instant::now()),
                Mode::Lockstep => Duration::from_millis(10),
            };
            super::bus::wait(&command_wake, left.min(Duration::from_millis(10)));
        }
        if got {
            rtt.add(round_trip);
            consecutive_misses = 0;
            if lost {
                eprintln!(
                    "plant: t = {:.3} s: the controller is back",
                    step_no as f64 * dt
                );
                lost = false;
            }
        } else {
            misses += 1;
            consecutive_misses += 1;
            let gone = match args.mode {
                Mode::Realtime => consecutive_misses as f64 * dt >= LOST_AFTER_S,
                Mode::Lockstep => true,
            };
            if gone && !lost {
                lost = true;
                eprintln!(
                    "plant: t = {:.3} s: no command from the controller; drives hold f_min = {} N",
                    step_no as f64 * dt,
                    d.tension.f_min
                );
            }
        }

        // Truth for the log.
        let ts = plant.true_state();
        let (mut base, mut plat) = ([[0.0; 3]; MAX_CABLES], [[0.0; 3]; MAX_CABLES]);
        let q = nalgebra::SVector::<f64, N>::from_iterator(ts.pose.iter().copied());
        if let Ok(kin) = robot.kinematics(&q) {
            for i in 0..M.min(MAX_CABLES) {
                base[i] = [
                    kin.base_points[i].x,
                    kin.base_points[i].y,
                    kin.base_points[i].z,
                ];
                plat[i] = [
                    kin.platform_points[i].x,
                    kin.platform_points[i].y,
                    kin.platform_points[i].z,
                ];
            }
            if ts.slider_position.is_finite() && M == 3 && matches!(d.model, Model::Planar3(_)) {
                base[2][0] = ts.slider_position;
            }
        }
        send(
            &truth_pub,
            TruthMsg {
                seq: step_no,
                t_ns: step_no * dt_ns,
                dof: N as u32,
                cables: M as u32,
                pose: pad::<MAX_DOF>(&ts.pose),
                velocity: pad::<MAX_DOF>(&ts.velocity),
                tension: pad::<MAX_CABLES>(&ts.tension),
                slack: std::array::from_fn(|i| ts.slack.get(i).copied().unwrap_or(false)),
                motor_torque: pad::<MAX_CABLES>(&ts.motor_torque),
                patient_force: pad::<MAX_DOF>(&ts.patient_force),
                slider_position: if ts.slider_position.is_finite() {
                    ts.slider_position
                } else {
                    0.0
                },
                base_points: base,
                platform_points: plat,
                deadline_misses: misses,
                // Wall-clock figures only in realtime: a lockstep log must not depend on timing.
                round_trip_ns: if args.mode == Mode::Realtime {
                    round_trip
                } else {
                    0
                },
                controller_lost: lost,
            },
        )?;
        k += 1;
        if last_period.is_some() {
            break;
        }
        // Lockstep may outrun the logger; keep it within 2 s of simulated time (this changes
        // timing only, never content).
        if args.mode == Mode::Lockstep && k.is_multiple_of(500) && !logger_gone {
            let behind = (2.0 / dt) as u64;
            // A logger that exists but has not reported yet (slow to start on a loaded
            // machine) is waited for too: without a first report the wait below returns at
            // once, the plant runs free and the logger's buffers overflow.
            if logged.is_none() && logger_exists() {
                let since = Instant::now();
                while logged.is_none() && since.elapsed() < args.logger_silence() {
                    if let Some(p) = drain(&progress)?.pop() {
                        logged = Some(p);
                    }
                    if sup.poll(&control)?.is_some() {
                        break;
                    }
                    std::thread::sleep(Duration::from_micros(200));
                }
                if logged.is_none() {
                    logger_gone = true;
                    eprintln!(
                        "plant: t = {:.3} s: the logger never reported; running on without it",
                        k as f64 * dt
                    );
                }
            }
            // A logger that falls silent (`logger_silence`) is taken as gone: control goes on.
            let caught_up = wait_for_logger(
                &progress,
                &mut logged,
                1,
                k.saturating_sub(behind),
                args.logger_silence().max(Duration::from_secs(2)),
                args.logger_silence(),
            )?;
            if !caught_up {
                logger_gone = true;
                eprintln!(
                    "plant: t = {:.3} s: the logger stopped reporting; running on without it",
                    k as f64 * dt
                );
            }
        }
        if args.mode == Mode::Realtime {
            let next = epoch + slip + Duration::from_nanos(k * dt_ns);
            let now = Instant::now();
            if now > next + Duration::from_secs_f64(STALL_S) {
                // The plant itself was held up (descheduled or stopped): catching up would
                // run the missed periods back to back, each a deadline miss, and after 50 ms
                // of them blame the controller. Skip ahead instead, and say so.
                let behind = now - next;
                stalls += 1;
                slip += behind;
                eprintln!(
                    "plant: t = {:.3} s: the plant stalled for {:.0} ms (its own loop was held up); resuming on the wall clock without catching up",
                    k as f64 * dt,
                    behind.as_secs_f64() * 1e3
                );
            } else if now > next {
                late_steps += 1;
            } else {
                // Sleep to the period boundary; the kernel overshoots by tens of µs, which
                // a yield loop would not fix on a loaded machine (it hands the core away).
                std::thread::sleep(next - now);
            }
        }
        if finish {
            // The exercise is over: this was the last step (deterministic in lockstep).
            break;
        }
    }
    // Our samples live in our shared memory: let the logger take them before we exit.
    // Also after a stop: the log must hold everything up to it. A dead logger is noticed
    // after a second of silence.
    if !logger_gone {
        // (Also a logger that has not reported yet: without it the wait returns at once.)
        let since = Instant::now();
        while logged.is_none() && logger_exists() && since.elapsed() < args.logger_silence() {
            if let Some(p) = drain(&progress)?.pop() {
                logged = Some(p);
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        wait_for_logger(
            &progress,
            &mut logged,
            1,
            k,
            args.logger_silence().max(Duration::from_secs(5)),
            args.logger_silence(),
        )?;
    }
    let wall = epoch.elapsed().as_secs_f64();
    let sim_t = k as f64 * dt;
    eprintln!(
        "plant: {k} steps, {sim_t:.2} s simulated in {wall:.2} s wall ({:.1}x real time); round trip p50 {:.0} µs, p99 {:.0} µs, p99.9 {:.0} µs, max {:.0} µs; {misses} deadline misses, {late_steps} late periods, {stalls} stalls, {rejected} rejected messages",
        sim_t / wall.max(1e-9),
        rtt.quantile_us(0.5),
        rtt.quantile_us(0.99),
        rtt.quantile_us(0.999),
        rtt.max_us()
    );
    if sup.supervised() {
        eprintln!(
            "plant: the session's heartbeat came at most {:.1} ms apart",
            sup.longest_gap().as_secs_f64() * 1e3
        );
    }
    match sup.stop() {
        Some(why) if why.session_gone() => Err(Error::SessionGone {
            role: "plant",
            why: why.to_string(),
            after: "; it ended in the safe state",
        }),
        _ => Ok(()),
    }
}
