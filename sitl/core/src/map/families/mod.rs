//! Layout families: rooms of kinds the random rooms ([`super::generate`]) do not make, for a
//! validation suite that is kept fixed and reported family by family (maps/validation/), and for
//! training on other seeds.
//!
//! | family | what |
//! |---|---|
//! | `aisles` | rows of shelves open at both ends, 1.6–3 m aisles, a main aisle through the centre |
//! | `offices` | desk clusters, cabinets and plants, partitions joined to the walls and free-standing |
//! | `crowd` | groups of 3–6 people (rings, queues, clusters) and a few walkers |
//! | `colonnade` | regular rows of columns or square pillars: a grid, staggered rows or a nave |
//! | `hall` | an open hall; walls across the room with corridors (2.4–3 m) leading out of it |
//! | `l-shaped` | an L-shaped room (a corner walled off), sometimes a doorway into one wing |
//! | `two-room` | two rooms: a wall across the arena with one or two doorways (1.6–3 m) |
//!
//! Every room follows the random rooms' rules: a valid map, 14–26 m sides, the spawn at the centre
//! with [`SPAWN_CLEAR_M`] free around it, flight altitude 1.5 m, ceiling 3 m, a random heading per
//! trial, and every two obstacles (and every obstacle and a boundary wall) either joined or at
//! least [`MIN_GAP_M`] apart, measured on the exact footprints. Walls that close off part of the
//! room (the L's corner, the wall between two rooms, a hall's walls) are joined to the boundary
//! walls and leave doorways of 1.6 m and more; bays and strips closed at their ends are
//! [`POCKET_M`] wide or more, and long free-standing obstacles [`TURN_ROOM_M`] from the boundary
//! walls, so the vehicle, which cannot stop or reverse, can always turn ([`super::rules`] checks
//! that).
//!
//! Each family's generator is in a file of its own (`aisles.rs`, …); this module holds the
//! [`Family`] names, the dispatch [`family_room`] and the pieces several families build with: the
//! random `Frame`, walls with openings, loose furniture and the fit margins.

use std::fmt;
use std::str::FromStr;

use rand::{Rng, RngExt};

use super::generate::random_shape;
use super::layout::{Fit, MIN_GAP_M, Room};
use super::model::{Map, ObstacleShape};
use super::prism::Footprint;

mod aisles;
mod colonnade;
mod crowd;
mod hall;
mod l_shaped;
mod offices;
mod two_room;

/// Radius of the clear disc around the spawn point, m.
pub const SPAWN_CLEAR_M: f32 = 1.5;
/// Flight altitude, m.
pub const ALTITUDE_M: f32 = 1.5;
/// Ceiling, m.
pub const CEILING_M: f32 = 3.0;
/// Least width of a bay, a dead end or the room left between a structure and a boundary wall, m:
/// a slow turn (0.8 m radius) with the body (0.3 m) and some margin.
pub const TURN_ROOM_M: f32 = 2.6;
/// Least width of a pocket (a bay, a strip closed at its ends) in which the vehicle can turn round
/// wherever it is, m: a slow turn's circle (1.6 m) with the body and margin on both sides.
pub const POCKET_M: f32 = 4.2;
/// Least width of a doorway, m.
pub const DOOR_MIN_M: f32 = 1.6;

/// A kind of room layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// Rows of shelves open at both ends.
    Aisles,
    /// Desk clusters and partitions.
    Offices,
    /// Groups of people.
    Crowd,
    /// Regular rows of columns.
    Colonnade,
    /// An open hall with corridors leading out of it.
    HallCorridors,
    /// An L-shaped room.
    LShaped,
    /// Two rooms joined by doorways.
    TwoRoom,
}

impl Family {
    /// Every family, in the order the suite lists them.
    pub const ALL: [Family; 7] = [
        Family::Aisles,
        Family::Offices,
        Family::Crowd,
        Family::Colonnade,
        Family::HallCorridors,
        Family::LShaped,
        Family::TwoRoom,
    ];

