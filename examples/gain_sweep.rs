//! Runs an exercise with the three adaptive variants over a list of adaptation gains γ and
//! prints, per variant and gain, the tracking error per repetition, the assistance and how
//! much of the patient's known force deficit the learned assistance explains
//! (`cdpr_hil::rig::exercise`; docs/CONTROL.md has the table).
//!
//! `cargo run --release --example gain_sweep -- centre-out-learning 400,100,50,25`
use cdpr_hil::rig::Assist;
use cdpr_hil::rig::exercise::exercise;

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("centre-out-learning", String::as_str);
    let gammas: Vec<f64> = args
        .get(2)
        .map_or("400,100,50,25", String::as_str)
        .split(',')
        .map(|g| g.trim().parse().map_err(|e| format!("γ `{g}`: {e}")))
        .collect::<Result<_, _>>()?;
    let s = cdpr_device::Scenario::load(format!(
        "{}/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .map_err(|e| e.to_string())?;
    let jobs: Vec<(f64, Assist)> = gammas
        .iter()
        .flat_map(|g| {
            [
                Assist::Adaptive,
                Assist::AdaptiveMovement,
                Assist::AdaptiveTime,
            ]
            .map(|a| (*g, a))
        })
        .collect();
    let runs = std::thread::scope(|sc| {
        let handles: Vec<_> = jobs
            .iter()
            .map(|&(g, a)| {
                let mut s = s.clone();
                s.device.control.adaptive.gamma = g;
                sc.spawn(move || exercise(&s, a, None).map(|r| (g, r)))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().map_err(|_| "a run panicked".to_string())?)
            .collect::<Result<Vec<_>, String>>()
    })?;
    let k = if cdpr_hil::rig::angular(&s.device) {
        180.0 / std::f64::consts::PI
    } else {
        1e3
    };
    println!(
        "| γ | assistance | tracking error per repetition | mean assistance, first / last | deficit explained per repetition |"
    );
    println!("|---|---|---|---|---|");
    for (g, r) in runs {
        let list = |v: &[f64], f: f64, d: usize| {
            v.iter()
                .map(|x| format!("{:.*}", d, x * f))
                .collect::<Vec<_>>()
                .join(" → ")
        };
        println!(
            "| {g} | {} | {} | {:.2} / {:.2} | {} % |",
            r.assist.name(),
            list(&r.tracking, k, 2),
            r.mean_assist.first().copied().unwrap_or(0.0),
            r.mean_assist.last().copied().unwrap_or(0.0),
            list(&r.explained, 100.0, 0)
        );
    }
    Ok(())
}
