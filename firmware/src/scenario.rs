//! The recorded input vector and its encoding, shared word for word by three builds:
//! the firmware's `build.rs` (host: generates the table), the firmware image (target: decodes
//! and replays it) and the root package's `tests/firmware_qemu.rs` (host: regenerates the
//! table, replays it through the host build and compares). `no_std`, no allocation; only
//! `cdpr_core` and `controller` are used.
//!
//! The generator is an ideal kinematic plant of the Sophia-4 (devices/sophia4.toml): exact
//! encoder counts of a known pose path, rounded to the nearest count, plus the high level's
//! commands. It runs only on the host; the target replays the bytes, so both builds see
//! bit-identical inputs (checked with an FNV-1a hash the firmware reports).
#![allow(dead_code)]

use cdpr_controller::low::{
    Command, Config, Fault, Input, Output, Request, Saturation, State, StopConfig,
};
use cdpr_core::CableRobot;
use cdpr_core::math::Real;
use cdpr_core::nalgebra::SVector;
use cdpr_core::planar::{Exit, PlanarRobot, Sophia4};
use cdpr_core::solve::{Bounds, Objective};

/// Control period (s): the low level at 1 kHz.
pub const DT: f64 = 1e-3;
/// Cable length per encoder count (m): 2π · 16 mm drum / 4000 ppr.
pub const LENGTH_PER_COUNT: f64 = 2.0 * core::f64::consts::PI * 0.016 / 4000.0;
/// Number of periods in the recording.
pub const RECORDS: usize = 480;
/// Bytes per encoded period.
pub const RECORD_BYTES: usize = 34;
/// Controller variants replayed over the same inputs: 0 = the device file (flat table, no
/// gravity load: exact force scaling), 1 = the same robot on a table tilted by 20° (gravity
/// compensation on: force scaling bisects, the most expensive path of the low level).
pub const VARIANTS: usize = 2;
/// 20° in rad.
pub const TILT_RAD: f64 = 0.349_065_850_398_865_9;

/// The Sophia-4 of devices/sophia4.toml, flat (`variant` 0) or tilted by 20° (`variant` 1),
/// computing in `T` (the plant and the host reference in f64, the motor board in f32; the
/// parameters are the same decimal numbers, rounded to `T`).
pub fn robot<T: Real>(variant: usize) -> Option<PlanarRobot<4, T>> {
    let tilt = if variant == 0 { 0.0 } else { TILT_RAD };
    let fixed = |x: f64, y: f64| Exit::Fixed {
        x: T::of(x),
        y: T::of(y),
    };
    PlanarRobot::new(
        [
            fixed(-0.20, -0.30),
            fixed(0.20, -0.30),
            fixed(0.45, 0.30),
            fixed(-0.45, 0.30),
        ],
        T::of(0.8),
        T::of(tilt),
    )
    .ok()
}

/// The low level's configuration (devices/sophia4.toml; rigid cables, since the ideal plant
/// reports unstretched = geometric lengths), in `T`.
pub fn config<T: Real>() -> Option<Config<2, 4, T>> {
    Some(Config {
        dt: T::of(DT),
        bounds: Bounds::uniform(T::of(5.0), T::of(87.0)).ok()?,
        drum_radius: T::of(0.016),
        length_per_count: T::of(LENGTH_PER_COUNT),
        cable_compliance: T::zero(),
        home: SVector::<T, 2>::zeros(),
        watchdog_periods: 3,
        stale_encoder_periods: 5,
        max_encoder_step: 400,
        workspace_min: SVector::<T, 2>::new(T::of(-0.25), T::of(-0.2)),
        workspace_max: SVector::<T, 2>::new(T::of(0.25), T::of(0.2)),
        workspace_margin: T::of(0.03),
        max_speed: T::of(2.0),
        velocity_cutoff_hz: T::of(30.0),
        fk_iterations: 4,
        fk_tolerance: T::of(1e-4),
        gravity_compensation: true,
        saturation: Saturation::ScaleAssistance,
        objective: Objective::MinNorm,
        axial_force_limit: T::INFINITY,
        stop: StopConfig {
            damping: T::of(60.0),
            stiffness: T::of(600.0),
            rest_speed: T::of(0.005),
            ramp_time: T::of(0.2),
            max_wrench: T::of(40.0),
        },
    })
}

/// One period of the recording.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Encoder counts (positive = paid out), zero at the home pose.
    pub counts: [i32; 4],
    /// Encoder reading sequence number.
    pub encoder_seq: u32,
    /// High-level command sequence number (unchanged = the high level is silent).
    pub command_seq: u32,
    /// Requested assistance wrench (N), stored as f32 so that the value the controller sees
    /// is exact on both sides and in either precision.
    pub wrench: [f32; 2],
    /// Emergency stop.
    pub estop: bool,
    /// 0 none, 1 arm, 2 disarm, 3 reset.
    pub request: u8,
}

