//! Output: standard output without panics, and output files written whole.
//!
//! `println!` panics when the write fails. Here a reader that went away
//! (`cdpr device list | head -1`) ends the command quietly with status 0 ([`Closed`]), and
//! any other failure (`> /dev/full`: no space left) is an error that names standard output.
//! Output files go into a folder checked by [`output_dir`] and are written by
//! [`write_with`] / [`write_file`] through a temporary file and a rename.

use std::fmt;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use cdpr_device::input::shown;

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

// ---------------------------------------------------------------------------------------
// Output files.

/// Kernel file systems: never a place for output files (writing "plots" into `/dev` or
/// `/proc` reaches devices and kernel settings).
const KERNEL_FOLDERS: [&str; 3] = ["/dev", "/proc", "/sys"];

/// Creates the folder `dir` for output files. Refuses a path that exists and is not a
/// folder, and any folder inside `/dev`, `/proc` or `/sys` (symbolic links resolved).
pub fn output_dir(dir: &Path) -> anyhow::Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!(
            "{}: the output folder exists and is not a folder",
            shown(dir)
        );
    }
    let abs = if dir.is_absolute() {
        dir.to_path_buf()
    } else {
        std::env::current_dir()
            .context("cannot read the working directory")?
            .join(dir)
    };
    // The nearest folder that exists, with its links resolved, decides where it is.
    let real = abs
        .ancestors()
        .find_map(|p| p.canonicalize().ok())
        .unwrap_or(abs.clone());
    if let Some(k) = KERNEL_FOLDERS.iter().find(|k| real.starts_with(k)) {
        bail!(
            "{}: refusing to write output files into {k} (a kernel file system); give another folder with --out",
            shown(dir)
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", shown(dir)))
}

/// A temporary path beside `path` with the same extension (plotters picks the image
/// format from it).
fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    path.with_file_name(format!(".{name}.{}.tmp{ext}", std::process::id()))
}

/// Writes a file through `write` (given a temporary path beside it) and renames it into
/// place: an interrupted run never leaves a half-written file, and whatever was at `path`
/// (a symbolic link, a FIFO) is replaced, never written through.
pub fn write_with(
    path: &Path,
    write: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    if path.is_dir() {
        bail!("{}: a folder is in the way of the output file", shown(path));
    }
    let tmp = temporary(path);
    let _ = std::fs::remove_file(&tmp);
    let done = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", shown(path)))
    });
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
}

/// Writes `bytes` to `path` (see [`write_with`]).
pub fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_with(path, |tmp| {
        std::fs::write(tmp, bytes).with_context(|| format!("cannot write {}", shown(path)))
    })
}
