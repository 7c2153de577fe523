//! Output files, written whole into a checked folder.
//!
//! [`output_dir`] creates the folder (never inside `/dev`, `/proc` or `/sys`);
//! [`write_with`] and [`write_file`] write through a temporary file beside the target and
//! a rename, so an interrupted run never leaves a half-written file and whatever was at the
//! path (a symbolic link, a FIFO) is replaced, never written through.

use std::io;
use std::path::{Path, PathBuf};

use crate::input::shown;

/// Kernel file systems: never a place for output files (writing "plots" into `/dev` or
/// `/proc` reaches devices and kernel settings).
const KERNEL_FOLDERS: [&str; 3] = ["/dev", "/proc", "/sys"];

/// Why an output file or folder could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output folder's path names something that is not a folder.
    #[error("{0}: the output folder exists and is not a folder")]
    NotAFolder(String),
    /// The output folder is inside a kernel file system.
    #[error(
        "{path}: refusing to write output files into {kernel} (a kernel file system); give another folder with --out"
    )]
    KernelFolder {
        /// The folder as given.
        path: String,
        /// The kernel file system it resolves into.
        kernel: &'static str,
    },
    /// A folder is where the output file should go.
    #[error("{0}: a folder is in the way of the output file")]
    FolderInTheWay(String),
    /// The working directory could not be read (to resolve a relative folder).
    #[error("cannot read the working directory: {0}")]
    WorkingDirectory(#[source] io::Error),
    /// Creating the folder failed.
    #[error("cannot create {path}: {source}")]
    Create {
        /// The folder.
        path: String,
        /// The system's reason.
        #[source]
        source: io::Error,
    },
    /// Writing or renaming the file failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The system's reason.
        #[source]
        source: io::Error,
    },
}

/// Creates the folder `dir` for output files. Refuses a path that exists and is not a
/// folder, and any folder inside `/dev`, `/proc` or `/sys` (symbolic links resolved).
pub fn output_dir(dir: &Path) -> Result<(), OutputError> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotAFolder(shown(dir)));
    }
    let abs = if dir.is_absolute() {
        dir.to_path_buf()
    } else {
        std::env::current_dir()
            .map_err(OutputError::WorkingDirectory)?
            .join(dir)
    };
    // The nearest folder that exists, with its links resolved, decides where it is.
    let real = abs
        .ancestors()
        .find_map(|p| p.canonicalize().ok())
        .unwrap_or(abs.clone());
    if let Some(k) = KERNEL_FOLDERS.iter().find(|k| real.starts_with(k)) {
        return Err(OutputError::KernelFolder {
            path: shown(dir),
            kernel: k,
        });
    }
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Create {
        path: shown(dir),
        source,
    })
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
/// place. On any failure the temporary file is removed and `path` is left as it was.
pub fn write_with<E: From<OutputError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    if path.is_dir() {
        return Err(OutputError::FolderInTheWay(shown(path)).into());
    }
    let tmp = temporary(path);
    let _ = std::fs::remove_file(&tmp);
    let done = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).map_err(|source| {
            OutputError::Write {
                path: shown(path),
                source,
            }
            .into()
        })
    });
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
}

/// Writes `bytes` to `path` (see [`write_with`]).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_with(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|source| OutputError::Write {
            path: shown(path),
            source,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_folders_and_files_in_the_way_are_refused() {
        assert!(matches!(
            output_dir(Path::new("/proc/cdpr-out")),
            Err(OutputError::KernelFolder {
                kernel: "/proc",
                ..
            })
        ));
        let dir = std::env::temp_dir().join(format!("cdpr-output-{}", std::process::id()));
        output_dir(&dir).unwrap();
        let file = dir.join("a.txt");
        write_file(&file, b"one").unwrap();
        assert_eq!(std::fs::read(&file).unwrap(), b"one");
        assert!(matches!(output_dir(&file), Err(OutputError::NotAFolder(_))));
        assert!(matches!(
            write_file(&dir, b"x"),
            Err(OutputError::FolderInTheWay(_))
        ));
        // A failed write leaves the old file and no temporary beside it.
        let failed: Result<(), OutputError> =
            write_with(&file, |_| Err(OutputError::FolderInTheWay("test".into())));
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&file).unwrap(), b"one");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
