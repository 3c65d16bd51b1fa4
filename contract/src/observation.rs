//! The observation pipeline: depth image (metres) → normalised, downsized frame → stack of the last
//! [`ObservationSpec::stack`] frames, taken at the policy rate. The network's input is
//! `[N, stack, height, width]` float32, oldest frame first.

/// A depth image in metres, row-major, top row first, planar depth (distance along the optical axis).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width * height` depths in metres; non-finite or ≤ 0 means "no return".
    pub data: Vec<f32>,
}

impl DepthImage {
    /// An image filled with one depth.
    pub fn filled(width: usize, height: usize, depth_m: f32) -> Self {
        Self { width, height, data: vec![depth_m; width * height] }
    }
}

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
    /// Depths above this (m), and pixels with no return, read as this.
    pub max_depth_m: f32,
}

impl Default for ObservationSpec {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ObservationSpec {
    /// The spec the shipped model is trained with: 4 frames of 32×24 from a 64×48 camera, 0.1–10 m.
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

    /// Normalises one depth in metres to (0, 1]: clamp to [min, max], divide by max. No return → 1.
    #[inline]
    pub fn normalise(&self, depth_m: f32) -> f32 {
        // NaN fails this test too: no return.
        if depth_m.is_nan() || depth_m <= 0.0 || depth_m.is_infinite() {
            return 1.0;
        }
        depth_m.clamp(self.min_depth_m, self.max_depth_m) / self.max_depth_m
    }

    /// Downsizes `image` to the spec's size and normalises it into `out` (`frame_len` floats).
    ///
    /// Each output pixel is the *nearest* depth of the source pixels it covers (min-pooling), so a
    /// thin pole that falls between output pixels does not vanish. Works for any source size at
    /// least as large as the output.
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
                for y in y0..y1 {
                    let row = &image.data[y * image.width..(y + 1) * image.width];
                    for &d in &row[x0..x1] {
                        nearest = nearest.min(self.normalise(d));
                    }
                }
                out[oy * self.width + ox] = nearest;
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
    fn normalise_clamps_and_treats_no_return_as_far() {
        let s = spec();
        assert_eq!(s.normalise(5.0), 0.5);
        assert_eq!(s.normalise(0.01), 0.01);
        assert_eq!(s.normalise(50.0), 1.0);
        assert_eq!(s.normalise(f32::NAN), 1.0);
        assert_eq!(s.normalise(0.0), 1.0);
        assert_eq!(s.normalise(f32::INFINITY), 1.0);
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