    /// The family's name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Family::Aisles => "aisles",
            Family::Offices => "offices",
            Family::Crowd => "crowd",
            Family::Colonnade => "colonnade",
            Family::HallCorridors => "hall",
            Family::LShaped => "l-shaped",
            Family::TwoRoom => "two-room",
        }
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Family {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Family::ALL.into_iter().find(|f| f.name() == s).ok_or_else(|| {
            let names: Vec<_> = Family::ALL.iter().map(|f| f.name()).collect();
            format!("unknown layout family \"{s}\" (expected one of {})", names.join(", "))
        })
    }
}

/// A room of `family` drawn with `rng`; its name says which (`FAMILY-NAME`).
pub fn family_room(rng: &mut impl Rng, family: Family, name: &str) -> Map {
    let name = format!("{}-{name}", family.name());
    match family {
        Family::Aisles => aisles::aisles(rng, name),
        Family::Offices => offices::offices(rng, name),
        Family::Crowd => crowd::crowd(rng, name),
        Family::Colonnade => colonnade::colonnade(rng, name),
        Family::HallCorridors => hall::hall(rng, name),
        Family::LShaped => l_shaped::l_shaped(rng, name),
        Family::TwoRoom => two_room::two_room(rng, name),
    }
}

/// To the centimetre, as a person would write it.
fn cm(v: f32) -> f32 {
    (v * 100.0).round() / 100.0 + 0.0
}

/// A side length in `lo..=hi`, to the decimetre.
fn side(rng: &mut impl Rng, lo: f32, hi: f32) -> f32 {
    (rng.random_range(lo..=hi) * 10.0).round() / 10.0
}

fn empty_room(name: String, size: [f32; 2]) -> Room {
    Room::new(name, size, [CEILING_M, ALTITUDE_M, SPAWN_CLEAR_M], Fit::Exact)
}

/// An empty room in a random orientation ([`Frame`]) whose sides along and across the layout are
/// drawn from `least`..=26 m: the frame, the room, those two sides and their halves.
fn framed_room(
    rng: &mut impl Rng,
    name: String,
    least: [f32; 2],
) -> (Frame, Room, [f32; 2], [f32; 2]) {
    let frame = Frame::random(rng);
    let sides = [side(rng, least[0], 26.0), side(rng, least[1], 26.0)];
    (frame, empty_room(name, frame.size(sides)), sides, sides.map(|s| s / 2.0))
}

/// A shape with its numbers rounded for the file: positions and sizes to the centimetre (sizes
/// at least 1 cm), headings to the degree.
fn tidy(shape: ObstacleShape) -> ObstacleShape {
    let p = |v: [f32; 2]| v.map(cm);
    let size = |v: f32| cm(v).max(0.01);
    match shape {
        ObstacleShape::Cylinder { center, radius, height } => ObstacleShape::Cylinder {
            center: p(center),
            radius: size(radius),
            height: size(height),
        },
        ObstacleShape::Wall { from, to, thickness, height } => ObstacleShape::Wall {
            from: p(from),
            to: p(to),
            thickness: size(thickness),
            height: size(height),
        },
        ObstacleShape::Pillar { center, size: s, yaw, height } => ObstacleShape::Pillar {
            center: p(center),
            size: s.map(size),
            yaw: yaw.to_degrees().round().rem_euclid(180.0).to_radians(),
            height: size(height),
        },
        ObstacleShape::Person { position, height } => {
            ObstacleShape::Person { position: p(position), height: size(height) }
        }
    }
}

/// Layout coordinates `[along, across]` to the world's `[x, y]`: the axes maybe swapped, each
/// maybe mirrored, so a family is drawn once and comes in every orientation.
#[derive(Debug, Clone, Copy)]
struct Frame {
    swap: bool,
    flip: [f32; 2],
}

impl Frame {
    fn random(rng: &mut impl Rng) -> Frame {
        let mut sign = || if rng.random::<bool>() { 1.0 } else { -1.0 };
        let flip = [sign(), sign()];
        Frame { swap: rng.random(), flip }
    }

    /// World sizes of layout sizes `[along, across]`.
    fn size(&self, [a, b]: [f32; 2]) -> [f32; 2] {
        if self.swap { [b, a] } else { [a, b] }
    }

    /// The world point of layout point `[along, across]`.
    fn p(&self, v: [f32; 2]) -> [f32; 2] {
        let [x, y] = self.size(v);
        [cm(x * self.flip[0]), cm(y * self.flip[1])]
    }

