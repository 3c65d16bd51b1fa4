//! The column-wise caster: 2D rays against prism footprints; the camera turns each footprint
//! interval into runs of rows (`camera.rs`).

use super::camera::rotated;
use crate::map::{Footprint, Prism};

/// One prism as seen from a sensor position, precomputed once per frame.
#[derive(Debug, Clone, Copy)]
enum Local {
    /// Centre relative to the sensor, and `|c|² − r²`.
    Circle { rel: [f32; 2], c: f32 },
    /// Sensor position in the rectangle's frame, its rotation, and half-extents.
    Rect { origin: [f32; 2], cos: f32, sin: f32, half: [f32; 2] },
}

/// Where a horizontal ray is inside a prism's footprint: `[enter, exit]` in metres along the ray.
#[derive(Debug, Clone, Copy)]
pub struct Interval {
    /// Horizontal distance where the ray enters the footprint (0 if it starts inside), m.
    pub enter: f32,
    /// Horizontal distance where it leaves, m.
    pub exit: f32,
    /// Bottom of the prism, m above the floor.
    pub z_min: f32,
    /// Top of the prism, m above the floor.
    pub z_max: f32,
    /// Index of the prism in the world's list.
    pub prism: u32,
}

/// Reusable per-frame state of the caster: no allocation once warmed up.
#[derive(Debug, Clone, Default)]
pub struct ColumnCaster {
    locals: Vec<(Local, f32, f32)>,
    /// Per prism, its bounding circle as seen from the sensor: the centre relative to the sensor
    /// (x, y, m) and the radius, m.
    bounds: Vec<([f32; 2], f32)>,
    intervals: Vec<Interval>,
    /// Per camera column, the prisms its ray may meet ([`Self::select_columns`]).
    by_column: Vec<Vec<u32>>,
}

impl ColumnCaster {
    /// Prepares the prisms for rays from `origin` (x, y, m).
    pub fn begin(&mut self, prisms: &[Prism], origin: [f32; 2]) {
        self.locals.clear();
        self.bounds.clear();
        for p in prisms {
            let (centre, radius) = match p.footprint {
                Footprint::Circle { center, radius } => (center, radius),
                Footprint::Rect { center, half, .. } => (center, half[0].hypot(half[1])),
            };
            self.bounds.push(([centre[0] - origin[0], centre[1] - origin[1]], radius));
            let local = match p.footprint {
                Footprint::Circle { center, radius } => {
                    let rel = [center[0] - origin[0], center[1] - origin[1]];
                    Local::Circle { rel, c: rel[0] * rel[0] + rel[1] * rel[1] - radius * radius }
                }
                Footprint::Rect { center, half, yaw } => {
                    let (sin, cos) = yaw.sin_cos();
                    let (dx, dy) = (origin[0] - center[0], origin[1] - center[1]);
                    Local::Rect {
                        origin: [cos * dx + sin * dy, -sin * dx + cos * dy],
                        cos,
                        sin,
                        half,
                    }
                }
            };
            self.locals.push((local, p.z_min, p.z_max));
        }
    }

    /// Footprint intervals along the unit horizontal direction `dir` that begin closer than
    /// `max_dist` m, in no particular order, testing every prism.
    pub fn intervals(&mut self, dir: [f32; 2], max_dist: f32) -> &[Interval] {
        let Self { locals, intervals, .. } = self;
        collect_intervals(locals, 0..locals.len(), dir, max_dist, intervals);
        &self.intervals
    }

