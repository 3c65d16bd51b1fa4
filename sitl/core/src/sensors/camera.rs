//! The forward depth camera: a pinhole model that reports planar depth (distance along the optical
//! axis, as stereo and structured-light cameras do), metres as f32, no return = max range.

use depthnav_contract::{CAMERA, DepthImage};
use nalgebra::UnitQuaternion;

use super::columns::{ColumnCaster, Interval};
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

/// The rows of one image column, as the rays' height gain per metre of planar depth.
struct ColumnRows<'a> {
    rise: &'a [f32],
    /// `1 / rise` per row.
    inverse: &'a [f32],
    focal: f32,
}

impl ColumnRows<'_> {
    /// The rows whose rise lies in `[lo, hi]`: rise falls linearly down the image,
    /// `rise(r) = (h/2 − ½ − r) / focal`, so they are one run of rows, found without a test per row.
    fn between(&self, lo: f32, hi: f32) -> std::ops::Range<usize> {
        let centre = self.rise.len() as f32 / 2.0 - 0.5;
        let first = (centre - hi * self.focal).ceil().max(0.0);
        let last = (centre - lo * self.focal).floor().min(self.rise.len() as f32 - 1.0);
        if last >= first { first as usize..last as usize + 1 } else { 0..0 }
    }

    /// Draws one prism into a column of planar depths (`column[r]`, nearest kept): the rows whose ray
    /// meets its side where the column's 2D ray enters the footprint, and the rows whose ray comes
    /// down onto its top (or up onto its bottom) inside the footprint. `stretch` is the column ray's
    /// horizontal length per metre of planar depth, `z` the camera's height. The nearest surface is
    /// the minimum over every prism, so the intervals need no order.
    fn paint(&self, iv: &Interval, z: f32, stretch: f32, column: &mut [f32]) {
        let (enter, exit) = (iv.enter / stretch, iv.exit / stretch);
        let (below, above) = (iv.z_min - z, iv.z_max - z);
        if enter > 0.0 {
            // The side: the ray's height at `enter`, z + rise·enter, lies within the prism's.
            for depth in &mut column[self.between(below / enter, above / enter)] {
                *depth = nearer(enter, *depth);
            }
        } else if below <= 0.0 && above >= 0.0 {
            // The camera is inside the prism.
            column.fill(0.0);
            return;
        }
        // The top seen from above (or the bottom from below): the ray reaches the plane `above`
        // (`below`) at planar depth plane/rise, which must fall between entry and exit.
        let plane = if above < 0.0 {
            above
        } else if below > 0.0 {
            below
        } else {
            return;
        };
        let (near, far) = (plane / enter, plane / exit);
        let range = if plane < 0.0 { self.between(near, far) } else { self.between(far, near) };
        for (depth, &inverse) in column[range.clone()].iter_mut().zip(&self.inverse[range]) {
            *depth = nearer(plane * inverse, *depth);
        }
    }
}

/// A camera-frame horizontal direction turned by the yaw whose sine and cosine are given.
#[inline]
pub(super) fn rotated(dir: [f32; 2], sin: f32, cos: f32) -> [f32; 2] {
    [cos * dir[0] - sin * dir[1], sin * dir[0] + cos * dir[1]]
}

