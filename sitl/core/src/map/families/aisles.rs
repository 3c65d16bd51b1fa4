//! The `aisles` family: rows of shelves open at both ends, with a main aisle through the centre
//! and cross aisles.

use rand::{Rng, RngExt};

use super::{CEILING_M, TURN_ROOM_M, cm, framed_room, furnish};
use crate::map::model::Map;

/// Rows of shelves, open at both ends: a main aisle through the centre across the rows, a cross
/// aisle at each end (and maybe one in the middle of each run), aisles 1.6–3 m between rows.
pub(super) fn aisles(rng: &mut impl Rng, name: String) -> Map {
    let (frame, mut room, [_, _], [hl, hw]) = framed_room(rng, name, [16.0, 14.0]);
    let main = cm(rng.random_range(1.7..2.4));
    let end = cm(rng.random_range(TURN_ROOM_M + 0.1..3.4));
    let depth = cm(rng.random_range(0.4..1.0));
    let height = if rng.random::<bool>() { CEILING_M } else { cm(rng.random_range(2.0..2.6)) };
    // Rows across, then shifted so both outer aisles are at least TURN_ROOM_M wide.
    let margin = TURN_ROOM_M + 0.1;
    // A room's aisles are about one width (1.6–2.6 m), each within 0.4 m of it (1.6–3 m).
    let aisle = rng.random_range(1.6..2.6f32);
    let mut rows = Vec::new();
    let mut b = -hw + margin;
    while b + depth <= hw - margin {
        rows.push(b + depth / 2.0);
        b += depth + cm(rng.random_range((aisle - 0.4).max(1.6)..=(aisle + 0.4).min(3.0)));
    }
    let excess = (hw - margin) - rows.last().map_or(hw - margin, |r| r + depth / 2.0);
    let shift = rng.random_range(0.0..=excess.max(0.0));
    // Each side's run of shelves, maybe split by a cross aisle.
    let run = hl - end - main;
    let mut segments = vec![(main, hl - end)];
    if run > 7.5 && rng.random::<bool>() {
        let width = cm(rng.random_range(1.8..2.6));
        // Shelves of at least 2.5 m either side of it where the run allows; a run under
        // width + 5 m (only just over 7.5 m, with a wide aisle) keeps 2.5 m on the inner side.
        let at = main + cm(rng.random_range(2.5..=(run - width - 2.5).max(2.5)));
        segments = vec![(main, at), (at + width, hl - end)];
    }
    let gaps = rng.random_range(0.0..0.15f32);
    for r in rows {
        let r = cm(r + shift);
        for s in [-1.0, 1.0] {
            for &(a0, a1) in &segments {
                if rng.random_range(0.0..1.0f32) < gaps {
                    continue;
                }
                let shelf = frame.wall([s * a0, r], [s * a1, r], depth, height);
                room.add_as(Some("shelf"), &[shelf]);
            }
        }
    }
    // A few people and boxes where there is room.
    furnish(rng, &mut room, [0.0, 0.008], [30, 70, 0, 0]);
    room.map
}
