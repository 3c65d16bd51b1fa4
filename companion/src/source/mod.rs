//! Depth sources: where the companion's depth frames come from. The SITL's UDP stream is one; a
//! recorded file is another; a camera driver on the onboard computer would be a third.

mod record;
mod replay;
mod udp;

use std::time::{Duration, Instant};

use depthnav_contract::{DepthFrame, WireError};

pub use record::Recorder;
pub use replay::ReplaySource;
pub use udp::UdpSource;

/// A depth frame and when it arrived.
#[derive(Debug, Clone)]
pub struct Received {
    /// The decoded, validated frame.
    pub frame: DepthFrame,
    /// When the source had it (the start of the frame-to-setpoint latency).
    pub at: Instant,
}

/// What a source produced within a timeout.
#[derive(Debug, Clone)]
pub enum SourceEvent {
    /// A valid frame.
    Frame(Received),
    /// Bytes that came as a frame but are not a valid one: counted and dropped, never flown.
    Invalid(InvalidFrame),
    /// Nothing within the timeout.
    Timeout,
    /// The source has no more frames (end of a replay).
    End,
}

/// Why received bytes are not a frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InvalidFrame {
    /// The wire format's own check failed (truncated, damaged, unknown version…).
    #[error(transparent)]
    Wire(#[from] WireError),
    /// A fragment of a frame larger than one datagram was malformed.
    #[error(transparent)]
    Fragment(#[from] depthnav_contract::fragment::FragmentError),
    /// A datagram held more bytes than the frame it starts with.
    #[error("datagram of {got} bytes holds a frame of {frame} bytes")]
    TrailingBytes {
        /// Datagram length.
        got: usize,
        /// Frame length.
        frame: usize,
    },
}

impl InvalidFrame {
    /// A one-word kind for operator messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Wire(WireError::Incomplete { .. }) => "truncated",
            Self::Wire(WireError::BadMagic(_)) => "magic",
            Self::Wire(WireError::Unsupported { .. }) => "version",
            Self::Wire(WireError::BadSize { .. }) => "size",
            Self::Wire(WireError::Checksum { .. }) => "checksum",
            Self::Wire(WireError::BadIntrinsics) => "intrinsics",
            Self::Fragment(_) => "fragment",
            Self::TrailingBytes { .. } => "length",
        }
    }
}

/// Counts kept by a source, for the status line and the exit summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SourceStats {
    /// Valid frames delivered.
    pub frames: u64,
    /// Invalid messages dropped.
    pub invalid: u64,
    /// Of those, truncated ones (partial datagrams).
    pub truncated: u64,
}

impl SourceStats {
    fn count(&mut self, event: &SourceEvent) {
        match event {
            SourceEvent::Frame(_) => self.frames += 1,
            SourceEvent::Invalid(e) => {
                self.invalid += 1;
                if matches!(e, InvalidFrame::Wire(WireError::Incomplete { .. })) {
                    self.truncated += 1;
                }
            }
            SourceEvent::Timeout | SourceEvent::End => {}
        }
    }
}

/// A source of depth frames.
pub trait DepthSource: Send {
    /// Waits up to `timeout` for the next frame (or invalid message).
    fn next_frame(&mut self, timeout: Duration) -> std::io::Result<SourceEvent>;

    /// What the source has delivered and dropped so far.
    fn stats(&self) -> SourceStats;

    /// Whether frames come whether or not they are read (a camera). A recording is not live: it is
    /// not read until the vehicle is ready, so a replay starts with its first frame and is repeatable.
    fn is_live(&self) -> bool {
        true
    }
}
