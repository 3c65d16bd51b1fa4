//! The `l-shaped` family: an L-shaped room (a corner walled off), sometimes with a doorway into one
//! wing.

use rand::{Rng, RngExt};

use super::{CEILING_M, DOOR_MIN_M, SPAWN_CLEAR_M, cm, framed_room, furnish, openings};
use crate::map::layout::MIN_GAP_M;
use crate::map::model::Map;

/// An L-shaped room: a corner of the arena walled off (35–60 % of each side), sometimes a wall with
/// a doorway (1.6–3 m) into one wing; loose obstacles.
pub(super) fn l_shaped(rng: &mut impl Rng, name: String) -> Map {
    let (frame, mut room, [along, across], [ha, hb]) = framed_room(rng, name, [16.0, 16.0]);
    let t = 0.2;
    let mut corner = None;
    for _ in 0..50 {
        let ca = cm(ha - rng.random_range(0.35..0.6) * along);
        let cb = cm(hb - rng.random_range(0.35..0.6) * across);
        if ca.max(0.0).hypot(cb.max(0.0)) < SPAWN_CLEAR_M + 0.7 {
            continue;
        }
        let walls = [
            frame.wall([ca, cb - t / 2.0], [ca, hb], t, CEILING_M),
            frame.wall([ca - t / 2.0, cb], [ha, cb], t, CEILING_M),
        ];
        if room.add_structure("inner-wall", &walls) {
            room.keep_clear(frame.rect([ca, cb], [ha, hb]));
            corner = Some((ca, cb));
            break;
        }
    }
    // A doorway into the wing beyond one of the two walls, continued across the room (clear of
    // the spawn point).
    if let Some((ca, cb)) = corner
        && rng.random::<bool>()
    {
        let far = SPAWN_CLEAR_M + 0.2;
        let sides: Vec<bool> = [(true, ca), (false, cb)]
            .into_iter()
            .filter(|(_, at)| at.abs() >= far)
            .map(|(down, _)| down)
            .collect();
        if !sides.is_empty() {
            let down = sides[rng.random_range(0..sides.len())];
            // Where the continued wall stands, and from where to where it runs.
            let (at, from, to) =
                if down { (ca, -hb, cb - t / 2.0) } else { (cb, -ha, ca - t / 2.0) };
            let point = |u: f32| if down { [at, u] } else { [u, at] };
            let (mid, half_len) = ((to + from) / 2.0, (to - from) / 2.0);
            for _ in 0..10 {
                let Some(doors) = openings(rng, 1, [DOOR_MIN_M + 0.02, 3.0], half_len, 1.0) else {
                    break;
                };
                let (c, w) = (mid + doors[0].0, doors[0].1);
                let segments = [
                    frame.wall(point(from), point(c - w / 2.0), t, CEILING_M),
                    frame.wall(point(c + w / 2.0), point(to), t, CEILING_M),
                ];
                if room.add_structure("door-wall", &segments) {
                    room.keep_clear(frame.disc(point(c), w / 2.0 + MIN_GAP_M));
                    break;
                }
            }
        }
    }
    furnish(rng, &mut room, [0.02, 0.05], [35, 25, 25, 15]);
    room.map
}
