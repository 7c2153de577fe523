//! The output folder of a session: chosen, locked for the whole run, and given a fresh log.
//!
//! * The folder is locked with `flock(LOCK_EX)` on the folder itself for as long as the
//!   session runs; the lock's file description is also inherited by the logger, so a
//!   folder stays locked while an orphaned logger finishes its file. The holder writes its
//!   pid into `session.pid` (removed at its end), which a refused session quotes.
//! * A log is never overwritten: an existing `session.mcap` refuses the run unless
//!   `--force`, which replaces it (and the report files beside it), and only if it is a
//!   regular file.
//! * The default folder `runs/<UTC timestamp>` is always a fresh one: `-2`, `-3`, … is
//!   appended when that name is taken (two sessions started in the same second).

use std::fs::File;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use rustix::fs::FlockOperation;
use rustix::io::FdFlags;

/// Why the output folder could not be prepared.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// A file system operation failed.
    #[error("cannot {what} {}: {source}", path.display())]
    Io {
        /// What was being done ("create the output folder", "remove", …).
        what: &'static str,
        /// On which path.
        path: PathBuf,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// Another session holds the folder's lock.
    #[error("{}", in_use(dir, *holder))]
    InUse {
        /// The folder.
        dir: PathBuf,
        /// The holder's pid from `session.pid`, and whether that process is alive.
        holder: Option<(u32, bool)>,
    },
    /// The lock could not be taken for another reason.
    #[error("cannot lock the output folder {}: {source}", dir.display())]
    Lock {
        /// The folder.
        dir: PathBuf,
        /// The system's reason.
        #[source]
        source: rustix::io::Errno,
    },
    /// A log is in the folder and `--force` was not given.
    #[error(
        "{} already exists ({found}): a session log is never overwritten; give another --out, or --force to replace it",
        log.display()
    )]
    LogExists {
        /// The log's path.
        log: PathBuf,
        /// What is there.
        found: String,
    },
    /// What is at the log's path is not a regular file (never replaced).
    #[error(
        "{} is {found}, not a regular file: refusing to replace it, even with --force",
        log.display()
    )]
    NotRegular {
        /// The log's path.
        log: PathBuf,
        /// What is there.
        found: String,
    },
    /// Every fresh name is taken.
    #[error("1000 output folders named {}/{name}* exist; give --out", base.display())]
    NoFreshName {
        /// The folder of the session folders.
        base: PathBuf,
        /// The timestamp name.
        name: String,
    },
}

/// The message of [`OutDirError::InUse`].
fn in_use(dir: &Path, holder: Option<(u32, bool)>) -> String {
    let dir = dir.display();
    match holder {
        Some((pid, true)) => format!(
            "the output folder {dir} is in use by another session (pid {pid}); give another --out, or wait until it ends"
        ),
        Some((pid, false)) => format!(
            "the output folder {dir} is in use: the session pid {pid} that took it has ended, but its logger is still finishing the log; try again in a moment, or give another --out"
        ),
        None => format!(
            "the output folder {dir} is in use by another session (which has not written its pid yet); give another --out"
        ),
    }
}

