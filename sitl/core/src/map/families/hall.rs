//! The `hall` family: an open hall with walls across the room and corridors leading out of it.

use rand::{Rng, RngExt};

use super::{
    CEILING_M, POCKET_M, TURN_ROOM_M, cm, framed_room, furnish, openings, wall_with_openings,
};
use crate::map::layout::MIN_GAP_M;
use crate::map::model::Map;

/// An open hall; at one or both ends a wall across the room with one or two corridors (2.4–3 m
/// wide, 1.5–6 m long) through it into a strip 4.2–6 m deep behind (two corridors only where the
/// hall has one such wall); loose obstacles in the hall.
pub(super) fn hall(rng: &mut impl Rng, name: String) -> Map {
    let (frame, mut room, [_, across], [hl, hw]) = framed_room(rng, name, [18.0, 14.0]);
    let t = 0.2;
    let both = hl >= 11.0 && across >= 16.0 && rng.random::<bool>();
    for s in if both { vec![-1.0, 1.0] } else { vec![1.0] } {
        for _ in 0..30 {
            // Deep enough to turn round at its dead ends.
            let depth = cm(rng.random_range(POCKET_M..(hl - 2.5).min(6.0)));
            let w = hl - depth;
            let count = if !both && across >= 20.0 && rng.random::<bool>() { 2 } else { 1 };
            // Openings are the corridors' outer widths: the clear width and two walls. The
            // corridors' walls stand out of the wall into the hall and the strip: the bays
            // between them and the boundary walls are pockets.
            let widths = [2.4 + 2.0 * t, 3.0 + 2.0 * t];
            let Some(corridors) = openings(rng, count, widths, hw, POCKET_M) else {
                continue;
            };
            let mut walls = wall_with_openings(&frame, s * w, hw, &corridors, t);
            let mut mouths = Vec::new();
            let mut reach = 0.0f32;
            for &(c, width) in &corridors {
                let inside = cm(rng.random_range(1.5..3.0));
                reach = reach.max(inside);
                let behind = cm(rng.random_range(0.0..=(depth - TURN_ROOM_M - 0.2).max(0.0)));
                let (a0, a1) = (s * (w - inside), s * (w + behind));
                for b in [c - width / 2.0 + t / 2.0, c + width / 2.0 - t / 2.0] {
                    walls.push(frame.wall([a0, cm(b)], [a1, cm(b)], t, CEILING_M));
                }
                mouths.push(frame.disc([a0, c], width / 2.0 + 1.0));
                mouths.push(frame.disc([a1, c], width / 2.0 + 0.5));
            }
            if room.add_structure("hall-wall", &walls) {
                for m in mouths {
                    room.keep_clear(m);
                }
                // Nothing loose behind the wall, nor beside the corridors in the hall.
                room.keep_clear(frame.rect([s * (w - reach - MIN_GAP_M), -hw], [s * hl, hw]));
                break;
            }
        }
    }
    furnish(rng, &mut room, [0.02, 0.05], [35, 30, 20, 15]);
    room.map
}
