//! The depth-frame wire format: how a depth camera (the SITL, or a driver on the onboard computer)
//! hands frames to the companion. One frame is one self-checking message, sent as one UDP datagram
//! or back to back on a byte stream (TCP, a pipe, a recorded file; split by [`crate::stream`]).
//!
//! ```text
//! offset size  field
//!      0    4  magic "DNDF"
//!      4    1  version (1)
//!      5    1  encoding (1 = f32 little-endian metres, planar depth)
//!      6    2  width, pixels (u16 LE)
//!      8    2  height, pixels (u16 LE)
//!     10    1  flags: bit 0 = the timestamp is the onboard computer's CLOCK_MONOTONIC; clear = the
//!              autopilot's clock (µs since its boot, as MAVLink TIMESYNC; simulated time in the
//!              SITL). Other bits must be 0.
//!     11    1  reserved, 0
//!     12    4  frame counter (u32 LE), +1 per frame from the same camera
//!     16    8  capture timestamp, microseconds (u64 LE) on the clock the flags name
//!     24  4wh  pixels, row-major, top row first
//! 24+4wh    4  CRC-32 (IEEE) of every byte before it (u32 LE)
//! ```
//!
//! # Pixel values (encoding 1)
//! | value | meaning | the network sees |
//! |---|---|---|
//! | finite, > 0 | a depth in metres along the optical axis | clamped to 0.1–10 m, ÷ 10 m |
//! | +∞ (or ≥ the camera's max range) | **beyond range**: nothing seen within range | far (1.0) |
//! | 0, negative, NaN | **invalid**: no data (too near, covered or dazzled lens, no texture) | blocked (0.0) |
//!
//! Real cameras: a RealSense (z16, 1 mm units) and most ToF cameras (Azure Kinect, PMD, Arducam ToF)
//! write 0 for every pixel without a trustworthy depth — nearer than the minimum range, saturated,
//! low confidence, and often beyond range too; a driver forwards those as 0.0 (invalid). Only a
//! driver that knows a pixel saw nothing within range (the SITL, or a ToF with a "no return" flag)
//! sends +∞ or the max range. When unsure, 0: the companion treats unknown as blocked and holds
//! when too much of the frame, or of any body-wide band of columns, is unknown
//! (docs/companion.md).
//!
//! A truncated message reads as [`WireError::Incomplete`] (wait for more bytes on a stream, drop it
//! on a datagram); any other error means the bytes are not a valid frame and must not be flown on.

use crate::observation::DepthImage;

/// First four bytes of every frame.
pub const MAGIC: [u8; 4] = *b"DNDF";
/// The format version this crate writes and reads.
pub const VERSION: u8 = 1;
/// Pixel encoding: f32 little-endian metres.
pub const ENCODING_F32_METRES: u8 = 1;
/// Bytes before the pixels.
pub const HEADER_LEN: usize = 24;
/// Bytes after the pixels.
pub const TRAILER_LEN: usize = 4;
/// UDP port the SITL sends depth frames to and the companion listens on by default.
pub const DEFAULT_DEPTH_PORT: u16 = 14600;
/// Largest frame accepted, pixels: bounds what a corrupt header can make a reader allocate.
pub const MAX_PIXELS: usize = 640 * 480;
/// Flags bit 0: the timestamp is the onboard computer's CLOCK_MONOTONIC, not the autopilot's clock.
pub const FLAG_HOST_MONOTONIC_CLOCK: u8 = 1;

/// Which clock a frame's capture timestamp is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrameClock {
    /// The autopilot's clock, µs since its boot (the SITL's simulated time): the companion maps it to
    /// its own clock through MAVLink TIMESYNC.
    #[default]
    Autopilot,
    /// CLOCK_MONOTONIC of the computer the companion runs on (a camera driver beside it).
    HostMonotonic,
}

/// One depth frame as sent on the wire.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthFrame {
    /// Sender's frame counter.
    pub counter: u32,
    /// Capture timestamp, microseconds on `clock` (simulated time in the SITL).
    pub timestamp_us: u64,
    /// The clock `timestamp_us` is on.
    pub clock: FrameClock,
    /// The depth image, metres.
    pub image: DepthImage,
}

