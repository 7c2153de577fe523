//! # cdpr-device
//!
//! The files that describe a cable-driven robot and a simulated session, read into
//! validated values in SI units:
//!
//! * [`device`]: device files (`devices/*.toml`): the kinematic model of one of the
//!   papers' three families or of a general family (point mass, planar body, spatial body),
//!   tension bounds, winch, cable, workspace and the `[control]` section; pose and wrench
//!   parsing for the command line.
//! * [`scenario`]: scenario files (`scenarios/*.toml`): the device to simulate, the
//!   patient, the exercise and the plant options.
//! * [`sampling`]: grids of a device's required workspace, with integration weights.
//! * [`caspr`] and [`import`]: CASPR's single-body models (bodies and cables XML) read and
//!   converted into device files of the general families.
//! * [`input`]: the bounded reader every input file goes through (regular files only, at
//!   most a size limit) and the quoting of file contents in messages.
//!
//! Both kinds of file go through one validator: unknown keys are errors, and every range
//! error names the file, the field, the value and the allowed range, in the file's units
//! (SI with the unit in the key; angles in degrees, marked `_deg`). Every failure is a
//! [`FileError`].
//!
//! ```
//! use cdpr_device::{Device, Scenario};
//!
//! # fn main() -> Result<(), cdpr_device::FileError> {
//! let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
//! let device = Device::load(format!("{root}/devices/sophia4.toml"))?;
//! assert_eq!(device.model.cables(), 4);
//! let scenario = Scenario::load(format!("{root}/scenarios/centre-out-impaired.toml"))?;
//! assert_eq!(scenario.device.name, device.name);
//! # Ok(())
//! # }
//! ```
//!
//! May depend on: `cdpr-core` (the models), `nalgebra`, `serde` and `toml` (the files),
//! `thiserror` (the error type) and `libc` (for `O_NONBLOCK`). Never on the solvers of
//! `cdpr-tension`, the controller, the simulator or the CLI.

pub mod caspr;
pub mod device;
pub mod error;
pub mod import;
pub mod input;
pub mod output;
pub mod sampling;
pub mod scenario;
mod validate;

pub use device::{Device, Model, Workspace};
pub use error::FileError;
pub use scenario::Scenario;
