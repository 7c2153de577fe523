//! Assist-as-needed in closed loop: what the adaptive controllers learn against what the
//! patient really lacks, and the tunnel and every adaptive variant on every device.
//!
//! * The learning exercise (`scenarios/centre-out-learning.toml`): 8 centre-out movements and
//!   their returns, 5 repetitions, a patient with a known force deficit (strength 70 % and a
//!   velocity-dependent resistance). On the 5th repetition the learned assistance of the
//!   movement-specific models must explain at least 80 % of the deficit along the path
//!   (`1 − Σ|L − D|² / Σ|D|²` over the reach phase, L the learned wrench, D the deficit the
//!   plant reports), and the tracking error must fall across repetitions. One table compares
//!   the three adaptive variants and the tunnel (and no assistance) on it.
//! * Every device (Sophia-3, Sophia-4, the shoulder, the wrist) with the tunnel and each
//!   adaptive variant, with its own gains from its device file, and a patient too weak to
//!   finish the reaches alone (strength 5 %; checked without assistance): every reach
//!   completes (within 5 mm or 1°; within the tunnel's half-width for the tunnel, which
//!   leaves the patient free there), no fault, tensions in bounds, and the assistance is
//!   not zero.
//!
//! `cargo test --test assist_as_needed -- --nocapture` prints the tables (docs/CONTROL.md).

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly
#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x < tol)` fails on NaN too

use cdpr_device::scenario::Scenario;
use cdpr_hil::rig::Assist;
use cdpr_hil::rig::exercise::{ExerciseRun as Run, exercise, repetitions};

fn scenario(name: &str) -> Scenario {
    Scenario::load(format!(
        "{}/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

#[test]
fn movement_specific_models_learn_the_patients_deficit_and_tracking_improves() {
    let s = scenario("centre-out-learning");
    assert_eq!(repetitions(&s), 5, "5 repetitions of the 16 movements");
    let (unit, k) = ("mm", 1e3);
    let runs: Vec<Run> = std::thread::scope(|sc| {
        let handles: Vec<_> = Assist::ALL
            .iter()
            .map(|a| {
                let s = &s;
                sc.spawn(move || exercise(s, *a, None).unwrap())
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    println!(
        "\n| assistance | tracking error, rep. 1 → 5 ({unit}, RMS over the reach) | mean assistance, rep. 1 / 5 (N) | peak assistance (N) | deficit explained by the learned assistance, rep. 1 → 5 | worst final error ({unit}) |"
    );
    println!("|---|---|---|---|---|---|");
    for r in &runs {
        println!(
            "| {} | {} | {:.2} / {:.2} | {:.1} | {} | {:.2} |",
            r.assist.name(),
            r.tracking
                .iter()
                .map(|e| format!("{:.2}", e * k))
                .collect::<Vec<_>>()
                .join(" → "),
            r.mean_assist[0],
            r.mean_assist[4],
            r.peak_assist,
            r.explained
                .iter()
                .map(|e| format!("{:.0} %", e * 100.0))
                .collect::<Vec<_>>()
                .join(" → "),
            r.worst_final * k
        );
    }
    for r in &runs {
        assert!(r.clean, "{}: {:?}", r.assist.name(), r.problem);
    }
    for r in runs
        .iter()
        .filter(|r| matches!(r.assist, Assist::AdaptiveMovement | Assist::AdaptiveTime))
    {
        assert!(
            r.explained[4] >= 0.8,
            "{}: the learned assistance explains {:.1} % of the deficit on the 5th repetition",
            r.assist.name(),
            r.explained[4] * 100.0
        );
        for (i, e) in r.tracking.iter().enumerate().skip(1) {
            assert!(
                *e < r.tracking[0],
                "{}: tracking error {:?} must fall across repetitions (repetition {} is not below the first)",
                r.assist.name(),
                r.tracking,
                i + 1
            );
        }
    }
}

#[test]
fn the_tunnel_and_every_adaptive_variant_assist_on_every_device() {
    let devices = [
        ("Sophia-4", "centre-out-impaired", 5e-3, "mm", 1e3),
        ("Sophia-3", "sophia3-centre-out", 5e-3, "mm", 1e3),
        (
            "shoulder (config I)",
            "shoulder-home-config1",
            1f64.to_radians(),
            "°",
            180.0 / std::f64::consts::PI,
        ),
        (
            "wrist",
            "wrist-centre-out",
            1f64.to_radians(),
            "°",
            180.0 / std::f64::consts::PI,
        ),
    ];
    let assists = [
        Assist::Tunnel,
        Assist::Adaptive,
        Assist::AdaptiveMovement,
        Assist::AdaptiveTime,
        Assist::None,
    ];
    println!(
        "\n| device | assistance | worst final error | RMS tracking error | mean assistance | peak assistance |"
    );
    println!("|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    for (device, name, tol, unit, k) in devices {
        // A patient who cannot finish the reaches alone (strength 5 %): the assistance has
        // work to do on every device, the tunnel's help on stall included.
        let mut s = scenario(name);
        s.patient.impairment = 0.95;
        let tunnel_width = s.device.control.tunnel.half_width;
        let runs: Vec<Run> = std::thread::scope(|sc| {
            let handles: Vec<_> = assists
                .iter()
                .map(|a| {
                    let s = &s;
                    sc.spawn(move || exercise(s, *a, Some(16)).unwrap())
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let force = if cdpr_hil::rig::angular(&s.device) {
            "N·m"
        } else {
            "N"
        };
        for r in &runs {
            println!(
                "| {device} | {} | {:.2} {unit} | {:.2} {unit} | {:.3} {force} | {:.3} {force} |",
                r.assist.name(),
                r.worst_final * k,
                r.tracking[0] * k,
                r.mean_assist[0],
                r.peak_assist
            );
            let tag = format!("{device}, {}", r.assist.name());
            if !r.clean {
                failures.push(format!("{tag}: {:?}", r.problem));
            }
            if r.assist == Assist::None {
                if !(r.worst_final > tol) {
                    failures.push(format!(
                        "{tag}: this patient must not finish alone (final error {:.2} {unit})",
                        r.worst_final * k
                    ));
                }
                continue;
            }
            // The tunnel leaves the patient free within its half-width of the path's end.
            let tol = if r.assist == Assist::Tunnel {
                tol.max(tunnel_width)
            } else {
                tol
            };
            if !(r.worst_final < tol) {
                failures.push(format!(
                    "{tag}: a reach ended {:.2} {unit} from its target",
                    r.worst_final * k
                ));
            }
            if !(r.mean_assist[0] > 0.0) {
                failures.push(format!("{tag}: no assistance at all"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
