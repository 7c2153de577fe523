//! The low level against an ideal kinematic "plant" (exact encoder counts of a known pose):
//! state machine, watchdog, faults, forward kinematics and tension bounds.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_controller::low::{
    Command, Config, Fault, Hold, Input, LowLevel, Request, Saturation, State, StopConfig,
};
use cdpr_core::CableRobot;
use cdpr_core::planar::{SOPHIA4_EXITS, Sophia4};
use cdpr_core::shao::{ShaoExo, ShaoParams};
use cdpr_core::solve::{Bounds, Objective};
use nalgebra::{SVector, Vector2};
use proptest::prelude::*;

#[path = "../../../tests/common/seed.rs"]
mod seed;

const LPC: f64 = 2.0 * std::f64::consts::PI * 0.016 / 4000.0;

fn sophia4() -> Sophia4 {
    Sophia4::new(SOPHIA4_EXITS, 0.8, 0.0).unwrap()
}

fn config() -> Config<2, 4> {
    Config {
        dt: 1e-3,
        bounds: Bounds::uniform(5.0, 87.0).unwrap(),
        drum_radius: 0.016,
        length_per_count: LPC,
        cable_compliance: 0.0,
        home: SVector::<f64, 2>::zeros(),
        watchdog_periods: 3,
        stale_encoder_periods: 5,
        max_encoder_step: 400,
        workspace_min: SVector::<f64, 2>::new(-0.25, -0.2),
        workspace_max: SVector::<f64, 2>::new(0.25, 0.2),
        workspace_margin: 0.03,
        max_speed: 2.0,
        velocity_cutoff_hz: 30.0,
        fk_iterations: 4,
        fk_tolerance: 1e-4,
        gravity_compensation: true,
        saturation: Saturation::ScaleAssistance,
        objective: Objective::MinNorm,
        axial_force_limit: f64::INFINITY,
        stop: StopConfig {
            damping: 60.0,
            stiffness: 600.0,
            rest_speed: 0.005,
            ramp_time: 0.2,
            max_wrench: 40.0,
        },
    }
}

/// Encoder counts of an ideal plant at pose `q`, with zero counts at the home pose.
fn counts(r: &Sophia4, q: Vector2<f64>) -> [i64; 4] {
    let l = r.kinematics(&q).unwrap().lengths;
    let l0 = r.kinematics(&SVector::<f64, 2>::zeros()).unwrap().lengths;
    std::array::from_fn(|i| ((l[i] - l0[i]) / LPC).round() as i64)
}

struct Rig {
    robot: Sophia4,
    low: LowLevel<Sophia4, 2, 4>,
    enc_seq: u32,
    cmd_seq: u32,
    at: Vector2<f64>,
}

impl Rig {
    fn new() -> Self {
        let robot = sophia4();
        let mut r = Rig {
            robot,
            low: LowLevel::new(robot, config()),
            enc_seq: 0,
            cmd_seq: 0,
            at: Vector2::zeros(),
        };
        let out = r.step(
            Vector2::zeros(),
            Vector2::zeros(),
            Request::Arm,
            false,
            true,
        );
        assert_eq!(out.state, State::Armed);
        r
    }

    /// Armed at home, with the saturation policy `sat`.
    fn armed_with(sat: Saturation) -> Self {
        let robot = sophia4();
        let mut cfg = config();
        cfg.saturation = sat;
        let mut r = Rig {
            robot,
            low: LowLevel::new(robot, cfg),
            enc_seq: 0,
            cmd_seq: 0,
            at: Vector2::zeros(),
        };
        r.step(
            Vector2::zeros(),
            Vector2::zeros(),
            Request::Arm,
            false,
            true,
        );
        r
    }

    fn step(
        &mut self,
        q: Vector2<f64>,
        wrench: Vector2<f64>,
        request: Request,
        estop: bool,
        fresh: bool,
    ) -> cdpr_controller::low::Output<2, 4> {
        self.enc_seq += 1;
        if fresh {
            self.cmd_seq += 1;
        }
        let input = Input {
            encoder_counts: counts(&self.robot, q),
            encoder_seq: self.enc_seq,
            command: Command {
                seq: self.cmd_seq,
                wrench,
            },
            estop,
            request,
        };
        let out = self.low.step(&input);
        self.at = q;
        let b = self.low.config().bounds;
        for i in 0..4 {
            assert!(
                out.tensions[i] >= b.min[i] && out.tensions[i] <= b.max[i],
                "tension {i} out of bounds: {}",
                out.tensions[i]
            );
        }
        out
    }

