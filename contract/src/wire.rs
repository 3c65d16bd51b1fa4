//! The depth-frame wire format: how a depth camera (the SITL, or a driver on the onboard computer)
//! hands frames to the companion. One frame is one self-checking message, sent as one UDP datagram
//! (or as fragments, [`crate::fragment`], when larger than one) or back to back on a byte stream
//! (TCP, a pipe, a recorded file; split by [`crate::stream`]).
//!
//! ```text
//! offset size  field
//!      0    4  magic "DNDF"
//!      4    1  version: 2 (1 is still read: the same without the intrinsics, f32 only)
//!      5    1  encoding: 1 = f32 little-endian metres; 2 = u16 little-endian millimetres
//!      6    2  width, pixels (u16 LE)
//!      8    2  height, pixels (u16 LE)
//!     10    1  flags: bit 0 = the timestamp is the onboard computer's CLOCK_MONOTONIC; clear = the
//!              autopilot's clock (µs since its boot, as MAVLink TIMESYNC; simulated time in the
//!              SITL). Other bits must be 0.
//!     11    1  camera id (which camera of the vehicle; version 1: reserved, 0)
//!     12    4  frame counter (u32 LE), +1 per frame from the same camera
//!     16    8  capture timestamp, microseconds (u64 LE) on the clock the flags name
//!     24   16  intrinsics: fx, fy, cx, cy (f32 LE, pixels; the pinhole model of the planar depth);
//!              all four 0 = not known (version 2 only)
//!     40  n·wh pixels, row-major, top row first (n = 4 for f32, 2 for u16)
//!  40+n·wh  4  CRC-32 (IEEE) of every byte before it (u32 LE)
//! ```
//!
//! # Pixel values
//! | encoding 1 (f32 m) | encoding 2 (u16 mm) | meaning | the network sees |
//! |---|---|---|---|
//! | finite, > 0 | 1–65534 | a depth along the optical axis | clamped to 0.1–10 m, ÷ 10 m |
//! | +∞ (or ≥ the camera's max range) | 65535 | **beyond range**: nothing seen within range | far (1.0) |
//! | 0, negative, NaN | 0 | **invalid**: no data (too near, covered or dazzled lens, no texture) | blocked (0.0) |
//!
//! Real cameras: a RealSense (z16, 1 mm units: encoding 2 as it comes) and most ToF cameras (Azure
//! Kinect, PMD, Arducam ToF) write 0 for every pixel without a trustworthy depth — nearer than the
//! minimum range, saturated, low confidence, and often beyond range too; a driver forwards those as
//! 0 (invalid). Only a driver that knows a pixel saw nothing within range (the SITL, or a ToF with a
//! "no return" flag) sends +∞ or 65535. When unsure, 0: the companion treats unknown as blocked and
//! holds when too much of the frame, or of any body-wide band of columns, is unknown
//! (docs/companion.md). `scripts/realsense_sender.py` is such a driver.
//!
//! A truncated message reads as [`WireError::Incomplete`] (wait for more bytes on a stream, drop it
//! on a datagram); any other error means the bytes are not a valid frame and must not be flown on.

use crate::observation::DepthImage;

/// First four bytes of every frame.
pub const MAGIC: [u8; 4] = *b"DNDF";
/// The format version this crate writes.
pub const VERSION: u8 = 2;
/// The first version, still read: no intrinsics, f32 pixels only.
pub const VERSION_1: u8 = 1;
/// Pixel encoding 1: f32 little-endian metres.
pub const ENCODING_F32_METRES: u8 = 1;
/// Pixel encoding 2: u16 little-endian millimetres.
pub const ENCODING_U16_MILLIMETRES: u8 = 2;
/// Bytes before the pixels in version 1.
pub const HEADER_LEN: usize = 24;
/// Bytes before the pixels in version 2 (version 1's, then the intrinsics).
pub const HEADER_V2_LEN: usize = 40;
/// Bytes after the pixels.
pub const TRAILER_LEN: usize = 4;
/// UDP port the SITL sends depth frames to and the companion listens on by default.
pub const DEFAULT_DEPTH_PORT: u16 = 14600;
/// Largest frame accepted, pixels: bounds what a corrupt header can make a reader allocate.
pub const MAX_PIXELS: usize = 640 * 480;
/// Flags bit 0: the timestamp is the onboard computer's CLOCK_MONOTONIC, not the autopilot's clock.
pub const FLAG_HOST_MONOTONIC_CLOCK: u8 = 1;
/// The u16 encoding's "beyond range" (0 is "invalid").
pub const BEYOND_RANGE_MM: u16 = u16::MAX;

