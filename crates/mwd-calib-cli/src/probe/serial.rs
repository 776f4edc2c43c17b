//! A serial port whose every read and write has a hard deadline.
//!
//! Why not `serialport`'s port: it polls for "readable" and then does a *blocking*
//! read, so when another process takes the bytes between the two (two programs on
//! one port), the read never returns and `--timeout-ms` means nothing; and its
//! `flush` is `tcdrain`, which waits forever for a peer that stopped reading. Here
//! the descriptor stays non-blocking: a read that finds nothing returns
//! `WouldBlock` after at most the poll interval, and a write that cannot proceed
//! gives up at its deadline with `TimedOut`.
//!
//! The port is configured raw (8N1, no flow control, no echo) at the given baud
//! rate and locked exclusively (`flock`), so a second `mwd-calib` on the same port
//! is refused at open rather than stealing frames.

use anyhow::{bail, Context, Result};
use nix::fcntl::{Flock, FlockArg};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::termios::{self, BaudRate, SetArg};
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::fd::AsFd;
use std::os::unix::fs::OpenOptionsExt;
use std::time::{Duration, Instant};

/// The baud rates a port accepts.
pub const BAUD_RATES: [u32; 13] = [
    1200, 2400, 4800, 9600, 19_200, 38_400, 57_600, 115_200, 230_400, 460_800, 921_600, 1_000_000,
    2_000_000,
];

fn baud_rate(baud: u32) -> Option<BaudRate> {
    Some(match baud {
        1200 => BaudRate::B1200,
        2400 => BaudRate::B2400,
        4800 => BaudRate::B4800,
        9600 => BaudRate::B9600,
        19_200 => BaudRate::B19200,
        38_400 => BaudRate::B38400,
        57_600 => BaudRate::B57600,
        115_200 => BaudRate::B115200,
        230_400 => BaudRate::B230400,
        460_800 => BaudRate::B460800,
        921_600 => BaudRate::B921600,
        1_000_000 => BaudRate::B1000000,
        2_000_000 => BaudRate::B2000000,
        _ => return None,
    })
}

/// Checks a baud rate before any port is opened.
pub fn check_baud(baud: u32) -> Result<BaudRate> {
    match baud_rate(baud) {
        Some(b) => Ok(b),
        None => bail!(
            "--baud {baud}: not a supported baud rate (one of {})",
            BAUD_RATES.map(|b| b.to_string()).join(", ")
        ),
    }
}

/// An open, locked, raw serial port with deadlines.
pub struct SerialPort {
    file: Flock<File>,
    /// Longest a read waits for a first byte.
    poll_interval: Duration,
    /// Longest a write waits for room.
    write_timeout: Duration,
}

impl SerialPort {
    /// Opens `path` at `baud`, raw 8N1; a read waits at most `poll_interval`, a
    /// write at most `write_timeout`.
    pub fn open(
        path: &str,
        baud: u32,
        poll_interval: Duration,
        write_timeout: Duration,
    ) -> Result<Self> {
        let speed = check_baud(baud)?;
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(nix::libc::O_NOCTTY | nix::libc::O_NONBLOCK)
            .open(path)
            .with_context(|| format!("cannot open serial port {path}"))?;
        let file = Flock::lock(file, FlockArg::LockExclusiveNonblock).map_err(|(_, e)| {
            anyhow::anyhow!("serial port {path} is in use by another program ({e})")
        })?;
        let mut t = termios::tcgetattr(file.as_fd())
            .with_context(|| format!("{path} is not a serial port (or pseudo-terminal)"))?;
        termios::cfmakeraw(&mut t);
        termios::cfsetspeed(&mut t, speed)
            .with_context(|| format!("{path}: cannot set {baud} baud"))?;
        t.control_flags |= termios::ControlFlags::CLOCAL | termios::ControlFlags::CREAD;
        termios::tcsetattr(file.as_fd(), SetArg::TCSANOW, &t)
            .with_context(|| format!("{path}: cannot configure the port"))?;
        Ok(Self {
            file,
            poll_interval,
            write_timeout,
        })
    }

    /// Waits until the port is ready for `events` or `wait` has passed.
    fn ready(&self, events: PollFlags, wait: Duration) -> io::Result<bool> {
        let ms = u16::try_from(wait.as_millis()).unwrap_or(u16::MAX);
        let mut fds = [PollFd::new(self.file.as_fd(), events)];
        match poll(&mut fds, PollTimeout::from(ms)) {
            Ok(n) => Ok(n > 0),
            Err(nix::errno::Errno::EINTR) => Ok(false),
            Err(e) => Err(io::Error::from(e)),
        }
    }
}

impl Read for SerialPort {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if !self.ready(PollFlags::POLLIN, self.poll_interval)? {
            return Err(io::ErrorKind::WouldBlock.into());
        }
        // Non-blocking: if someone else took the bytes since the poll, this is
        // WouldBlock, not a wait without end.
        match (&*self.file).read(buf) {
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "the serial port was closed (the probe or emulator went away)",
            )),
            r => r,
        }
    }
}

impl Write for SerialPort {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let deadline = Instant::now() + self.write_timeout;
        loop {
            match (&*self.file).write(buf) {
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                r => return r,
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    "the probe is not reading (its input is full)",
                ));
            }
            self.ready(PollFlags::POLLOUT, left.min(self.poll_interval))?;
        }
    }

    /// Nothing to do: writes go straight to the descriptor (and waiting for the
    /// line to drain, `tcdrain`, has no deadline).
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}
