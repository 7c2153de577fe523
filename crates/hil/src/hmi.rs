//! The HMI process: the therapist's and patient's side. It walks the exercise's targets,
//! one point-to-point reach at a time, and shows progress: a live terminal view of the
//! workspace when stdout is a terminal, plain progress lines otherwise.
//!
//! Its decisions depend only on the controller's status at HMI period boundaries, so a
//! lockstep session is deterministic.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use iceoryx2::port::update_connections::UpdateConnections;

use super::bus::{Bus, drain, send};
use super::msg::{MAX_DOF, StatusMsg, TargetMsg, pad, state_name};
use super::supervise::Supervision;
use super::{InjectKind, Mode, RoleArgs};
use crate::topics;
use cdpr_device::device::Workspace;

/// Time a reach may take beyond the patient's reach and dwell times before it is skipped (s).
const REACH_SLACK: f64 = 3.0;

/// One finished reach.
#[derive(Clone, Debug)]
pub struct ReachResult {
    /// Whether it was reached (error below tolerance and at rest) before the time-out.
    pub reached: bool,
    /// Time from the start of the reach to the end (s).
    pub time: f64,
    /// Distance to the target at the end (m or rad).
    pub final_error: f64,
}

/// Runs the HMI role.
pub fn run(args: &RoleArgs) -> Result<()> {
    super::supervise::adopt(args)?;
    let scenario = super::load_scenario(args)?;
    let d = &scenario.device;
    let dof = d.model.dof();
    let angular = !matches!(d.workspace, Workspace::Planar { .. });
    let (tol, unit, show) = if angular {
        (1f64.to_radians(), "°", 180.0 / std::f64::consts::PI)
    } else {
        (0.005, "mm", 1e3)
    };
    let dt = 1.0 / args.rate;
    let dt_ns = (1e9 / args.rate).round() as u64;
    let strength = scenario.patient.strength();
    let bus = Bus::new(&args.prefix, "hmi")?;
    let status = bus.subscriber(topics::STATUS)?;
    let control = bus.subscriber(topics::CONTROL)?;
    let mut sup = Supervision::new(args, &bus.node)?;
    let out = bus.publisher(topics::TARGET)?;
    let out_conn = &out;
    let tty = std::io::stdout().is_terminal();
    let targets = scenario.targets.clone();
    let reach_limit = scenario.patient.reach_time + scenario.patient.dwell + REACH_SLACK;
    let dwell_ok = 0.2;

    let mut seq = 0u64;
    let mut movement = 0usize;
    let mut reach_start = 0.0;
    let mut at_rest_since: Option<f64> = None;
    let mut results: Vec<ReachResult> = Vec::new();
    let mut last_status: Option<u64> = None;
    let mut last_draw = Instant::now();
    let mut done = false;
    let mut last_seen = Instant::now();
    // Fault injection (`--inject target-outside@T`, tests only): from T on the HMI commands
    // a target outside the workspace box — beyond its upper edge in the first coordinate by
    // a quarter of the box, in the middle of the others.
    let outside_from = args
        .inject
        .iter()
        .filter(|f| f.kind == InjectKind::TargetOutside)
        .map(|f| f.at)
        .reduce(f64::min);
    let outside: Vec<f64> = {
        let (lo, hi, _, _) = crate::rig::limits(d);
        lo.iter()
            .zip(hi.iter())
            .enumerate()
            .take(dof)
            .map(|(i, (a, b))| {
                if i == 0 {
                    b + 0.25 * (b - a)
                } else {
                    0.5 * (a + b)
                }
            })
            .collect()
    };
    let injecting = std::cell::Cell::new(false);
    if let Some(at) = outside_from {
        eprintln!("hmi: FAULT INJECTION (test use only): target-outside@{at}");
    }
    let publish = |seq: &mut u64,
                   for_step: u64,
                   movement: usize,
                   done: bool|
     -> Result<(), crate::bus::BusError> {
        *seq += 1;
        let mut target = targets
            .get(movement)
            .or(targets.last())
            .cloned()
            .unwrap_or_else(|| scenario.start.clone());
        if outside_from.is_some_and(|at| for_step as f64 * dt + 1e-9 >= at) {
            if !injecting.replace(true) {
                eprintln!(
                    "hmi: t = {:.3} s: injecting target-outside: commanding {outside:?} (outside the workspace)",
                    for_step as f64 * dt
                );
            }
            target = outside.clone();
        }
        send(
            &out,
            TargetMsg {
                seq: *seq,
                for_step,
                t_ns: for_step * dt_ns,
                movement: movement as u32,
                dof: dof as u32,
                target: pad::<MAX_DOF>(&target),
                request: 0,
                done,
                strength,
            },
        )
    };
    if targets.is_empty() {
        eprintln!("hmi: the scenario has no targets; nothing to do");
        publish(&mut seq, args.hmi_div, 0, true)?;
        return Ok(());
    }
    publish(&mut seq, args.hmi_div, 0, false)?;
    println!(
        "hmi: {} on {}: {} reaches, {:?} mode at {} Hz (strength {:.0}%)",
        scenario.name,
        d.name,
        targets.len(),
        args.mode,
        args.rate,
        strength * 100.0
    );
    while !done {
        if sup.poll(&control)?.is_some() {
            break;
        }
        let msgs = drain(&status)?;
        if msgs.is_empty() {
            // Deliver the history (the first target) to subscribers that joined late.
            let _ = out_conn.update_connections();
            if last_seen.elapsed() > Duration::from_secs_f64(args.peer_timeout().max(30.0)) {
                eprintln!(
                    "hmi: no controller status for {:.0} s; stopping",
                    args.peer_timeout().max(30.0)
                );
                break;
            }
            std::thread::sleep(Duration::from_micros(200));
            continue;
        }
        last_seen = Instant::now();
        for st in msgs {
            if st.validate(last_status).is_err() {
                continue;
            }
            last_status = Some(st.seq);
            if !st.seq.is_multiple_of(args.hmi_div) {
                continue;
            }
            let t = st.seq as f64 * dt;
            let err = st.target_error;
            let speed = st
                .velocity
                .iter()
                .take(dof)
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt();
            // Encoder-derived speed is noisy on the coarse wrist encoders: judge rest loosely there.
            let settled_speed = if angular { 0.2 } else { 0.01 };
            if st.movement as usize == movement && err < tol && speed < settled_speed {
                at_rest_since.get_or_insert(t);
            } else {
                at_rest_since = None;
            }
            let reached = at_rest_since.is_some_and(|t0| t - t0 >= dwell_ok)
                && t - reach_start >= scenario.patient.reach_time;
            let timeout = t - reach_start > reach_limit;
            if reached || timeout {
                let r = ReachResult {
                    reached,
                    time: t - reach_start,
                    final_error: err,
                };
                if !tty {
                    println!(
                        "hmi: reach {:>2}/{}: {} in {:.2} s, final error {:.2} {unit}",
                        movement + 1,
                        targets.len(),
                        if reached { "reached" } else { "TIMED OUT" },
                        r.time,
                        err * show
                    );
                }
                results.push(r);
                movement += 1;
                reach_start = t;
                at_rest_since = None;
            }
            let over = movement >= targets.len() || t >= scenario.duration;
            publish(
                &mut seq,
                st.seq + args.hmi_div,
                movement.min(targets.len() - 1),
                over,
            )?;
            if over {
                done = true;
            }
            if tty && last_draw.elapsed() > Duration::from_millis(100) {
                last_draw = Instant::now();
                draw(&st, &scenario, movement, results.len(), t, unit, show);
            }
        }
    }
    let ok = results.iter().filter(|r| r.reached).count();
    let worst = results.iter().map(|r| r.final_error).fold(0.0, f64::max);
    // A run shorter than the exercise ends mid-reach: say so rather than "0/0".
    let unfinished = if results.len() < targets.len() {
        format!(
            "; the run ended during reach {} of {}",
            results.len() + 1,
            targets.len()
        )
    } else {
        String::new()
    };
    println!(
        "hmi: {ok}/{} reaches reached (tolerance {:.1} {unit}); worst final error {:.2} {unit}{unfinished}{}",
        results.len(),
        tol * show,
        worst * show,
        if args.mode == Mode::Realtime {
            ""
        } else {
            " (lockstep)"
        }
    );
    std::io::stdout().flush().ok();
    match sup.stop() {
        Some(why) if why.session_gone() => Err(Error::SessionGone {
            role: "hmi",
            why: why.to_string(),
            after: "",
        }),
        _ => Ok(()),
    }
}

