//! # sim
//!
//! Simulated plants, the "hardware" of hardware-in-the-loop emulation: the planar point
//! mass (Sophia-3/4), the spherical-joint arm exoskeleton and the wrist, with cables,
//! winches, encoders and a patient.
//!
//! May depend on: `cdpr-core`, `tension` (device files), `nalgebra`, `thiserror`.
//!
//! Status: the plants are not written yet (issue 5); this crate only fixes the place.

pub use cdpr_core;
