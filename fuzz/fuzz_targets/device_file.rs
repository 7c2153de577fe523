//! The device-file parser (`cdpr_device::device::Device::parse`, `devices/*.toml`) on arbitrary
//! text, seeded with the real device files.
//!
//! Promises checked on every device that parses: the numbers the rest of the toolkit takes
//! on trust are finite and in range (tension bounds, winch, workspace), the bounds build
//! core `Bounds`, and what the commands do next with a device (`cdpr device show`:
//! kinematics at the workspace centre, the holding tensions there, a workspace grid) ends
//! in a result or an error, never a crash.

#![no_main]

use std::path::Path;

use cdpr_core::solve::{Bounds, Scaling};
use libfuzzer_sys::fuzz_target;
use cdpr_device::device::{Device, Workspace};
use cdpr_tension::dispatch::{Dispatcher, Method};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(d) = Device::parse(text, Path::new("fuzz.toml")) else {
        return;
    };
    let t = d.tension;
    assert!(
        t.f_min.is_finite() && t.f_max.is_finite() && 0.0 <= t.f_min && t.f_min <= t.f_max,
        "accepted tension bounds [{}, {}]",
        t.f_min,
        t.f_max
    );
    assert!(
        Bounds::<4>::uniform(t.f_min, t.f_max).is_ok(),
        "the device's bounds are refused by the core solvers: {t:?}"
    );
    let w = &d.winch;
    let lpc = w.length_per_count();
    assert!(
        lpc.is_finite() && lpc > 0.0 && w.max_tension().is_finite() && w.max_tension() >= t.f_max,
        "accepted winch {w:?}"
    );
    // The controller's encoder-jump limit (crates/hil/src/ctl.rs).
    assert!((1e3 / lpc) as i64 > 0, "no encoder range for {w:?}");
    let centre = d.workspace.centre();
    assert_eq!(centre.len(), d.model.pose_coords().len());
    assert!(
        centre.iter().all(|v| v.is_finite()),
        "workspace centre {centre:?}"
    );
    match &d.workspace {
        Workspace::Planar { x, y } => assert!(x[0] < x[1] && y[0] < y[1]),
        Workspace::Wrist { theta_x, theta_y } => {
            assert!(theta_x[0] < theta_x[1] && theta_y[0] < theta_y[1])
        }
        Workspace::Spherical { horizontal, side } => {
            assert!(*horizontal > 0.0 && *side > 0.0)
        }
        Workspace::PoseBox { lower, upper } => {
            assert_eq!(lower.len(), d.model.pose_coords().len());
            assert!(lower.iter().zip(upper).all(|(lo, hi)| lo < hi))
        }
    }
    if let Ok(k) = d.model.kinematics(&centre) {
        assert!(
            k.structure.iter().flatten().all(|v| v.is_finite())
                && k.lengths.iter().all(|v| v.is_finite())
                && k.gravity_wrench.iter().all(|v| v.is_finite()),
            "non-finite kinematics at the workspace centre: {k:?}"
        );
    }
    let mut dispatcher = Dispatcher::new();
    for method in [Method::MinNorm, Method::MinSum] {
        if let Ok(rep) = dispatcher.solve_model(
            &d.model,
            &centre,
            None,
            t.f_min,
            t.f_max,
            method,
            Scaling::Largest,
        ) && rep.feasible
        {
            assert!(
                rep.tensions.iter().all(|f| t.f_min <= *f && *f <= t.f_max),
                "holding tensions {:?} outside [{}, {}]",
                rep.tensions,
                t.f_min,
                t.f_max
            );
        }
    }
    for q in d.workspace.grid(3) {
        let _ = d.model.kinematics(&q);
    }
});
