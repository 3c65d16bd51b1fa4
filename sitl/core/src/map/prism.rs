//! Every obstacle is a union of vertical prisms: a 2D footprint extruded between two heights.
//!
//! This is the one description of obstacle geometry. The rapier colliders, the column-wise depth
//! caster, the lidar, the map validator and the renderer are all built from it, so they agree.

use super::model::{Arena, ObstacleShape};

/// Body radius of a person, m: half of the 0.5 m shoulder width.
pub const PERSON_BODY_RADIUS: f32 = 0.25;
/// Share of a person's height that is body (feet to shoulders); the rest is the head.
pub const PERSON_SHOULDER_FRACTION: f32 = 0.85;
/// Radius of a person's head, m.
pub const PERSON_HEAD_RADIUS: f32 = 0.12;
/// Thickness of the arena's boundary walls, m (they stand just outside the arena).
pub const BOUNDARY_WALL_THICKNESS: f32 = 0.2;

/// A 2D shape seen from above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footprint {
    /// A disc.
    Circle {
        /// Centre `[x, y]`, m.
        center: [f32; 2],
        /// Radius, m.
        radius: f32,
    },
    /// A rectangle rotated by `yaw` about its centre.
    Rect {
        /// Centre `[x, y]`, m.
        center: [f32; 2],
        /// Half-extents along the rectangle's own axes, m.
        half: [f32; 2],
        /// Rotation, rad, counter-clockwise.
        yaw: f32,
    },
}

/// A footprint extruded from `z_min` to `z_max` (m above the floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prism {
    /// Shape seen from above.
    pub footprint: Footprint,
    /// Bottom, m.
    pub z_min: f32,
    /// Top, m.
    pub z_max: f32,
}

impl Footprint {
    /// Distance from `p` to the footprint's boundary, negative inside.
    pub fn signed_distance(&self, p: [f32; 2]) -> f32 {
        match *self {
            Footprint::Circle { center, radius } => {
                (p[0] - center[0]).hypot(p[1] - center[1]) - radius
            }
            Footprint::Rect { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                // Into the rectangle's own frame.
                let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
                let (qx, qy) = (lx.abs() - half[0], ly.abs() - half[1]);
                let outside = qx.max(0.0).hypot(qy.max(0.0));
                outside + qx.max(qy).min(0.0)
            }
        }
    }

    /// Axis-aligned bounds `[min_x, min_y, max_x, max_y]`.
    pub fn bounds(&self) -> [f32; 4] {
        match *self {
            Footprint::Circle { center, radius } => {
                [center[0] - radius, center[1] - radius, center[0] + radius, center[1] + radius]
            }
            Footprint::Rect { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let ex = (c * half[0]).abs() + (s * half[1]).abs();
                let ey = (s * half[0]).abs() + (c * half[1]).abs();
                [center[0] - ex, center[1] - ey, center[0] + ex, center[1] + ey]
            }
        }
    }
}

impl Footprint {
    /// The corners of a rectangle, counter-clockwise; a circle has none.
    pub fn corners(&self) -> Vec<[f32; 2]> {
        match *self {
            Footprint::Circle { .. } => Vec::new(),
            Footprint::Rect { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
                    .map(|[sx, sy]: [f32; 2]| {
                        let (lx, ly) = (sx * half[0], sy * half[1]);
                        [center[0] + c * lx - s * ly, center[1] + s * lx + c * ly]
                    })
                    .to_vec()
            }
        }
    }

    /// The free distance between two footprints, m: exact where they are apart, zero or negative
    /// where they touch or overlap.
    pub fn gap(&self, other: &Footprint) -> f32 {
        match (*self, *other) {
            (
                Footprint::Circle { center: a, radius: ra },
                Footprint::Circle { center: b, radius: rb },
            ) => (a[0] - b[0]).hypot(a[1] - b[1]) - ra - rb,
            (Footprint::Circle { center, radius }, rect @ Footprint::Rect { .. })
            | (rect @ Footprint::Rect { .. }, Footprint::Circle { center, radius }) => {
                rect.signed_distance(center) - radius
            }
            (Footprint::Rect { .. }, Footprint::Rect { .. }) => {
                let (ca, cb) = (self.corners(), other.corners());
                // Separating axes: the rectangles' edge directions.
                let axes = [self, other].map(|f| match *f {
                    Footprint::Rect { yaw, .. } => yaw,
                    Footprint::Circle { .. } => 0.0,
                });
                let mut separation = f32::NEG_INFINITY;
                for yaw in axes {
                    let (s, c) = yaw.sin_cos();
                    for axis in [[c, s], [-s, c]] {
                        let span = |ps: &[[f32; 2]]| {
                            ps.iter()
                                .map(|p| p[0] * axis[0] + p[1] * axis[1])
                                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                                    (lo.min(v), hi.max(v))
                                })
                        };
                        let ((a0, a1), (b0, b1)) = (span(&ca), span(&cb));
                        separation = separation.max((b0 - a1).max(a0 - b1));
                    }
                }
                if separation <= 0.0 {
                    return separation;
                }
                // Apart: the nearest points include a corner of one of them.
                let to = |f: &Footprint, ps: &[[f32; 2]]| {
                    ps.iter().map(|&p| f.signed_distance(p)).fold(f32::INFINITY, f32::min)
                };
                to(other, &ca).min(to(self, &cb))
            }
        }
    }
}

