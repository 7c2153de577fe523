//! Output: standard output without panics, and output files written whole.
//!
//! `println!` panics when the write fails. Here a reader that went away
//! (`cdpr device list | head -1`) ends the command quietly with status 0 ([`Closed`]), and
//! any other failure (`> /dev/full`: no space left) is an error that names standard output.
//! Output files: `cdpr_tension::output`.

use std::fmt;
use std::io::{self, Write};

/// Standard output was closed by its reader (broken pipe): stop quietly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Closed;

impl fmt::Display for Closed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("standard output was closed")
    }
}

impl std::error::Error for Closed {}

/// The error for a failed write to standard output.
pub fn error(e: io::Error) -> anyhow::Error {
    if e.kind() == io::ErrorKind::BrokenPipe {
        anyhow::Error::new(Closed)
    } else {
        anyhow::Error::new(e).context("cannot write to standard output")
    }
}

/// Writes one line to standard output.
pub fn line(args: fmt::Arguments<'_>) -> anyhow::Result<()> {
    let mut out = io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .map_err(error)
}

/// Flushes standard output (at the end of a command: buffered text must not be lost
/// silently).
pub fn flush() -> anyhow::Result<()> {
    io::stdout().lock().flush().map_err(error)
}

/// Whether `e` is (caused by) a closed standard output.
pub fn is_closed(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.downcast_ref::<Closed>().is_some())
}

/// `println!` that returns its error (`?` in a function returning `anyhow::Result`).
macro_rules! outln {
    () => {
        $crate::out::line(format_args!(""))?
    };
    ($($arg:tt)*) => {
        $crate::out::line(format_args!($($arg)*))?
    };
}
pub(crate) use outln;

pub use cdpr_device::output::{output_dir, write_file, write_with};