/// Why bytes are not a valid depth frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// Fewer bytes than the frame needs: on a stream, read more; on a datagram, it was cut.
    #[error("incomplete depth frame: {have} of at least {need} bytes")]
    Incomplete {
        /// Bytes available.
        have: usize,
        /// Bytes needed for the whole frame (or the header, while it is not complete).
        need: usize,
    },
    /// Not the start of a frame.
    #[error("bad magic {0:02x?}, expected \"DNDF\"")]
    BadMagic([u8; 4]),
    /// A version, encoding or flag this reader does not know.
    #[error("unsupported depth frame version {version} encoding {encoding} flags {flags:#04x}")]
    Unsupported {
        /// Version byte.
        version: u8,
        /// Encoding byte.
        encoding: u8,
        /// Flags byte.
        flags: u8,
    },
    /// Zero or absurd image size.
    #[error("bad depth frame size {width}x{height}")]
    BadSize {
        /// Width field.
        width: u16,
        /// Height field.
        height: u16,
    },
    /// The bytes were damaged on the way.
    #[error("depth frame checksum mismatch: got {got:08x}, computed {computed:08x}")]
    Checksum {
        /// CRC in the trailer.
        got: u32,
        /// CRC of the bytes received.
        computed: u32,
    },
}

impl DepthFrame {
    /// Bytes of the encoded frame for an image of `width × height`.
    pub fn encoded_len(width: usize, height: usize) -> usize {
        HEADER_LEN + 4 * width * height + TRAILER_LEN
    }