    fn wall(&self, from: [f32; 2], to: [f32; 2], thickness: f32, height: f32) -> ObstacleShape {
        ObstacleShape::Wall { from: self.p(from), to: self.p(to), thickness, height }
    }

    /// An axis-aligned box.
    fn block(&self, center: [f32; 2], size: [f32; 2], height: f32) -> ObstacleShape {
        ObstacleShape::Pillar { center: self.p(center), size: self.size(size), yaw: 0.0, height }
    }

    fn disc(&self, center: [f32; 2], radius: f32) -> Footprint {
        Footprint::Circle { center: self.p(center), radius }
    }

    /// An axis-aligned rectangle from layout corners `lo` to `hi`.
    fn rect(&self, lo: [f32; 2], hi: [f32; 2]) -> Footprint {
        let center = self.p([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0]);
        let half = self.size([(hi[0] - lo[0]).abs() / 2.0, (hi[1] - lo[1]).abs() / 2.0]);
        Footprint::Rect { center, half, yaw: 0.0 }
    }
}

/// A person's height: mostly adults, some children whose heads reach the flight altitude.
fn person_height(rng: &mut impl Rng) -> f32 {
    if rng.random_range(0.0..1.0f32) < 0.15 {
        cm(rng.random_range(1.3..1.55))
    } else {
        cm(rng.random_range(1.55..1.95))
    }
}

/// Loose furniture: a shape of the random rooms' kinds (`weights`: cylinder, person, pillar,
/// wall), tidied.
fn furniture(rng: &mut impl Rng, half: [f32; 2], weights: [u32; 4]) -> ObstacleShape {
    tidy(random_shape(rng, half, CEILING_M, weights))
}

/// Least gaps `[to the boundary walls, to other obstacles]` for free-standing `shapes`: a long
/// one (or a long group) stays [`TURN_ROOM_M`] from the boundary walls, so that the passage
/// behind it is wide enough to turn in; a short one [`MIN_GAP_M`].
fn margins(shapes: &[ObstacleShape]) -> [f32; 2] {
    let [x0, y0, x1, y1] = shapes
        .iter()
        .flat_map(|s| s.prisms())
        .map(|p| p.footprint.bounds())
        .fold([f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY], |a, b| {
            [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]
        });
    let long = (x1 - x0).max(y1 - y0) > 2.5;
    [if long { TURN_ROOM_M } else { MIN_GAP_M }, MIN_GAP_M]
}

/// Adds loose obstacles drawn by `draw` until the room holds `extra` more, where they fit.
fn scatter<R: Rng>(
    rng: &mut R,
    room: &mut Room,
    extra: usize,
    draw: impl FnMut(&mut R) -> ObstacleShape,
) {
    let target = room.map.obstacles.len() + extra;
    room.fill(rng, target, draw, |s| margins(std::slice::from_ref(s)));
}

/// Adds about `density` × area loose obstacles (`weights` as [`furniture`]) where they fit.
fn furnish(rng: &mut impl Rng, room: &mut Room, density: [f32; 2], weights: [u32; 4]) {
    let area = room.map.arena.size_x * room.map.arena.size_y;
    let extra = (area * rng.random_range(density[0]..=density[1])).round() as usize;
    let half = room.half;
    scatter(rng, room, extra, |rng| furniture(rng, half, weights));
}

/// The wall across the room at `along` (centre line), from boundary to boundary but for
/// `openings` `(centre, width)` across, as segments of `thickness`.
fn wall_with_openings(
    frame: &Frame,
    along: f32,
    hw: f32,
    openings: &[(f32, f32)],
    thickness: f32,
) -> Vec<ObstacleShape> {
    let mut edges = vec![-hw];
    for &(c, w) in openings {
        edges.extend([c - w / 2.0, c + w / 2.0]);
    }
    edges.push(hw);
    edges
        .chunks(2)
        .filter(|e| e[1] - e[0] > 0.05)
        .map(|e| frame.wall([along, e[0]], [along, e[1]], thickness, CEILING_M))
        .collect()
}

