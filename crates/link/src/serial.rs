//! A serial port as a link [`Stream`]: a tty (a board's USB CDC port, a UART adapter, or a
//! pseudo-terminal QEMU wires a UART to) in raw mode at a given baud rate, with read
//! timeouts by `poll`.

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;
use std::time::Duration;

use rustix::event::{PollFd, PollFlags, Timespec, poll};
use rustix::termios::{OptionalActions, tcgetattr, tcsetattr};

use crate::host::Stream;

/// An open serial port.
pub struct Serial {
    file: File,
    timeout: Option<Duration>,
}

impl Serial {
    /// Opens `path` (not as the controlling terminal), sets raw mode, 8 data bits and
    /// `baud`.
    pub fn open(path: &Path, baud: u32) -> io::Result<Self> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc_o_noctty())
            .open(path)?;
        let mut t = tcgetattr(&file)?;
        t.make_raw();
        t.set_speed(baud)?;
        tcsetattr(&file, OptionalActions::Now, &t)?;
        Ok(Self {
            file,
            timeout: None,
        })
    }
}

/// `O_NOCTTY`: opening a tty must not make it the controlling terminal.
fn libc_o_noctty() -> i32 {
    rustix::fs::OFlags::NOCTTY.bits() as i32
}

impl Read for Serial {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let ts = self.timeout.map(|d| {
            Timespec::try_from(d).unwrap_or(Timespec {
                tv_sec: i64::MAX,
                tv_nsec: 0,
            })
        });
        let mut fds = [PollFd::new(&self.file, PollFlags::IN)];
        if poll(&mut fds, ts.as_ref())? == 0 {
            return Err(io::ErrorKind::TimedOut.into());
        }
        self.file.read(buf)
    }
}

impl Write for Serial {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl Stream for Serial {
    fn set_read_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()> {
        self.timeout = timeout;
        Ok(())
    }
}
