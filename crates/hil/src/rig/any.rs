//! A closed loop of any device family behind one run-time interface ([`AnyRig`]): tests and
//! tools that compare devices drive the same code without knowing `N` and `M`.

use cdpr_controller::low::{Fault, Hold, State, Transition};
use cdpr_core::CableRobot;
use cdpr_core::planar::{Sophia3, Sophia4};
use cdpr_core::shao::ShaoExo;
use cdpr_core::wrist::Wrist;
use cdpr_device::device::Model;
use cdpr_device::scenario::Scenario;
use cdpr_sim::{AnyPlant, Plant};
use nalgebra::SVector;

use super::{Assist, Injection, Record, Rig, high_config, low_config};

/// Overrides of the low level's configuration (tests of its surveillance).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LowOverrides {
    /// Upper corner of the workspace box (pose units).
    pub workspace_max: Option<Vec<f64>>,
    /// Tolerance beyond the box (pose units).
    pub workspace_margin: Option<f64>,
    /// Speed limit (m/s or rad/s).
    pub max_speed: Option<f64>,
    /// Limit on the axial force (N).
    pub axial_force_limit: Option<f64>,
}

fn build<P: Plant<N, M>, R: CableRobot<N, M> + Copy, const N: usize, const M: usize>(
    s: &Scenario,
    plant: P,
    robot: R,
    assist: Assist,
    o: &LowOverrides,
) -> Result<Rig<P, R, N, M>, String> {
    let mut cfg = low_config::<N, M>(s, 1000.0)?;
    if let Some(w) = &o.workspace_max {
        cfg.workspace_max = SVector::from_iterator(w.iter().copied().chain(std::iter::repeat(0.0)));
    }
    if let Some(m) = o.workspace_margin {
        cfg.workspace_margin = m;
    }
    if let Some(v) = o.max_speed {
        cfg.max_speed = v;
    }
    if let Some(a) = o.axial_force_limit {
        cfg.axial_force_limit = a;
    }
    Rig::with_configs(s, plant, robot, assist, cfg, high_config::<N>(s, assist))
}

/// One period of an [`AnyRig`], in run-time sized vectors (SI; twists for velocities).
#[derive(Clone, Debug, PartialEq)]
pub struct Period {
    /// Time at the end of the period (s).
    pub t: f64,
    /// The low level's state after the period.
    pub state: State,
    /// The latched fault (or the watchdog while in SafeHold).
    pub fault: Option<Fault>,
    /// The transition of this period.
    pub transition: Option<Transition>,
    /// The protective stop's phase.
    pub hold: Hold,
    /// The low level's pose estimate.
    pub pose: Vec<f64>,
    /// The low level's velocity estimate (twist).
    pub velocity: Vec<f64>,
    /// The plant's true pose.
    pub true_pose: Vec<f64>,
    /// The plant's true velocity (twist).
    pub true_velocity: Vec<f64>,
    /// Commanded tensions (N).
    pub tensions: Vec<f64>,
    /// Whether a cable went slack in the plant.
    pub slack: bool,
    /// Force-scaling factor.
    pub scale: f64,
    /// The arm force (Shao's LAFI, N), on devices with the index.
    pub axial_force: Option<f64>,
    /// Whether the axial-force limit scaled the assistance down.
    pub axial_limited: bool,
    /// The wrench requested of the cables (load + assistance or stop).
    pub requested: Vec<f64>,
    /// The wrench the commanded tensions exert at the estimate.
    pub exerted: Vec<f64>,
    /// Whether the high level ran this period.
    pub high: bool,
    /// The high level's nominal pose (the estimate when it did not run).
    pub desired: Vec<f64>,
    /// The high level's learned (adaptive) wrench.
    pub learned: Vec<f64>,
    /// Magnitude of the high level's assistance.
    pub assistance: f64,
    /// The adaptive model (slot) in use.
    pub model: usize,
    /// The patient's force deficit (what they lack against a healthy self).
    pub deficit: Vec<f64>,
    /// The patient's force.
    pub patient_force: Vec<f64>,
}

/// A [`Rig`] of any family.
#[allow(clippy::large_enum_variant)]
pub enum AnyRig {
    /// Sophia-4.
    Sophia4(Rig<cdpr_sim::Sophia4Plant, Sophia4, 2, 4>),
    /// Sophia-3.
    Sophia3(Rig<cdpr_sim::Sophia3Plant, Sophia3, 2, 3>),
    /// The shoulder.
    Shao(Rig<cdpr_sim::ShaoPlant, ShaoExo, 3, 4>),
    /// The wrist.
    Wrist(Rig<cdpr_sim::WristPlant, Wrist, 2, 3>),
}

