//! The polygon fence's zones, as ArduPilot's `AC_PolyFence_loader` holds them once loaded:
//! inclusion and exclusion polygons and circles, in metres east and north of home (the front end
//! converts the uploaded latitudes and longitudes with the SITL's flat-earth scaling). The vehicle
//! breaches when it is outside any inclusion zone or inside any exclusion zone (the intersection of
//! the inclusion zones; FENCE_OPTIONS' union is not simulated).

/// A circle zone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre, m east and north of home.
    pub centre_m: [f32; 2],
    /// Radius, m (> 0: the upload refuses others).
    pub radius_m: f32,
}

/// The zones of the uploaded fence.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FenceZones {
    /// Polygons to stay inside, vertices m east and north of home (at least 3 each).
    pub inclusion_polygons: Vec<Vec<[f32; 2]>>,
    /// Polygons to stay outside.
    pub exclusion_polygons: Vec<Vec<[f32; 2]>>,
    /// Circles to stay inside.
    pub inclusion_circles: Vec<Circle>,
    /// Circles to stay outside.
    pub exclusion_circles: Vec<Circle>,
    /// The fence return point (MAV_CMD_NAV_FENCE_RETURN_POINT): kept, as ArduPilot keeps it, but
    /// Copter's RTL flies home, so nothing flies to it.
    pub return_point_m: Option<[f32; 2]>,
}

/// Where a position stands against the zones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneCheck {
    /// Outside an inclusion zone or inside an exclusion zone.
    pub breached: bool,
    /// How far outside the fence, m (negative: inside, by the distance to the nearest edge), as
    /// ArduPilot's `breached()` computes it for the give-up distance.
    pub outside_m: f32,
}

/// The vertices without a closing repeat of the first (ArduPilot's `Polygon_complete`).
fn open_ring(vertices: &[[f32; 2]]) -> &[[f32; 2]] {
    match vertices {
        [first, .., last] if vertices.len() > 3 && first == last => &vertices[..vertices.len() - 1],
        _ => vertices,
    }
}

/// The ring's edges, each (start, end), the last one closing it.
fn edges(vertices: &[[f32; 2]]) -> impl Iterator<Item = ([f32; 2], [f32; 2])> + '_ {
    let ring = open_ring(vertices);
    ring.iter().zip(ring.iter().cycle().skip(1)).map(|(a, b)| (*a, *b))
}