    /// Appends the encoded frame to `out` (cleared first, so a buffer can be reused per frame).
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        let (w, h) = (self.image.width, self.image.height);
        assert!(w * h <= MAX_PIXELS && w > 0 && h > 0, "frame size out of range");
        assert_eq!(self.image.data.len(), w * h, "image buffer does not match its size");
        out.clear();
        out.reserve(Self::encoded_len(w, h));
        out.extend_from_slice(&MAGIC);
        out.push(VERSION);
        out.push(ENCODING_F32_METRES);
        out.extend_from_slice(&(w as u16).to_le_bytes());
        out.extend_from_slice(&(h as u16).to_le_bytes());
        out.push(match self.clock {
            FrameClock::Autopilot => 0,
            FrameClock::HostMonotonic => FLAG_HOST_MONOTONIC_CLOCK,
        });
        out.push(0);
        out.extend_from_slice(&self.counter.to_le_bytes());
        out.extend_from_slice(&self.timestamp_us.to_le_bytes());
        for d in &self.image.data {
            out.extend_from_slice(&d.to_le_bytes());
        }
        let crc = crc32fast::hash(out);
        out.extend_from_slice(&crc.to_le_bytes());
    }

    /// Checks that `buf` starts with a whole, valid frame and returns its length in bytes.
    pub fn check(buf: &[u8]) -> Result<usize, WireError> {
        if buf.len() < HEADER_LEN {
            // A wrong magic is reported as soon as it can be seen, so a stream can resynchronise.
            let n = buf.len().min(4);
            if buf[..n] != MAGIC[..n] {
                let mut m = [0u8; 4];
                m[..n].copy_from_slice(&buf[..n]);
                return Err(WireError::BadMagic(m));
            }
            return Err(WireError::Incomplete { have: buf.len(), need: HEADER_LEN });
        }
        let magic: [u8; 4] = buf[0..4].try_into().expect("4 bytes");
        if magic != MAGIC {
            return Err(WireError::BadMagic(magic));
        }
        let (version, encoding, flags) = (buf[4], buf[5], buf[10]);
        if version != VERSION
            || encoding != ENCODING_F32_METRES
            || flags & !FLAG_HOST_MONOTONIC_CLOCK != 0
        {
            // An unknown clock flag cannot be aged: refused like an unknown version.
            return Err(WireError::Unsupported { version, encoding, flags });
        }
        let width = u16::from_le_bytes([buf[6], buf[7]]);
        let height = u16::from_le_bytes([buf[8], buf[9]]);
        let pixels = width as usize * height as usize;
        if pixels == 0 || pixels > MAX_PIXELS {
            return Err(WireError::BadSize { width, height });
        }
        let len = Self::encoded_len(width as usize, height as usize);
        if buf.len() < len {
            return Err(WireError::Incomplete { have: buf.len(), need: len });
        }
        let body = len - TRAILER_LEN;
        let got = u32::from_le_bytes(buf[body..len].try_into().expect("4 bytes"));
        let computed = crc32fast::hash(&buf[..body]);
        if got != computed {
            return Err(WireError::Checksum { got, computed });
        }
        Ok(len)
    }

    /// Decodes the frame at the start of `buf`, returning it and the bytes it took.
    pub fn decode(buf: &[u8]) -> Result<(DepthFrame, usize), WireError> {
        let len = Self::check(buf)?;
        let width = u16::from_le_bytes([buf[6], buf[7]]) as usize;
        let height = u16::from_le_bytes([buf[8], buf[9]]) as usize;
        let counter = u32::from_le_bytes(buf[12..16].try_into().expect("4 bytes"));
        let timestamp_us = u64::from_le_bytes(buf[16..24].try_into().expect("8 bytes"));
        let clock = if buf[10] & FLAG_HOST_MONOTONIC_CLOCK != 0 {
            FrameClock::HostMonotonic
        } else {
            FrameClock::Autopilot
        };
        let data = buf[HEADER_LEN..len - TRAILER_LEN]
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
            .collect();
        let image = DepthImage { width, height, data };
        Ok((DepthFrame { counter, timestamp_us, clock, image }, len))
    }

    /// Offset of the next possible frame start after a bad one (`buf[1..]` searched for the
    /// magic), so a stream reader can resynchronise without losing the following frames.
    pub fn resync_offset(buf: &[u8]) -> usize {
        buf.windows(4)
            .skip(1)
            .position(|w| w == MAGIC)
            .map_or(buf.len().saturating_sub(3).max(1), |p| p + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> DepthFrame {
        let data = (0..12).map(|i| i as f32 * 0.5).collect();
        DepthFrame {
            counter: 7,
            timestamp_us: 1_234_567,
            clock: FrameClock::Autopilot,
            image: DepthImage { width: 4, height: 3, data },
        }
    }

    #[test]
    fn the_clock_flag_round_trips_and_unknown_flags_are_refused() {
        let mut buf = Vec::new();
        let host = DepthFrame { clock: FrameClock::HostMonotonic, ..frame() };
        host.encode_into(&mut buf);
        assert_eq!(buf[10], FLAG_HOST_MONOTONIC_CLOCK);
        assert_eq!(DepthFrame::decode(&buf).unwrap().0, host);
        buf[10] = 0x02;
        let body = buf.len() - TRAILER_LEN;
        let crc = crc32fast::hash(&buf[..body]);
        buf[body..].copy_from_slice(&crc.to_le_bytes());
        assert!(matches!(DepthFrame::check(&buf), Err(WireError::Unsupported { flags: 2, .. })));
    }

    #[test]
    fn invalid_and_beyond_range_pixels_survive_the_wire() {
        let mut f = frame();
        f.image.data[0] = 0.0;
        f.image.data[1] = f32::INFINITY;
        f.image.data[2] = f32::NAN;
        let mut buf = Vec::new();
        f.encode_into(&mut buf);
        let back = DepthFrame::decode(&buf).unwrap().0.image.data;
        assert_eq!(back[0], 0.0);
        assert_eq!(back[1], f32::INFINITY);
        assert!(back[2].is_nan());
    }

    #[test]
    fn round_trip() {
        let mut buf = Vec::new();
        frame().encode_into(&mut buf);
        assert_eq!(buf.len(), DepthFrame::encoded_len(4, 3));
        let (back, used) = DepthFrame::decode(&buf).unwrap();
        assert_eq!(used, buf.len());
        assert_eq!(back, frame());
    }

    #[test]
    fn every_truncation_is_incomplete() {
        let mut buf = Vec::new();
        frame().encode_into(&mut buf);
        for n in 0..buf.len() {
            assert!(
                matches!(DepthFrame::check(&buf[..n]), Err(WireError::Incomplete { .. })),
                "prefix of {n} bytes"
            );
        }
    }

    #[test]
    fn every_flipped_byte_is_detected() {
        let mut buf = Vec::new();
        frame().encode_into(&mut buf);
        for i in 0..buf.len() {
            let mut bad = buf.clone();
            bad[i] ^= 0x5a;
            assert!(DepthFrame::check(&bad).is_err(), "byte {i} flipped went unnoticed");
        }
    }

    #[test]
    fn absurd_size_is_refused_before_allocating() {
        let mut buf = Vec::new();
        frame().encode_into(&mut buf);
        buf[6..8].copy_from_slice(&u16::MAX.to_le_bytes());
        buf[8..10].copy_from_slice(&u16::MAX.to_le_bytes());
        assert!(matches!(DepthFrame::check(&buf), Err(WireError::BadSize { .. })));
    }

    #[test]
    fn resync_finds_the_next_frame_after_garbage() {
        let mut one = Vec::new();
        frame().encode_into(&mut one);
        let mut stream = b"garbage!".to_vec();
        stream.extend_from_slice(&one);
        assert!(DepthFrame::check(&stream).is_err());
        let skip = DepthFrame::resync_offset(&stream);
        assert_eq!(skip, 8);
        assert_eq!(DepthFrame::decode(&stream[skip..]).unwrap().0, frame());
    }
}
