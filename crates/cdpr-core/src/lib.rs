//! # cdpr-core
//!
//! The allocation-free heart of the toolkit: geometry, kinematics and tension solvers for
//! cable-driven parallel robots, written so that the same code runs on a desktop, in the
//! simulator and on a Cortex-M4F motor board.
//!
//! * `#![no_std]`, no `alloc`: every type is fixed-size (`nalgebra` static matrices, const
//!   generics), and nothing on a hot path can panic.
//! * Errors are small `Copy` enums ([`ModelError`]).
//! * Units are SI throughout (m, N, N·m, rad, s); degrees never appear in this crate.
//! * The models and solvers are generic over the scalar ([`math::Real`]: `f64` by default,
//!   `f32` on a motor board whose FPU is single precision), in nalgebra's style;
//!   `CableRobot<N, M>`, `Bounds<M>` and the rest mean the `f64` versions.
//!
//! May depend on: `nalgebra` (without default features, with `libm`) and `libm`. Nothing else.
//!
//! ## Device families
//! Every family implements [`CableRobot`]:
//! * [`planar::PlanarRobot`]: the Sophia-3 / Sophia-4 point-mass robots (Rosati et al.);
//! * [`shao::ShaoExo`]: the 4-cable spherical-joint shoulder exoskeleton (Shao et al.);
//! * [`wrist::Wrist`]: the 3-cable universal-joint wrist prosthesis (Sanjuan et al.).
#![cfg_attr(not(feature = "std"), no_std)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod error;
pub mod math;
pub mod model;
pub mod planar;
pub mod shao;
pub mod solve;
pub mod wrist;

pub use error::ModelError;
pub use model::{CableRobot, Kinematics};
pub use nalgebra;