impl Record {
    /// Little-endian encoding.
    pub fn to_bytes(self) -> [u8; RECORD_BYTES] {
        let mut b = [0u8; RECORD_BYTES];
        for (i, c) in self.counts.iter().enumerate() {
            b[4 * i..4 * i + 4].copy_from_slice(&c.to_le_bytes());
        }
        b[16..20].copy_from_slice(&self.encoder_seq.to_le_bytes());
        b[20..24].copy_from_slice(&self.command_seq.to_le_bytes());
        b[24..28].copy_from_slice(&self.wrench[0].to_bits().to_le_bytes());
        b[28..32].copy_from_slice(&self.wrench[1].to_bits().to_le_bytes());
        b[32] = u8::from(self.estop);
        b[33] = self.request;
        b
    }

    /// Decodes [`Record::to_bytes`].
    pub fn from_bytes(b: &[u8; RECORD_BYTES]) -> Self {
        let w = |i: usize| [b[i], b[i + 1], b[i + 2], b[i + 3]];
        Record {
            counts: [
                i32::from_le_bytes(w(0)),
                i32::from_le_bytes(w(4)),
                i32::from_le_bytes(w(8)),
                i32::from_le_bytes(w(12)),
            ],
            encoder_seq: u32::from_le_bytes(w(16)),
            command_seq: u32::from_le_bytes(w(20)),
            wrench: [
                f32::from_bits(u32::from_le_bytes(w(24))),
                f32::from_bits(u32::from_le_bytes(w(28))),
            ],
            estop: b[32] != 0,
            request: b[33],
        }
    }

    /// The controller input of this period, in `T`.
    pub fn input<T: Real>(&self) -> Input<2, 4, T> {
        Input {
            encoder_counts: [
                i64::from(self.counts[0]),
                i64::from(self.counts[1]),
                i64::from(self.counts[2]),
                i64::from(self.counts[3]),
            ],
            encoder_seq: self.encoder_seq,
            command: Command {
                seq: self.command_seq,
                wrench: SVector::<T, 2>::new(
                    T::of(f64::from(self.wrench[0])),
                    T::of(f64::from(self.wrench[1])),
                ),
            },
            estop: self.estop,
            request: match self.request {
                1 => Request::Arm,
                2 => Request::Disarm,
                3 => Request::Reset,
                _ => Request::None,
            },
        }
    }
}

/// FNV-1a (64 bit) of a byte string, streaming.
pub fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a offset basis.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

// ---- The generator (host side; compiled but unused in the image) ----

/// Phases of the recording (period indices).
const ARM_1: usize = 5;
const SCALE_WINDOWS: [(usize, usize); 3] = [(60, 80), (150, 170), (250, 262)];
const WATCHDOG: (usize, usize) = (200, 210);
const ESTOP: (usize, usize) = (300, 303);
const RESET: usize = 305;
const HOME_AGAIN: usize = 350;
const ARM_2: usize = 355;
const NAN_COMMAND: usize = 470;

fn lissajous(t: f64, ramp: f64, ax: f64, fx: f64, ay: f64, fy: f64) -> SVector<f64, 2> {
    use cdpr_core::math::sin;
    let two_pi = 2.0 * core::f64::consts::PI;
    SVector::<f64, 2>::new(ax * sin(two_pi * fx * t), ay * sin(two_pi * fy * t)) * ramp
}

fn ramp(t: f64, rise: f64) -> f64 {
    if t >= rise { 1.0 } else { t / rise }
}

/// The plant's pose in period `k` (first run: a Lissajous figure, held through the
/// emergency stop, walked back home while Idle; second run: a smaller figure).
fn pose(k: usize) -> SVector<f64, 2> {
    let first = |k: usize| {
        let t = k.saturating_sub(ARM_1 + 1) as f64 * DT;
        lissajous(t, ramp(t, 0.1), 0.12, 0.8, 0.08, 1.3)
    };
    if k <= ARM_1 {
        SVector::zeros()
    } else if k < ESTOP.0 {
        first(k)
    } else if k < RESET {
        first(ESTOP.0)
    } else if k < HOME_AGAIN {
        let s = (k - RESET) as f64 / (HOME_AGAIN - RESET) as f64;
        first(ESTOP.0) * (1.0 - s)
    } else if k <= ARM_2 {
        SVector::zeros()
    } else {
        let t = (k - ARM_2 - 1) as f64 * DT;
        lissajous(t, ramp(t, 0.05), 0.06, 1.5, -0.1, 1.0)
    }
}

