//! # cdpr
//!
//! A Rust toolkit for cable-driven rehabilitation robots: a device designer (geometry,
//! tensions, workspaces, force indices), a real-time controller that also builds for a
//! Cortex-M4F motor board, and a simulator for hardware-in-the-loop emulation.
//!
//! This facade re-exports the workspace crates and owns the cross-crate tests (`tests/`)
//! and benchmarks (`benches/`).
//!
//! ## Features
//! * `std` (default): adds [`device`] (device and scenario files), [`tension`] (reference
//!   solvers, workspaces, indices) and [`sim`] (the plants). Without it, only the `no_std`
//!   crates [`core`] and [`controller`] are available.
//!
//! May depend on: the workspace crates only.
#![cfg_attr(not(feature = "std"), no_std)]

pub use cdpr_controller as controller;
pub use cdpr_core as core;
#[cfg(feature = "std")]
pub use cdpr_device as device;
#[cfg(feature = "std")]
pub use cdpr_sim as sim;
#[cfg(feature = "std")]
pub use cdpr_tension as tension;