/// The smaller of two depths, as one `minss`: depths here are never NaN, so `f32::min`'s NaN rule
/// would only cost instructions in the innermost loops.
#[inline]
fn nearer(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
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
    /// Per row: `1 / rows[r]`, for the depth at which a row's ray meets a horizontal plane.
    inverse_rows: Vec<f32>,
    /// Focal length, pixels.
    focal: f32,
    caster: ColumnCaster,
    /// Per row, the planar depth of the floor, the ceiling or nothing, for the frame being drawn.
    background: Vec<f32>,
    /// The column being drawn, planar depth per row before clamping.
    column: Vec<f32>,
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
        let inverse_rows = rows.iter().map(|&rise| 1.0 / rise).collect();
        Self {
            config,
            columns,
            rows,
            inverse_rows,
            focal,
            caster: ColumnCaster::default(),
            background: vec![0.0; config.height],
            column: vec![0.0; config.height],
        }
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
        let z = position[2];
        let ceiling = world.map().arena.ceiling;
        // Planar depth is the same along a row for a horizontal plane: the floor (rays going
        // down) and the ceiling (up) are one division per row, not per pixel.
        for (far, &rise) in self.background.iter_mut().zip(&self.rows) {
            let plane = if rise < 0.0 { -z / rise } else { (ceiling - z) / rise };
            *far = plane.min(self.config.max_range_m);
        }
        self.caster.begin(world.prisms(), [position[0], position[1]]);
        // Each column tests only the prisms whose bearing span covers it.
        self.caster.select_columns(yaw, w, self.focal);
        let (min, max) = (self.config.min_range_m, self.config.max_range_m);
        debug_assert!(self.background.iter().all(|&d| d <= max));
        let rows = ColumnRows { rise: &self.rows, inverse: &self.inverse_rows, focal: self.focal };
        for (c, &(dir, stretch)) in self.columns.iter().enumerate() {
            let world_dir = rotated(dir, sin, cos);
            let intervals = self.caster.column_intervals(c, world_dir, max * stretch);
            self.column.copy_from_slice(&self.background);
            for iv in intervals {
                rows.paint(iv, z, stretch, &mut self.column);
            }
            // Every depth is at most the background's, already within range.
            for (row, &depth) in out.data.chunks_exact_mut(w).zip(&self.column) {
                row[c] = if depth > min { depth } else { min };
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

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::world::World;

    /// The nearest hit along one pixel's ray, tested pixel by pixel against every prism (the
    /// caster's algorithm before rows were found in runs): horizontal metres, `max_dist` if none.
    fn first_hit(intervals: &[Interval], z0: f32, slope: f32, ceiling: f32, max_dist: f32) -> f32 {
        let mut best = max_dist;
        if slope < 0.0 {
            best = best.min(-z0 / slope);
        } else if slope > 0.0 {
            best = best.min((ceiling - z0) / slope);
        }
        for iv in intervals {
            let (a, b) = ((iv.z_min - z0) / slope, (iv.z_max - z0) / slope);
            let enter = iv.enter.max(a.min(b));
            if enter <= iv.exit.min(a.max(b)) {
                best = best.min(enter);
            }
        }
        best
    }

    /// Rows found in runs give the picture that testing every pixel gives: at random poses and
    /// heights (under, level with and above short obstacles, some inside a prism) in the shipped
    /// maps and a room of every validation family, every pixel within 0.1 mm, but for a ray that
    /// grazes an edge exactly (at most 1 in 10,000 pixels).
    #[test]
    fn rows_in_runs_draw_what_pixel_by_pixel_tests_draw() {
        let maps =
            std::path::Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
                .join("../../maps");
        let names = [
            "train",
            "map_a",
            "map_b",
            "map_c",
            "validation/aisles-1",
            "validation/offices-6",
            "validation/crowd-2",
            "validation/colonnade-3",
            "validation/hall-2",
            "validation/l-shaped-4",
            "validation/two-room-1",
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(15);
        let mut camera = DepthCamera::new(CameraConfig::default());
        let mut image = camera.blank_image();
        let mut reference = ColumnCaster::default();
        let config = *camera.config();
        let (mut pixels, mut off) = (0usize, 0usize);
        for name in names {
            let world = World::load(&maps.join(format!("{name}.toml"))).unwrap();
            let arena = world.map().arena;
            for _ in 0..100 {
                let p = [
                    rng.random_range(-arena.size_x / 2.0..arena.size_x / 2.0),
                    rng.random_range(-arena.size_y / 2.0..arena.size_y / 2.0),
                    rng.random_range(0.2..arena.ceiling - 0.2),
                ];
                let yaw = rng.random_range(-4.0f32..4.0);
                camera.render_level(&world, p, yaw, &mut image);
                reference.begin(world.prisms(), [p[0], p[1]]);
                let (sin, cos) = yaw.sin_cos();
                for (c, &(dir, stretch)) in camera.columns.iter().enumerate() {
                    let world_dir = rotated(dir, sin, cos);
                    let max_dist = config.max_range_m * stretch;
                    let intervals = reference.intervals(world_dir, max_dist).to_vec();
                    for (r, &rise) in camera.rows.iter().enumerate() {
                        let s =
                            first_hit(&intervals, p[2], rise / stretch, arena.ceiling, max_dist);
                        let expected = (s / stretch).clamp(config.min_range_m, config.max_range_m);
                        let got = image.data[r * config.width + c];
                        pixels += 1;
                        off += usize::from((got - expected).abs() > 1e-4);
                    }
                }
            }
        }
        assert!(off * 10_000 <= pixels, "{off} of {pixels} pixels differ by more than 0.1 mm");
    }
}