/// A terminal view of the workspace: target `T`, end effector `o`, nominal point `+`.
fn draw(
    st: &StatusMsg,
    s: &cdpr_device::scenario::Scenario,
    movement: usize,
    done: usize,
    t: f64,
    unit: &str,
    show: f64,
) {
    let (w, h) = (51usize, 21usize);
    let (x0, x1, y0, y1) = match &s.device.workspace {
        Workspace::Planar { x, y } => (x[0], x[1], y[0], y[1]),
        Workspace::Spherical { horizontal, side } => {
            (-0.5 * horizontal, 0.5 * horizontal, -0.5 * side, 0.5 * side)
        }
        Workspace::Wrist { theta_x, theta_y } => (theta_x[0], theta_x[1], theta_y[0], theta_y[1]),
        Workspace::PoseBox { lower, upper } => (
            lower.first().copied().unwrap_or(-1.0),
            upper.first().copied().unwrap_or(1.0),
            lower.get(1).copied().unwrap_or(-1.0),
            upper.get(1).copied().unwrap_or(1.0),
        ),
    };
    let cell = |x: f64, y: f64| -> Option<(usize, usize)> {
        let i = ((x - x0) / (x1 - x0) * (w - 1) as f64).round();
        let j = ((y1 - y) / (y1 - y0) * (h - 1) as f64).round();
        (i >= 0.0 && j >= 0.0 && (i as usize) < w && (j as usize) < h)
            .then_some((i as usize, j as usize))
    };
    let mut grid = vec![vec![' '; w]; h];
    for tg in &s.targets {
        if let (Some(x), Some(y)) = (tg.first(), tg.get(1))
            && let Some((i, j)) = cell(*x, *y)
        {
            grid[j][i] = '.';
        }
    }
    for (p, c) in [(&st.target, 'T'), (&st.desired, '+'), (&st.pose, 'o')] {
        if let Some((i, j)) = cell(p[0], p[1]) {
            grid[j][i] = c;
        }
    }
    let mut out = String::from("\x1b[H\x1b[2J");
    out.push_str(&format!(
        "{} — t = {:6.2} s  reach {}/{}  state {}  error {:6.2} {unit}  assist {:5.2}  scale {:.2}\n",
        s.name,
        t,
        movement + 1,
        s.targets.len(),
        state_name(st.state),
        st.target_error * show,
        st.assistance,
        st.scale
    ));
    out.push('+');
    out.push_str(&"-".repeat(w));
    out.push_str("+\n");
    for row in grid {
        out.push('|');
        out.extend(row);
        out.push_str("|\n");
    }
    out.push('+');
    out.push_str(&"-".repeat(w));
    out.push_str(&format!(
        "+\n  o end effector   + nominal path   T target   . other targets   ({done} done)\n"
    ));
    print!("{out}");
    std::io::stdout().flush().ok();
}