    /// One period on the raw encoder counts `c` (a fresh reading, the command of seq 99).
    fn step_counts(&mut self, c: [i64; 4]) -> cdpr_controller::low::Output<2, 4> {
        self.enc_seq += 1;
        self.low.step(&Input {
            encoder_counts: c,
            encoder_seq: self.enc_seq,
            command: Command {
                seq: 99,
                wrench: Vector2::zeros(),
            },
            estop: false,
            request: Request::None,
        })
    }

    /// Moves the ideal plant to `q` at 0.1 m/s, one 1 ms period at a time.
    fn walk_to(&mut self, q: Vector2<f64>) -> cdpr_controller::low::Output<2, 4> {
        let from = self.at;
        let n = (((q - from).norm() / 1e-4).ceil() as usize).max(1);
        let mut out = None;
        for k in 1..=n {
            out = Some(self.step(
                from + (q - from) * (k as f64 / n as f64),
                Vector2::zeros(),
                Request::None,
                false,
                true,
            ));
        }
        out.unwrap()
    }
}

#[test]
fn arms_runs_and_holds_safe_on_watchdog_within_3_periods() {
    let mut rig = Rig::new();
    let q = Vector2::new(0.0, 0.0);
    let out = rig.step(q, Vector2::new(3.0, 0.0), Request::None, false, true);
    assert_eq!(out.state, State::Running);
    assert!(
        (out.exerted - Vector2::new(3.0, 0.0)).norm() < 1e-6,
        "exerted {}",
        out.exerted
    );
    // The high level stops: SafeHold within 3 periods.
    let mut periods = 0;
    loop {
        periods += 1;
        let out = rig.step(q, Vector2::new(3.0, 0.0), Request::None, false, false);
        if out.state == State::SafeHold {
            assert_eq!(out.fault, Some(Fault::Watchdog));
            assert!(
                out.exerted.norm() < 1e-6,
                "SafeHold exerts no force: {}",
                out.exerted
            );
            assert!(out.transition.is_some());
            break;
        }
        assert!(periods < 3, "not in SafeHold after {periods} periods");
    }
    assert!(periods <= 3);
    // The heartbeat returns: Running again.
    let out = rig.step(q, Vector2::new(1.0, 0.0), Request::None, false, true);
    assert_eq!(out.state, State::Running);
}

#[test]
fn faults_latch_until_reset() {
    let mut rig = Rig::new();
    let q = Vector2::new(0.05, 0.02);
    assert_eq!(rig.walk_to(q).state, State::Running);
    let out = rig.step(q, Vector2::zeros(), Request::None, true, true);
    assert_eq!(out.state, State::Fault);
    assert_eq!(out.fault, Some(Fault::EmergencyStop));
    assert!(
        out.motors_enabled,
        "the protective stop holds with the motors on"
    );
    assert!(
        matches!(out.hold, Hold::Brake | Hold::Pose),
        "{:?}",
        out.hold
    );
    // At rest the stop holds the pose: no net force on a flat table.
    let mut out = out;
    for _ in 0..300 {
        out = rig.step(q, Vector2::zeros(), Request::None, true, true);
    }
    assert_eq!(out.hold, Hold::Pose);
    assert!(out.exerted.norm() < 0.05, "exerted {}", out.exerted);
    // E-stop released, commands keep coming: still latched.
    let out = rig.step(q, Vector2::zeros(), Request::None, false, true);
    assert_eq!(out.state, State::Fault);
    let out = rig.step(q, Vector2::zeros(), Request::Reset, false, true);
    assert_eq!(out.state, State::Idle);
    assert!(!out.motors_enabled);
}

