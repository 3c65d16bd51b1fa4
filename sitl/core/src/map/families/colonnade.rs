//! The `colonnade` family: regular rows of round or square columns (a grid, staggered rows or a
//! nave) and a few visitors.

use rand::{Rng, RngExt};

use super::{CEILING_M, TURN_ROOM_M, cm, framed_room, person_height, scatter};
use crate::map::layout::{MIN_GAP_M, random_point};
use crate::map::model::{Map, ObstacleShape};

/// Regular rows of columns (round or square, one size a room): a full grid, staggered rows, or a
/// nave between two (or four) rows; at least [`TURN_ROOM_M`] from the boundary walls.
pub(super) fn colonnade(rng: &mut impl Rng, name: String) -> Map {
    let (frame, mut room, [_, _], [hl, hw]) = framed_room(rng, name, [16.0, 14.0]);
    let round = rng.random::<bool>();
    let extent =
        if round { 2.0 * cm(rng.random_range(0.15..0.45)) } else { cm(rng.random_range(0.3..0.8)) };
    let column = |p: [f32; 2]| {
        if round {
            ObstacleShape::Cylinder { center: frame.p(p), radius: extent / 2.0, height: CEILING_M }
        } else {
            frame.block(p, [extent, extent], CEILING_M)
        }
    };
    let least = (extent + MIN_GAP_M + 0.4).max(2.2);
    let reach = |h: f32| h - TURN_ROOM_M - extent / 2.0;
    // Positions k × pitch + offset within reach of the centre line.
    let line = |pitch: f32, offset: f32, limit: f32| -> Vec<f32> {
        let n = ((limit + offset.abs()) / pitch).ceil() as i32 + 1;
        (-n..=n).map(|k| cm(k as f32 * pitch + offset)).filter(|v| v.abs() <= limit).collect()
    };
    // Drawn again (closer) until there are rows of columns, not a handful.
    let mut at: Vec<[f32; 2]> = Vec::new();
    for attempt in 0..20 {
        let spread = (1.8 - 0.1 * attempt as f32).max(0.2);
        let pitch_a = cm(rng.random_range(least..least + spread));
        let pitch_b = cm(rng.random_range(least..least + spread));
        let offset_a = if rng.random::<bool>() { 0.0 } else { pitch_a / 2.0 };
        at.clear();
        match rng.random_range(0..3) {
            0 | 1 => {
                let staggered = rng.random::<bool>();
                let offset_b = if rng.random::<bool>() { 0.0 } else { pitch_b / 2.0 };
                for (j, b) in line(pitch_b, offset_b, reach(hw)).into_iter().enumerate() {
                    let shift = if staggered && j % 2 == 1 { pitch_a / 2.0 } else { 0.0 };
                    let row = line(pitch_a, offset_a + shift, reach(hl));
                    at.extend(row.into_iter().map(|a| [a, b]));
                }
            }
            _ => {
                let nave = cm(rng.random_range(3.4..5.0)) + extent;
                let mut rows = vec![-nave / 2.0, nave / 2.0];
                let outer = nave / 2.0 + pitch_b;
                if outer <= reach(hw) && rng.random::<bool>() {
                    rows.extend([-outer, outer]);
                }
                for b in rows {
                    at.extend(line(pitch_a, offset_a, reach(hl)).into_iter().map(|a| [a, cm(b)]));
                }
            }
        }
        if at.len() >= 12 {
            break;
        }
    }
    for p in at {
        room.add_as(Some("column"), &[column(p)]);
    }
    // Visitors.
    let extra = rng.random_range(0..=3);
    let half = room.half;
    scatter(rng, &mut room, extra, |rng| ObstacleShape::Person {
        position: random_point(rng, half, MIN_GAP_M + 0.5).map(cm),
        height: person_height(rng),
    });
    room.map
}