/// How a frame's pixels are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    /// f32 metres: exact, 4 bytes a pixel (the SITL's).
    #[default]
    F32Metres,
    /// u16 millimetres: what RealSense and ToF cameras emit, 2 bytes a pixel, 1 mm steps up to
    /// 65.534 m.
    U16Millimetres,
}

impl Encoding {
    /// Bytes per pixel.
    pub fn pixel_bytes(self) -> usize {
        match self {
            Self::F32Metres => 4,
            Self::U16Millimetres => 2,
        }
    }

    fn byte(self) -> u8 {
        match self {
            Self::F32Metres => ENCODING_F32_METRES,
            Self::U16Millimetres => ENCODING_U16_MILLIMETRES,
        }
    }
}

/// A depth in metres as the u16 encoding writes it: invalid 0, beyond range (+∞, or past 65.534 m)
/// [`BEYOND_RANGE_MM`], otherwise the nearest millimetre, at least 1.
pub fn metres_to_mm(depth_m: f32) -> u16 {
    match crate::Pixel::classify(depth_m) {
        crate::Pixel::Invalid => 0,
        crate::Pixel::BeyondRange => BEYOND_RANGE_MM,
        crate::Pixel::Depth(d) if d * 1000.0 >= BEYOND_RANGE_MM as f32 - 0.5 => BEYOND_RANGE_MM,
        crate::Pixel::Depth(d) => ((d * 1000.0).round() as u16).max(1),
    }
}

/// A u16 millimetre pixel in metres (0 → 0.0, invalid; [`BEYOND_RANGE_MM`] → +∞).
pub fn mm_to_metres(mm: u16) -> f32 {
    match mm {
        BEYOND_RANGE_MM => f32::INFINITY,
        mm => mm as f32 / 1000.0,
    }
}

/// The pinhole model of a depth camera, pixels: focal lengths and principal point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length along the rows, pixels.
    pub fx: f32,
    /// Focal length along the columns, pixels.
    pub fy: f32,
    /// Principal point, column.
    pub cx: f32,
    /// Principal point, row.
    pub cy: f32,
}

impl Intrinsics {
    /// An ideal camera `width` × `height` px with horizontal field of view `hfov_deg` and square
    /// pixels, centred (the SITL's camera).
    pub fn ideal(width: usize, height: usize, hfov_deg: f32) -> Self {
        let fx = width as f32 / 2.0 / (hfov_deg.to_radians() / 2.0).tan();
        Self { fx, fy: fx, cx: width as f32 / 2.0, cy: height as f32 / 2.0 }
    }

    /// The horizontal field of view of an image `width` px wide, degrees (about the principal point).
    pub fn hfov_deg(&self, width: usize) -> f32 {
        ((self.cx / self.fx).atan() + ((width as f32 - self.cx) / self.fx).atan()).to_degrees()
    }
}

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
    /// Which camera of the vehicle.
    pub camera_id: u8,
    /// The camera's pinhole model, if the sender knows it.
    pub intrinsics: Option<Intrinsics>,
    /// How the pixels go on the wire (decoded: how they came).
    pub encoding: Encoding,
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
    /// Intrinsics that are not a camera: not finite, or a focal length not positive.
    #[error("bad depth frame intrinsics (fx, fy, cx, cy in pixels, or all 0 for unknown)")]
    BadIntrinsics,
    /// The bytes were damaged on the way.
    #[error("depth frame checksum mismatch: got {got:08x}, computed {computed:08x}")]
    Checksum {
        /// CRC in the trailer.
        got: u32,
        /// CRC of the bytes received.
        computed: u32,
    },
}

