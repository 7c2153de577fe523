//! The high level's building blocks: minimum-jerk plans, tunnel, wall, adaptive forgetting.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_controller::high::{
    Adaptive, AdaptiveConfig, Basis, MinJerk, Tunnel, TunnelConfig, VirtualWall,
};
use nalgebra::{SVector, Vector2};
use proptest::prelude::*;

#[path = "../../../tests/common/seed.rs"]
mod seed;

proptest! {
    #![proptest_config(seed::config(256))]
    #[test]
    fn min_jerk_starts_and_ends_at_rest(x0 in -1.0..1.0f64, y0 in -1.0..1.0f64, x1 in -1.0..1.0f64, y1 in -1.0..1.0f64, t in 0.2..3.0f64) {
        let p = MinJerk::new(Vector2::new(x0, y0), Vector2::new(x1, y1), t);
        let a = p.sample(0.0);
        let b = p.sample(t);
        prop_assert!((a.pos - Vector2::new(x0, y0)).norm() < 1e-15);
        prop_assert!((b.pos - Vector2::new(x1, y1)).norm() < 1e-12);
        prop_assert!(a.vel.norm() < 1e-15 && b.vel.norm() < 1e-12 && a.acc.norm() < 1e-15 && b.acc.norm() < 1e-9);
        // Peak speed at mid-time is 1.875 × the mean speed (property of the quintic).
        let mid = p.sample(0.5 * t);
        let mean = (Vector2::new(x1, y1) - Vector2::new(x0, y0)).norm() / t;
        prop_assert!((mid.vel.norm() - 1.875 * mean).abs() < 1e-9 * (1.0 + mean));
        // Velocity is the derivative of position.
        let h = 1e-6 * t;
        let s = p.sample(0.3 * t);
        let fd = (p.sample(0.3 * t + h).pos - p.sample(0.3 * t - h).pos) / (2.0 * h);
        prop_assert!((fd - s.vel).norm() < 1e-5 * (1.0 + mean));
    }
}

#[test]
fn paper_wall_is_3_n_per_mm_at_150_mm() {
    let w = VirtualWall::new(Vector2::new(0.0, 1.0), 0.150, 3000.0);
    assert_eq!(w.force(&Vector2::new(0.02, 0.149)), Vector2::zeros());
    let f = w.force(&Vector2::new(0.02, 0.152));
    assert!((f - Vector2::new(0.0, -6.0)).norm() < 1e-9, "{f}");
}

#[test]
fn tunnel_is_free_inside_elastic_outside_and_helps_on_stall() {
    let cfg = TunnelConfig {
        half_width: 0.01,
        stiffness: 500.0,
        damping: 0.0,
        ..TunnelConfig::default()
    };
    let mut t = Tunnel::new(cfg, Vector2::zeros(), Vector2::new(0.1, 0.0));
    let v = Vector2::zeros();
    let f = t.step(&Vector2::new(0.02, 0.005), &v, 1e-3);
    assert_eq!(f.force, Vector2::zeros());
    let f = t.step(&Vector2::new(0.03, 0.03), &v, 1e-3);
    assert!(
        (f.force - Vector2::new(0.0, -10.0)).norm() < 1e-9,
        "{}",
        f.force
    );
    // Stalled inside the tunnel: help along the path appears after stall_time.
    let mut help = 0.0;
    for _ in 0..2000 {
        help = t.step(&Vector2::new(0.03, 0.0), &v, 1e-3).help;
    }
    assert!(help > 0.0 && help <= cfg.help_max);
    let f = t.step(&Vector2::new(0.03, 0.0), &v, 1e-3);
    assert!(f.force.x > 0.0 && f.force.y.abs() < 1e-12);
}

fn adaptive_cfg() -> AdaptiveConfig<2, 9> {
    let centres = std::array::from_fn(|k| {
        Vector2::new(-0.1 + 0.1 * (k % 3) as f64, -0.1 + 0.1 * (k / 3) as f64)
    });
    AdaptiveConfig {
        basis: Basis::Position,
        centres,
        origin: SVector::zeros(),
        width: 0.07,
        kp: 100.0,
        kd: 5.0,
        lambda: 10.0,
        gamma: 20.0,
        forgetting: 0.5,
        max_param: 100.0,
    }
}

#[test]
fn adaptive_learns_under_error_and_forgets_without_it() {
    let mut a: Adaptive<2, 9, 1> = Adaptive::new(adaptive_cfg());
    let x = Vector2::new(0.0, 0.0);
    let xd = Vector2::new(0.0, 0.01); // the patient lags 1 cm behind
    let z = Vector2::zeros();
    for _ in 0..2000 {
        a.step(&x, &z, &xd, &z, 0.5, 0, 1e-3);
    }
    let learned = a.step(&x, &z, &xd, &z, 0.5, 0, 1e-3).learned;
    assert!(learned.y > 1.0, "learned toward the target: {learned}");
    // Error gone: the learned force decays as e^{-ρ t}.
    let before = a.step(&x, &z, &x, &z, 0.5, 0, 1e-3).learned.norm();
    for _ in 0..2000 {
        a.step(&x, &z, &x, &z, 0.5, 0, 1e-3);
    }
    let after = a.step(&x, &z, &x, &z, 0.5, 0, 1e-3).learned.norm();
    let expected = before * (-0.5f64 * 2.0).exp();
    assert!(
        (after - expected).abs() < 0.01 * expected,
        "after {after}, expected {expected}"
    );
}

#[test]
fn movement_specific_models_do_not_interfere_and_time_basis_follows_phase() {
    let mut a: Adaptive<2, 9, 2> = Adaptive::new(adaptive_cfg());
    let x = Vector2::new(0.0, 0.0);
    let z = Vector2::zeros();
    for _ in 0..1000 {
        a.step(&x, &z, &Vector2::new(0.01, 0.0), &z, 0.5, 0, 1e-3);
        a.step(&x, &z, &Vector2::new(-0.01, 0.0), &z, 0.5, 1, 1e-3);
    }
    let m0 = a.params(0).unwrap() * a.basis(&x, 0.5);
    let m1 = a.params(1).unwrap() * a.basis(&x, 0.5);
    assert!(
        m0.x > 0.5 && m1.x < -0.5,
        "movement-specific models: {m0} {m1}"
    );

    let mut cfg = adaptive_cfg();
    cfg.basis = Basis::Time;
    cfg.width = 0.1;
    for (k, c) in cfg.centres.iter_mut().enumerate() {
        *c = SVector::<f64, 2>::new(k as f64 / 8.0, 0.0);
    }
    let t: Adaptive<2, 9, 1> = Adaptive::new(cfg);
    let g = t.basis(&Vector2::new(5.0, 5.0), 0.5);
    assert!(
        (g[4] - 1.0).abs() < 1e-12,
        "the centre at phase 0.5 is fully active, whatever the position"
    );
}
