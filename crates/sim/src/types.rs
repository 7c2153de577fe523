//! The plain `Copy` message types that cross the plant boundary: motor commands in,
//! sensor readings out, plus the "true" state for logging and an initial condition.
//!
//! All are fixed-size (`[f64; M]`, counts as `i64`, `#[repr(C)]`) so that they can become
//! shared-memory payloads without change.

/// What the controller sends to the plant every control period (held constant over it).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Command<const M: usize> {
    /// Motor torque command per winch (N·m at the drum); positive winds the cable in (pulls).
    /// Saturated at ± the device's rated torque; a non-finite entry is taken as 0.
    pub motor_torque: [f64; M],
    /// Sophia-3 only: set-point of the moving pulley block along its guide (m, world x).
    /// Clamped to the travel; non-finite holds the last set-point. Ignored by other plants.
    pub slider_position: f64,
}

impl<const M: usize> Command<M> {
    /// All torques zero, slider set-point 0.
    pub fn zero() -> Self {
        Self {
            motor_torque: [0.0; M],
            slider_position: 0.0,
        }
    }

    /// The given torques (N·m), slider set-point 0.
    pub fn torques(motor_torque: [f64; M]) -> Self {
        Self {
            motor_torque,
            slider_position: 0.0,
        }
    }
}

/// What the plant's sensors report after a step: the controller's only view of the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Sensors<const M: usize> {
    /// Number of steps completed (1 after the first step).
    pub step: u64,
    /// Simulated time at the end of the step (s).
    pub time: f64,
    /// Drum encoder counts per winch: `floor(θ · ppr / 2π)` with θ the drum angle from its
    /// zero, positive when paying cable out. Cable paid out = zero length
    /// ([`crate::PlantInfo::encoder_zero_lengths`]) + counts · 2πr/ppr.
    pub encoder_counts: [i64; M],
    /// Measured cable tensions (N): true tension + bias + noise. All 0 when the plant has no
    /// tension sensors (`tension_valid` false).
    pub tension: [f64; M],
    /// Whether the plant has tension sensors.
    pub tension_valid: bool,
    /// Sophia-3: encoder of the block's gearmotor, `floor(x_block / (lead / ppr))` with the
    /// winch ppr. 0 for other plants.
    pub slider_counts: i64,
}

/// The simulator's "true" state after a step, for logging and tests (never for control).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrueState<const N: usize, const M: usize> {
    /// Simulated time (s).
    pub time: f64,
    /// Pose in the model's coordinates (planar: x, y in m; Shao: α, β, γ in rad; wrist:
    /// θx, θy in rad).
    pub pose: [f64; N],
    /// The twist that W is dual to (planar: velocity, m/s; Shao: angular velocity in the
    /// global frame, rad/s, i.e. `E(q) q̇`; wrist: θ̇x, θ̇y, rad/s).
    pub velocity: [f64; N],
    /// Cable tensions (N), never negative.
    pub tension: [f64; M],
    /// Whether each cable is slack (geometric length ≤ paid-out length).
    pub slack: [bool; M],
    /// Motor torques after the current loop (N·m), positive pulling.
    pub motor_torque: [f64; M],
    /// Drum angles from their zero (rad), positive paying out.
    pub drum_angle: [f64; M],
    /// Drum speeds (rad/s).
    pub drum_speed: [f64; M],
    /// Unstretched cable paid out by each winch (m).
    pub paid_out: [f64; M],
    /// Geometric cable length, exit to attachment (m).
    pub cable_length: [f64; M],
    /// Sophia-3: block position (m); NaN for other plants.
    pub slider_position: f64,
    /// Sophia-3: block velocity (m/s); NaN for other plants.
    pub slider_velocity: f64,
    /// Generalized force the patient exerts (W's units); zero without a patient.
    pub patient_force: [f64; N],
    /// The patient's force deficit in this state (W's units; zero without a patient): what
    /// the impaired patient lacks against the same patient healthy (`Patient::deficit`).
    pub patient_deficit: [f64; N],
    /// The patient's current target pose (NaN without a patient).
    pub patient_target: [f64; N],
    /// The point the patient intends to be at now (minimum-jerk path; NaN without a patient).
    pub patient_intended: [f64; N],
    /// Mechanical energy of the moving body (kinetic + gravitational, J).
    pub energy: f64,
    /// Integrator substeps used in the last step.
    pub substeps: u32,
}

/// An initial condition: where the plant starts and how the cables are pretensioned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Initial<const N: usize, const M: usize> {
    /// Pose (model coordinates, SI).
    pub pose: [f64; N],
    /// Initial twist (same meaning as [`TrueState::velocity`]).
    pub velocity: [f64; N],
    /// Cable pretension (N, ≥ 0). Each cable's paid-out length is set so that its stretch
    /// gives this tension, and each motor's torque is `r · tension` (the current loop has
    /// settled), so the drums start in equilibrium and the controller can take over.
    pub tension: [f64; M],
}

impl<const N: usize, const M: usize> Initial<N, M> {
    /// At rest at `pose`, every cable at `tension` (N).
    pub fn at_rest(pose: [f64; N], tension: f64) -> Self {
        Self {
            pose,
            velocity: [0.0; N],
            tension: [tension; M],
        }
    }
}
