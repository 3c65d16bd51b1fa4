//! The telemetry log: every frame sent and received, each preceded by its time as a big-endian
//! u64 of Unix microseconds — MAVProxy's `.tlog` format, which pymavlink, MAVProxy and
//! MAVExplorer read. Times are the simulated clock (boot Unix time + simulated time), the same
//! clock SYSTEM_TIME reports, so a log replays at simulated speed.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Writes a `.tlog`.
pub struct Tlog {
    out: BufWriter<File>,
}

impl Tlog {
    /// Creates (or truncates) the log at `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self { out: BufWriter::with_capacity(64 * 1024, File::create(path)?) })
    }

    /// Appends one frame stamped `unix_us`.
    pub fn write(&mut self, unix_us: u64, frame: &[u8]) -> io::Result<()> {
        self.out.write_all(&unix_us.to_be_bytes())?;
        self.out.write_all(frame)
    }

    /// Pushes buffered bytes to the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

impl Drop for Tlog {
    fn drop(&mut self) {
        let _ = self.out.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_timestamp_then_frame() {
        let dir = std::env::temp_dir().join(format!("sitl-tlog-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.tlog");
        {
            let mut t = Tlog::create(&path).unwrap();
            t.write(0x0102_0304_0506_0708, &[0xfd, 1, 2]).unwrap();
        }
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes, [1, 2, 3, 4, 5, 6, 7, 8, 0xfd, 1, 2]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
