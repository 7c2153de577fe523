//! Helpers shared by the integration tests.
#![allow(dead_code, clippy::expect_used)]

use std::path::PathBuf;

use cdpr_device::device::Device;

/// The property tests' fixed seed and failure persistence (shared with the workspace's).
#[path = "../../../../tests/common/seed.rs"]
pub mod seed;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Loads `devices/<name>.toml`.
pub fn device(name: &str) -> Device {
    Device::load(root().join("devices").join(format!("{name}.toml"))).expect("device file loads")
}

/// Path of `scenarios/<name>.toml`.
pub fn scenario_path(name: &str) -> PathBuf {
    root().join("scenarios").join(format!("{name}.toml"))
}
