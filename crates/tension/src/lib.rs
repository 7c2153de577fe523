//! # tension
//!
//! The std side of the device designer: Clarabel reference solvers, workspaces, force
//! indices, the design space and its evaluation, design atlases and optimisation, on the devices read by `cdpr-device`.
//!
//! May depend on: `cdpr-core`, `cdpr-device` (device files), `nalgebra`, `clarabel`,
//! `rayon` (atlases, translation workspaces), `serde`, `thiserror` (library errors). It never depends
//! on the controller, the simulator or the CLI.

pub mod atlas;
pub mod design;
pub mod dispatch;
pub mod indices;
pub mod optimize;
pub mod reference;
pub mod translation;
pub mod workspace;