/// The high level's request in period `k` (N).
fn wrench(k: usize) -> [f32; 2] {
    use cdpr_core::math::{cos, sin};
    if k == NAN_COMMAND {
        return [f32::NAN, 0.0];
    }
    let t = k as f64 * DT;
    let two_pi = 2.0 * core::f64::consts::PI;
    let w = match SCALE_WINDOWS
        .iter()
        .position(|(a, b)| (*a..*b).contains(&k))
    {
        // Far beyond f_max: force scaling must act.
        Some(0) => [0.0, 400.0],
        Some(1) => [-300.0, 250.0],
        Some(_) => [350.0, -350.0],
        None => [15.0 * cos(two_pi * 2.0 * t), 10.0 * sin(two_pi * 1.5 * t)],
    };
    [w[0] as f32, w[1] as f32]
}

fn round(x: f64) -> i32 {
    if x >= 0.0 {
        (x + 0.5) as i32
    } else {
        (x - 0.5) as i32
    }
}

/// Period `k` of the recording, from the ideal plant `robot` (use `robot::<f64>(0)`).
pub fn generate(robot: &Sophia4, k: usize) -> Record {
    let lengths = |q: &SVector<f64, 2>| {
        robot
            .kinematics(q)
            .map_or(SVector::<f64, 4>::zeros(), |k| k.lengths)
    };
    let l0 = lengths(&SVector::zeros());
    let l = lengths(&pose(k));
    let counts = core::array::from_fn(|i| round((l[i] - l0[i]) / LENGTH_PER_COUNT));
    let command_seq = if (WATCHDOG.0..WATCHDOG.1).contains(&k) {
        WATCHDOG.0 as u32
    } else {
        k as u32 + 1
    };
    Record {
        counts,
        encoder_seq: k as u32 + 1,
        command_seq,
        wrench: wrench(k),
        estop: (ESTOP.0..ESTOP.1).contains(&k),
        request: if k == ARM_1 || k == ARM_2 {
            1
        } else if k == RESET {
            3
        } else {
            0
        },
    }
}

// ---- The output encoding (both sides) ----

/// Number of values reported per period.
pub const FIELDS: usize = 27;
/// Index of the first f64 field; the fields before it are integers and must match exactly.
pub const FIRST_FLOAT: usize = 8;
/// Field names, in order.
pub const FIELD_NAMES: [&str; FIELDS] = [
    "state",
    "fault",
    "fault_index",
    "motors_enabled",
    "transitions",
    "transition_from",
    "transition_to",
    "transition_reason",
    "fault_value",
    "scale",
    "tension0",
    "tension1",
    "tension2",
    "tension3",
    "torque0",
    "torque1",
    "torque2",
    "torque3",
    "pose_x",
    "pose_y",
    "velocity_x",
    "velocity_y",
    "exerted_x",
    "exerted_y",
    "requested_x",
    "requested_y",
    "fk_residual",
];

/// A stable code, an index and a value for a fault.
fn fault_parts(f: Option<Fault>) -> (u64, u64, f64) {
    match f {
        None => (0, 0, 0.0),
        Some(Fault::EmergencyStop) => (1, 0, 0.0),
        Some(Fault::StaleEncoders) => (2, 0, 0.0),
        Some(Fault::EncoderJump { cable }) => (3, cable as u64, 0.0),
        Some(Fault::NonFiniteCommand) => (4, 0, 0.0),
        Some(Fault::Kinematics { residual }) => (5, 0, residual),
        Some(Fault::Workspace { coordinate }) => (6, coordinate as u64, 0.0),
        Some(Fault::Overspeed) => (7, 0, 0.0),
        Some(Fault::Distribution(_)) => (8, 0, 0.0),
        Some(Fault::TensionBounds { cable }) => (9, cable as u64, 0.0),
        Some(Fault::Watchdog) => (10, 0, 0.0),
    }
}

fn state_code(s: State) -> u64 {
    u64::from(s.code())
}

/// The reported values of one period: integers first, then the f64 bit patterns of the
/// values (an f32 value widened to f64, exactly).
pub fn fields<T: Real>(o: &Output<2, 4, T>) -> [u64; FIELDS] {
    let (fault, fault_index, fault_value) = fault_parts(o.fault);
    let (from, to, reason) = match o.transition {
        Some(t) => (
            state_code(t.from),
            state_code(t.to),
            fault_parts(t.reason).0,
        ),
        None => (0xff, 0xff, 0xff),
    };
    let b = |x: T| x.to_f64().to_bits();
    [
        state_code(o.state),
        fault,
        fault_index,
        u64::from(o.motors_enabled),
        u64::from(o.transitions),
        from,
        to,
        reason,
        fault_value.to_bits(),
        b(o.scale),
        b(o.tensions[0]),
        b(o.tensions[1]),
        b(o.tensions[2]),
        b(o.tensions[3]),
        b(o.motor_torques[0]),
        b(o.motor_torques[1]),
        b(o.motor_torques[2]),
        b(o.motor_torques[3]),
        b(o.pose[0]),
        b(o.pose[1]),
        b(o.velocity[0]),
        b(o.velocity[1]),
        b(o.exerted[0]),
        b(o.exerted[1]),
        b(o.requested[0]),
        b(o.requested[1]),
        b(o.fk_residual),
    ]
}
