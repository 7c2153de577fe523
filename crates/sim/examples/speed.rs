//! Prints how much faster than real time each scenario's plant runs at a 1 kHz control
//! rate (10 substeps minimum), single-threaded. Run with
//! `cargo run --release -p cdpr-sim --example speed [-- SECONDS]`.

use std::path::PathBuf;
use std::time::Instant;

use cdpr_device::scenario::Scenario;
use cdpr_sim::{AnyPlant, Command, Plant, SimError};

fn run<const N: usize, const M: usize>(
    p: &mut impl Plant<N, M>,
    t: f64,
    steps: usize,
) -> Result<(u32, f64), SimError> {
    let cmd = Command::torques([t; M]);
    let start = Instant::now();
    for _ in 0..steps {
        p.step(&cmd, 1e-3)?;
    }
    Ok((p.true_state().substeps, start.elapsed().as_secs_f64()))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds: f64 = std::env::args().nth(1).map_or(Ok(20.0), |s| s.parse())?;
    let steps = (seconds * 1000.0) as usize;
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    println!(
        "{:<22} {:>9} {:>10} {:>12} {:>14}",
        "scenario", "substeps", "sim s", "wall s", "× real time"
    );
    for name in [
        "centre-out-impaired",
        "sophia3-centre-out",
        "shoulder-reach",
        "wrist-centre-out",
    ] {
        let s = Scenario::load(dir.join(format!("{name}.toml")))?;
        let t = s.device.winch.drum_radius * s.pretension;
        let (n, wall) = match AnyPlant::from_scenario(&s)? {
            AnyPlant::Sophia3(mut p) => run(&mut p, t, steps)?,
            AnyPlant::Sophia4(mut p) => run(&mut p, t, steps)?,
            AnyPlant::Shao(mut p) => run(&mut p, t, steps)?,
            AnyPlant::Wrist(mut p) => run(&mut p, t, steps)?,
        };
        println!(
            "{name:<22} {n:>9} {seconds:>10.1} {wall:>12.4} {:>14.0}",
            seconds / wall
        );
    }
    Ok(())
}