#[test]
fn encoder_jump_stale_encoders_and_nan_commands_fault() {
    // At rest, a jump leaves the stop nothing to brake: on a level table the load-holding
    // tensions hold the handle by themselves, so the stop holds without feedback at once.
    let mut rig = Rig::new();
    let q = Vector2::new(0.0, 0.0);
    rig.step(q, Vector2::zeros(), Request::None, false, true);
    let mut c = counts(&rig.robot, q);
    c[2] += 1000;
    let out = rig.step_counts(c);
    assert_eq!(out.fault, Some(Fault::EncoderJump { cable: 2 }));
    assert_eq!(
        out.hold,
        Hold::Open,
        "at rest on a stable device: the open hold"
    );
    assert!(rig.low.open_hold_stable(&q));

    // Moving at 0.1 m/s (20 times the rest speed) when one encoder jumps.
    let mut rig = Rig::new();
    rig.walk_to(Vector2::new(1e-3, 0.0));
    let mut c = counts(&rig.robot, Vector2::new(1.1e-3, 0.0));
    c[2] += 1000;
    let out = rig.step_counts(c);
    assert_eq!(out.fault, Some(Fault::EncoderJump { cable: 2 }));
    assert_eq!(
        out.hold,
        Hold::Brake,
        "one jumping encoder: the stop brakes on the others"
    );
    // A second encoder jumps: nothing left to trust, the stop opens.
    c[0] += 1000;
    let out = rig.step_counts(c);
    assert_eq!(
        out.fault,
        Some(Fault::EncoderJump { cable: 2 }),
        "the first fault stays"
    );
    assert_eq!(out.hold, Hold::Open);

    let mut rig = Rig::new();
    rig.step(q, Vector2::zeros(), Request::None, false, true);
    let out = rig.step(q, Vector2::new(f64::NAN, 0.0), Request::None, false, true);
    assert_eq!(out.fault, Some(Fault::NonFiniteCommand));
    assert!(
        matches!(out.hold, Hold::Brake | Hold::Pose),
        "{:?}",
        out.hold
    );
    assert!(out.tensions.iter().all(|t| t.is_finite()));

    let mut rig = Rig::new();
    rig.step(q, Vector2::zeros(), Request::None, false, true);
    let input = Input {
        encoder_counts: counts(&rig.robot, q),
        encoder_seq: rig.enc_seq,
        command: Command {
            seq: 1000,
            wrench: Vector2::zeros(),
        },
        estop: false,
        request: Request::None,
    };
    // The same encoder sequence number again and again: the first repeat is one silent
    // period, and the fault latches at exactly `stale_encoder_periods` of them, not before.
    let periods = rig.low.config().stale_encoder_periods;
    assert!(periods > 1, "the check needs periods before the fault");
    let mut last = None;
    for k in 1..=periods {
        let mut i = input;
        i.command.seq += k;
        let out = rig.low.step(&i);
        if k < periods {
            assert_eq!(
                (out.state, out.fault),
                (State::Running, None),
                "{k} stale period(s) of {periods}"
            );
            last = Some(out.tensions);
        } else {
            assert_eq!(
                (out.state, out.fault),
                (State::Fault, Some(Fault::StaleEncoders)),
                "after {periods} stale periods"
            );
            assert!(out.transition.is_some());
            // Sensing has failed: the stop starts from the last valid tensions and ramps
            // (no step to f_min), within the bounds.
            let cfg = rig.low.config();
            assert_eq!(out.hold, Hold::Open);
            let (lo, hi) = (cfg.bounds.min, cfg.bounds.max);
            let ramp = (hi - lo).max() * cfg.dt / cfg.stop.ramp_time;
            let step = (out.tensions - last.unwrap()).amax();
            assert!(
                step <= ramp + 1e-9,
                "a step of {step} N (ramp {ramp} N/period)"
            );
            for ((t, l), h) in out.tensions.iter().zip(lo.iter()).zip(hi.iter()) {
                assert!(*t >= *l && *t <= *h, "{t} outside [{l}, {h}]");
            }
        }
    }
}

#[test]
fn leaving_the_workspace_faults() {
    let mut rig = Rig::new();
    let mut q = Vector2::new(0.0, 0.0);
    let mut last = None;
    for _ in 0..400 {
        q.x += 0.001;
        let out = rig.step(q, Vector2::zeros(), Request::None, false, true);
        if out.state == State::Fault {
            last = out.fault;
            break;
        }
    }
    assert_eq!(last, Some(Fault::Workspace { coordinate: 0 }));
    assert!(q.x > 0.28 - 1e-9 && q.x < 0.29, "faulted at x = {}", q.x);
}

