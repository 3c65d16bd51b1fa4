//! Playing a recorded depth stream (frames back to back in the wire format) as if a camera sent it.

use std::fs::File;
use std::io::{self, BufReader};
use std::path::Path;
use std::time::{Duration, Instant};

use depthnav_contract::{DepthFrame, StreamDecoder};

use super::{DepthSource, Received, SourceEvent, SourceStats};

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
                    let event = SourceEvent::Invalid(e.into());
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
