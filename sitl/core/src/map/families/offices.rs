//! The `offices` family: desk clusters, cabinets, plants and people, and partitions joined to the
//! boundary walls or free-standing.

use rand::{Rng, RngExt};

use super::{CEILING_M, Frame, POCKET_M, cm, empty_room, margins, person_height, scatter, side};
use crate::map::layout::{MIN_GAP_M, Room, random_point};
use crate::map::model::{Map, ObstacleShape};

/// Desk clusters (desks with screens, 1.6–2.2 m), cabinets, plants and people; partitions joined
/// to the boundary walls (bays at least [`POCKET_M`] wide) and free-standing ones.
pub(super) fn offices(rng: &mut impl Rng, name: String) -> Map {
    let size = [side(rng, 14.0, 26.0), side(rng, 14.0, 26.0)];
    let mut room = empty_room(name, size);
    let half = room.half;
    // Partitions from the boundary walls, square to them.
    let mut joined: Vec<ObstacleShape> = Vec::new();
    for _ in 0..rng.random_range(0..=3) {
        for _ in 0..20 {
            let frame = Frame { swap: rng.random(), flip: [1.0, 1.0] };
            let [ha, hb] = frame.size(half);
            let s = if rng.random::<bool>() { 1.0 } else { -1.0 };
            let length = cm(rng.random_range(2.0..(hb - 3.0).min(5.0)));
            let at = cm(rng.random_range(-ha + POCKET_M..ha - POCKET_M));
            let wall = frame.wall([at, s * hb], [at, s * (hb - length)], 0.1, CEILING_M);
            let print = wall.prisms()[0].footprint;
            let bays_wide = joined.iter().all(|o| o.prisms()[0].footprint.gap(&print) >= POCKET_M);
            if bays_wide && room.add_structure("partition", &[wall]) {
                joined.push(wall);
                break;
            }
        }
    }
    // Desk clusters: 2–6 desks side by side and back to back.
    let area = size[0] * size[1];
    let clusters = (area * rng.random_range(0.01..0.022)).round().max(2.0) as usize;
    let mut placed = 0;
    for _ in 0..clusters * 30 {
        if placed == clusters {
            break;
        }
        let (w, d) = (cm(rng.random_range(1.2..1.6)), cm(rng.random_range(0.6..0.8)));
        let shapes = [(2, 1), (3, 1), (2, 2), (3, 2), (1, 2), (4, 2), (2, 2), (3, 2)];
        let (cols, rows) = shapes[rng.random_range(0..shapes.len())];
        let yaw_deg: f32 = match rng.random_range(0..10) {
            0..4 => 0.0,
            4..8 => 90.0,
            _ => 15.0 * rng.random_range(1..6) as f32,
        };
        let yaw = yaw_deg.to_radians();
        let reach = 0.5 * (cols as f32 * w).hypot(rows as f32 * d);
        let c = random_point(rng, half, MIN_GAP_M + reach).map(cm);
        let height = cm(rng.random_range(1.6..2.2));
        let (s, co) = yaw.sin_cos();
        let desks: Vec<ObstacleShape> = (0..cols)
            .flat_map(|i| (0..rows).map(move |j| (i, j)))
            .map(|(i, j)| {
                let lx = (i as f32 - (cols - 1) as f32 / 2.0) * w;
                let ly = (j as f32 - (rows - 1) as f32 / 2.0) * d;
                let center = [c[0] + co * lx - s * ly, c[1] + s * lx + co * ly];
                let center = center.map(|v| (v * 1000.0).round() / 1000.0 + 0.0);
                ObstacleShape::Pillar { center, size: [w, d], yaw, height }
            })
            .collect();
        if place(&mut room, Some("desk"), &desks) {
            placed += 1;
        }
    }
    // Free-standing screens, cabinets, plants, people.
    let extra = rng.random_range(3..=8) + (area / 80.0) as usize;
    scatter(rng, &mut room, extra, |rng| {
        let c = random_point(rng, half, MIN_GAP_M).map(cm);
        match rng.random_range(0..10) {
            0..3 => {
                let length = cm(rng.random_range(1.6..4.0));
                let to = if rng.random::<bool>() {
                    [c[0] + length, c[1]]
                } else {
                    [c[0], c[1] + length]
                };
                ObstacleShape::Wall { from: c, to, thickness: 0.1, height: CEILING_M }
            }
            3..6 => {
                let size = [cm(rng.random_range(0.5..1.0)), cm(rng.random_range(0.4..0.6))];
                let yaw = if rng.random::<bool>() { 0.0 } else { 90f32.to_radians() };
                ObstacleShape::Pillar { center: c, size, yaw, height: CEILING_M }
            }
            6..8 => {
                let radius = cm(rng.random_range(0.2..0.35));
                ObstacleShape::Cylinder {
                    center: c,
                    radius,
                    height: cm(rng.random_range(1.4..2.0)),
                }
            }
            _ => ObstacleShape::Person { position: c, height: person_height(rng) },
        }
    });
    room.map
}

/// Adds free-standing `shapes` named `ROLE-n` where they fit with their [`margins`].
fn place(room: &mut Room, role: Option<&str>, shapes: &[ObstacleShape]) -> bool {
    room.add_spaced(role, shapes, margins(shapes))
}