fn period<P: Plant<N, M>, R: CableRobot<N, M> + Copy, const N: usize, const M: usize>(
    rig: &Rig<P, R, N, M>,
    r: &Record<N, M>,
) -> Period {
    let v = |x: &SVector<f64, N>| x.iter().copied().collect::<Vec<_>>();
    let h = r.high;
    Period {
        t: r.truth.time,
        state: r.low.state,
        fault: r.low.fault,
        transition: r.low.transition,
        hold: r.low.hold,
        pose: v(&r.low.pose),
        velocity: v(&r.low.velocity),
        true_pose: r.truth.pose.to_vec(),
        true_velocity: r.truth.velocity.to_vec(),
        tensions: r.low.tensions.iter().copied().collect(),
        slack: r.truth.slack.iter().any(|s| *s),
        scale: r.low.scale,
        axial_force: r.low.axial_force,
        axial_limited: r.low.axial_limited,
        requested: v(&r.low.requested),
        exerted: v(&r.low.exerted),
        high: h.is_some(),
        desired: h.map_or_else(|| v(&r.low.pose), |h| v(&h.desired)),
        learned: h.map_or_else(|| vec![0.0; N], |h| v(&h.learned)),
        assistance: h.map_or(0.0, |h| h.assistance),
        model: h.map_or(rig.high.model(), |h| h.model),
        deficit: r.truth.patient_deficit.to_vec(),
        patient_force: r.truth.patient_force.to_vec(),
    }
}

macro_rules! each {
    ($self:expr, $r:ident => $e:expr) => {
        match $self {
            AnyRig::Sophia4($r) => $e,
            AnyRig::Sophia3($r) => $e,
            AnyRig::Shao($r) => $e,
            AnyRig::Wrist($r) => $e,
        }
    };
}

impl AnyRig {
    /// The closed loop of `scenario`'s device and patient, armed, at 1 kHz.
    pub fn new(scenario: &Scenario, assist: Assist) -> Result<Self, String> {
        Self::with_overrides(scenario, assist, &LowOverrides::default())
    }

    /// Like [`AnyRig::new`], with parts of the low level's configuration overridden.
    pub fn with_overrides(
        scenario: &Scenario,
        assist: Assist,
        o: &LowOverrides,
    ) -> Result<Self, String> {
        let s = scenario;
        let plant = AnyPlant::from_scenario(s).map_err(|e| e.to_string())?;
        Ok(match (plant, s.device.model) {
            (AnyPlant::Sophia4(p), Model::Planar4(r)) => {
                AnyRig::Sophia4(build(s, p, r, assist, o)?)
            }
            (AnyPlant::Sophia3(p), Model::Planar3(r)) => {
                AnyRig::Sophia3(build(s, p, r, assist, o)?)
            }
            (AnyPlant::Shao(p), Model::Shao(r)) => AnyRig::Shao(build(s, p, r, assist, o)?),
            (AnyPlant::Wrist(p), Model::Wrist(r)) => AnyRig::Wrist(build(s, p, r, assist, o)?),
            _ => return Err("the plant does not match the device".into()),
        })
    }

    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        match self {
            AnyRig::Shao(_) => 3,
            _ => 2,
        }
    }

    /// One period.
    pub fn step(&mut self) -> Result<Period, String> {
        each!(self, r => {
            let rec = r.step()?;
            Ok(period(r, &rec))
        })
    }

    /// Starts a reach to `target` (SI pose).
    pub fn set_target(&mut self, target: &[f64]) {
        each!(self, r => {
            let t = SVector::from_iterator(target.iter().copied().chain(std::iter::repeat(0.0)));
            r.set_target(t)
        })
    }

    /// The geodesic distance between two poses (m, or rad: the rotation angle on the
    /// shoulder), through the device's chart.
    pub fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        each!(self, r => {
            let (a, b) = (
                SVector::from_iterator(a.iter().copied().chain(std::iter::repeat(0.0))),
                SVector::from_iterator(b.iter().copied().chain(std::iter::repeat(0.0))),
            );
            r.low.robot().difference(&a, &b).map_or(f64::NAN, |d| d.norm())
        })
    }

    /// Whether the low level's open hold at `pose` holds the device without feedback
    /// (`LowLevel::open_hold_stable`).
    pub fn open_hold_stable(&self, pose: &[f64]) -> bool {
        each!(self, r => {
            let q = SVector::from_iterator(pose.iter().copied().chain(std::iter::repeat(0.0)));
            r.low.open_hold_stable(&q)
        })
    }

    /// Injects `what` from `at` s on.
    pub fn inject(&mut self, at: f64, what: Injection) {
        each!(self, r => r.injection = Some((at, what)))
    }

    /// Adds `w` to every command of the high level (W's frame and units).
    pub fn set_extra(&mut self, w: &[f64]) {
        each!(self, r => {
            r.extra = SVector::from_iterator(w.iter().copied().chain(std::iter::repeat(0.0)))
        })
    }

    /// Changes the patient's impairment now (1: no voluntary force at all).
    pub fn set_impairment(&mut self, impairment: f64) -> Result<(), String> {
        each!(self, r => match r.plant.patient_mut() {
            Some(p) => p.set_impairment(impairment).map_err(|e| e.to_string()),
            None => Err("no patient".into()),
        })
    }

    /// Simulated time of the next step (s).
    pub fn time(&self) -> f64 {
        each!(self, r => r.time())
    }
}
