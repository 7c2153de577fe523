//! The inverse of `shao::ee_rotation`: (α, β, γ) from a rotation, on the branch nearest a
//! hint; and the plant's reported pose stays continuous while the arm swings.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

mod common;

use cdpr_core::shao::ee_rotation;
use cdpr_device::scenario::PlantOptions;
use cdpr_sim::shao::pose_from_rotation;
use cdpr_sim::{Command, Initial, Plant, ShaoPlant};
use proptest::prelude::*;

proptest! {
    #![proptest_config(common::seed::config(2000))]

    #[test]
    fn round_trip(a in -3.1f64..3.1, b in -3.1f64..3.1, g in -3.1f64..3.1, noise in prop::array::uniform3(-0.3f64..0.3)) {
        prop_assume!(a.abs() > 1e-3);
        let r = ee_rotation(a, b, g);
        let hint = [a + noise[0], b + noise[1], g + noise[2]];
        let q = pose_from_rotation(&r, &hint);
        prop_assert!((q[0] - a).abs() < 1e-9 && (q[1] - b).abs() < 1e-8 && (q[2] - g).abs() < 1e-8, "{:?} vs {:?}", q, [a, b, g]);
        // From any hint the result reproduces the rotation.
        let q2 = pose_from_rotation(&r, &[0.0, 0.0, 0.0]);
        prop_assert!((ee_rotation(q2[0], q2[1], q2[2]) - r).norm() < 1e-12);
    }
}

#[test]
fn singular_alpha_zero_keeps_beta_and_gives_gamma() {
    for (b, g) in [(0.3, 0.5), (-1.0, 2.0), (2.5, -0.4)] {
        let r = ee_rotation(0.0, b, g);
        let q = pose_from_rotation(&r, &[0.0, b, 0.0]);
        assert!(
            q[0].abs() < 1e-12 && (q[1] - b).abs() < 1e-15 && (q[2] - g).abs() < 1e-12,
            "{q:?}"
        );
        let r = ee_rotation(std::f64::consts::PI, b, g);
        let q = pose_from_rotation(&r, &[3.0, b, g]);
        assert!((ee_rotation(q[0], q[1], q[2]) - r).norm() < 1e-12, "{q:?}");
    }
    // The other branch (−α, β + π, γ + π) is the same rotation; the hint decides.
    let r = ee_rotation(0.4, 0.2, 0.1);
    let q = pose_from_rotation(&r, &[-0.4, 0.2 + 3.1, 0.1 + 3.1]);
    assert!((q[0] + 0.4).abs() < 1e-12 && (ee_rotation(q[0], q[1], q[2]) - r).norm() < 1e-12);
}

#[test]
fn plant_pose_is_continuous_and_consistent() {
    let d = common::device("shao-config1");
    let init = Initial {
        pose: [0.6, 0.5, 0.0],
        velocity: [0.5, -1.0, 2.0],
        tension: [0.0; 4],
    };
    let opts = PlantOptions {
        detach_cables: true,
        ..PlantOptions::frictionless()
    };
    let mut p = ShaoPlant::from_device(&d, &init, opts, None).expect("plant");
    let mut last = p.true_state().pose;
    for _ in 0..2000 {
        p.step(&Command::zero(), 1e-3).expect("step");
        let q = p.true_state().pose;
        let r = p.exo().base_rotation() * ee_rotation(q[0], q[1], q[2]);
        assert!((r - p.rotation()).norm() < 1e-9);
        // Away from α = 0 the pose moves a little per ms.
        if q[0].abs() > 0.05 {
            for i in 0..3 {
                assert!((q[i] - last[i]).abs() < 0.1, "jump {last:?} -> {q:?}");
            }
        }
        last = q;
    }
}
