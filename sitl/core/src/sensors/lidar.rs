//! The 360° planar lidar at the body centre. Its nearest return is the paper's "minimum distance".

use super::columns::ColumnCaster;
use crate::world::World;

/// Lidar settings. Defaults: 360 beams (1°), 0.05–12 m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarConfig {
    /// Beams around the full circle, evenly spaced, beam 0 straight ahead, counter-clockwise (360).
    pub beams: usize,
    /// Nearest range reported, m (0.05).
    pub min_range_m: f32,
    /// Farthest range, m (12); no return reads as this.
    pub max_range_m: f32,
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self { beams: 360, min_range_m: 0.05, max_range_m: 12.0 }
    }
}

/// A level planar lidar with its beam table precomputed.
#[derive(Debug, Clone)]
pub struct Lidar {
    config: LidarConfig,
    /// Unit beam directions in the heading's frame, beam 0 straight ahead, counter-clockwise.
    beams: Vec<[f32; 2]>,
    caster: ColumnCaster,
}

impl Lidar {
    /// A lidar with `config`.
    pub fn new(config: LidarConfig) -> Self {
        let beams = (0..config.beams)
            .map(|i| {
                let (sin, cos) = (i as f32 * std::f32::consts::TAU / config.beams as f32).sin_cos();
                [cos, sin]
            })
            .collect();
        Self { config, beams, caster: ColumnCaster::default() }
    }

    /// The lidar's settings.
    pub fn config(&self) -> &LidarConfig {
        &self.config
    }

    /// Scans from `position` (world ENU, m) with heading `yaw` (rad): writes one range per beam
    /// (m) into `ranges` and returns the nearest.
    pub fn scan(&mut self, world: &World, position: [f32; 3], yaw: f32, ranges: &mut [f32]) -> f32 {
        assert_eq!(ranges.len(), self.config.beams, "one range per beam");
        let max = self.config.max_range_m;
        self.caster.begin(world.prisms(), [position[0], position[1]]);
        self.caster.level_scan(position[2], yaw, &self.beams, max, ranges);
        let mut nearest = max;
        for range in ranges.iter_mut() {
            *range = range.max(self.config.min_range_m);
            nearest = nearest.min(*range);
        }
        nearest
    }
}
