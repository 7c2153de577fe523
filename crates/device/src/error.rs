//! [`FileError`]: why a device or scenario file could not be used.

use std::path::PathBuf;

use crate::input::{InputError, shown};

/// Why a device or scenario file could not be used. Every message starts with the file;
/// a range error also names the field, the value as written and the allowed range, in the
/// file's units.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read: missing, not a regular file, too large, not text.
    #[error("{reason}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why (the message names the path; not a `source`, so it is not printed twice).
        reason: InputError,
    },
    /// The TOML is malformed, a key is unknown or missing, or a value has the wrong type.
    #[error("{}: {message}", shown(path))]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the key and the line).
        message: String,
    },
    /// A value is outside its allowed range.
    #[error(
        "{}: field `{field}` = {value} is out of range; allowed: {allowed}",
        shown(path)
    )]
    Range {
        /// The file.
        path: PathBuf,
        /// Dotted path of the field, as written in the file.
        field: String,
        /// The rejected value, as written (in file units).
        value: String,
        /// The allowed range, in file units.
        allowed: String,
    },
    /// The values of a device file are each in range but together describe an unusable
    /// device.
    #[error("{}: {message}", shown(path))]
    Geometry {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The device file named by a scenario file could not be used.
    #[error("{}: field `device`: {device}", shown(path))]
    Device {
        /// The scenario file.
        path: PathBuf,
        /// The device file's error (it names the device file; not a `source`, so it is
        /// not printed twice).
        device: Box<FileError>,
    },
}

impl FileError {
    /// The file the error is about (for [`FileError::Device`], the scenario file).
    pub fn path(&self) -> &std::path::Path {
        match self {
            FileError::Read { path, .. }
            | FileError::Syntax { path, .. }
            | FileError::Range { path, .. }
            | FileError::Geometry { path, .. }
            | FileError::Device { path, .. } => path,
        }
    }
}
