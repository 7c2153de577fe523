//! Plant speed: one simulated second (1000 steps of 1 ms, at least 10 RK4 substeps each)
//! per iteration, with the scenario's patient, friction and sensors. The real-time factor
//! is 1 s divided by the reported time per iteration.
#![allow(missing_docs)]

use std::hint::black_box;
use std::path::PathBuf;

use cdpr_device::scenario::Scenario;
use cdpr_sim::{AnyPlant, Command, Plant};
use criterion::{Criterion, criterion_group, criterion_main};

fn scenario(name: &str) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"));
    match Scenario::load(&path) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

fn plant(s: &Scenario) -> AnyPlant {
    match AnyPlant::from_scenario(s) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    }
}

fn run<const N: usize, const M: usize>(p: &mut impl Plant<N, M>, t: f64) {
    let cmd = Command::torques([t; M]);
    for _ in 0..1000 {
        let _ = black_box(p.step(black_box(&cmd), 1e-3));
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("one simulated second at 1 kHz");
    g.sample_size(20);
    for name in [
        "centre-out-impaired",
        "sophia3-centre-out",
        "shoulder-reach",
        "wrist-centre-out",
    ] {
        let s = scenario(name);
        let t = s.device.winch.drum_radius * s.pretension;
        let fresh = plant(&s);
        g.bench_function(name, |b| {
            b.iter_batched_ref(
                || fresh.clone(),
                |p| match p {
                    AnyPlant::Sophia3(p) => run(p, t),
                    AnyPlant::Sophia4(p) => run(p, t),
                    AnyPlant::Shao(p) => run(p, t),
                    AnyPlant::Wrist(p) => run(p, t),
                },
                criterion::BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
