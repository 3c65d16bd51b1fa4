//! The column-wise caster: 2D rays against prism footprints, then a height test per row.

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
    /// Per prism, the bearings it covers from the sensor: `(centre, half width)`, rad, ENU; half
    /// width ≥ π when the sensor is inside its bounding circle.
    spans: Vec<(f32, f32)>,
    intervals: Vec<Interval>,
}

impl ColumnCaster {
    /// Prepares the prisms for rays from `origin` (x, y, m).
    pub fn begin(&mut self, prisms: &[Prism], origin: [f32; 2]) {
        self.locals.clear();
        self.spans.clear();
        for p in prisms {
            let (centre, radius) = match p.footprint {
                Footprint::Circle { center, radius } => (center, radius),
                Footprint::Rect { center, half, .. } => (center, half[0].hypot(half[1])),
            };
            let (dx, dy) = (centre[0] - origin[0], centre[1] - origin[1]);
            let dist = dx.hypot(dy);
            // A little slack so rounding never drops a ray that grazes the bounding circle.
            let half_width = if dist > radius * 1.001 {
                (radius / dist).asin() + 1e-3
            } else {
                std::f32::consts::TAU
            };
            self.spans.push((dy.atan2(dx), half_width));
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

    /// Footprint intervals along the unit horizontal direction `dir`, sorted by entry distance,
    /// closer than `max_dist` m.
    pub fn intervals(&mut self, dir: [f32; 2], max_dist: f32) -> &[Interval] {
        self.intervals.clear();
        for (i, &(local, z_min, z_max)) in self.locals.iter().enumerate() {
            if let Some((enter, exit)) = local.intersect(dir)
                && enter < max_dist
            {
                self.intervals.push(Interval { enter, exit, z_min, z_max, prism: i as u32 });
            }
        }
        self.intervals.sort_unstable_by(|a, b| a.enter.total_cmp(&b.enter));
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
        for (&(local, z_min, z_max), &(centre, half_width)) in self.locals.iter().zip(&self.spans) {
            if z < z_min || z > z_max {
                continue;
            }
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

    /// The nearest hit, in horizontal metres, of a ray through the intervals of the last
    /// [`Self::intervals`] call climbing `slope` m per horizontal metre from height `z0`; also
    /// the floor (z = 0) and the ceiling. `None` if nothing is hit before `max_dist`.
    pub fn first_hit(&self, z0: f32, slope: f32, ceiling: f32, max_dist: f32) -> Option<f32> {
        let mut best = max_dist;
        if slope < 0.0 {
            best = best.min(-z0 / slope);
        } else if slope > 0.0 {
            best = best.min((ceiling - z0) / slope);
        }
        for iv in &self.intervals {
            if iv.enter >= best {
                break;
            }
            // The stretch of the ray whose height lies within the prism's.
            let (lo, hi) = if slope == 0.0 {
                if z0 < iv.z_min || z0 > iv.z_max {
                    continue;
                }
                (f32::NEG_INFINITY, f32::INFINITY)
            } else {
                let (a, b) = ((iv.z_min - z0) / slope, (iv.z_max - z0) / slope);
                (a.min(b), a.max(b))
            };
            let enter = iv.enter.max(lo);
            if enter <= iv.exit.min(hi) {
                best = best.min(enter);
            }
        }
        (best < max_dist).then_some(best)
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
