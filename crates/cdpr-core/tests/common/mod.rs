//! Helpers shared by the core's integration tests.

/// The property tests' fixed seed and failure persistence (shared with the workspace's).
#[path = "../../../../tests/common/seed.rs"]
pub mod seed;
