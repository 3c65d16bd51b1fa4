//! Is a well-formed depth frame fit to fly on? The wire format's CRC says the bytes arrived intact;
//! these checks say whether the picture is recent, seen, and live:
//! - **age**: capture time older than `max_frame_age_s` (a stalled pipeline, a socket buffer that
//!   filled during a stall) — or the clock to age it on is not known yet;
//! - **blinded**: too many invalid pixels (0/NaN: covered or dazzled lens, too near) in the frame or
//!   in any band of columns as wide as the vehicle's body at 1 m — the band catches an obstacle
//!   that is unknown right where the vehicle would fly even when the rest of the frame is fine;
//! - **frozen**: the same pixels again and again, with new timestamps, while the vehicle moves (a
//!   hung driver re-sending its last frame).
//!
//! Pure: the caller supplies the frame's age and whether the scene must be changing.

use depthnav_contract::{DepthImage, Pixel};

/// Thresholds of the checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckConfig {
    /// Oldest capture time flown on, s of the frame's clock; 0 turns the age check off.
    pub max_frame_age_s: f64,
    /// Largest share of invalid pixels in the frame or in any body-wide band of columns.
    pub max_invalid_share: f32,
    /// Columns of the camera's image (of this width) that the body spans at 1 m.
    pub band_fraction: f32,
    /// Identical frames in a row, while moving, that mean a frozen camera.
    pub frozen_frames: u32,
}

impl CheckConfig {
    /// The share of the image width the body spans at 1 m: `body_width / (2·tan(hfov/2))`.
    pub fn band_fraction(body_width_m: f32, hfov_deg: f32) -> f32 {
        (body_width_m / (2.0 * (hfov_deg.to_radians() / 2.0).tan())).clamp(0.0, 1.0)
    }
}

/// What the checks found; everything but `Good` holds the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameCheck {
    /// Fit to fly on.
    Good,
    /// Captured longer ago than the limit.
    Old {
        /// Age, ms.
        age_ms: u32,
    },
    /// The autopilot's clock is not known yet (no TIMESYNC answer), so age cannot be told.
    NoClock,
    /// Too much of the frame, or of one body-wide band, is invalid.
    Blinded {
        /// Invalid share of the frame, %.
        frame_pct: u8,
        /// Invalid share of the worst band, %.
        band_pct: u8,
    },
    /// The same pixels this many frames in a row while the vehicle moves.
    Frozen {
        /// Identical frames in a row.
        repeats: u32,
    },
}

/// What the picture is expected to do, for the frozen test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scene {
    /// The vehicle is not commanded to move (hovering, held, idle): repeats are expected and do not
    /// count — a noise-free simulated camera gives bit-identical frames in a hover.
    Still,
    /// The vehicle is commanded to move: the picture must change.
    Moving,
    /// Held for a frozen camera: only a picture other than the frozen one is good.
    HeldFrozen,
}

/// The checks' state: the last frame's pixels, for the frozen test.
#[derive(Debug, Clone)]
pub struct DepthChecks {
    config: CheckConfig,
    last: Vec<u32>,
    repeats: u32,
    /// The picture that repeated, while held for it.
    frozen: Vec<u32>,
}

impl DepthChecks {
    /// Checks with `config`.
    pub fn new(config: CheckConfig) -> Self {
        Self { config, last: Vec::new(), repeats: 0, frozen: Vec::new() }
    }

    /// The thresholds.
    pub fn config(&self) -> &CheckConfig {
        &self.config
    }

    /// Checks one frame. `age_s` is its age on its own clock (`None`: the clock is unknown);
    /// `scene` says whether the picture must be changing.
    pub fn check(&mut self, image: &DepthImage, age_s: Option<f64>, scene: Scene) -> FrameCheck {
        let frozen = self.frozen_test(image, scene);
        if self.config.max_frame_age_s > 0.0 {
            match age_s {
                None => return FrameCheck::NoClock,
                Some(age) if age > self.config.max_frame_age_s => {
                    return FrameCheck::Old { age_ms: (age * 1e3).min(u32::MAX as f64) as u32 };
                }
                Some(_) => {}
            }
        }
        let band = ((self.config.band_fraction * image.width as f32).round() as usize).max(1);
        let shares = image.invalid_shares(band);
        let limit = self.config.max_invalid_share;
        if shares.frame > limit || shares.worst_band > limit {
            let pct = |s: f32| (s * 100.0).round() as u8;
            return FrameCheck::Blinded {
                frame_pct: pct(shares.frame),
                band_pct: pct(shares.worst_band),
            };
        }
        frozen.map_or(FrameCheck::Good, |repeats| FrameCheck::Frozen { repeats })
    }

    /// `Some(repeats)` if `image` is a frozen picture. Counts identical frames in a row while moving;
    /// a uniform picture (all beyond range in a large open space, say) can repeat honestly and
    /// never counts.
    fn frozen_test(&mut self, image: &DepthImage, scene: Scene) -> Option<u32> {
        if self.config.frozen_frames == 0 {
            return None;
        }
        let same_as = |bits: &[u32]| {
            bits.len() == image.data.len()
                && bits.iter().zip(&image.data).all(|(&a, b)| a == b.to_bits())
        };
        // Only asked when the picture repeats while moving: the common frame skips both scans.
        let uniform = || {
            image.data.windows(2).all(|w| w[0].to_bits() == w[1].to_bits())
                || image.data.iter().all(|&d| Pixel::is_invalid(d))
        };
        match scene {
            Scene::HeldFrozen if !self.frozen.is_empty() && same_as(&self.frozen) => {
                self.repeats = self.repeats.saturating_add(1);
                return Some(self.repeats);
            }
            Scene::Moving if same_as(&self.last) && !uniform() => {
                self.repeats = self.repeats.saturating_add(1);
                if self.repeats < self.config.frozen_frames {
                    return None;
                }
                self.frozen.clone_from(&self.last);
                return Some(self.repeats);
            }
            // A new picture, or a still scene: start counting afresh from this one.
            _ => {}
        }
        self.repeats = 0;
        self.frozen.clear();
        self.last.clear();
        self.last.extend(image.data.iter().map(|d| d.to_bits()));
        None
    }
}

