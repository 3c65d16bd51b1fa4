//! The observation pipeline: depth image (metres) → normalised, downsized frame → stack of the last
//! [`ObservationSpec::stack`] frames, taken at the policy rate. The network's input is
//! `[N, stack, height, width]` float32, oldest frame first.
//!
//! # What a pixel can say
//! A depth camera reports three different things, and the pipeline keeps them apart
//! ([`Pixel::classify`]):
//! - a **depth** (finite, > 0): something is there, this far along the optical axis;
//! - **beyond range** (+∞, or ≥ the camera's maximum): the sensor saw nothing within its range —
//!   free space as far as it can tell, read as far (1.0);
//! - **invalid** (0, negative, NaN): no data — nearer than the camera's minimum range, a covered or
//!   dazzled lens, no texture. Unknown is never free space: a pooled pixel that is at least half
//!   invalid reads as [`INVALID_NORMALISED`] (0.0), nearer than any valid depth; the rest of a
//!   block's invalid pixels are ignored, so scattered holes do not blind the network.

/// What the network sees for a pooled pixel with no data: 0.0, below every valid depth
/// (`min_depth_m / max_depth_m`, 0.01 by default), so "unknown" reads as "blocked".
pub const INVALID_NORMALISED: f32 = 0.0;

/// A depth image in metres, row-major, top row first, planar depth (distance along the optical axis).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width * height` depths in metres: +∞ = beyond range; 0, negative or NaN = invalid (no data).
    pub data: Vec<f32>,
}

impl DepthImage {
    /// An image filled with one depth.
    pub fn filled(width: usize, height: usize, depth_m: f32) -> Self {
        Self { width, height, data: vec![depth_m; width * height] }
    }

    /// The share of invalid pixels in the whole image and in the worst band of `band_columns`
    /// adjacent columns (all rows): what the companion's supervisor holds on.
    pub fn invalid_shares(&self, band_columns: usize) -> InvalidShares {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || self.data.len() != w * h {
            return InvalidShares { frame: 1.0, worst_band: 1.0 };
        }
        let mut per_column = vec![0usize; w];
        for row in self.data.chunks_exact(w) {
            for (count, &d) in per_column.iter_mut().zip(row) {
                *count += usize::from(Pixel::is_invalid(d));
            }
        }
        let total: usize = per_column.iter().sum();
        let band = band_columns.clamp(1, w);
        let mut in_band: usize = per_column[..band].iter().sum();
        let mut worst = in_band;
        for c in band..w {
            in_band = in_band + per_column[c] - per_column[c - band];
            worst = worst.max(in_band);
        }
        InvalidShares {
            frame: total as f32 / (w * h) as f32,
            worst_band: worst as f32 / (band * h) as f32,
        }
    }
}

/// Shares of invalid pixels in a depth image ([`DepthImage::invalid_shares`]), 0–1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvalidShares {
    /// Over the whole image.
    pub frame: f32,
    /// Over the band of columns with the most invalid pixels.
    pub worst_band: f32,
}

/// One raw depth value, classified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pixel {
    /// A depth, metres (finite, > 0).
    Depth(f32),
    /// Nothing within the sensor's range (+∞).
    BeyondRange,
    /// No data (0, negative, NaN).
    Invalid,
}

impl Pixel {
    /// Classifies a raw depth in metres as the wire format defines it.
    #[inline]
    pub fn classify(depth_m: f32) -> Self {
        if depth_m.is_nan() || depth_m <= 0.0 {
            Self::Invalid
        } else if depth_m == f32::INFINITY {
            Self::BeyondRange
        } else {
            Self::Depth(depth_m)
        }
    }

    /// Whether a raw depth carries no data.
    #[inline]
    pub fn is_invalid(depth_m: f32) -> bool {
        depth_m.is_nan() || depth_m <= 0.0
    }
}

/// A depth camera's image size and horizontal field of view (pixels are square).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraShape {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f32,
}

/// The depth camera the shipped model is trained behind: 64×48 px, 90° horizontal field of view.
/// The SITL's camera defaults to it, and [`ObservationSpec::DEFAULT`] min-pools its frames to 32×24.
pub const CAMERA: CameraShape = CameraShape { width: 64, height: 48, hfov_deg: 90.0 };

/// Shape and normalisation of what the network sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationSpec {
    /// Width of one network input frame, pixels.
    pub width: usize,
    /// Height of one network input frame, pixels.
    pub height: usize,
    /// Frames stacked, the network's input channels.
    pub stack: usize,
    /// Depths below this (m) read as this: nearer than the camera can see is still near.
    pub min_depth_m: f32,
    /// Depths above this (m), and beyond-range pixels, read as this (1.0 after normalisation).
    pub max_depth_m: f32,
}

impl Default for ObservationSpec {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ObservationSpec {
    /// The spec the shipped model is trained with: 4 frames of 32×24 from the 64×48 [`CAMERA`],
    /// 0.1–10 m.
    pub const DEFAULT: Self =
        Self { width: 32, height: 24, stack: 4, min_depth_m: 0.1, max_depth_m: 10.0 };

    /// Floats in one processed frame.
    pub fn frame_len(&self) -> usize {
        self.width * self.height
    }