#[test]
fn force_scaling_keeps_direction_when_fmax_is_not_enough() {
    let mut rig = Rig::new();
    let q = Vector2::new(0.0, 0.1);
    rig.walk_to(q);
    let want = Vector2::new(0.0, 400.0);
    let out = rig.step(q, want, Request::None, false, true);
    assert_eq!(out.state, State::Running);
    assert!(out.scale < 1.0 && out.scale > 0.0, "scale {}", out.scale);
    let angle = (out.exerted.x).atan2(out.exerted.y).abs();
    assert!(angle < 1e-6, "direction error {angle} rad");
    assert!(
        (out.tensions.max() - 87.0).abs() < 1e-9,
        "the most loaded cable sits at f_max"
    );
}

#[test]
fn the_stop_brakes_a_moving_device_then_holds_the_pose_it_reached() {
    let mut rig = Rig::new();
    let mut q = Vector2::new(0.0, 0.0);
    let v = Vector2::new(0.1, 0.0);
    // Running, moving at 0.1 m/s along x.
    for _ in 0..200 {
        q += v * 1e-3;
        rig.step(q, Vector2::zeros(), Request::None, false, true);
    }
    // The high level goes silent: SafeHold brakes against the motion (the ideal plant keeps
    // moving: the brake must push back, D·v capped at max_wrench).
    let stop = rig.low.config().stop;
    let mut braked = None;
    for k in 0..60 {
        q += v * 1e-3;
        let out = rig.step(q, Vector2::zeros(), Request::None, false, false);
        if k > 40 {
            assert_eq!(out.state, State::SafeHold);
            assert_eq!(out.hold, Hold::Brake);
            braked = Some(out);
        }
    }
    let out = braked.unwrap();
    let want = -(v * stop.damping);
    assert!(
        (out.exerted - want).norm() < 0.05 * want.norm(),
        "brake {} vs -D·v = {want}",
        out.exerted
    );
    // The device comes to rest: the pose is held; pushed 2 mm away, it pulls back with K.
    for _ in 0..300 {
        rig.step(q, Vector2::zeros(), Request::None, false, false);
    }
    let held = rig.step(q, Vector2::zeros(), Request::None, false, false);
    assert_eq!(held.hold, Hold::Pose);
    let off = Vector2::new(0.0, 0.002);
    let mut out = held;
    for _ in 0..300 {
        out = rig.step(q + off, Vector2::zeros(), Request::None, false, false);
    }
    let pull = -(off * stop.stiffness);
    assert!(
        (out.exerted - pull).norm() < 0.05 * pull.norm() + 0.02,
        "hold {} vs -K·e = {pull}",
        out.exerted
    );
}

