//! The library half of the `cdpr` command-line package: the parts of the session that other
//! code must reach without running a process: the IPC message types and their validation,
//! and the reader of session logs (used by the binary, the fuzz targets and the tests).
//!
//! May depend on iceoryx2 (for the `ZeroCopySend` derive), serde_json (for the log
//! schemas) and mcap (for reading logs); it holds no I/O and no `anyhow`.

#[path = "session/msg.rs"]
pub mod msg;
pub mod session_log;
pub mod topics;
