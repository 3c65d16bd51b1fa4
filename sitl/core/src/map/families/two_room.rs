//! The `two-room` family: a wall across the arena with one or two doorways.

use rand::{Rng, RngExt};

use super::{DOOR_MIN_M, cm, framed_room, furnish, openings, wall_with_openings};
use crate::map::layout::MIN_GAP_M;
use crate::map::model::Map;

/// Two rooms: a wall across the arena, 2 m or more from the centre, with one or two doorways
/// (1.6–3 m); loose obstacles in both.
pub(super) fn two_room(rng: &mut impl Rng, name: String) -> Map {
    let (frame, mut room, [_, across], [hl, hw]) = framed_room(rng, name, [16.0, 14.0]);
    for _ in 0..30 {
        let w = cm(rng.random_range(2.0..=hl - 5.0));
        let t = cm(rng.random_range(0.15..0.25));
        let count = if across >= 16.0 && rng.random::<bool>() { 2 } else { 1 };
        let Some(doors) = openings(rng, count, [DOOR_MIN_M, 3.0], hw, 1.0) else {
            continue;
        };
        if room.add_structure("door-wall", &wall_with_openings(&frame, w, hw, &doors, t)) {
            for (c, width) in doors {
                room.keep_clear(frame.disc([w, c], width / 2.0 + MIN_GAP_M));
            }
            break;
        }
    }
    furnish(rng, &mut room, [0.025, 0.06], [35, 25, 25, 15]);
    room.map
}