/// The layout a header announces: its length and the pixels' encoding.
fn layout(buf: &[u8]) -> Result<(usize, Encoding), WireError> {
    let (version, encoding, flags) = (buf[4], buf[5], buf[10]);
    let unsupported = WireError::Unsupported { version, encoding, flags };
    // An unknown clock flag cannot be aged: refused like an unknown version.
    if flags & !FLAG_HOST_MONOTONIC_CLOCK != 0 {
        return Err(unsupported);
    }
    match (version, encoding) {
        (VERSION_1, ENCODING_F32_METRES) if buf[11] == 0 => Ok((HEADER_LEN, Encoding::F32Metres)),
        (VERSION, ENCODING_F32_METRES) => Ok((HEADER_V2_LEN, Encoding::F32Metres)),
        (VERSION, ENCODING_U16_MILLIMETRES) => Ok((HEADER_V2_LEN, Encoding::U16Millimetres)),
        _ => Err(unsupported),
    }
}

impl DepthFrame {
    /// A frame from camera 0 with no intrinsics, written in f32 metres.
    pub fn new(counter: u32, timestamp_us: u64, clock: FrameClock, image: DepthImage) -> Self {
        Self {
            counter,
            timestamp_us,
            clock,
            camera_id: 0,
            intrinsics: None,
            encoding: Encoding::F32Metres,
            image,
        }
    }

    /// Bytes of the encoded f32 frame for an image of `width × height` (the SITL's).
    pub fn encoded_len(width: usize, height: usize) -> usize {
        Self::encoded_len_as(width, height, Encoding::F32Metres)
    }

    /// Bytes of the encoded frame for an image of `width × height` in `encoding`.
    pub fn encoded_len_as(width: usize, height: usize, encoding: Encoding) -> usize {
        HEADER_V2_LEN + encoding.pixel_bytes() * width * height + TRAILER_LEN
    }

    /// Appends the encoded frame (version 2, in the frame's `encoding`) to `out` (cleared first,
    /// so a buffer can be reused per frame).
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        let (w, h) = (self.image.width, self.image.height);
        assert!(w * h <= MAX_PIXELS && w > 0 && h > 0, "frame size out of range");
        assert_eq!(self.image.data.len(), w * h, "image buffer does not match its size");
        out.clear();
        out.reserve(Self::encoded_len_as(w, h, self.encoding));
        out.extend_from_slice(&MAGIC);
        out.push(VERSION);
        out.push(self.encoding.byte());
        out.extend_from_slice(&(w as u16).to_le_bytes());
        out.extend_from_slice(&(h as u16).to_le_bytes());
        out.push(match self.clock {
            FrameClock::Autopilot => 0,
            FrameClock::HostMonotonic => FLAG_HOST_MONOTONIC_CLOCK,
        });
        out.push(self.camera_id);
        out.extend_from_slice(&self.counter.to_le_bytes());
        out.extend_from_slice(&self.timestamp_us.to_le_bytes());
        let k = self.intrinsics.unwrap_or(Intrinsics { fx: 0.0, fy: 0.0, cx: 0.0, cy: 0.0 });
        for v in [k.fx, k.fy, k.cx, k.cy] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        match self.encoding {
            Encoding::F32Metres => {
                for d in &self.image.data {
                    out.extend_from_slice(&d.to_le_bytes());
                }
            }
            Encoding::U16Millimetres => {
                for &d in &self.image.data {
                    out.extend_from_slice(&metres_to_mm(d).to_le_bytes());
                }
            }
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
        let (header, encoding) = layout(buf)?;
        let width = u16::from_le_bytes([buf[6], buf[7]]);
        let height = u16::from_le_bytes([buf[8], buf[9]]);
        let pixels = width as usize * height as usize;
        if pixels == 0 || pixels > MAX_PIXELS {
            return Err(WireError::BadSize { width, height });
        }
        let len = header + encoding.pixel_bytes() * pixels + TRAILER_LEN;
        if buf.len() < len {
            return Err(WireError::Incomplete { have: buf.len(), need: len });
        }
        let body = len - TRAILER_LEN;
        let got = u32::from_le_bytes(buf[body..len].try_into().expect("4 bytes"));
        let computed = crc32fast::hash(&buf[..body]);
        if got != computed {
            return Err(WireError::Checksum { got, computed });
        }
        if header == HEADER_V2_LEN {
            intrinsics(buf)?;
        }
        Ok(len)
    }

