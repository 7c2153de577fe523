//! Runs a scenario in process (no IPC) and prints the loop's state: a quick look at tuning.
//! `cargo run --example loop_debug -- scenarios/wrist-centre-out.toml 5`
use cdpr_device::device::Model;
use cdpr_hil::rig::{Assist, Rig};
use cdpr_sim::AnyPlant;

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "scenarios/centre-out-impaired.toml".into());
    let secs: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let s = cdpr_device::Scenario::load(&path).map_err(|e| e.to_string())?;
    let plant = AnyPlant::from_scenario(&s).map_err(|e| e.to_string())?;
    macro_rules! go {
        ($p:expr, $r:expr, $n:literal, $m:literal) => {{
            let assist = match std::env::var("ASSIST").as_deref() { Ok("none") => Assist::None, Ok("tunnel") => Assist::Tunnel, _ => Assist::Adaptive };
            let mut rig = Rig::<_, _, $n, $m>::new(&s, $p, $r, assist, 1000.0)?;
            let t0 = nalgebra::SVector::<f64, $n>::from_iterator(s.targets[0].iter().copied());
            rig.set_target(t0);
            for k in 0..(secs * 1000.0) as usize {
                let r = rig.step()?;
                if k % 100 == 0 || r.low.transition.is_some() {
                    println!("t={:.2} state={:?} fault={:?} pose={:?} true={:?} T={:?} scale={:.2} fk={:.2e} v={:?}",
                        k as f64 * 1e-3, r.low.state, r.low.fault, r.low.pose.as_slice(), r.truth.pose, r.low.tensions.as_slice(), r.low.scale, r.low.fk_residual, r.low.velocity.as_slice());
                }
            }
        }};
    }
    match (plant, s.device.model) {
        (AnyPlant::Sophia4(p), Model::Planar4(r)) => go!(p, r, 2, 4),
        (AnyPlant::Shao(p), Model::Shao(r)) => go!(p, r, 3, 4),
        (AnyPlant::Wrist(p), Model::Wrist(r)) => go!(p, r, 2, 3),
        (AnyPlant::Sophia3(p), Model::Planar3(r)) => go!(p, r, 2, 3),
        _ => return Err("mismatch".into()),
    }
    Ok(())
}
