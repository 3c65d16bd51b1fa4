//! A serial port set up with the classic termios calls (TCGETS/TCSETS and a standard `B*` rate), for
//! where the `serialport` crate's termios2 ioctls (TCGETS2/TCSETS2, which it always uses on Linux)
//! are missing: qemu-user, which the aarch64 HIL test runs the companion under, and sandboxes that
//! filter ioctls. glibc itself still uses the classic calls. Only tried when `serialport` fails with
//! ENOSYS or ENOTTY on a path that is a terminal.
//!
//! Reads and writes wait at most the link's timeout (poll(2) on a non-blocking descriptor), as
//! `serialport`'s do, so a stalled peer never blocks the writer thread.

use std::fs::{File, OpenOptions};
use std::io::{self, ErrorKind, Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::time::Duration;

/// Whether `serialport`'s error `e` is the termios2 ioctls missing (ENOSYS, ENOTTY). serialport
/// keeps no errno, only nix's fixed English description of it, so that is what is compared.
pub fn is_missing_termios2(e: &serialport::Error) -> bool {
    e.kind() == serialport::ErrorKind::Unknown
        && matches!(e.description.as_str(), "Function not implemented" | "Not a typewriter")
}

/// The termios constant for `baud`, if it is a standard Linux rate.
fn speed(baud: u32) -> Option<libc::speed_t> {
    Some(match baud {
        9600 => libc::B9600,
        19200 => libc::B19200,
        38400 => libc::B38400,
        57600 => libc::B57600,
        115_200 => libc::B115200,
        230_400 => libc::B230400,
        460_800 => libc::B460800,
        500_000 => libc::B500000,
        576_000 => libc::B576000,
        921_600 => libc::B921600,
        1_000_000 => libc::B1000000,
        1_152_000 => libc::B1152000,
        1_500_000 => libc::B1500000,
        2_000_000 => libc::B2000000,
        2_500_000 => libc::B2500000,
        3_000_000 => libc::B3000000,
        3_500_000 => libc::B3500000,
        4_000_000 => libc::B4000000,
        _ => return None,
    })
}

/// One side (reader or writer) of a port opened by [`open`].
pub struct ClassicSerial {
    file: File,
    timeout: Duration,
}

/// Opens `path` raw, 8N1, no flow control, at `baud`; returns a reader and a writer of the port.
pub fn open(
    path: &str,
    baud: u32,
    timeout: Duration,
) -> io::Result<(ClassicSerial, ClassicSerial)> {
    let rate = speed(baud).ok_or_else(|| {
        io::Error::new(
            ErrorKind::InvalidInput,
            format!("{baud} baud is not a standard rate, and this system has no termios2"),
        )
    })?;
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOCTTY | libc::O_NONBLOCK)
        .open(path)?;
    let fd = file.as_raw_fd();
    // SAFETY: `fd` is an open descriptor owned by `file`; `tio` is a plain C struct that
    // tcgetattr fills before it is read, and the calls only read or write it.
    unsafe {
        let mut tio: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(fd, &mut tio) != 0 {
            return Err(io::Error::last_os_error());
        }
        libc::cfmakeraw(&mut tio);
        tio.c_cflag |= libc::CLOCAL | libc::CREAD;
        tio.c_cflag &= !(libc::CRTSCTS | libc::CSTOPB | libc::PARENB);
        tio.c_cc[libc::VMIN] = 0;
        tio.c_cc[libc::VTIME] = 0;
        if libc::cfsetspeed(&mut tio, rate) != 0 || libc::tcsetattr(fd, libc::TCSANOW, &tio) != 0 {
            return Err(io::Error::last_os_error());
        }
        libc::tcflush(fd, libc::TCIOFLUSH);
    }
    let writer = ClassicSerial { file: file.try_clone()?, timeout };
    Ok((ClassicSerial { file, timeout }, writer))
}

impl ClassicSerial {
    /// Waits until the port is ready for `events`, at most the timeout; false if it is not.
    fn ready(&self, events: libc::c_short) -> io::Result<bool> {
        let mut fds = libc::pollfd { fd: self.file.as_raw_fd(), events, revents: 0 };
        let ms = self.timeout.as_millis().min(i32::MAX as u128) as libc::c_int;
        // SAFETY: one valid pollfd, for the length given.
        match unsafe { libc::poll(&mut fds, 1, ms) } {
            -1 => {
                let e = io::Error::last_os_error();
                if e.kind() == ErrorKind::Interrupted { Ok(false) } else { Err(e) }
            }
            0 => Ok(false),
            _ => Ok(true),
        }
    }
}

impl Read for ClassicSerial {
    /// As the `serialport` reader: nothing within the timeout is `TimedOut`, not the end.
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if !self.ready(libc::POLLIN)? {
            return Err(io::Error::new(ErrorKind::TimedOut, "no bytes"));
        }
        match self.file.read(buf) {
            Ok(0) => Err(io::Error::new(ErrorKind::TimedOut, "no bytes")),
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                Err(io::Error::new(ErrorKind::TimedOut, "no bytes"))
            }
            other => other,
        }
    }
}

impl Write for ClassicSerial {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if !self.ready(libc::POLLOUT)? {
            return Err(io::Error::new(ErrorKind::TimedOut, "serial write timed out"));
        }
        match self.file.write(buf) {
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                Err(io::Error::new(ErrorKind::TimedOut, "serial write timed out"))
            }
            other => other,
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_standard_rates_have_a_classic_speed() {
        assert_eq!(speed(921_600), Some(libc::B921600));
        assert_eq!(speed(57_600), Some(libc::B57600));
        assert_eq!(speed(250_000), None);
        let e = open("/dev/null", 250_000, Duration::from_millis(10)).err().unwrap();
        assert!(e.to_string().contains("not a standard rate"), "{e}");
        // /dev/null is no terminal: tcgetattr refuses it.
        assert!(open("/dev/null", 921_600, Duration::from_millis(10)).is_err());
    }

    #[test]
    fn the_missing_ioctl_errors_are_recognised() {
        use serialport::{Error, ErrorKind};
        assert!(is_missing_termios2(&Error::new(ErrorKind::Unknown, "Function not implemented")));
        assert!(is_missing_termios2(&Error::new(ErrorKind::Unknown, "Not a typewriter")));
        let missing =
            Error::new(ErrorKind::Io(io::ErrorKind::NotFound), "No such file or directory");
        assert!(!is_missing_termios2(&missing));
    }
}
