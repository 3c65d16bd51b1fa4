//! The optional sensor noise model: Gaussian range noise, pixel dropout, latency in frames.
//! Off by default; every draw comes from the simulator's seeded generator.

use rand::RngExt;
use rand_distr::{Distribution, Normal};

/// Noise and fault settings (all zero = perfect sensors). The SITL exposes them as parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseConfig {
    /// Depth noise standard deviation at 1 m, m; grows with the square of depth, as in stereo.
    pub depth_std_m: f32,
    /// Probability that a depth pixel has no return (reads as max range).
    pub depth_dropout: f32,
    /// Frames of latency: a frame is delivered this many frames after it was taken.
    pub depth_latency_frames: usize,
    /// Lidar range noise standard deviation, m.
    pub lidar_std_m: f32,
}

impl NoiseConfig {
    /// Whether any depth noise or dropout is on.
    pub fn depth_noisy(&self) -> bool {
        self.depth_std_m > 0.0 || self.depth_dropout > 0.0
    }

    /// Adds range noise and dropout to a depth image in place, clamped to `[min, max]`.
    pub fn apply_depth(&self, rng: &mut impl rand::Rng, data: &mut [f32], min: f32, max: f32) {
        let unit = Normal::new(0.0f32, 1.0).expect("unit normal");
        for d in data.iter_mut() {
            if self.depth_dropout > 0.0 && rng.random::<f32>() < self.depth_dropout {
                *d = max;
            } else if self.depth_std_m > 0.0 && *d < max {
                let noisy = *d + unit.sample(rng) * self.depth_std_m * *d * *d;
                *d = noisy.clamp(min, max);
            }
        }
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
