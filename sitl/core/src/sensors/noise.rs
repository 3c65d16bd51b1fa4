//! The optional sensor noise model: Gaussian range noise, invalid pixels (single ones, blobs, bands,
//! blank frames), latency in frames. Off by default; every draw comes from the simulator's seeded
//! generator.

use rand::RngExt;
use rand_distr::{Distribution, Normal};

/// The value a depth camera writes for a pixel with no data (contract: invalid, never far).
pub const INVALID_DEPTH: f32 = 0.0;

/// Invalid pixels of the kinds real depth cameras produce, drawn per frame: scattered holes (no
/// texture, specular surfaces), blobs (a hand or a smudge on the lens, too-near objects), bands
/// (a wall edge's stereo shadow, interference rows) and now and then a blank frame. The trainer uses
/// it as augmentation so the policy is robust to unknown pixels; all zero = off.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InvalidPixels {
    /// Per frame, a hole rate is drawn uniformly from `[0, pixel_max]`; each pixel is invalid with it.
    pub pixel_max: f32,
    /// Chance per frame of one blob: an ellipse 10–40 % of the image wide.
    pub blob_prob: f32,
    /// Chance per frame of one band: 2–25 % of the columns (or, one time in four, of the rows).
    pub band_prob: f32,
    /// Chance per frame that every pixel is invalid.
    pub blank_prob: f32,
}

impl InvalidPixels {
    /// Whether any invalid pixels are drawn.
    pub fn any(&self) -> bool {
        self.pixel_max > 0.0
            || self.blob_prob > 0.0
            || self.band_prob > 0.0
            || self.blank_prob > 0.0
    }

    /// Marks pixels of a `width × height` image invalid, in place.
    pub fn apply(&self, rng: &mut impl rand::Rng, data: &mut [f32], width: usize, height: usize) {
        if !self.any() || width == 0 || height == 0 {
            return;
        }
        if self.blank_prob > 0.0 && rng.random::<f32>() < self.blank_prob {
            data.fill(INVALID_DEPTH);
            return;
        }
        if self.pixel_max > 0.0 {
            let rate = rng.random::<f32>() * self.pixel_max;
            for d in data.iter_mut() {
                if rng.random::<f32>() < rate {
                    *d = INVALID_DEPTH;
                }
            }
        }
        if self.blob_prob > 0.0 && rng.random::<f32>() < self.blob_prob {
            let rx = rng.random_range(0.05..0.2) * width as f32;
            let ry = rx * rng.random_range(0.5..1.5);
            let (cx, cy) =
                (rng.random::<f32>() * width as f32, rng.random::<f32>() * height as f32);
            for (i, d) in data.iter_mut().enumerate() {
                let (x, y) = ((i % width) as f32 + 0.5, (i / width) as f32 + 0.5);
                if ((x - cx) / rx).powi(2) + ((y - cy) / ry).powi(2) <= 1.0 {
                    *d = INVALID_DEPTH;
                }
            }
        }
        if self.band_prob > 0.0 && rng.random::<f32>() < self.band_prob {
            let rows = rng.random::<f32>() < 0.25;
            let across = if rows { height } else { width };
            let span = ((rng.random_range(0.02..0.25) * across as f32).ceil() as usize).max(1);
            let start = rng.random_range(0..=across - span.min(across));
            for (i, d) in data.iter_mut().enumerate() {
                let at = if rows { i / width } else { i % width };
                if (start..start + span).contains(&at) {
                    *d = INVALID_DEPTH;
                }
            }
        }
    }
}

/// Noise and fault settings (all zero = perfect sensors). The SITL exposes them as parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseConfig {
    /// Depth noise standard deviation at 1 m, m; grows with the square of depth, as in stereo.
    pub depth_std_m: f32,
    /// Probability that a depth pixel has no data (reads as invalid, 0.0, as a real camera's).
    pub depth_dropout: f32,
    /// Structured invalid pixels (augmentation in training).
    pub invalid: InvalidPixels,
    /// Frames of latency: a frame is delivered this many frames after it was taken.
    pub depth_latency_frames: usize,
    /// Lidar range noise standard deviation, m.
    pub lidar_std_m: f32,
}

