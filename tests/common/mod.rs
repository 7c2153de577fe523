//! Helpers shared by the integration tests of the facade crate.

pub mod oracles;
pub mod seed;
