//! # controller
//!
//! The dual-loop controller of the PC/104 architecture in Rosati et al.:
//! * [`low`]: the low level (1 kHz by default, up to 10 kHz) — forward kinematics from the
//!   encoders, force distribution with force scaling, torque commands, surveillance and a
//!   latched fault state machine (Idle → Armed → Running → SafeHold or Fault);
//! * [`high`]: the high level — minimum-jerk reaches, impedance tunnel with help on lack of
//!   progress, virtual walls, adaptive assist-as-needed with forgetting (and its
//!   movement-specific and time-based variants).
//!
//! Each loop is a plain struct with a `step`, so the simulator, the tests, the session and
//! the firmware all run the same code. `no_std` unless the `std` feature is on; no
//! allocation; all state is fixed-size. The low level is generic over the scalar
//! (`cdpr_core::math::Real`, `f64` unless said otherwise; the motor board runs it in `f32`).
//!
//! May depend on: `cdpr-core`, `nalgebra` (no default features) and `libm`. Nothing with `std`.
#![cfg_attr(not(feature = "std"), no_std)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod high;
pub mod low;

pub use cdpr_core;

/// Square root through libm (works without std).
#[inline]
pub(crate) fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}