/// Whether `p` is inside the polygon (crossing number, as ArduPilot's `Polygon_outside`).
pub fn inside_polygon(p: [f32; 2], vertices: &[[f32; 2]]) -> bool {
    let mut inside = false;
    for (a, b) in edges(vertices) {
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x_at = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x_at {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `p` to the segment `a`–`b`, m.
fn distance_to_segment(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let length2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if length2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (ap[0] - t * ab[0]).hypot(ap[1] - t * ab[1])
}

/// Distance from `p` to the polygon's nearest edge, m (ArduPilot's
/// `Polygon_closest_distance_point`).
pub fn distance_to_edges(p: [f32; 2], vertices: &[[f32; 2]]) -> f32 {
    edges(vertices).map(|(a, b)| distance_to_segment(p, a, b)).fold(f32::INFINITY, f32::min)
}

fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl FenceZones {
    /// How many zones (ArduPilot's `total_fence_count`: the return point is not one). With none,
    /// the polygon fence is not present.
    pub fn count(&self) -> usize {
        self.inclusion_polygons.len()
            + self.exclusion_polygons.len()
            + self.inclusion_circles.len()
            + self.exclusion_circles.len()
    }

    /// Whether every inclusion circle is at least `margin_m` in radius (ArduPilot's
    /// `check_inclusion_circle_margin`, a pre-arm check).
    pub fn inclusion_circles_fit(&self, margin_m: f32) -> bool {
        self.inclusion_circles.iter().all(|c| c.radius_m >= margin_m)
    }

    /// Checks `p` (m east and north of home) against every zone, in ArduPilot's order and with
    /// its distances: inside an exclusion zone is a breach at once; outside any inclusion zone is
    /// one too.
    pub fn check(&self, p: [f32; 2]) -> ZoneCheck {
        let mut outside_m = f32::MIN;
        let mut inclusions_outside = 0;
        for polygon in &self.inclusion_polygons {
            let edge_m = distance_to_edges(p, polygon);
            if inside_polygon(p, polygon) {
                outside_m = outside_m.max(-edge_m);
            } else {
                inclusions_outside += 1;
                // Outside several: the nearest way back in counts.
                outside_m = if outside_m > 0.0 { outside_m.min(edge_m) } else { edge_m };
            }
        }
        for polygon in &self.exclusion_polygons {
            let edge_m = distance_to_edges(p, polygon);
            if inside_polygon(p, polygon) {
                return ZoneCheck { breached: true, outside_m: edge_m };
            }
            outside_m = outside_m.max(-edge_m);
        }
        for circle in &self.exclusion_circles {
            let from_centre_m = distance(p, circle.centre_m);
            outside_m = outside_m.max(circle.radius_m - from_centre_m);
            if from_centre_m < circle.radius_m {
                return ZoneCheck { breached: true, outside_m };
            }
        }
        for circle in &self.inclusion_circles {
            let from_centre_m = distance(p, circle.centre_m);
            outside_m = outside_m.max(from_centre_m - circle.radius_m);
            if from_centre_m > circle.radius_m {
                inclusions_outside += 1;
            }
        }
        if outside_m == f32::MIN {
            outside_m = 0.0;
        }
        ZoneCheck { breached: inclusions_outside > 0, outside_m }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 m square centred on home.
    fn square() -> Vec<[f32; 2]> {
        vec![[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]]
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn inside_and_outside_a_polygon_closed_or_not() {
        let mut closed = square();
        closed.push(closed[0]);
        for ring in [square(), closed] {
            assert!(inside_polygon([0.0, 0.0], &ring));
            assert!(inside_polygon([1.9, -1.9], &ring));
            assert!(!inside_polygon([2.1, 0.0], &ring));
            assert!(!inside_polygon([0.0, -3.0], &ring));
            assert!(close(distance_to_edges([0.0, 0.0], &ring), 2.0));
            assert!(close(distance_to_edges([3.0, 0.0], &ring), 1.0));
            assert!(close(distance_to_edges([5.0, 6.0], &ring), 5.0), "to the corner (2, 2)");
        }
        // A concave "L": its notch is outside.
        let l = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [1.0, 1.0], [1.0, 4.0], [0.0, 4.0]];
        assert!(inside_polygon([0.5, 3.0], &l) && inside_polygon([3.0, 0.5], &l));
        assert!(!inside_polygon([3.0, 3.0], &l));
    }

    #[test]
    fn zones_breach_outside_inclusions_and_inside_exclusions_with_ardupilots_distances() {
        let circle = |x: f32, radius_m: f32| Circle { centre_m: [x, 0.0], radius_m };
        let include = FenceZones { inclusion_polygons: vec![square()], ..FenceZones::default() };
        let exclude = FenceZones {
            exclusion_polygons: vec![square()],
            exclusion_circles: vec![circle(10.0, 1.0)],
            ..FenceZones::default()
        };
        // Inclusion zones intersect: the square and a circle over its east side.
        let both = FenceZones { inclusion_circles: vec![circle(2.0, 1.5)], ..include.clone() };
        let cases = [
            (&include, 1.0, false, -1.0, "inside the square: 1 m from its edge"),
            (&include, 3.5, true, 1.5, "outside it by 1.5 m"),
            (&exclude, 0.5, true, 1.5, "inside the excluded square"),
            (&exclude, 10.25, true, 0.75, "inside the excluded circle"),
            (&exclude, 6.0, false, -3.0, "between them: the circle is nearer"),
            (&both, 1.5, false, -0.5, "inside both inclusions"),
            (&both, -1.5, true, 2.0, "inside the square only"),
            (&both, 3.0, true, 1.0, "inside the circle only"),
        ];
        for (zones, x, breached, outside_m, why) in cases {
            let check = zones.check([x, 0.0]);
            assert!(
                check.breached == breached && close(check.outside_m, outside_m),
                "{why}: {check:?}"
            );
        }
        assert_eq!(include.count(), 1);
        assert!(both.inclusion_circles_fit(1.5) && !both.inclusion_circles_fit(1.6));
    }

    #[test]
    fn no_zones_no_breach() {
        let zones = FenceZones { return_point_m: Some([1.0, 1.0]), ..FenceZones::default() };
        assert_eq!(zones.count(), 0, "a return point is not a zone");
        assert_eq!(zones.check([100.0, 0.0]), ZoneCheck { breached: false, outside_m: 0.0 });
    }
}
