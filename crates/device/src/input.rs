//! Reading the files the tools are given, and quoting what came from them.
//!
//! Every file the tools read (device and scenario files, pose CSVs, session logs) goes
//! through [`read_bytes`] or [`read_text`]: the path must name a regular file (a FIFO would
//! block, a character device such as `/dev/zero` never ends), it is opened without blocking
//! and checked again once open, and it is read up to a size limit. Errors name the path.
//!
//! Text that came from a file or the command line is quoted in messages through
//! [`escape`] (control characters written as escapes, so a name cannot drive the
//! terminal) and [`excerpt`] (at most a short prefix); numbers through [`Num`] (exponent
//! form for extreme magnitudes, not 309 digits).

use std::borrow::Cow;
use std::fmt;
use std::fs::{File, Metadata, OpenOptions};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Largest device or scenario file (bytes): the real ones are a few KiB.
pub const TOML_LIMIT: u64 = 1 << 20;
/// Largest pose file of `cdpr solve --poses` (bytes).
pub const CSV_LIMIT: u64 = 64 << 20;
/// Largest session log `cdpr report` reads (bytes); the log is read into memory.
pub const LOG_LIMIT: u64 = 4 << 30;

/// Why an input file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The path does not exist or cannot be opened.
    #[error("{}: cannot open: {error}", shown(path))]
    Open {
        /// The file.
        path: PathBuf,
        /// The I/O error (in the message; not a `source`, so it is not printed twice).
        error: std::io::Error,
    },
    /// The path names something that is not a regular file.
    #[error("{}: not a regular file (it is a {kind}); give a file", shown(path))]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is instead: directory, FIFO, character device, …
        kind: &'static str,
    },
    /// The file is larger than the limit for its kind.
    #[error(
        "{}: {} is too large for {what}; allowed: at most {}",
        shown(path),
        bytes(*size),
        bytes(*limit)
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size, or the bytes read when it grew while being read.
        size: u64,
        /// The limit.
        limit: u64,
        /// What the file was read as ("a device file").
        what: &'static str,
    },
    /// Reading failed part way.
    #[error("{}: cannot read: {error}", shown(path))]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error (in the message; not a `source`, so it is not printed twice).
        error: std::io::Error,
    },
    /// The file is not UTF-8 text.
    #[error("{}: not UTF-8 text (invalid byte at offset {offset})", shown(path))]
    NotText {
        /// The file.
        path: PathBuf,
        /// Offset of the first invalid byte.
        offset: usize,
    },
}

/// A path for a message, with control characters escaped.
pub fn shown(path: &Path) -> String {
    escape(&path.display().to_string()).into_owned()
}

/// A byte count for a message: `512 bytes`, `3.2 MiB`, `8.0 GiB`.
pub fn bytes(n: u64) -> String {
    const UNITS: [&str; 6] = ["KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    if n < 1024 {
        return format!("{n} bytes");
    }
    let mut v = n as f64 / 1024.0;
    let mut unit = UNITS[0];
    for u in UNITS.iter().skip(1) {
        if v < 1024.0 {
            break;
        }
        v /= 1024.0;
        unit = u;
    }
    format!("{v:.1} {unit}")
}

fn kind_of(meta: &Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("FIFO");
        }
        if t.is_char_device() {
            return Some("character device");
        }
        if t.is_block_device() {
            return Some("block device");
        }
        if t.is_socket() {
            return Some("socket");
        }
    }
    Some("special file")
}

/// Whether `path` names a regular file (following symbolic links).
pub fn is_regular_file(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| m.file_type().is_file())
}

/// Opens `path` for reading if it is a regular file; returns the file and its size.
///
/// The type is checked before opening (opening a FIFO blocks until a writer comes) and
/// again on the open file (the path may have been replaced in between); the open itself
/// does not block.
pub fn open_regular(path: &Path) -> Result<(File, u64), InputError> {
    let open_err = |error| InputError::Open {
        path: path.to_path_buf(),
        error,
    };
    let not_regular = |kind| InputError::NotRegular {
        path: path.to_path_buf(),
        kind,
    };
    let meta = std::fs::metadata(path).map_err(open_err)?;
    if let Some(kind) = kind_of(&meta) {
        return Err(not_regular(kind));
    }
    let mut options = OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(open_err)?;
    let meta = file.metadata().map_err(open_err)?;
    if let Some(kind) = kind_of(&meta) {
        return Err(not_regular(kind));
    }
    Ok((file, meta.len()))
}

