//! # controller
//!
//! The dual-loop controller of the PC/104-style architecture in Rosati et al.: a low level
//! (kinematics, force distribution, surveillance) and a high level (assistance). Each loop
//! is a plain struct with a `step`, so that the simulator, the tests, the session and the
//! firmware run the same code.
//!
//! `no_std` unless the `std` feature is on; no allocation; fixed-capacity state.
//!
//! May depend on: `cdpr-core` and `nalgebra` (no default features). Nothing with `std`.
//!
//! Status: the loops are not written yet (issue 6); this crate only fixes the place and
//! the dependency rules.
#![cfg_attr(not(feature = "std"), no_std)]

pub use cdpr_core;
