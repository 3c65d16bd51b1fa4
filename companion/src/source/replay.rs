//! Playing a recorded depth stream (frames back to back in the wire format) as if a camera sent it.

use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;
use std::time::{Duration, Instant};

use depthnav_contract::{DepthFrame, WireError};

use super::{DepthSource, InvalidFrame, Received, SourceEvent, SourceStats};

/// Splits a byte stream into frames, resynchronising after damaged bytes.
pub struct StreamDecoder<R> {
    reader: R,
    buf: Vec<u8>,
    eof: bool,
}

impl<R: Read> StreamDecoder<R> {
    /// Decodes frames from `reader`.
    pub fn new(reader: R) -> Self {
        Self { reader, buf: Vec::new(), eof: false }
    }

    /// The next frame, an invalid stretch of bytes (skipped), or `None` at a clean end of stream.
    pub fn next_frame(&mut self) -> io::Result<Option<Result<DepthFrame, InvalidFrame>>> {
        loop {
            if self.buf.is_empty() && self.eof {
                return Ok(None);
            }
            match DepthFrame::check(&self.buf) {
                Ok(len) => {
                    let (frame, _) =
                        DepthFrame::decode(&self.buf[..len]).map_err(io::Error::other)?;
                    self.buf.drain(..len);
                    return Ok(Some(Ok(frame)));
                }
                Err(WireError::Incomplete { have, need }) if !self.eof => {
                    let mut chunk = (&mut self.reader).take((need - have) as u64);
                    if chunk.read_to_end(&mut self.buf)? == 0 {
                        self.eof = true;
                    }
                }
                Err(e @ WireError::Incomplete { .. }) => {
                    self.buf.clear();
                    return Ok(Some(Err(e.into())));
                }
                Err(e) => {
                    let skip = DepthFrame::resync_offset(&self.buf).min(self.buf.len());
                    self.buf.drain(..skip);
                    return Ok(Some(Err(e.into())));
                }
            }
        }
    }
}

/// Plays a recorded file, each frame at its recorded time offset divided by `speed`.
pub struct ReplaySource {
    frames: StreamDecoder<BufReader<File>>,
    speed: f64,
    /// Wall time of the first frame, and its timestamp.
    origin: Option<(Instant, u64)>,
    pending: Option<DepthFrame>,
    ended: bool,
    stats: SourceStats,
}

impl ReplaySource {
    /// Opens `path`; `speed` 1.0 plays in real time, 2.0 twice as fast, 0 as fast as asked.
    pub fn open(path: &Path, speed: f64) -> io::Result<Self> {
        let file = File::open(path)?;
        Ok(Self {
            frames: StreamDecoder::new(BufReader::new(file)),
            speed,
            origin: None,
            pending: None,
            ended: false,
            stats: SourceStats::default(),
        })
    }

    fn due(&self, frame: &DepthFrame) -> Option<Instant> {
        let (t0, ts0) = self.origin?;
        if self.speed <= 0.0 {
            return None;
        }
        let offset_s = frame.timestamp_us.saturating_sub(ts0) as f64 / 1e6 / self.speed;
        Some(t0 + Duration::from_secs_f64(offset_s))
    }
}

impl DepthSource for ReplaySource {
    fn next_frame(&mut self, timeout: Duration) -> io::Result<SourceEvent> {
        if self.pending.is_none() && !self.ended {
            match self.frames.next_frame()? {
                Some(Ok(frame)) => self.pending = Some(frame),
                Some(Err(e)) => {
                    let event = SourceEvent::Invalid(e);
                    self.stats.count(&event);
                    return Ok(event);
                }
                None => {
                    self.ended = true;
                    return Ok(SourceEvent::End);
                }
            }
        }
        let Some(frame) = self.pending.take() else {
            std::thread::sleep(timeout);
            return Ok(SourceEvent::Timeout);
        };
        let now = Instant::now();
        if let Some(due) = self.due(&frame) {
            if due > now + timeout {
                std::thread::sleep(timeout);
                self.pending = Some(frame);
                return Ok(SourceEvent::Timeout);
            }
            std::thread::sleep(due.saturating_duration_since(now));
        } else if self.origin.is_none() {
            self.origin = Some((now, frame.timestamp_us));
        }
        let event = SourceEvent::Frame(Received { frame, at: Instant::now() });
        self.stats.count(&event);
        Ok(event)
    }

    fn stats(&self) -> SourceStats {
        self.stats
    }

    fn is_live(&self) -> bool {
        false
    }
}
