//! The shoulder exoskeleton at and through its home pose (α = 0, where (α, β, γ) has its
//! coordinate singularity): closed loop on Shao's configurations I and II, forward → inverse
//! kinematics round trips, and the arm-force (LAFI) limit.
//!
//! `cargo test --test shoulder_home -- --nocapture` prints the figures.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_controller::low::{
    Command, Config, Input, LowLevel, Request, Saturation, State, StopConfig,
};
use cdpr_core::CableRobot;
use cdpr_core::shao::{ShaoExo, ShaoParams, ee_rotation, exp_rotation, geodesic_angle};
use cdpr_core::solve::{Bounds, Objective};
use cdpr_device::device::Model;
use cdpr_device::scenario::Scenario;
use cdpr_hil::rig::{AnyRig, Assist, LowOverrides};
use nalgebra::{SVector, Vector3};
use proptest::prelude::*;

fn scenario(name: &str) -> Scenario {
    Scenario::load(format!(
        "{}/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn q3(v: &[f64]) -> SVector<f64, 3> {
    SVector::<f64, 3>::from_iterator(v.iter().copied())
}

/// Figures of one configuration's run.
struct HomeRun {
    worst_final_deg: f64,
    worst_estimate_deg: f64,
    reaches: usize,
    through_zero: usize,
    peak_tension: f64,
    peak_axial: f64,
}

/// Runs the scenario's exercise with the adaptive controller and checks, at every step, that
/// the controller runs, the tensions are in bounds and the estimate's geodesic error is below
/// 0.1°; at the end of every dwell, that the arm is within 1° of the target.
fn home_run(name: &str) -> HomeRun {
    let s = scenario(name);
    let Model::Shao(exo) = s.device.model else {
        panic!("{name} is not a shoulder scenario")
    };
    let mut rig = AnyRig::new(&s, Assist::Adaptive).unwrap();
    let lo = s.device.tension.f_min.max(s.pretension);
    let hi = s.device.tension.f_max;
    let per_reach = ((s.patient.reach_time + s.patient.dwell) * 1000.0).round() as usize;
    let mut out = HomeRun {
        worst_final_deg: 0.0,
        worst_estimate_deg: 0.0,
        reaches: 0,
        through_zero: 0,
        peak_tension: 0.0,
        peak_axial: 0.0,
    };
    for (m, t) in s.targets.iter().enumerate() {
        rig.set_target(t);
        let mut min_alpha = f64::INFINITY;
        let mut last = None;
        for _ in 0..per_reach {
            let p = rig.step().unwrap();
            assert_eq!(p.state, State::Running, "{name} reach {m}: {:?}", p.fault);
            for f in &p.tensions {
                assert!(
                    *f >= lo - 1e-9 && *f <= hi + 1e-9,
                    "{name} reach {m}: tension {f} outside [{lo}, {hi}]"
                );
                out.peak_tension = out.peak_tension.max(*f);
            }
            let est = geodesic_angle(&q3(&p.pose), &q3(&p.true_pose)).to_degrees();
            assert!(
                est < 0.1,
                "{name} reach {m} at t = {:.3} s: estimate {est:.4}° from the truth",
                p.t
            );
            out.worst_estimate_deg = out.worst_estimate_deg.max(est);
            // The arm's angle from home: α, whatever β does.
            let home = geodesic_angle(&SVector::zeros(), &q3(&p.true_pose));
            min_alpha = min_alpha.min(home);
            out.peak_axial = out.peak_axial.max(p.axial_force.unwrap_or(0.0));
            last = Some(p);
        }
        let p = last.unwrap();
        let err = geodesic_angle(&q3(t), &q3(&p.true_pose)).to_degrees();
        assert!(
            err < 1.0,
            "{name} reach {m} to {t:?}: final error {err:.3}°"
        );
        out.worst_final_deg = out.worst_final_deg.max(err);
        out.reaches += 1;
        if min_alpha < 0.5f64.to_radians() {
            out.through_zero += 1;
        }
    }
    let _ = exo;
    out
}

#[test]
fn shao_configurations_reach_out_of_and_across_the_home_pose() {
    for (name, config) in [
        ("shoulder-home-config1", "I"),
        ("shoulder-home-config2", "II"),
    ] {
        let r = home_run(name);
        println!(
            "config {config}: {} reaches, {} of them within 0.5° of α = 0; worst final error {:.3}°, worst estimate error {:.4}°, peak tension {:.2} N, peak arm force {:.2} N",
            r.reaches,
            r.through_zero,
            r.worst_final_deg,
            r.worst_estimate_deg,
            r.peak_tension,
            r.peak_axial
        );
        assert_eq!(r.reaches, 28);
        assert_eq!(
            r.through_zero, r.reaches,
            "every reach starts, ends or passes at α = 0"
        );
    }
}

/// The default tension objective of the shoulder is Shao's minimum tension sum (eq 14).
#[test]
fn the_shoulders_default_objective_is_the_minimum_tension_sum() {
    for name in ["shoulder-home-config1", "shoulder-home-config2"] {
        let s = scenario(name);
        assert_eq!(s.device.control.objective, Objective::MinSum);
        let cfg = cdpr_hil::rig::low_config::<3, 4>(&s, 1000.0).unwrap();
        assert_eq!(cfg.objective, Objective::MinSum);
    }
}

fn config_one() -> ShaoExo {
    ShaoExo::new(ShaoParams::config_i()).unwrap()
}

/// The low level of an ideal plant with 1 µm encoders, armed at `home`.
fn shoulder_low(robot: ShaoExo, home: SVector<f64, 3>) -> LowLevel<ShaoExo, 3, 4> {
    let cfg = Config {
        dt: 1e-3,
        bounds: Bounds::uniform(0.5, 100.0).unwrap(),
        drum_radius: 0.015,
        length_per_count: 1e-6,
        cable_compliance: 0.0,
        home,
        watchdog_periods: 3,
        stale_encoder_periods: 5,
        max_encoder_step: 100_000,
        workspace_min: SVector::<f64, 3>::new(-2.0, -4.0, -2.0),
        workspace_max: SVector::<f64, 3>::new(2.0, 4.0, 2.0),
        workspace_margin: 0.0,
        max_speed: 100.0,
        velocity_cutoff_hz: 30.0,
        fk_iterations: 6,
        fk_tolerance: 1e-5,
        gravity_compensation: true,
        saturation: Saturation::ScaleAssistance,
        objective: Objective::MinSum,
        axial_force_limit: f64::INFINITY,
        stop: StopConfig {
            damping: 2.0,
            stiffness: 8.0,
            rest_speed: 0.02,
            ramp_time: 0.2,
            max_wrench: 2.0,
        },
    };
    LowLevel::new(robot, cfg)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Forward kinematics of the inverse kinematics gives the pose back, geodesically, along
    /// paths that run through α = 0 or pass it at up to 0.2° (the encoders quantise to 1 µm).
    #[test]
    fn forward_kinematics_inverts_the_inverse_through_and_near_home(
        swing in 5.0..40.0f64,
        direction in -180.0..180.0f64,
        miss in 0.0..0.2f64,
        twist in -10.0..10.0f64,
    ) {
        let robot = config_one();
        let rb = robot.base_rotation();
        // A straight swing (a geodesic) from `swing`° on one side of home to `swing`° on the
        // other, offset sideways by `miss`°: through α = 0 when miss = 0.
        let d = direction.to_radians();
        let axis = rb * Vector3::new(0.0, d.cos(), d.sin());
        let side = rb * Vector3::new(0.0, -d.sin(), d.cos());
        let twist_axis = rb * Vector3::x();
        let pose_at = |s: f64| -> SVector<f64, 3> {
            let w = axis * (swing.to_radians() * s) + side * miss.to_radians()
                + twist_axis * (twist.to_radians() * s.abs() * 0.1);
            let r = rb.transpose() * exp_rotation(&w) * rb;
            let p = cdpr_core::shao::pose_from_rotation(&r, &[0.0, 0.0, 0.0]);
            SVector::from(p)
        };
        let start = pose_at(-1.0);
        let mut low = shoulder_low(robot, start);
        let l0 = robot.kinematics(&start).unwrap().lengths;
        let enc = |q: &SVector<f64, 3>| -> [i64; 4] {
            let l = robot.kinematics(q).unwrap().lengths;
            std::array::from_fn(|i| ((l[i] - l0[i]) / 1e-6).round() as i64)
        };
        let mut input = Input {
            encoder_counts: enc(&start),
            encoder_seq: 0,
            command: Command { seq: 0, wrench: SVector::zeros() },
            estop: false,
            request: Request::Arm,
        };
        prop_assert_eq!(low.step(&input).state, State::Armed);
        input.request = Request::None;
        let steps = 400;
        let mut worst: f64 = 0.0;
        for k in 1..=steps {
            let q = pose_at(-1.0 + 2.0 * k as f64 / steps as f64);
            input.encoder_counts = enc(&q);
            input.encoder_seq = k;
            input.command.seq = k;
            let out = low.step(&input);
            prop_assert_eq!(out.state, State::Running, "{:?} at step {}", out.fault, k);
            let e = geodesic_angle(&out.pose, &q);
            worst = worst.max(e);
        }
        // 1 µm on ~1 m cables: about 1e-6 rad; a generous 1e-4 rad (0.006°).
        prop_assert!(worst < 1e-4, "worst geodesic error {:.2e} rad", worst);
    }

    /// The chart is exact: `retract(q, difference(q, p))` is `p` (the same rotation), for
    /// any pair, α = 0 included.
    #[test]
    fn the_shoulders_chart_round_trips(
        a in prop_oneof![Just(0.0), -1.2..1.2f64], b in -3.1..3.1f64, c in -1.0..1.0f64,
        x in prop_oneof![Just(0.0), -1.2..1.2f64], y in -3.1..3.1f64, z in -1.0..1.0f64,
    ) {
        let robot = config_one();
        let (q, p) = (SVector::<f64, 3>::new(a, b, c), SVector::<f64, 3>::new(x, y, z));
        let d = robot.difference(&q, &p).unwrap();
        let back = robot.retract(&q, &d).unwrap();
        let e = (ee_rotation(back[0], back[1], back[2]) - ee_rotation(p[0], p[1], p[2])).norm();
        prop_assert!(e < 1e-9, "{back} vs {p}: {e:.2e}");
        prop_assert!(back.iter().all(|v| v.abs() <= std::f64::consts::PI + 1e-12));
    }
}

/// LAFI (Shao's eq 12, the force the cables press along the arm) is computed every period and
/// kept within the device file's limit: an assistance pushed far beyond it is scaled down, and
/// the status says so.
#[test]
fn the_arm_force_limit_scales_the_assistance_down_and_says_so() {
    let s = scenario("shoulder-home-config1");
    let limit = s
        .device
        .control
        .arm_force_limit
        .expect("the shoulder's device file sets an arm-force limit");
    let mut rig = AnyRig::with_overrides(&s, Assist::None, &LowOverrides::default()).unwrap();
    rig.set_target(&[0.0, 0.0, 0.0]);
    let (mut limited, mut free) = (0usize, 0usize);
    let mut smallest_scale: f64 = 1.0;
    let mut peak: f64 = 0.0;
    // A torque about the base's y′ axis, ramped from 0 to 3 N·m over 3 s (the arm's own load
    // is 1 N·m at most): the request grows until the limit binds.
    let Model::Shao(exo) = s.device.model else {
        panic!()
    };
    let axis = exo.base_rotation() * Vector3::new(0.0, 1.0, 0.0);
    for k in 0..3000 {
        let w = axis * (3.0 * k as f64 / 3000.0);
        rig.set_extra(&[w.x, w.y, w.z]);
        let p = rig.step().unwrap();
        assert_eq!(p.state, State::Running, "{:?}", p.fault);
        let af = p.axial_force.expect("the shoulder reports its arm force");
        peak = peak.max(af);
        assert!(
            af <= limit + 1e-6,
            "arm force {af} N above the limit {limit} N"
        );
        if p.axial_limited {
            limited += 1;
            smallest_scale = smallest_scale.min(p.scale);
            assert!(p.scale < 1.0);
        } else {
            free += 1;
        }
    }
    println!(
        "arm-force limit {limit} N: {free} periods free, {limited} limited (smallest scale {smallest_scale:.3}); peak arm force {peak:.3} N"
    );
    assert!(free > 100, "the limit must not bind on a small request");
    assert!(
        limited > 100,
        "the request must be pushed until the limit binds"
    );
    assert!(
        (peak - limit).abs() < 0.01 * limit,
        "once bound, the arm force sits at the limit: {peak} vs {limit}"
    );
}