impl NoiseConfig {
    /// Whether any depth noise or dropout is on.
    pub fn depth_noisy(&self) -> bool {
        self.depth_std_m > 0.0 || self.depth_dropout > 0.0 || self.invalid.any()
    }

    /// Adds range noise, dropout and invalid pixels to a `width`-column depth image in place; depths
    /// stay within `[min, max]`, invalid pixels are [`INVALID_DEPTH`].
    pub fn apply_depth(
        &self,
        rng: &mut impl rand::Rng,
        data: &mut [f32],
        width: usize,
        min: f32,
        max: f32,
    ) {
        let unit = Normal::new(0.0f32, 1.0).expect("unit normal");
        for d in data.iter_mut() {
            if self.depth_dropout > 0.0 && rng.random::<f32>() < self.depth_dropout {
                *d = INVALID_DEPTH;
            } else if self.depth_std_m > 0.0 && *d < max {
                let noisy = *d + unit.sample(rng) * self.depth_std_m * *d * *d;
                *d = noisy.clamp(min, max);
            }
        }
        let height = data.len().checked_div(width).unwrap_or(0);
        self.invalid.apply(rng, data, width, height);
    }

    /// Adds range noise to lidar ranges in place, clamped to `[min, max]`.
    pub fn apply_lidar(&self, rng: &mut impl rand::Rng, ranges: &mut [f32], min: f32, max: f32) {
        if self.lidar_std_m <= 0.0 {
            return;
        }
        let unit = Normal::new(0.0f32, 1.0).expect("unit normal");
        for r in ranges.iter_mut().filter(|r| **r < max) {
            *r = (*r + unit.sample(rng) * self.lidar_std_m).clamp(min, max);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthnav_contract::CAMERA;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn invalid_share(data: &[f32]) -> f32 {
        data.iter().filter(|&&d| d == INVALID_DEPTH).count() as f32 / data.len() as f32
    }

    #[test]
    fn each_kind_of_invalid_pixels_appears_and_off_changes_nothing() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (w, h) = (CAMERA.width, CAMERA.height);
        let mut data = vec![5.0; w * h];
        InvalidPixels::default().apply(&mut rng, &mut data, w, h);
        assert_eq!(invalid_share(&data), 0.0);

        let blank = InvalidPixels { blank_prob: 1.0, ..Default::default() };
        blank.apply(&mut rng, &mut data, w, h);
        assert_eq!(invalid_share(&data), 1.0);

        let band = InvalidPixels { band_prob: 1.0, ..Default::default() };
        let blob = InvalidPixels { blob_prob: 1.0, ..Default::default() };
        let holes = InvalidPixels { pixel_max: 0.2, ..Default::default() };
        for kind in [band, blob, holes] {
            let mut total = 0.0;
            for _ in 0..50 {
                let mut data = vec![5.0; w * h];
                kind.apply(&mut rng, &mut data, w, h);
                let share = invalid_share(&data);
                assert!(share < 0.6, "{kind:?}: {share}");
                total += share;
            }
            assert!(total / 50.0 > 0.01, "{kind:?} made almost no invalid pixels");
        }
    }

    #[test]
    fn dropout_makes_pixels_invalid_not_far() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let noise = NoiseConfig { depth_dropout: 0.5, ..Default::default() };
        let mut data = vec![3.0; 1000];
        noise.apply_depth(&mut rng, &mut data, 40, 0.1, 10.0);
        assert!(data.iter().all(|&d| d == 3.0 || d == INVALID_DEPTH));
        assert!((0.4..0.6).contains(&invalid_share(&data)));
    }
}