impl ObstacleShape {
    /// The prisms this obstacle is made of (one, or two for a person).
    pub fn prisms(&self) -> Vec<Prism> {
        match *self {
            ObstacleShape::Cylinder { center, radius, height } => {
                vec![Prism {
                    footprint: Footprint::Circle { center, radius },
                    z_min: 0.0,
                    z_max: height,
                }]
            }
            ObstacleShape::Wall { from, to, thickness, height } => {
                let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
                let footprint = Footprint::Rect {
                    center: [(from[0] + to[0]) / 2.0, (from[1] + to[1]) / 2.0],
                    half: [dx.hypot(dy) / 2.0, thickness / 2.0],
                    yaw: dy.atan2(dx),
                };
                vec![Prism { footprint, z_min: 0.0, z_max: height }]
            }
            ObstacleShape::Pillar { center, size, yaw, height } => {
                let footprint =
                    Footprint::Rect { center, half: [size[0] / 2.0, size[1] / 2.0], yaw };
                vec![Prism { footprint, z_min: 0.0, z_max: height }]
            }
            ObstacleShape::Person { position, height } => {
                let shoulders = height * PERSON_SHOULDER_FRACTION;
                vec![
                    Prism {
                        footprint: Footprint::Circle {
                            center: position,
                            radius: PERSON_BODY_RADIUS,
                        },
                        z_min: 0.0,
                        z_max: shoulders,
                    },
                    Prism {
                        footprint: Footprint::Circle {
                            center: position,
                            radius: PERSON_HEAD_RADIUS,
                        },
                        z_min: shoulders,
                        z_max: height,
                    },
                ]
            }
        }
    }
}

impl Arena {
    /// The four boundary walls, floor to ceiling, just outside the arena: north, south, east, west.
    pub fn boundary_prisms(&self) -> [Prism; 4] {
        let (hx, hy, t) = (self.size_x / 2.0, self.size_y / 2.0, BOUNDARY_WALL_THICKNESS);
        let wall = |center: [f32; 2], half: [f32; 2]| Prism {
            footprint: Footprint::Rect { center, half, yaw: 0.0 },
            z_min: 0.0,
            z_max: self.ceiling,
        };
        [
            wall([0.0, hy + t / 2.0], [hx + t, t / 2.0]),
            wall([0.0, -hy - t / 2.0], [hx + t, t / 2.0]),
            wall([hx + t / 2.0, 0.0], [t / 2.0, hy + t]),
            wall([-hx - t / 2.0, 0.0], [t / 2.0, hy + t]),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rect_signed_distance() {
        let r = Footprint::Rect {
            center: [1.0, 0.0],
            half: [1.0, 0.5],
            yaw: std::f32::consts::FRAC_PI_2,
        };
        // Rotated 90°: extends ±0.5 in x and ±1 in y around (1, 0).
        assert!((r.signed_distance([1.0, 0.0]) + 0.5).abs() < 1e-6);
        assert!((r.signed_distance([2.5, 0.0]) - 1.0).abs() < 1e-6);
        assert!((r.signed_distance([1.0, 3.0]) - 2.0).abs() < 1e-5);
        let b = r.bounds();
        assert!((b[0] - 0.5).abs() < 1e-6 && (b[3] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn gaps_between_footprints_are_exact_apart_and_not_positive_when_overlapping() {
        let square = |center, yaw| Footprint::Rect { center, half: [0.5, 0.5], yaw };
        let circle = |center, radius| Footprint::Circle { center, radius };
        assert!((square([0.0, 0.0], 0.0).gap(&square([3.0, 0.0], 0.0)) - 2.0).abs() < 1e-6);
        // A diamond's tip towards a square's face.
        let diamond = square([3.0, 0.0], std::f32::consts::FRAC_PI_4);
        let expected = 3.0 - 0.5 - 0.5 * 2f32.sqrt();
        assert!((square([0.0, 0.0], 0.0).gap(&diamond) - expected).abs() < 1e-5);
        assert!((diamond.gap(&square([0.0, 0.0], 0.0)) - expected).abs() < 1e-5);
        // Corner to corner.
        let d = square([0.0, 0.0], 0.0).gap(&square([2.0, 2.0], 0.0));
        assert!((d - 2f32.sqrt()).abs() < 1e-5);
        // A cross of two long bars overlaps though no corner is inside the other.
        let bar = |yaw| Footprint::Rect { center: [0.0, 0.0], half: [3.0, 0.1], yaw };
        assert!(bar(0.0).gap(&bar(std::f32::consts::FRAC_PI_2)) <= 0.0);
        // Touching faces.
        assert!(square([0.0, 0.0], 0.0).gap(&square([1.0, 0.3], 0.0)).abs() < 1e-6);
        assert!((circle([0.0, 0.0], 0.5).gap(&circle([2.0, 0.0], 0.5)) - 1.0).abs() < 1e-6);
        assert!((circle([0.0, 2.0], 0.5).gap(&square([0.0, 0.0], 0.0)) - 1.0).abs() < 1e-6);
        assert!(circle([0.0, 0.6], 0.5).gap(&square([0.0, 0.0], 0.0)) < 0.0);
    }

    #[test]
    fn person_is_body_and_head() {
        let p = ObstacleShape::Person { position: [0.0, 0.0], height: 1.7 }.prisms();
        assert_eq!(p.len(), 2);
        assert!((p[0].z_max - 1.445).abs() < 1e-4 && p[1].z_max == 1.7);
    }
}
