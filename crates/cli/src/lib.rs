//! The library half of the `cdpr` command-line package: the parts of the session that other
//! code must reach without running a process, today the IPC message types and their
//! validation (used by the binary, the fuzz targets and the tests).
//!
//! May depend on iceoryx2 (for the `ZeroCopySend` derive) and serde_json (for the log
//! schemas); it holds no I/O and no `anyhow`.

#[path = "session/msg.rs"]
pub mod msg;