    /// For a camera `width` columns wide with focal length `focal` px looking along `yaw` (rad,
    /// ENU), which prisms each column's ray may meet: those whose bounding circle (from
    /// [`Self::begin`]) lies across the column, with a column of margin each side for rounding. A
    /// 90° camera sees about a quarter of a room's prisms, each over a few columns, so
    /// [`Self::column_intervals`] tests far fewer. The circle's two tangent rays are projected
    /// onto the image plane, `column = −(left / forward)·focal + w/2 − ½`: no trigonometry per
    /// prism, which was a quarter of a frame's instructions when bearings were angles.
    pub fn select_columns(&mut self, yaw: f32, width: usize, focal: f32) {
        self.by_column.resize_with(width, Vec::new);
        for list in &mut self.by_column[..width] {
            list.clear();
        }
        let last = width as i64 - 1;
        let centre_column = width as f32 / 2.0 - 0.5;
        let column = |[forward, left]: [f32; 2]| -left / forward * focal + centre_column;
        let (sin, cos) = yaw.sin_cos();
        for (i, &(rel, radius)) in self.bounds.iter().enumerate() {
            // The circle's centre in the camera's level frame (forward, left).
            let [f, l] = rotated(rel, -sin, cos);
            let d2 = f * f + l * l;
            let (first, end) = if d2 <= (radius * 1.001) * (radius * 1.001) {
                (0, last)
            } else {
                // sin and cos of the tangents' angle to the centre, with 1e-3 rad or more of
                // slack so rounding never drops a ray that grazes the circle: R/d + 1e-3 < 1 here.
                let s = radius / d2.sqrt() + 1e-3;
                let c = (1.0 - s * s).sqrt();
                // The tangents counter-clockwise (left in the image) and clockwise of the centre.
                let left_tangent = [f * c - l * s, l * c + f * s];
                let right_tangent = [f * c + l * s, l * c - f * s];
                let (first, end) = match (left_tangent[0] > 0.0, right_tangent[0] > 0.0) {
                    (true, true) => (column(left_tangent).floor(), column(right_tangent).ceil()),
                    // Past the right edge of the half-plane ahead: on to the last column.
                    (true, false) => (column(left_tangent).floor(), f32::INFINITY),
                    (false, true) => (f32::NEG_INFINITY, column(right_tangent).ceil()),
                    // Both tangents behind: the circle (under 180° wide) is behind the camera.
                    (false, false) => continue,
                };
                // `as` saturates, so the infinities stay at the ends.
                ((first as i64).saturating_sub(1).max(0), (end as i64).saturating_add(1).min(last))
            };
            for c in first..=end {
                self.by_column[c as usize].push(i as u32);
            }
        }
    }

    /// [`Self::intervals`] for camera column `column` of the last [`Self::select_columns`]: only
    /// the prisms that column may meet are tested, with the same results.
    pub fn column_intervals(&mut self, column: usize, dir: [f32; 2], max_dist: f32) -> &[Interval] {
        let Self { locals, intervals, by_column, .. } = self;
        let which = by_column[column].iter().map(|&i| i as usize);
        collect_intervals(locals, which, dir, max_dist, intervals);
        &self.intervals
    }

    /// A level scan from height `z`: ray `i` leaves along `beams[i]` (unit directions evenly spaced
    /// counter-clockwise around the circle from the heading, in the heading's frame) turned by `yaw`.
    /// Writes each ray's first hit (m, `max_dist` if none) into `ranges`, testing only the rays that
    /// fall within a prism's bearing span, so the cost follows what is in view.
    pub fn level_scan(
        &self,
        z: f32,
        yaw: f32,
        beams: &[[f32; 2]],
        max_dist: f32,
        ranges: &mut [f32],
    ) {
        use std::f32::consts::TAU;
        let n = beams.len();
        assert_eq!(ranges.len(), n, "one range per beam");
        let step = TAU / n as f32;
        let (sin, cos) = yaw.sin_cos();
        ranges.fill(max_dist);
        for (&(local, z_min, z_max), &(rel, radius)) in self.locals.iter().zip(&self.bounds) {
            if z < z_min || z > z_max {
                continue;
            }
            // The bearings the prism covers: centre ± half width, rad, ENU; all of them when the
            // sensor is inside its bounding circle.
            let dist = rel[0].hypot(rel[1]);
            // A little slack so rounding never drops a ray that grazes the bounding circle.
            let half_width =
                if dist > radius * 1.001 { (radius / dist).asin() + 1e-3 } else { TAU };
            let centre = rel[1].atan2(rel[0]);
            let (first, last) = if half_width >= std::f32::consts::PI {
                (0, n as i64 - 1)
            } else {
                let rel = (centre - yaw).rem_euclid(TAU);
                (
                    ((rel - half_width) / step).ceil() as i64,
                    ((rel + half_width) / step).floor() as i64,
                )
            };
            for k in first..=last {
                let i = k.rem_euclid(n as i64) as usize;
                let b = beams[i];
                let dir = [cos * b[0] - sin * b[1], sin * b[0] + cos * b[1]];
                if let Some((enter, _)) = local.intersect(dir)
                    && enter < ranges[i]
                {
                    ranges[i] = enter;
                }
            }
        }
    }
}

