//! # tension
//!
//! The std side of the device designer: device files, Clarabel reference solvers,
//! workspaces, force indices, the design space and its evaluation, design atlases and
//! optimisation.
//!
//! May depend on: `cdpr-core`, `nalgebra`, `clarabel`, `rayon` (atlases),
//! `serde`/`toml`/`serde_json`, `thiserror` (library errors) and `libc` (for `O_NONBLOCK`). It never depends on the controller, the simulator or the CLI.

pub mod atlas;
pub mod design;
pub mod device;
pub mod dispatch;
pub mod indices;
pub mod input;
pub mod optimize;
pub mod output;
pub mod reference;
pub mod workspace;

pub use device::{Device, DeviceError, Model};
