//! Recording the depth input: valid frames in the wire format, back to back, as the replay source reads.

use std::fs::File;
use std::io::{self, Write};
use std::path::Path;

/// Appends encoded frames to a file.
pub struct Recorder {
    file: File,
}

impl Recorder {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self { file: File::create(path)? })
    }

    /// Writes one encoded frame. Unbuffered: a companion killed mid-flight leaves whole frames behind
    /// (at worst a cut last one, which the replay reports as truncated).
    pub fn write(&mut self, encoded_frame: &[u8]) -> io::Result<()> {
        self.file.write_all(encoded_frame)
    }
}