/// The footprint intervals of prisms `which` along `dir` that begin closer than `max_dist`.
fn collect_intervals(
    locals: &[(Local, f32, f32)],
    which: impl Iterator<Item = usize>,
    dir: [f32; 2],
    max_dist: f32,
    out: &mut Vec<Interval>,
) {
    out.clear();
    for i in which {
        let (local, z_min, z_max) = locals[i];
        if let Some((enter, exit)) = local.intersect(dir)
            && enter < max_dist
        {
            out.push(Interval { enter, exit, z_min, z_max, prism: i as u32 });
        }
    }
}

impl Local {
    /// Entry and exit distance of the ray from the sensor along unit `dir`, if it meets the footprint
    /// ahead of the sensor.
    #[inline]
    fn intersect(&self, dir: [f32; 2]) -> Option<(f32, f32)> {
        match *self {
            Local::Circle { rel, c } => {
                let b = rel[0] * dir[0] + rel[1] * dir[1];
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let root = disc.sqrt();
                let exit = b + root;
                (exit >= 0.0).then(|| ((b - root).max(0.0), exit))
            }
            Local::Rect { origin, cos, sin, half } => {
                let d = [cos * dir[0] + sin * dir[1], -sin * dir[0] + cos * dir[1]];
                let (mut enter, mut exit) = (0.0f32, f32::INFINITY);
                for k in 0..2 {
                    if d[k].abs() < 1e-9 {
                        if origin[k].abs() > half[k] {
                            return None;
                        }
                    } else {
                        let inv = 1.0 / d[k];
                        let (t1, t2) = ((-half[k] - origin[k]) * inv, (half[k] - origin[k]) * inv);
                        enter = enter.max(t1.min(t2));
                        exit = exit.min(t1.max(t2));
                    }
                }
                (enter <= exit).then_some((enter, exit))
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

    /// The column selection is exact: at random poses in every shipped map, each column of a
    /// 64-wide 90° camera meets the same prisms at the same distances as testing them all.
    #[test]
    fn selecting_prisms_by_column_changes_no_interval() {
        let maps =
            std::path::Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
                .join("../../maps");
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let (width, focal) = (64usize, 32.0f32);
        for name in ["train", "map_a", "map_b", "map_c"] {
            let world = World::load(&maps.join(format!("{name}.toml"))).unwrap();
            let a = world.map().arena;
            let mut caster = ColumnCaster::default();
            for _ in 0..300 {
                let origin = [
                    rng.random_range(-a.size_x / 2.0..a.size_x / 2.0),
                    rng.random_range(-a.size_y / 2.0..a.size_y / 2.0),
                ];
                let yaw = rng.random_range(-4.0f32..4.0);
                caster.begin(world.prisms(), origin);
                caster.select_columns(yaw, width, focal);
                for c in 0..width {
                    let u = (c as f32 + 0.5 - width as f32 / 2.0) / focal;
                    let n = (1.0 + u * u).sqrt();
                    let (sin, cos) = yaw.sin_cos();
                    let dir = [cos / n + sin * u / n, sin / n - cos * u / n];
                    let key = |iv: &Interval| (iv.enter.to_bits(), iv.exit.to_bits(), iv.prism);
                    let mut all: Vec<_> = caster.intervals(dir, 20.0).iter().map(key).collect();
                    let mut selected: Vec<_> =
                        caster.column_intervals(c, dir, 20.0).iter().map(key).collect();
                    all.sort_unstable();
                    selected.sort_unstable();
                    assert_eq!(selected, all, "{name} at {origin:?}, yaw {yaw}, column {c}");
                }
            }
        }
    }
}