/// Reads a whole regular file of at most `limit` bytes; `what` names it in the error
/// ("a device file").
pub fn read_bytes(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, InputError> {
    let (file, size) = open_regular(path)?;
    let too_large = |size| InputError::TooLarge {
        path: path.to_path_buf(),
        size,
        limit,
        what,
    };
    if size > limit {
        return Err(too_large(size));
    }
    let mut buf = Vec::new();
    buf.try_reserve_exact(usize::try_from(size).unwrap_or(usize::MAX))
        .map_err(|_| too_large(size))?;
    file.take(limit.saturating_add(1))
        .read_to_end(&mut buf)
        .map_err(|error| InputError::Read {
            path: path.to_path_buf(),
            error,
        })?;
    if buf.len() as u64 > limit {
        return Err(too_large(buf.len() as u64));
    }
    Ok(buf)
}

/// [`read_bytes`], as UTF-8 text.
pub fn read_text(path: &Path, limit: u64, what: &'static str) -> Result<String, InputError> {
    let buf = read_bytes(path, limit, what)?;
    String::from_utf8(buf).map_err(|e| InputError::NotText {
        path: path.to_path_buf(),
        offset: e.utf8_error().valid_up_to(),
    })
}

/// Whether `c` must not reach a terminal raw: control characters (C0, DEL, C1) and the
/// bidirectional overrides and isolates, which reorder what is displayed.
fn unsafe_char(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// `s` with control characters written as escapes (`\n`, `\t`, `\u{1b}`); printable text,
/// including non-ASCII (°, µ), is kept.
pub fn escape(s: &str) -> Cow<'_, str> {
    if !s.chars().any(unsafe_char) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if unsafe_char(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// At most `max` characters of `s`, escaped, with the length of the rest when cut.
pub fn excerpt(s: &str, max: usize) -> String {
    match s.char_indices().nth(max) {
        None => escape(s).into_owned(),
        Some((cut, _)) => format!(
            "{}… ({} more)",
            escape(&s[..cut]),
            bytes((s.len() - cut) as u64)
        ),
    }
}

/// Each line of a parser's message cut to `max` characters (a TOML error quotes the
/// offending line and underlines it, twice the size of a huge value).
pub fn shorten_lines(message: &str, max: usize) -> String {
    message
        .lines()
        .map(|l| excerpt(l, max))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A number for a message: plain for moderate magnitudes (`0.25`, `100`), exponent form
/// beyond (`1e308`, `2.9e-9`), so a message never holds hundreds of digits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v.is_finite() && v != 0.0 && !(1e-6..1e15).contains(&a) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn numbers_stay_short() {
        assert_eq!(Num(1e308).to_string(), "1e308");
        assert_eq!(Num(-2.9e-9).to_string(), "-2.9e-9");
        assert_eq!(Num(0.25).to_string(), "0.25");
        assert_eq!(Num(100.0).to_string(), "100");
        assert_eq!(Num(0.0).to_string(), "0");
        assert_eq!(Num(f64::NAN).to_string(), "NaN");
        assert_eq!(Num(f64::NEG_INFINITY).to_string(), "-inf");
        assert!(Num(f64::MAX).to_string().len() < 30);
        assert!(Num(f64::MIN_POSITIVE).to_string().len() < 30);
    }

    #[test]
    fn control_characters_are_escaped_and_excerpts_cut() {
        assert_eq!(escape("Sophia-4 (°, µm)"), "Sophia-4 (°, µm)");
        assert_eq!(escape("a\u{1b}[31mred\n"), "a\\u{1b}[31mred\\n");
        assert_eq!(escape("x\u{202e}y"), "x\\u{202e}y");
        let long = "x".repeat(1000);
        let e = excerpt(&long, 10);
        assert!(e.starts_with("xxxxxxxxxx… ("), "{e}");
        assert!(e.len() < 40, "{e}");
        assert_eq!(excerpt("short", 10), "short");
        assert_eq!(bytes(100), "100 bytes");
        assert_eq!(bytes(3 << 20), "3.0 MiB");
    }

    #[test]
    fn only_regular_files_are_read() {
        let dir = std::env::temp_dir();
        let e = read_text(&dir, TOML_LIMIT, "a device file").unwrap_err();
        assert!(
            matches!(
                e,
                InputError::NotRegular {
                    kind: "directory",
                    ..
                }
            ),
            "{e}"
        );
        #[cfg(unix)]
        {
            let e = read_text(Path::new("/dev/zero"), TOML_LIMIT, "a device file").unwrap_err();
            assert!(e.to_string().contains("character device"), "{e}");
        }
        let e = read_text(Path::new("/nonexistent/x.toml"), TOML_LIMIT, "x").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/x.toml: cannot open"),
            "{e}"
        );
    }
}
