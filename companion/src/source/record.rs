//! Recording the depth input: valid frames in the wire format, back to back, as the replay source reads.
//!
//! A recording must never ground the flight: the UDP source drops a recorder whose write fails (disk
//! full) or that reaches its size cap, says so once, and goes on delivering frames.

use std::io::{self, ErrorKind, Write};
use std::path::{Path, PathBuf};

use crate::decision_log::create_new;

/// Appends encoded frames to a file (or any writer), up to an optional size cap.
pub struct Recorder {
    out: Box<dyn Write + Send>,
    path: PathBuf,
    written: u64,
    max_bytes: Option<u64>,
}

impl Recorder {
    /// Creates a new file at `path`, never overwriting one: if it exists, `.1`, `.2`, … go before the
    /// extension ([`crate::decision_log::create_new`]); [`Self::path`] is the name used. No size cap.
    pub fn create(path: &Path) -> io::Result<Self> {
        let (file, path) = create_new(path)?;
        Ok(Self::new(file, path))
    }

    /// Records to `out`, named `path` in messages.
    pub fn new(out: impl Write + Send + 'static, path: impl Into<PathBuf>) -> Self {
        Self { out: Box::new(out), path: path.into(), written: 0, max_bytes: None }
    }

    /// Stops recording before the file would exceed `max_bytes` (None: no cap).
    pub fn with_max_bytes(mut self, max_bytes: Option<u64>) -> Self {
        self.max_bytes = max_bytes;
        self
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes recorded so far.
    pub fn bytes_written(&self) -> u64 {
        self.written
    }

    /// Writes one encoded frame. Unbuffered: a companion killed mid-flight leaves whole frames behind
    /// (at worst a cut last one, which the replay reports as truncated). A frame that would take the
    /// file past its cap is not written and is an error of kind `FileTooLarge`; after any error the
    /// recording is over (the caller drops the recorder).
    pub fn write(&mut self, encoded_frame: &[u8]) -> io::Result<()> {
        let len = encoded_frame.len() as u64;
        if let Some(max) = self.max_bytes
            && self.written + len > max
        {
            return Err(io::Error::new(
                ErrorKind::FileTooLarge,
                format!(
                    "size cap reached: {} bytes recorded, the next frame would pass {} MB (record_max_mb)",
                    self.written,
                    max / 1_000_000
                ),
            ));
        }
        self.out.write_all(encoded_frame)?;
        self.written += len;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::fs::OpenOptions;

    use super::*;
    use crate::decision_log::scratch_dir;

    #[test]
    fn a_second_recording_gets_a_new_name() {
        let dir = scratch_dir("record-names");
        let path = dir.join("depth.dndf");
        let mut first = Recorder::create(&path).unwrap();
        first.write(b"first").unwrap();
        let mut second = Recorder::create(&path).unwrap();
        second.write(b"second").unwrap();
        assert_eq!(first.path(), path);
        assert_eq!(second.path(), dir.join("depth.1.dndf"));
        drop((first, second));
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        assert_eq!(std::fs::read(dir.join("depth.1.dndf")).unwrap(), b"second");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn the_cap_stops_before_a_frame_would_pass_it() {
        let dir = scratch_dir("record-cap");
        let mut r = Recorder::create(&dir.join("depth.dndf")).unwrap().with_max_bytes(Some(25));
        for _ in 0..2 {
            r.write(&[7; 10]).unwrap();
        }
        let e = r.write(&[7; 10]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::FileTooLarge);
        assert!(e.to_string().contains("record_max_mb"), "{e}");
        assert_eq!(r.bytes_written(), 20);
        assert_eq!(std::fs::metadata(r.path()).unwrap().len(), 20, "only whole frames");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_full_disk_is_an_error() {
        let full = OpenOptions::new().write(true).open("/dev/full").unwrap();
        let mut r = Recorder::new(full, "/dev/full");
        assert_eq!(r.write(&[1; 100]).unwrap_err().kind(), ErrorKind::StorageFull);
    }
}
