//! Exercises run in closed loop and scored against the patient model: tracking error per
//! repetition, assistance, and how much of the patient's known force deficit the learned
//! assistance explains. Shared by `tests/assist_as_needed.rs` and `examples/gain_sweep.rs`.

use cdpr_device::scenario::Scenario;

use super::{AnyRig, Assist};
use cdpr_controller::low::State;

/// Per-repetition and per-run figures of one assistance on an exercise.
#[derive(Clone, Debug)]
pub struct ExerciseRun {
    /// The assistance.
    pub assist: Assist,
    /// RMS tracking error (distance from the nominal pose) over the reach phase, per
    /// repetition (m or rad).
    pub tracking: Vec<f64>,
    /// Mean assistance magnitude over the reach phase, per repetition.
    pub mean_assist: Vec<f64>,
    /// Peak assistance magnitude, over the whole run.
    pub peak_assist: f64,
    /// `1 − Σ|L − D|² / Σ|D|²` over the reach phase, per repetition.
    pub explained: Vec<f64>,
    /// Largest distance from the target at the end of a dwell (m or rad).
    pub worst_final: f64,
    /// Whether every tension stayed in its bounds and the controller never left Running.
    pub clean: bool,
    /// The first problem, if not clean.
    pub problem: Option<String>,
}

/// Runs `reaches` reaches of the scenario's exercise (all if `None`).
pub fn exercise(
    s: &Scenario,
    assist: Assist,
    reaches: Option<usize>,
) -> Result<ExerciseRun, String> {
    if s.targets.is_empty() {
        return Err(format!("{}: the exercise has no targets", s.name));
    }
    let mut rig = AnyRig::new(s, assist)?;
    let n = reaches.unwrap_or(s.targets.len()).min(s.targets.len());
    // A repetition is one pass over the distinct movements (16 for a centre-out with returns).
    let per_rep = s.targets.len() / repetitions(s);
    let reps = n.div_ceil(per_rep);
    let (reach_steps, dwell_steps) = (
        (s.patient.reach_time * 1000.0).round() as usize,
        (s.patient.dwell * 1000.0).round() as usize,
    );
    let lo = s.device.tension.f_min.max(s.pretension);
    let hi = s.device.tension.f_max;
    let mut run = ExerciseRun {
        assist,
        tracking: vec![0.0; reps],
        mean_assist: vec![0.0; reps],
        peak_assist: 0.0,
        explained: vec![0.0; reps],
        worst_final: 0.0,
        clean: true,
        problem: None,
    };
    let mut err2 = vec![0.0; reps];
    let mut res2 = vec![0.0; reps];
    let mut def2 = vec![0.0; reps];
    let mut count = vec![0usize; reps];
    for (i, t) in s.targets.iter().take(n).enumerate() {
        let rep = i / per_rep;
        rig.set_target(t);
        let mut last = None;
        for k in 0..reach_steps + dwell_steps {
            let p = rig.step()?;
            if p.state != State::Running && run.problem.is_none() {
                run.clean = false;
                run.problem = Some(format!("reach {i}: {:?} ({:?})", p.state, p.fault));
            }
            if p.tensions.iter().any(|f| *f < lo - 1e-9 || *f > hi + 1e-9) && run.problem.is_none()
            {
                run.clean = false;
                run.problem = Some(format!("reach {i}: tensions {:?}", p.tensions));
            }
            run.peak_assist = run.peak_assist.max(p.assistance);
            if k < reach_steps {
                let e = rig.distance(&p.desired, &p.true_pose);
                err2[rep] += e * e;
                run.mean_assist[rep] += p.assistance;
                count[rep] += 1;
                for (l, d) in p.learned.iter().zip(&p.deficit) {
                    res2[rep] += (l - d) * (l - d);
                    def2[rep] += d * d;
                }
            }
            last = Some(p);
        }
        let Some(p) = last else { break };
        run.worst_final = run.worst_final.max(rig.distance(t, &p.true_pose));
    }
    for r in 0..reps {
        let c = count[r].max(1) as f64;
        run.tracking[r] = (err2[r] / c).sqrt();
        run.mean_assist[r] /= c;
        run.explained[r] = if def2[r] > 0.0 {
            1.0 - res2[r] / def2[r]
        } else {
            0.0
        };
    }
    Ok(run)
}

/// How many times the scenario's exercise repeats its movements.
pub fn repetitions(s: &Scenario) -> usize {
    let n = s.targets.len();
    (1..=n)
        .rev()
        .find(|&r| {
            n.is_multiple_of(r) && {
                let m = n / r;
                (0..n).all(|i| s.targets[i] == s.targets[i % m])
            }
        })
        .unwrap_or(1)
}
