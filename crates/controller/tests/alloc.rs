//! A counting global allocator shows that 100,000 low-level steps (with the high level
//! running adaptive assistance with movement-specific models, and the protective stop in
//! between) allocate nothing.

#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use cdpr_controller::high::{
    self, AdaptiveConfig, Assistance, Basis, HighLevel, Models, TunnelConfig, VirtualWall,
};
use cdpr_controller::low::{
    Command, Config, Input, LowLevel, Request, Saturation, State, StopConfig,
};
use cdpr_core::CableRobot;
use cdpr_core::planar::{SOPHIA4_EXITS, Sophia4};
use cdpr_core::solve::{Bounds, Objective};
use nalgebra::{SVector, Vector2};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Allocations are counted on the thread that runs the loop only: the test harness's
    /// own threads may allocate meanwhile (seen once under a loaded machine: 4 allocations
    /// that no `no_std`, alloc-free crate of the loop can make).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.with(Cell::get) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn hundred_thousand_low_level_steps_allocate_nothing() {
    let robot = Sophia4::new(SOPHIA4_EXITS, 0.8, 0.2).unwrap();
    let lpc = 2.0 * std::f64::consts::PI * 0.016 / 4000.0;
    let cfg = Config {
        dt: 1e-3,
        bounds: Bounds::uniform(5.0, 87.0).unwrap(),
        drum_radius: 0.016,
        length_per_count: lpc,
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
    };
    let centres = std::array::from_fn(|k| {
        Vector2::new(-0.2 + 0.1 * (k % 5) as f64, -0.2 + 0.1 * (k / 5) as f64)
    });
    let hcfg = high::Config::<2, 25> {
        assistance: Assistance::Adaptive,
        move_duration: 1.5,
        tunnel: TunnelConfig::default(),
        adaptive: AdaptiveConfig {
            basis: Basis::Position,
            centres,
            origin: SVector::zeros(),
            width: 0.07,
            kp: 200.0,
            kd: 10.0,
            lambda: 10.0,
            gamma: 50.0,
            forgetting: 0.2,
            max_param: 200.0,
        },
        models: Models::PerMovement,
        same_target: 1e-3,
        wall: Some(VirtualWall::new(Vector2::new(0.0, 1.0), 0.15, 3000.0)),
        max_wrench: 60.0,
    };
    let mut low = LowLevel::new(robot, cfg);
    let mut high: HighLevel<2, 25, 8> = HighLevel::new(hcfg);
    let l0 = robot
        .kinematics(&SVector::<f64, 2>::zeros())
        .unwrap()
        .lengths;
    let mut input = Input {
        encoder_counts: [0; 4],
        encoder_seq: 0,
        command: Command {
            seq: 0,
            wrench: SVector::zeros(),
        },
        estop: false,
        request: Request::Arm,
    };
    low.step(&input);
    input.request = Request::None;

    COUNTED.with(|c| c.set(true));
    // The counter sees this thread's allocations.
    let probe = ALLOCS.load(Ordering::SeqCst);
    drop(std::hint::black_box(vec![0u8; 16]));
    assert!(
        ALLOCS.load(Ordering::SeqCst) > probe,
        "the counter counts nothing"
    );
    let before = ALLOCS.load(Ordering::SeqCst);
    let (mut running, mut held) = (0u32, 0u32);
    for k in 0..100_000u32 {
        // An ideal plant that follows a circle, and a new target every 2 s.
        let t = f64::from(k) * 1e-3;
        let q = Vector2::new(0.1 * (0.5 * t).sin(), 0.1 * (0.5 * t).cos() - 0.1);
        if k % 2000 == 0 {
            let target = Vector2::new(
                0.1 * (f64::from(k / 2000)).cos(),
                0.1 * (f64::from(k / 2000)).sin(),
            );
            high.set_target(q, target);
        }
        let l = robot.kinematics(&q).unwrap().lengths;
        for i in 0..4 {
            input.encoder_counts[i] = ((l[i] - l0[i]) / lpc).round() as i64;
        }
        input.encoder_seq = k + 1;
        let out = low.step(&input);
        let h = high.step(&out.pose, &out.velocity, 1e-3);
        // Every 10 s the high level is silent for 0.2 s: the protective stop (brake, then
        // the pose hold) runs too, and the fresh commands after it resume Running.
        if k % 10_000 >= 200 {
            input.command = h.command;
        }
        running += u32::from(out.state == State::Running);
        held += u32::from(out.state == State::SafeHold);
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(false));
    assert!(
        running > 97_000 && held > 1_500,
        "the loop must really run and stop: {running} running, {held} safe-hold periods"
    );
    assert_eq!(after - before, 0, "allocations on the hot path");
}