#[test]
fn failed_sensing_holds_the_last_tensions_ramps_to_the_load_and_feeds_nothing_back() {
    // Stale readings: the encoder sequence stops (5 periods, see `config`).
    let mut rig = Rig::new();
    let q = Vector2::new(0.05, 0.02);
    rig.walk_to(q);
    // Assisting with 8 N along x.
    let mut last = None;
    for _ in 0..50 {
        last = Some(rig.step(q, Vector2::new(8.0, 0.0), Request::None, false, true));
    }
    let (before, estimate) = last.map(|o| (o.tensions, o.pose)).unwrap();
    // The readings stop refreshing: after `stale_encoder_periods` the fault latches, and the
    // stop still commands the last tensions commanded with valid sensing.
    let mut input = Input {
        encoder_counts: counts(&rig.robot, q),
        encoder_seq: rig.enc_seq,
        command: Command {
            seq: 10_000,
            wrench: Vector2::new(8.0, 0.0),
        },
        estop: false,
        request: Request::None,
    };
    let mut out = rig.low.step(&input);
    let mut last_valid = out.tensions;
    while out.state == State::Running {
        last_valid = out.tensions;
        input.command.seq += 1;
        out = rig.low.step(&input);
    }
    assert_eq!(out.fault, Some(Fault::StaleEncoders));
    assert_eq!(out.hold, Hold::Open);
    assert!(
        (out.tensions - last_valid).norm() < 1e-9,
        "{} vs {last_valid}",
        out.tensions
    );
    assert!(
        (last_valid - before).norm() < 1.0,
        "assisting as before: {last_valid} vs {before}"
    );
    // Ramp to the load-holding distribution (a flat table: the zero wrench), whatever the
    // encoders say now (a device moved 3 cm away reads the same tensions).
    let ramp = rig.low.config().stop.ramp_time;
    let steps = (ramp / 1e-3).round() as u32 + 5;
    let mut outs = Vec::new();
    for k in 0..steps {
        rig.enc_seq += 1;
        input.encoder_seq = rig.enc_seq;
        input.command.seq += 1;
        input.encoder_counts = counts(
            &rig.robot,
            q + Vector2::new(0.03 * k as f64 / steps as f64, 0.0),
        );
        outs.push(rig.low.step(&input));
    }
    for w in outs.windows(2) {
        let (a, b) = (w[0].tensions, w[1].tensions);
        assert!(
            (b - a).norm() < 1.5 * (before.norm() + 1.0) * 1e-3 / ramp,
            "a smooth ramp"
        );
    }
    let end = outs.last().unwrap();
    assert_eq!(end.hold, Hold::Open);
    assert!(
        end.exerted.norm() < 1e-6,
        "holds the load only: {}",
        end.exerted
    );
    assert!(
        (end.pose - estimate).norm() < 1e-9,
        "the pose estimate is the last valid one"
    );
}

#[test]
fn a_braking_stop_opens_when_its_sensing_fails() {
    let mut rig = Rig::new();
    let q = Vector2::new(0.0, 0.05);
    rig.walk_to(q);
    let out = rig.step(q, Vector2::zeros(), Request::None, true, true);
    assert_eq!(out.fault, Some(Fault::EmergencyStop));
    assert_ne!(out.hold, Hold::Open);
    // The encoders stop refreshing: the stop stops feeding them back.
    let input = Input {
        encoder_counts: counts(&rig.robot, q),
        encoder_seq: rig.enc_seq,
        command: Command {
            seq: 1,
            wrench: Vector2::zeros(),
        },
        estop: true,
        request: Request::None,
    };
    let mut hold = out.hold;
    for k in 0..10 {
        let mut i = input;
        i.command.seq += k;
        let out = rig.low.step(&i);
        assert_eq!(
            out.fault,
            Some(Fault::EmergencyStop),
            "the first fault stays latched"
        );
        hold = out.hold;
    }
    assert_eq!(hold, Hold::Open);
}

#[test]
fn the_papers_scaling_and_clamping_are_options() {
    let q = Vector2::new(0.0, 0.1);
    let want = Vector2::new(0.0, 400.0);
    let mut outs = Vec::new();
    for sat in [
        Saturation::ScaleAssistance,
        Saturation::ScaleAll,
        Saturation::Clamp,
    ] {
        let mut rig = Rig::armed_with(sat);
        rig.walk_to(q);
        let out = rig.step(q, want, Request::None, false, true);
        assert_eq!(out.state, State::Running, "{sat:?}: {:?}", out.fault);
        assert!(
            (out.tensions.max() - 87.0).abs() < 1e-9,
            "{sat:?}: a cable at f_max"
        );
        outs.push(out);
    }
    // Both scalings keep the direction; the default exerts more (its f_max is in the
    // distribution, the paper's scales a solution that ignored it).
    for o in &outs[..2] {
        assert!(o.exerted.x.abs() < 1e-6 * o.exerted.norm(), "{}", o.exerted);
        assert!(o.scale > 0.0 && o.scale < 1.0);
    }
    assert!(outs[0].exerted.y >= outs[1].exerted.y - 1e-9);
    // Clamping does not scale.
    assert_eq!(outs[2].scale, 1.0);
}

