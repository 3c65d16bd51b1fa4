//! The forward depth camera: a pinhole model that reports planar depth (distance along the optical
//! axis, as stereo and structured-light cameras do), metres as f32, no return = max range.

use depthnav_contract::{CAMERA, DepthImage};
use nalgebra::UnitQuaternion;

use super::columns::ColumnCaster;
use crate::world::World;

/// Depth camera settings. Defaults: the shipped model's [`CAMERA`] (64×48 px, 90° horizontal field
/// of view), 0.1–10 m, 15 Hz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraConfig {
    /// Image width, pixels (64).
    pub width: usize,
    /// Image height, pixels (48). Pixels are square, so the vertical field of view follows.
    pub height: usize,
    /// Horizontal field of view, degrees (90).
    pub hfov_deg: f32,
    /// Nearest depth reported, m (0.1); anything nearer reads as this.
    pub min_range_m: f32,
    /// Farthest depth reported, m (10); farther, or no return, reads as this.
    pub max_range_m: f32,
    /// Frames per second of simulated time that the SITL streams (15).
    pub rate_hz: f32,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width: CAMERA.width,
            height: CAMERA.height,
            hfov_deg: CAMERA.hfov_deg,
            min_range_m: 0.1,
            max_range_m: 10.0,
            rate_hz: 15.0,
        }
    }
}

/// A depth camera with its per-column ray table precomputed.
#[derive(Debug, Clone)]
pub struct DepthCamera {
    config: CameraConfig,
    /// Per column: unit horizontal direction in the camera's level frame (forward, left), and the
    /// horizontal length of the pixel ray per metre of depth, `√(1 + u²)`.
    columns: Vec<([f32; 2], f32)>,
    /// Per row: the pixel ray's height gain per metre of depth (positive up), `−v`.
    rows: Vec<f32>,
    /// Focal length, pixels.
    focal: f32,
    caster: ColumnCaster,
}

impl DepthCamera {
    /// A camera with `config`.
    pub fn new(config: CameraConfig) -> Self {
        let focal = (config.width as f32 / 2.0) / (config.hfov_deg.to_radians() / 2.0).tan();
        let columns: Vec<([f32; 2], f32)> = (0..config.width)
            .map(|c| {
                let u = (c as f32 + 0.5 - config.width as f32 / 2.0) / focal;
                let n = (1.0 + u * u).sqrt();
                ([1.0 / n, -u / n], n)
            })
            .collect();
        let rows: Vec<f32> = (0..config.height)
            .map(|r| -((r as f32 + 0.5 - config.height as f32 / 2.0) / focal))
            .collect();
        Self { config, columns, rows, focal, caster: ColumnCaster::default() }
    }

    /// The camera's settings.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// An image buffer of the camera's size.
    pub fn blank_image(&self) -> DepthImage {
        DepthImage::filled(self.config.width, self.config.height, self.config.max_range_m)
    }

    fn clamp_depth(&self, depth: Option<f32>) -> f32 {
        depth.map_or(self.config.max_range_m, |d| {
            d.clamp(self.config.min_range_m, self.config.max_range_m)
        })
    }

    /// Renders a level camera at `position` (world ENU, m) looking along `yaw` (rad, ENU): the
    /// column-wise path. The camera is stabilised in roll and pitch, as on a gimbal or with its image
    /// compensated for attitude, so its columns stay vertical.
    pub fn render_level(
        &mut self,
        world: &World,
        position: [f32; 3],
        yaw: f32,
        out: &mut DepthImage,
    ) {
        let (w, h) = (self.config.width, self.config.height);
        assert!(
            out.width == w && out.height == h && out.data.len() == w * h,
            "image of the camera's size"
        );
        let (sin, cos) = yaw.sin_cos();
        let ceiling = world.map().arena.ceiling;
        self.caster.begin(world.prisms(), [position[0], position[1]]);
        // Each column tests only the prisms whose bearing span covers it.
        self.caster.select_columns(yaw, w, self.focal);
        for (c, &(dir, stretch)) in self.columns.iter().enumerate() {
            let world_dir = [cos * dir[0] - sin * dir[1], sin * dir[0] + cos * dir[1]];
            let max_dist = self.config.max_range_m * stretch;
            self.caster.column_intervals(c, world_dir, max_dist);
            for (r, &rise) in self.rows.iter().enumerate() {
                let hit = self.caster.first_hit(position[2], rise / stretch, ceiling, max_dist);
                out.data[r * w + c] = self.clamp_depth(hit.map(|s| s / stretch));
            }
        }
    }

    /// Renders a camera of any attitude (`attitude`: camera FLU → world ENU) by casting every pixel
    /// through the rapier world: the general 3D path, for a body-fixed camera or shapes that are not
    /// prisms.
    pub fn render_general(
        &self,
        world: &World,
        position: [f32; 3],
        attitude: &UnitQuaternion<f32>,
        out: &mut DepthImage,
    ) {
        let (w, h) = (self.config.width, self.config.height);
        assert!(
            out.width == w && out.height == h && out.data.len() == w * h,
            "image of the camera's size"
        );
        for (r, &rise) in self.rows.iter().enumerate() {
            for (c, &(dir, stretch)) in self.columns.iter().enumerate() {
                // Camera-frame ray with unit forward component: its time of impact is planar depth.
                let cam = nalgebra::Vector3::new(1.0, dir[1] * stretch, rise);
                let d = attitude * cam;
                let hit = world
                    .cast_ray(position, [d.x, d.y, d.z], self.config.max_range_m)
                    .map(|(t, _)| t);
                out.data[r * w + c] = self.clamp_depth(hit);
            }
        }
    }
}
