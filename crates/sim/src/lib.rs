//! # sim
//!
//! Simulated plants, the "hardware" of hardware-in-the-loop emulation: what the controller
//! drives when there is no robot. Each plant is a plain struct whose
//! [`Plant::step`]`(commands, dt)` advances the physics and returns the sensor readings;
//! it is deterministic (same seed and inputs, same bits) and much faster than real time.
//!
//! * [`planar::PlanarPlant`]: the Sophia-4 / Sophia-3 point mass sliding on a (tilted)
//!   table with Coulomb + viscous friction; Sophia-3's lower exit rides a ball-screw block
//!   with its own servo dynamics and travel limits.
//! * [`shao::ShaoPlant`]: the arm on a spherical shoulder joint (quaternion state, body
//!   angular velocity), 4 cables, gravity at the cuff.
//! * [`wrist::WristPlant`]: the hand on a universal joint, 3 cables.
//! * Shared by all ([`actuator`]): unilateral cables (stiff spring-damper, `E·A / L`, pull
//!   only, slack reported), winches with a first-order current loop, torque saturation,
//!   rotor + drum inertia, quantising encoders and optional noisy, biased tension sensors.
//! * [`patient`]: impedance about the intended point, minimum-jerk voluntary reaches
//!   scaled by the impairment, seeded tremor and noise; parameters
//!   ([`PatientParams`]) from scenario files (`scenarios/*.toml`, read by `cdpr-device`).
//! * Integration: RK4 with internal substeps (at least [`PlantOptions::substeps`], more
//!   when the stiffest mode needs them); randomness from the self-contained [`rng`].
//!
//! Messages ([`Command`], [`Sensors`]) are `Copy`, `#[repr(C)]`, fixed-size.
//!
//! Devices, scenarios and the plants' parameters ([`PatientParams`], [`PlantOptions`])
//! are those of `cdpr-device`.
//!
//! [`PatientParams`]: cdpr_device::scenario::PatientParams
//! [`PlantOptions`]: cdpr_device::scenario::PlantOptions
//! [`PlantOptions::substeps`]: cdpr_device::scenario::PlantOptions::substeps
//!
//! May depend on: `cdpr-core` (models), `cdpr-device` (device and scenario files),
//! `nalgebra` and `thiserror`. Never on the tension solvers, the controller or the CLI.

pub mod actuator;
pub mod any;
pub mod error;
mod integrate;
pub mod patient;
pub mod planar;
pub mod plant;
pub mod rng;
pub mod shao;
pub mod types;
pub mod wrist;

pub use actuator::WinchParams;
pub use any::AnyPlant;
pub use cdpr_core;
pub use error::SimError;
pub use patient::Patient;
pub use planar::{PlanarPlant, Sophia3Plant, Sophia4Plant};
pub use plant::{Plant, PlantInfo};
pub use shao::ShaoPlant;
pub use types::{Command, Initial, Sensors, TrueState};
pub use wrist::WristPlant;