    /// Floats in one observation (the whole stack).
    pub fn observation_len(&self) -> usize {
        self.frame_len() * self.stack
    }

    /// The network input shape `[1, stack, height, width]`.
    pub fn input_shape(&self) -> [usize; 4] {
        [1, self.stack, self.height, self.width]
    }

    /// Normalises one raw depth in metres: a depth is clamped to [min, max] and divided by max, so
    /// it lands in [min/max, 1]; beyond range is 1.0; invalid (no data) is [`INVALID_NORMALISED`].
    #[inline]
    pub fn normalise(&self, depth_m: f32) -> f32 {
        match Pixel::classify(depth_m) {
            Pixel::Depth(d) => d.clamp(self.min_depth_m, self.max_depth_m) / self.max_depth_m,
            Pixel::BeyondRange => 1.0,
            Pixel::Invalid => INVALID_NORMALISED,
        }
    }

    /// Downsizes `image` to the spec's size and normalises it into `out` (`frame_len` floats).
    ///
    /// Each output pixel is the *nearest* valid depth of the source pixels it covers (min-pooling),
    /// so a thin pole that falls between output pixels does not vanish. If at least half of the
    /// block is invalid, the output is [`INVALID_NORMALISED`]: unknown reads as blocked, never as
    /// far (see the module doc). Works for any source size at least as large as the output.
    pub fn process(&self, image: &DepthImage, out: &mut [f32]) -> Result<(), ObservationError> {
        if image.width < self.width || image.height < self.height {
            return Err(ObservationError::TooSmall {
                got: (image.width, image.height),
                need: (self.width, self.height),
            });
        }
        if image.data.len() != image.width * image.height {
            return Err(ObservationError::BadLength {
                got: image.data.len(),
                expected: image.width * image.height,
            });
        }
        assert_eq!(out.len(), self.frame_len(), "output buffer must hold one frame");
        for oy in 0..self.height {
            let (y0, y1) = (oy * image.height / self.height, (oy + 1) * image.height / self.height);
            for ox in 0..self.width {
                let (x0, x1) = (ox * image.width / self.width, (ox + 1) * image.width / self.width);
                let mut nearest = 1.0f32;
                let mut invalid = 0usize;
                for y in y0..y1 {
                    let row = &image.data[y * image.width..(y + 1) * image.width];
                    for &d in &row[x0..x1] {
                        if Pixel::is_invalid(d) {
                            invalid += 1;
                        } else {
                            nearest = nearest.min(self.normalise(d));
                        }
                    }
                }
                let pixels = (y1 - y0) * (x1 - x0);
                out[oy * self.width + ox] =
                    if 2 * invalid >= pixels { INVALID_NORMALISED } else { nearest };
            }
        }
        Ok(())
    }
}

/// Why an image cannot become an observation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObservationError {
    /// The image is smaller than the network's input.
    #[error("depth image {}x{} is smaller than the observation {}x{}", got.0, got.1, need.0, need.1)]
    TooSmall {
        /// (width, height) received.
        got: (usize, usize),
        /// (width, height) required at least.
        need: (usize, usize),
    },
    /// The pixel buffer does not match the stated size.
    #[error("depth image holds {got} pixels, its size says {expected}")]
    BadLength {
        /// Pixels present.
        got: usize,
        /// width × height.
        expected: usize,
    },
}

/// The last `stack` processed frames, oldest first, as the network's input.
#[derive(Debug, Clone)]
pub struct FrameStack {
    spec: ObservationSpec,
    /// `stack` frames in a ring; `newest` is the slot written last.
    frames: Vec<f32>,
    newest: usize,
    filled: bool,
}

impl FrameStack {
    /// An empty stack: the first push fills every slot, as at an episode start.
    pub fn new(spec: ObservationSpec) -> Self {
        Self { spec, frames: vec![0.0; spec.observation_len()], newest: 0, filled: false }
    }

    /// The spec this stack was made for.
    pub fn spec(&self) -> &ObservationSpec {
        &self.spec
    }

    /// Forgets all frames (a new episode, or a gap in the depth stream).
    pub fn clear(&mut self) {
        self.filled = false;
    }

    /// Whether at least one frame has been pushed since the last clear.
    pub fn is_ready(&self) -> bool {
        self.filled
    }

    /// Processes `image` and pushes it as the newest frame.
    pub fn push_image(&mut self, image: &DepthImage) -> Result<(), ObservationError> {
        let n = self.spec.frame_len();
        let slot = if self.filled { (self.newest + 1) % self.spec.stack } else { 0 };
        self.spec.process(image, &mut self.frames[slot * n..(slot + 1) * n])?;
        if !self.filled {
            // Repeat the first frame so the network never sees zeros that no camera produced.
            for s in 1..self.spec.stack {
                self.frames.copy_within(0..n, s * n);
            }
            self.filled = true;
        }
        self.newest = slot;
        Ok(())
    }