proptest! {
    #![proptest_config(seed::config(200))]
    /// Forward kinematics recovers the pose to within the encoder resolution.
    #[test]
    fn forward_kinematics_tracks_a_moving_pose(x in -0.2..0.2f64, y in -0.15..0.15f64) {
        let mut rig = Rig::new();
        // Walk from home to (x, y) in small steps, as a hand would.
        let steps = 200;
        let mut out = None;
        for k in 1..=steps {
            let q = Vector2::new(x, y) * (k as f64 / steps as f64);
            out = Some(rig.step(q, Vector2::zeros(), Request::None, false, true));
        }
        let out = out.unwrap();
        prop_assert_eq!(out.state, State::Running);
        prop_assert!((out.pose - Vector2::new(x, y)).norm() < 5.0 * LPC, "pose error {}", (out.pose - Vector2::new(x, y)).norm());
    }
}

#[test]
fn shoulder_forward_kinematics_converges() {
    let robot = ShaoExo::new(ShaoParams::config_i()).unwrap();
    let lpc = 1e-6;
    let home = SVector::<f64, 3>::new(0.2, 0.3, 0.0);
    let cfg = Config {
        dt: 1e-3,
        bounds: Bounds::uniform(0.0, 100.0).unwrap(),
        drum_radius: 0.015,
        length_per_count: lpc,
        cable_compliance: 0.0,
        home,
        watchdog_periods: 3,
        stale_encoder_periods: 5,
        max_encoder_step: 100_000,
        workspace_min: SVector::repeat(-2.0),
        workspace_max: SVector::repeat(2.0),
        workspace_margin: 0.0,
        max_speed: 100.0,
        velocity_cutoff_hz: 30.0,
        fk_iterations: 10,
        fk_tolerance: 1e-5,
        gravity_compensation: true,
        saturation: Saturation::ScaleAssistance,
        objective: Objective::MinNorm,
        axial_force_limit: f64::INFINITY,
        stop: StopConfig {
            damping: 60.0,
            stiffness: 600.0,
            rest_speed: 0.005,
            ramp_time: 0.2,
            max_wrench: 40.0,
        },
    };
    let mut low = LowLevel::new(robot, cfg);
    let l0 = robot.kinematics(&home).unwrap().lengths;
    let enc = |q: &SVector<f64, 3>| -> [i64; 4] {
        let l = robot.kinematics(q).unwrap().lengths;
        std::array::from_fn(|i| ((l[i] - l0[i]) / lpc).round() as i64)
    };
    let mut seq = 0;
    let mut input = Input {
        encoder_counts: enc(&home),
        encoder_seq: 0,
        command: Command {
            seq: 0,
            wrench: SVector::zeros(),
        },
        estop: false,
        request: Request::Arm,
    };
    assert_eq!(low.step(&input).state, State::Armed);
    input.request = Request::None;
    let goal = SVector::<f64, 3>::new(0.5, 0.8, 0.1);
    let mut out = None;
    for k in 1..=300 {
        seq += 1;
        let q = home + (goal - home) * (k as f64 / 300.0);
        input.encoder_counts = enc(&q);
        input.encoder_seq = seq;
        input.command.seq = seq;
        out = Some(low.step(&input));
    }
    let out = out.unwrap();
    assert_eq!(out.state, State::Running, "{:?}", out.fault);
    assert!(
        (out.pose - goal).norm() < 1e-4,
        "pose error {}",
        (out.pose - goal).norm()
    );
}