/// An [`OutDirError::Io`] for `path`.
fn io(what: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> OutDirError {
    let path = path.to_path_buf();
    move |source| OutDirError::Io { what, path, source }
}

/// Name of the log in the folder.
pub const LOG: &str = "session.mcap";
/// Name of the file that holds the pid of the session that locks the folder.
pub const PID_FILE: &str = "session.pid";
/// What a session writes beside its log (removed with the log by `--force`).
pub const REPORT_FILES: [&str; 8] = [
    "summary.json",
    "outcome.json",
    "path.png",
    "path.svg",
    "tensions.png",
    "tensions.svg",
    "assistance.png",
    "assistance.svg",
];

/// A locked output folder with a fresh, empty log file in it.
pub struct OutDir {
    /// The folder.
    pub dir: PathBuf,
    /// The log, `<dir>/session.mcap`: empty, created by this session.
    pub log: PathBuf,
    lock: File,
    /// Whether the log holds a session (kept at the end); a log of a session that never
    /// started (a start-up abort) is removed, so that it does not refuse the next run.
    keep_log: bool,
}

impl OutDir {
    /// Chooses (`out`, or a fresh `runs/<timestamp>`), locks and prepares the folder.
    pub fn prepare(out: Option<&Path>, force: bool, timestamp: &str) -> Result<Self, OutDirError> {
        let dir = match out {
            Some(d) => {
                std::fs::create_dir_all(d).map_err(io("create the output folder", d))?;
                d.to_path_buf()
            }
            None => fresh(Path::new("runs"), timestamp)?,
        };
        let lock = File::open(&dir).map_err(io("open the output folder", &dir))?;
        match rustix::fs::flock(&lock, FlockOperation::NonBlockingLockExclusive) {
            Ok(()) => {}
            Err(rustix::io::Errno::WOULDBLOCK) => {
                let holder = std::fs::read_to_string(dir.join(PID_FILE))
                    .ok()
                    .and_then(|t| t.trim().parse::<u32>().ok());
                let alive = |pid: u32| Path::new(&format!("/proc/{pid}")).exists();
                return Err(OutDirError::InUse {
                    holder: holder.map(|pid| (pid, alive(pid))),
                    dir,
                });
            }
            Err(source) => return Err(OutDirError::Lock { dir, source }),
        }
        let log = dir.join(LOG);
        match std::fs::symlink_metadata(&log) {
            Err(e) if e.kind() == ErrorKind::NotFound => {}
            Err(e) => return Err(io("look at", &log)(e)),
            Ok(m) if !force => {
                return Err(OutDirError::LogExists {
                    found: describe(&m),
                    log,
                });
            }
            Ok(m) if !m.file_type().is_file() => {
                return Err(OutDirError::NotRegular {
                    found: describe(&m),
                    log,
                });
            }
            Ok(_) => {
                std::fs::remove_file(&log).map_err(io("remove (--force)", &log))?;
                for f in REPORT_FILES {
                    let p = dir.join(f);
                    if std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_file()) {
                        std::fs::remove_file(&p).map_err(io("remove (--force)", &p))?;
                    }
                }
                eprintln!(
                    "session: --force: replacing the log and the report in {}",
                    dir.display()
                );
            }
        }
        File::create_new(&log).map_err(io("create", &log))?;
        let pid = dir.join(PID_FILE);
        std::fs::write(&pid, format!("{}\n", std::process::id())).map_err(io("write", &pid))?;
        Ok(Self {
            dir,
            log,
            lock,
            keep_log: false,
        })
    }

    /// Whether processes started from now on inherit the folder's lock (only the logger
    /// should: it writes into the folder, and may outlive a killed session).
    pub fn inherit_lock(&self, inherit: bool) -> Result<(), OutDirError> {
        let flags = if inherit {
            FdFlags::empty()
        } else {
            FdFlags::CLOEXEC
        };
        rustix::io::fcntl_setfd(&self.lock, flags).map_err(|e| OutDirError::Io {
            what: "set up the lock of",
            path: self.dir.clone(),
            source: e.into(),
        })
    }

    /// The log holds a session: keep it at the end, whatever happens.
    pub fn keep_log(&mut self) {
        self.keep_log = true;
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        // A start-up abort leaves no log behind (ours: created by this session, and it
        // holds no step; left there, it would refuse the next run).
        if !self.keep_log {
            let _ = std::fs::remove_file(&self.log);
        }
        let _ = std::fs::remove_file(self.dir.join(PID_FILE));
        // The lock goes with the last open copy of `lock` (ours, or the logger's).
    }
}

/// `base/<name>`, or `base/<name>-2`, `-3`, …: the first that did not exist, created.
fn fresh(base: &Path, name: &str) -> Result<PathBuf, OutDirError> {
    std::fs::create_dir_all(base).map_err(io("create the folder", base))?;
    for n in 1..=1000u32 {
        let d = if n == 1 {
            base.join(name)
        } else {
            base.join(format!("{name}-{n}"))
        };
        match std::fs::create_dir(&d) {
            Ok(()) => return Ok(d),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io("create the output folder", &d)(e)),
        }
    }
    Err(OutDirError::NoFreshName {
        base: base.to_path_buf(),
        name: name.to_string(),
    })
}

/// What a file system entry is, for a message.
fn describe(m: &std::fs::Metadata) -> String {
    use std::os::unix::fs::FileTypeExt;
    let t = m.file_type();
    if t.is_file() {
        format!("a file of {} bytes", m.len())
    } else if t.is_dir() {
        "a directory".into()
    } else if t.is_symlink() {
        "a symbolic link".into()
    } else if t.is_fifo() {
        "a named pipe".into()
    } else if t.is_char_device() || t.is_block_device() {
        "a device".into()
    } else {
        "a special file".into()
    }
}
