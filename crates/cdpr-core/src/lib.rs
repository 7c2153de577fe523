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
//! * [`wrist::Wrist`]: the 3-cable universal-joint wrist prosthesis (Sanjuan et al.);
//! * [`point_mass::PointMass`]: a spatial point mass on 4 to 12 cables;
//! * [`planar_body::PlanarBody`]: a planar rigid body (x, y, φ) on 4 to 12 cables;
//! * [`spatial_body::SpatialBody`]: a spatial rigid body (6 DOF) on 7 to 12 cables, its
//!   orientation in either convention of [`pose::Convention`].
//!
//! The general families take their cable exits as [`pulley::Anchor`]s: a point, or a
//! swivelling pulley of given radius and axis (Pott's model), whose wrapped length and
//! tangent point follow the cable. [`fk`] is the forward kinematics (lengths to pose) of
//! every family.
#![cfg_attr(not(feature = "std"), no_std)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod error;
pub mod fk;
pub mod math;
pub mod model;
pub mod planar;
pub mod planar_body;
pub mod point_mass;
pub mod pose;
pub mod pulley;
pub mod shao;
pub mod solve;
pub mod spatial_body;
pub mod stiffness;
pub mod wrist;

pub use error::{DesignError, ModelError};
pub use model::{CableRobot, Kinematics};
pub use nalgebra;