    /// Writes the stack, oldest frame first, into `out` (`observation_len` floats).
    pub fn write_observation(&self, out: &mut [f32]) {
        let n = self.spec.frame_len();
        let k = self.spec.stack;
        assert_eq!(out.len(), n * k, "output buffer must hold one observation");
        for i in 0..k {
            let slot = (self.newest + 1 + i) % k;
            out[i * n..(i + 1) * n].copy_from_slice(&self.frames[slot * n..(slot + 1) * n]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> ObservationSpec {
        ObservationSpec { width: 2, height: 2, stack: 3, min_depth_m: 0.1, max_depth_m: 10.0 }
    }

    #[test]
    fn normalise_clamps_reads_beyond_range_as_far_and_invalid_as_blocked() {
        let s = spec();
        assert_eq!(s.normalise(5.0), 0.5);
        assert_eq!(s.normalise(0.01), 0.01);
        assert_eq!(s.normalise(50.0), 1.0);
        assert_eq!(s.normalise(f32::INFINITY), 1.0);
        for invalid in [0.0, -0.0, -1.0, f32::NAN, f32::NEG_INFINITY] {
            assert_eq!(s.normalise(invalid), INVALID_NORMALISED, "{invalid}");
        }
        assert!(INVALID_NORMALISED < s.normalise(0.0001), "invalid is nearer than any depth");
    }

    #[test]
    fn a_blinded_camera_reads_as_blocked_not_as_free_space() {
        let s = spec();
        let mut out = vec![0.5; 4];
        s.process(&DepthImage::filled(4, 4, 0.0), &mut out).unwrap();
        assert_eq!(out, vec![INVALID_NORMALISED; 4]);
        s.process(&DepthImage::filled(4, 4, f32::NAN), &mut out).unwrap();
        assert_eq!(out, vec![INVALID_NORMALISED; 4]);
    }

    #[test]
    fn a_mostly_invalid_block_is_blocked_a_scattered_hole_is_ignored() {
        let s = spec();
        let mut img = DepthImage::filled(4, 4, 8.0);
        img.data[0] = 0.0; // one of four pixels in the top-left block: ignored
        img.data[2] = 0.0; // two of four in the top-right block: blocked
        img.data[3] = f32::NAN;
        img.data[8] = f32::INFINITY; // beyond range is far, not invalid
        let mut out = vec![0.0; 4];
        s.process(&img, &mut out).unwrap();
        assert_eq!(out, vec![0.8, INVALID_NORMALISED, 0.8, 0.8]);
    }

    #[test]
    fn invalid_shares_find_the_worst_band() {
        let mut img = DepthImage::filled(8, 2, 3.0);
        for row in 0..2 {
            img.data[row * 8 + 6] = 0.0;
            img.data[row * 8 + 7] = f32::NAN;
        }
        img.data[0] = f32::INFINITY; // beyond range is not invalid
        let shares = img.invalid_shares(2);
        assert_eq!(shares.frame, 4.0 / 16.0);
        assert_eq!(shares.worst_band, 1.0);
        assert_eq!(img.invalid_shares(4).worst_band, 0.5);
        assert_eq!(DepthImage::filled(8, 2, 0.0).invalid_shares(3).frame, 1.0);
        assert_eq!(DepthImage::filled(8, 2, 2.0).invalid_shares(100).worst_band, 0.0);
    }

    #[test]
    fn min_pooling_keeps_a_thin_pole() {
        let s = spec();
        let mut img = DepthImage::filled(4, 4, 10.0);
        img.data[4 + 1] = 2.0; // one near pixel in the top-left block
        let mut out = vec![0.0; 4];
        s.process(&img, &mut out).unwrap();
        assert_eq!(out, vec![0.2, 1.0, 1.0, 1.0]);
    }

    #[test]
    fn rejects_small_or_inconsistent_images() {
        let s = spec();
        let mut out = vec![0.0; 4];
        assert!(matches!(
            s.process(&DepthImage::filled(1, 4, 1.0), &mut out),
            Err(ObservationError::TooSmall { .. })
        ));
        let bad = DepthImage { width: 4, height: 4, data: vec![1.0; 3] };
        assert!(matches!(s.process(&bad, &mut out), Err(ObservationError::BadLength { .. })));
    }

    #[test]
    fn stack_is_oldest_first_and_starts_full() {
        let s = spec();
        let mut stack = FrameStack::new(s);
        let mut obs = vec![0.0; s.observation_len()];
        stack.push_image(&DepthImage::filled(2, 2, 1.0)).unwrap();
        stack.write_observation(&mut obs);
        assert!(obs.iter().all(|&v| v == 0.1));
        stack.push_image(&DepthImage::filled(2, 2, 2.0)).unwrap();
        stack.push_image(&DepthImage::filled(2, 2, 3.0)).unwrap();
        stack.push_image(&DepthImage::filled(2, 2, 4.0)).unwrap();
        stack.write_observation(&mut obs);
        let firsts: Vec<f32> = obs.chunks(4).map(|c| c[0]).collect();
        assert_eq!(firsts, vec![0.2, 0.3, 0.4]);
        stack.clear();
        stack.push_image(&DepthImage::filled(2, 2, 5.0)).unwrap();
        stack.write_observation(&mut obs);
        assert!(obs.iter().all(|&v| v == 0.5));
    }
}