/// Between the first cable of the unbounded distribution at f_max and the end of the bounded
/// distribution's feasibility, the paper's options scale (or clamp) the unbounded solution and
/// the default redistributes: the band where the two methods differ.
#[test]
fn the_papers_scaling_starts_at_the_first_saturated_cable() {
    use cdpr_core::solve::solve;
    let open = Bounds {
        min: SVector::repeat(5.0),
        max: SVector::repeat(f64::INFINITY),
    };
    let bounded = Bounds::uniform(5.0, 87.0).unwrap();
    // A pose and the smallest load along a direction whose unbounded solution is 5 % past
    // f_max while a bounded distribution still exists (a pull toward one frame corner).
    let (q, want) = [
        (0.1, 0.1),
        (-0.1, 0.1),
        (0.15, 0.0),
        (0.0, 0.1),
        (0.1, -0.1),
    ]
    .into_iter()
    .flat_map(|(x, y)| (0..16).map(move |a| (Vector2::new(x, y), a)))
    .find_map(|(q, a)| {
        let w = sophia4().kinematics(&q).unwrap().structure;
        let angle = (a as f64 * 22.5).to_radians();
        let d = Vector2::new(angle.cos(), angle.sin());
        (1..1000)
            .map(|k| d * k as f64)
            .find(|f| {
                let o = solve(&w, f, &open, Objective::MinNorm).unwrap().tensions;
                o.max() > 1.05 * 87.0 && solve(&w, f, &bounded, Objective::MinNorm).is_ok()
            })
            .map(|f| (q, f))
    })
    .expect("a load in the band");
    for sat in [
        Saturation::ScaleAssistance,
        Saturation::ScaleAll,
        Saturation::Clamp,
    ] {
        let mut rig = Rig::armed_with(sat);
        rig.walk_to(q);
        let out = rig.step(q, want, Request::None, false, true);
        assert_eq!(out.state, State::Running, "{sat:?}: {:?}", out.fault);
        // The distribution at the low level's own estimate of the pose.
        let w = sophia4().kinematics(&out.pose).unwrap().structure;
        let f = solve(&w, &out.requested, &open, Objective::MinNorm)
            .unwrap()
            .tensions;
        let b = solve(&w, &out.requested, &bounded, Objective::MinNorm)
            .unwrap()
            .tensions;
        let close = |a: &SVector<f64, 4>, e: &SVector<f64, 4>| (a - e).amax() < 1e-6;
        match sat {
            Saturation::ScaleAssistance => {
                assert_eq!(out.scale, 1.0, "the default exerts the whole request");
                assert!(close(&out.tensions, &b), "{} vs {b}", out.tensions);
            }
            Saturation::ScaleAll => {
                let s = 87.0 / f.max();
                assert!((out.scale - s).abs() < 1e-9, "scale {} vs {s}", out.scale);
                let e = f.map(|t| (t * s).max(5.0));
                assert!(close(&out.tensions, &e), "{} vs {e}", out.tensions);
            }
            Saturation::Clamp => {
                assert_eq!(out.scale, 1.0);
                let e = f.map(|t| t.min(87.0));
                assert!(close(&out.tensions, &e), "{} vs {e}", out.tensions);
            }
        }
    }
}

/// The codes of status messages and logs are the controller's own, one per kind, and name
/// back to what they code.
#[test]
fn fault_state_and_hold_codes_round_trip() {
    use cdpr_core::solve::SolveError;
    let faults = [
        (Fault::EmergencyStop, "emergency-stop"),
        (Fault::StaleEncoders, "stale-encoders"),
        (Fault::EncoderJump { cable: 2 }, "encoder-jump"),
        (Fault::NonFiniteCommand, "non-finite-command"),
        (Fault::Kinematics { residual: 0.1 }, "kinematics"),
        (Fault::Workspace { coordinate: 1 }, "workspace"),
        (Fault::Overspeed, "overspeed"),
        (
            Fault::Distribution(SolveError::RankDeficient),
            "distribution",
        ),
        (Fault::TensionBounds { cable: 0 }, "tension-bounds"),
        (Fault::Watchdog, "watchdog"),
    ];
    let mut codes: Vec<u8> = faults.iter().map(|(f, _)| f.code()).collect();
    for (f, name) in &faults {
        assert_eq!(Fault::code_name(f.code()), *name, "{f:?}");
    }
    codes.sort_unstable();
    codes.dedup();
    assert_eq!(codes, (1..=10).collect::<Vec<u8>>());
    assert_eq!(Fault::code_name(0), "none");
    assert_eq!(Fault::code_name(11), "unknown");
    for s in [
        State::Idle,
        State::Armed,
        State::Running,
        State::SafeHold,
        State::Fault,
    ] {
        assert_eq!(State::from_code(s.code()), Some(s));
    }
    assert_eq!(State::from_code(5), None);
    for h in [Hold::None, Hold::Brake, Hold::Pose, Hold::Open] {
        assert_eq!(Hold::from_code(h.code()), Some(h));
    }
    assert_eq!(Hold::from_code(4), None);
}