#[cfg(test)]
mod tests {
    use depthnav_contract::CAMERA;

    use super::*;

    fn config() -> CheckConfig {
        CheckConfig {
            max_frame_age_s: 0.3,
            max_invalid_share: 0.4,
            band_fraction: CheckConfig::band_fraction(0.6, CAMERA.hfov_deg),
            frozen_frames: 3,
        }
    }

    fn scene(seed: u32) -> DepthImage {
        let (width, height) = (CAMERA.width, CAMERA.height);
        let data =
            (0..width * height).map(|i| 1.0 + ((i as u32 * 7 + seed) % 50) as f32 * 0.1).collect();
        DepthImage { width, height, data }
    }

    #[test]
    fn the_band_is_the_body_at_one_metre() {
        // 0.6 m at 1 m through a 90° lens: 0.3 of the width, 19 of 64 columns.
        assert!((config().band_fraction - 0.3).abs() < 1e-6);
    }

    #[test]
    fn old_frames_and_an_unknown_clock_hold_unless_the_check_is_off() {
        let mut c = DepthChecks::new(config());
        assert_eq!(c.check(&scene(0), Some(0.1), Scene::Moving), FrameCheck::Good);
        assert_eq!(c.check(&scene(1), Some(0.45), Scene::Moving), FrameCheck::Old { age_ms: 450 });
        assert_eq!(c.check(&scene(2), None, Scene::Moving), FrameCheck::NoClock);
        let mut off = DepthChecks::new(CheckConfig { max_frame_age_s: 0.0, ..config() });
        assert_eq!(off.check(&scene(3), None, Scene::Moving), FrameCheck::Good);
    }

    #[test]
    fn a_covered_lens_or_a_blind_band_holds_scattered_holes_do_not() {
        let mut c = DepthChecks::new(config());
        let blank = DepthImage::filled(CAMERA.width, CAMERA.height, 0.0);
        assert_eq!(
            c.check(&blank, Some(0.05), Scene::Moving),
            FrameCheck::Blinded { frame_pct: 100, band_pct: 100 }
        );
        // 20 invalid columns on the left: 31% of the frame, a whole band.
        let mut side = scene(4);
        for (i, d) in side.data.iter_mut().enumerate() {
            if i % CAMERA.width < 20 {
                *d = f32::NAN;
            }
        }
        assert!(matches!(
            c.check(&side, Some(0.05), Scene::Moving),
            FrameCheck::Blinded { frame_pct: 31, band_pct: 100 }
        ));
        // Every seventh pixel: 14%, evenly spread.
        let mut holes = scene(5);
        for d in holes.data.iter_mut().step_by(7) {
            *d = 0.0;
        }
        assert_eq!(c.check(&holes, Some(0.05), Scene::Moving), FrameCheck::Good);
    }

    #[test]
    fn a_repeated_picture_while_moving_is_frozen_a_new_one_releases_it() {
        let mut c = DepthChecks::new(config());
        let frozen = scene(6);
        assert_eq!(c.check(&frozen, Some(0.05), Scene::Moving), FrameCheck::Good);
        assert_eq!(c.check(&frozen, Some(0.05), Scene::Moving), FrameCheck::Good);
        assert_eq!(c.check(&frozen, Some(0.05), Scene::Moving), FrameCheck::Good);
        assert_eq!(c.check(&frozen, Some(0.05), Scene::Moving), FrameCheck::Frozen { repeats: 3 });
        // Held and hovering: the frozen picture still counts as frozen, any other is good, and
        // then repeats of the new picture are a hover's, not a freeze.
        let held = Scene::HeldFrozen;
        assert_eq!(c.check(&frozen, Some(0.05), held), FrameCheck::Frozen { repeats: 4 });
        assert_eq!(c.check(&scene(7), Some(0.05), held), FrameCheck::Good);
        assert_eq!(c.check(&scene(7), Some(0.05), held), FrameCheck::Good);
        assert_eq!(c.check(&scene(7), Some(0.05), held), FrameCheck::Good);
    }

    #[test]
    fn repeats_while_hovering_or_of_a_uniform_picture_are_not_frozen() {
        let mut c = DepthChecks::new(config());
        let still = scene(8);
        for _ in 0..6 {
            assert_eq!(c.check(&still, Some(0.05), Scene::Still), FrameCheck::Good);
        }
        // Hover repeats do not carry over into flight: the count starts when moving starts.
        for _ in 0..2 {
            assert_eq!(c.check(&still, Some(0.05), Scene::Moving), FrameCheck::Good);
        }
        assert_eq!(c.check(&still, Some(0.05), Scene::Moving), FrameCheck::Frozen { repeats: 3 });
        let open = DepthImage::filled(CAMERA.width, CAMERA.height, f32::INFINITY);
        for _ in 0..6 {
            assert_eq!(c.check(&open, Some(0.05), Scene::Moving), FrameCheck::Good);
        }
    }
}