/// `count` openings `(centre, width)` of widths in `width` across a wall from −hw to hw, with
/// segments of at least `segment` m between them and at the ends; `None` if they do not fit.
fn openings(
    rng: &mut impl Rng,
    count: usize,
    width: [f32; 2],
    hw: f32,
    segment: f32,
) -> Option<Vec<(f32, f32)>> {
    for _ in 0..50 {
        let mut o: Vec<(f32, f32)> = (0..count)
            .map(|_| {
                // Even centimetres, so the edges are whole ones.
                let w = 2.0 * cm(rng.random_range(width[0]..=width[1]) / 2.0);
                let c = cm(rng.random_range(-hw + segment + w / 2.0..hw - segment - w / 2.0));
                (c, w)
            })
            .collect();
        o.sort_by(|a, b| a.0.total_cmp(&b.0));
        let apart =
            o.windows(2).all(|p| p[1].0 - p[1].1 / 2.0 - (p[0].0 + p[0].1 / 2.0) >= segment);
        if apart {
            return Some(o);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::map::rules;

    fn room(family: Family, seed: u64) -> Map {
        family_room(&mut ChaCha8Rng::seed_from_u64(seed), family, "t")
    }

    /// Rooms of seeds 0..20 of `family`: the sample the layout tests look at.
    fn rooms(family: Family) -> Vec<Map> {
        (0..20).map(|seed| room(family, seed)).collect()
    }

    /// How many obstacles of each role (`ROLE-n`, or their kind for loose ones).
    fn roles(map: &Map) -> HashMap<&str, usize> {
        let mut out = HashMap::new();
        for o in &map.obstacles {
            *out.entry(o.name.rsplit_once('-').map_or(o.name.as_str(), |(role, _)| role))
                .or_default() += 1;
        }
        out
    }

    /// How many obstacles of `role` the map has.
    fn count(map: &Map, role: &str) -> usize {
        roles(map).get(role).copied().unwrap_or(0)
    }

    #[test]
    fn rooms_have_their_familys_obstacles() {
        let signatures = [
            (Family::Aisles, "shelf", 4),
            (Family::Offices, "desk", 4),
            (Family::Colonnade, "column", 6),
            (Family::HallCorridors, "hall-wall", 4),
        ];
        for (family, role, least) in signatures {
            for map in &rooms(family) {
                assert!(count(map, role) >= least, "{}: {:?}", map.name, roles(map));
            }
        }
    }

    #[test]
    fn rooms_are_mostly_people() {
        for map in &rooms(Family::Crowd) {
            let people = count(map, "person");
            assert!(people >= 9 && people * 5 >= map.obstacles.len() * 4, "{}", map.name);
        }
    }

    #[test]
    fn rooms_have_a_corner_walled_off_and_some_a_doorway() {
        let rooms = rooms(Family::LShaped);
        for map in &rooms {
            assert_eq!(count(map, "inner-wall"), 2, "{}", map.name);
            let doors = doorways(map, "door-wall");
            assert!(doors.iter().all(|&d| d >= DOOR_MIN_M - 0.02), "{}: {doors:?}", map.name);
        }
        let with_doors = rooms.iter().filter(|m| count(m, "door-wall") == 2).count();
        assert!(with_doors >= 3, "{with_doors} L-shaped rooms of 20 with a doorway");
    }

    #[test]
    fn rooms_have_a_wall_with_doorways() {
        for map in &rooms(Family::TwoRoom) {
            let doors = doorways(map, "door-wall");
            assert!(!doors.is_empty(), "{}: no doorway", map.name);
            assert!(doors.iter().all(|&d| d >= DOOR_MIN_M - 0.02), "{}: {doors:?}", map.name);
        }
    }

    #[test]
    fn names_read_back() {
        for family in Family::ALL {
            assert_eq!(family.name().parse::<Family>(), Ok(family));
            assert_eq!(family.to_string(), family.name());
        }
        let err = "hallway".parse::<Family>().unwrap_err();
        assert!(err.contains("\"hallway\"") && err.contains("aisles, offices, crowd"), "{err}");
    }

    #[test]
    fn every_family_gives_valid_rooms_with_a_clear_spawn_and_no_slots() {
        for family in Family::ALL {
            for seed in 0..40 {
                let map = room(family, seed);
                let what = format!("{} {seed}", family.name());
                map.validate().unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_eq!(map.name, format!("{}-t", family.name()));
                for side in [map.arena.size_x, map.arena.size_y] {
                    assert!((14.0..=26.0).contains(&side), "{what}: side {side}");
                }
                assert_eq!(map.arena.ceiling, CEILING_M);
                assert_eq!(map.spawn.position, [0.0, 0.0]);
                assert_eq!(map.spawn.altitude, ALTITUDE_M);
                assert_eq!(map.spawn.yaw, None);
                let clear = rules::spawn_clearance(&map);
                assert!(clear >= SPAWN_CLEAR_M - 1e-3, "{what}: {clear:.2} m free at the spawn");
                // Every two obstacles, and each and the boundary walls: joined, or 1.2 m apart.
                let slots = rules::slots(&map);
                assert!(slots.is_empty(), "{what}: {slots:?}");
                assert!(map.obstacles.len() >= 5, "{what}: {} obstacles", map.obstacles.len());
            }
        }
    }

    /// Training draws thousands of rooms from one running generator, so a draw that only a
    /// rare seed reaches must not panic (an aisles room with a run just over 7.5 m and a wide
    /// cross aisle once asked for an empty range and ended a training run at 5k steps; with the
    /// old draw this test fails at aisles seed 4746).
    #[test]
    fn every_family_draws_a_room_from_any_seed() {
        for family in Family::ALL {
            // Aisles seed 4746 was such a room.
            let seeds = if family == Family::Aisles { 0..10_000 } else { 0..4000 };
            for seed in seeds {
                let map = std::panic::catch_unwind(|| room(family, seed));
                assert!(map.is_ok(), "{} {seed}: the generator panicked", family.name());
            }
        }
    }

    #[test]
    fn a_seed_gives_one_room_and_families_differ() {
        for seed in 0..5 {
            let rooms = Family::ALL.map(|f| room(f, seed));
            for (i, a) in rooms.iter().enumerate() {
                assert_eq!(*a, room(Family::ALL[i], seed), "{} {seed}", a.name);
                assert_ne!(a.obstacles, room(Family::ALL[i], seed + 1).obstacles);
                for b in &rooms[i + 1..] {
                    assert_ne!(a.obstacles, b.obstacles, "{} and {}", a.name, b.name);
                }
            }
        }
    }

    #[test]
    fn rooms_fly_for_ever_from_the_spawn_in_any_direction() {
        for family in Family::ALL {
            for seed in 0..3 {
                let report = rules::check(&room(family, seed));
                let problems = report.problems();
                assert!(problems.is_empty(), "{} {seed}: {problems:?}", family.name());
            }
        }
    }

    /// The gaps between the pieces of a wall with doorways that do not touch.
    fn doorways(map: &Map, role: &str) -> Vec<f32> {
        let pieces: Vec<_> = map
            .obstacles
            .iter()
            .filter(|o| o.name.starts_with(&format!("{role}-")))
            .map(|o| o.shape.prisms()[0].footprint)
            .collect();
        let mut out = Vec::new();
        for (i, a) in pieces.iter().enumerate() {
            for b in &pieces[i + 1..] {
                let gap = a.gap(b);
                if gap > rules::TOUCH_M && gap < 3.5 {
                    out.push(gap);
                }
            }
        }
        out
    }

    /// Each family's own layout is tested in its file; here, that every family's rooms vary.
    #[test]
    fn families_vary() {
        for family in Family::ALL {
            let rooms = rooms(family);
            let sides: Vec<f32> =
                rooms.iter().flat_map(|m| [m.arena.size_x, m.arena.size_y]).collect();
            let spread = |v: &[f32]| {
                v.iter().copied().fold(f32::NEG_INFINITY, f32::max)
                    - v.iter().copied().fold(f32::INFINITY, f32::min)
            };
            assert!(spread(&sides) >= 6.0, "{}: sides {sides:?}", family.name());
            let n: Vec<f32> = rooms.iter().map(|m| m.obstacles.len() as f32).collect();
            assert!(spread(&n) >= 5.0, "{}: obstacle counts {n:?}", family.name());
        }
    }
}