    /// Decodes the frame at the start of `buf`, returning it and the bytes it took.
    pub fn decode(buf: &[u8]) -> Result<(DepthFrame, usize), WireError> {
        let len = Self::check(buf)?;
        let (header, encoding) = layout(buf)?;
        let width = u16::from_le_bytes([buf[6], buf[7]]) as usize;
        let height = u16::from_le_bytes([buf[8], buf[9]]) as usize;
        let counter = u32::from_le_bytes(buf[12..16].try_into().expect("4 bytes"));
        let timestamp_us = u64::from_le_bytes(buf[16..24].try_into().expect("8 bytes"));
        let clock = if buf[10] & FLAG_HOST_MONOTONIC_CLOCK != 0 {
            FrameClock::HostMonotonic
        } else {
            FrameClock::Autopilot
        };
        let intrinsics = if header == HEADER_V2_LEN { intrinsics(buf)? } else { None };
        let pixels = &buf[header..len - TRAILER_LEN];
        let data = match encoding {
            Encoding::F32Metres => pixels
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
                .collect(),
            Encoding::U16Millimetres => pixels
                .chunks_exact(2)
                .map(|b| mm_to_metres(u16::from_le_bytes([b[0], b[1]])))
                .collect(),
        };
        let image = DepthImage { width, height, data };
        let frame = DepthFrame {
            counter,
            timestamp_us,
            clock,
            camera_id: buf[11],
            intrinsics,
            encoding,
            image,
        };
        Ok((frame, len))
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

/// A version 2 header's intrinsics: `None` for all zero, refused unless finite with positive
/// focal lengths.
fn intrinsics(buf: &[u8]) -> Result<Option<Intrinsics>, WireError> {
    let f = |i: usize| f32::from_le_bytes(buf[24 + 4 * i..28 + 4 * i].try_into().expect("4 bytes"));
    let (fx, fy, cx, cy) = (f(0), f(1), f(2), f(3));
    if [fx, fy, cx, cy].iter().all(|v| v.to_bits() == 0) {
        return Ok(None);
    }
    if ![fx, fy, cx, cy].iter().all(|v| v.is_finite()) || fx <= 0.0 || fy <= 0.0 {
        return Err(WireError::BadIntrinsics);
    }
    Ok(Some(Intrinsics { fx, fy, cx, cy }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> DepthFrame {
        let data = (0..12).map(|i| i as f32 * 0.5).collect();
        DepthFrame::new(
            7,
            1_234_567,
            FrameClock::Autopilot,
            DepthImage { width: 4, height: 3, data },
        )
    }

    /// Version 1 bytes of `frame()`, as writers before version 2 sent them.
    fn version_1() -> Vec<u8> {
        let f = frame();
        let mut buf = b"DNDF".to_vec();
        buf.extend_from_slice(&[1, 1, 4, 0, 3, 0, 0, 0]);
        buf.extend_from_slice(&f.counter.to_le_bytes());
        buf.extend_from_slice(&f.timestamp_us.to_le_bytes());
        for d in &f.image.data {
            buf.extend_from_slice(&d.to_le_bytes());
        }
        let crc = crc32fast::hash(&buf);
        buf.extend_from_slice(&crc.to_le_bytes());
        buf
    }

    #[test]
    fn version_1_frames_still_read() {
        let buf = version_1();
        assert_eq!(DepthFrame::check(&buf), Ok(buf.len()));
        assert_eq!(DepthFrame::decode(&buf).unwrap().0, frame());
    }

    #[test]
    fn millimetres_round_trip_with_invalid_and_beyond_range_kept_apart() {
        let mut f = DepthFrame { encoding: Encoding::U16Millimetres, camera_id: 3, ..frame() };
        f.image.data[0] = 0.0;
        f.image.data[1] = f32::INFINITY;
        f.image.data[2] = f32::NAN;
        f.image.data[3] = 70.0; // past 65.534 m: beyond range
        f.image.data[4] = 0.0004; // under half a millimetre: the nearest valid, 1 mm
        f.image.data[5] = 1.2344;
        let mut buf = Vec::new();
        f.encode_into(&mut buf);
        assert_eq!(buf.len(), DepthFrame::encoded_len_as(4, 3, Encoding::U16Millimetres));
        assert_eq!(buf.len(), HEADER_V2_LEN + 2 * 12 + TRAILER_LEN);
        let back = DepthFrame::decode(&buf).unwrap().0;
        assert_eq!((back.camera_id, back.encoding), (3, Encoding::U16Millimetres));
        let d = &back.image.data;
        assert_eq!(&d[..6], &[0.0, f32::INFINITY, 0.0, f32::INFINITY, 0.001, 1.234]);
        let mut again = Vec::new();
        back.encode_into(&mut again);
        assert_eq!(again, buf, "a decoded millimetre frame encodes to the same bytes");
    }

    #[test]
    fn intrinsics_round_trip_and_give_the_field_of_view() {
        let k = Intrinsics::ideal(64, 48, 90.0);
        assert!((k.fx - 32.0).abs() < 1e-4 && (k.hfov_deg(64) - 90.0).abs() < 1e-3);
        let f = DepthFrame { intrinsics: Some(k), ..frame() };
        let mut buf = Vec::new();
        f.encode_into(&mut buf);
        assert_eq!(DepthFrame::decode(&buf).unwrap().0, f);
        // fx 382 px across 640 px: about 80° wide.
        let d435 = Intrinsics { fx: 382.0, fy: 382.0, cx: 320.0, cy: 240.0 };
        assert!((d435.hfov_deg(640) - 79.9).abs() < 0.1, "{}", d435.hfov_deg(640));
    }

    #[test]
    fn intrinsics_that_are_not_a_camera_are_refused() {
        for bad in [[-1.0f32, 1.0, 0.0, 0.0], [f32::NAN, 1.0, 2.0, 2.0], [0.0, 0.0, 1.0, 0.0]] {
            let mut buf = Vec::new();
            frame().encode_into(&mut buf);
            for (i, v) in bad.iter().enumerate() {
                buf[24 + 4 * i..28 + 4 * i].copy_from_slice(&v.to_le_bytes());
            }
            let body = buf.len() - TRAILER_LEN;
            let crc = crc32fast::hash(&buf[..body]);
            buf[body..].copy_from_slice(&crc.to_le_bytes());
            assert_eq!(DepthFrame::check(&buf), Err(WireError::BadIntrinsics), "{bad:?}");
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

    #[test]
    fn frames_written_by_the_python_encoder_decode() {
        // scripts/depthwire.py wrote these (fuzz/make_seeds.py): the two encoders agree.
        let seeds =
            std::path::Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
                .join("../fuzz/seeds/depth_wire");
        let mm = std::fs::read(seeds.join("frame_v2_mm_camera_2.bin")).unwrap();
        let (f, used) = DepthFrame::decode(&mm).unwrap();
        assert_eq!(used, mm.len());
        assert_eq!((f.counter, f.timestamp_us, f.camera_id), (9, 77, 2));
        assert_eq!(
            (f.clock, f.encoding, f.intrinsics),
            (FrameClock::HostMonotonic, Encoding::U16Millimetres, None)
        );
        assert_eq!(&f.image.data[..4], &[0.0, 0.001, 65.534, f32::INFINITY]);
        let f32_frame = std::fs::read(seeds.join("frame_v2_f32_intrinsics.bin")).unwrap();
        let f = DepthFrame::decode(&f32_frame).unwrap().0;
        assert_eq!(f.intrinsics, Some(Intrinsics { fx: 1.5, fy: 1.5, cx: 1.5, cy: 1.0 }));
        assert_eq!(f.image.data, vec![1.0, 2.5, 0.0, f32::INFINITY, 9.5, 0.25]);
        let mut again = Vec::new();
        f.encode_into(&mut again);
        assert_eq!(again, f32_frame, "the Rust encoder writes the same bytes");
    }
}
