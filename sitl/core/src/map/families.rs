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

use std::f32::consts::PI;
use std::fmt;
use std::str::FromStr;

use rand::{Rng, RngExt};

use super::generate::random_shape;
use super::layout::{Fit, MIN_GAP_M, Room, random_point};
use super::model::{Map, ObstacleShape};
use super::prism::Footprint;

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
        Family::Aisles => aisles(rng, name),
        Family::Offices => offices(rng, name),
        Family::Crowd => crowd(rng, name),
        Family::Colonnade => colonnade(rng, name),
        Family::HallCorridors => hall(rng, name),
        Family::LShaped => l_shaped(rng, name),
        Family::TwoRoom => two_room(rng, name),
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

/// Adds free-standing `shapes` named `ROLE-n` where they fit with their [`margins`].
fn place(room: &mut Room, role: Option<&str>, shapes: &[ObstacleShape]) -> bool {
    room.add_spaced(role, shapes, margins(shapes))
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

/// Rows of shelves, open at both ends: a main aisle through the centre across the rows, a cross
/// aisle at each end (and maybe one in the middle of each run), aisles 1.6–3 m between rows.
fn aisles(rng: &mut impl Rng, name: String) -> Map {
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
        let at = main + cm(rng.random_range(2.5..=run - width - 2.5));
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

/// Desk clusters (desks with screens, 1.6–2.2 m), cabinets, plants and people; partitions joined
/// to the boundary walls (bays at least [`POCKET_M`] wide) and free-standing ones.
fn offices(rng: &mut impl Rng, name: String) -> Map {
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

/// Groups of 3–6 people, 1.2–1.45 m apart within a group (rings, sometimes around one more in the
/// middle; queues; loose clusters) and 2–3 m from other groups, and a few people alone and columns.
fn crowd(rng: &mut impl Rng, name: String) -> Map {
    let size = [side(rng, 14.0, 26.0), side(rng, 14.0, 26.0)];
    let mut room = empty_room(name, size);
    let half = room.half;
    let groups = (size[0] * size[1] * rng.random_range(0.015..0.03)).round().max(3.0) as usize;
    let least = 2.0 * super::prism::PERSON_BODY_RADIUS + MIN_GAP_M;
    // Free space between groups, wider than within them.
    let between = cm(rng.random_range(2.0..3.0));
    let mut placed = 0;
    for _ in 0..groups * 30 {
        if placed == groups {
            break;
        }
        let n = rng.random_range(3..=6usize);
        let spacing = rng.random_range(least + 0.01..least + 0.25);
        let layout = rng.random_range(0..3);
        let mut at: Vec<[f32; 2]> = match layout {
            0 => {
                // A ring, around one more when it is large.
                let (ring, middle) = if n <= 4 { (n, false) } else { (n - 1, true) };
                let r = (spacing / (2.0 * (PI / ring as f32).sin())).max(if middle {
                    spacing
                } else {
                    0.0
                });
                let mut v: Vec<[f32; 2]> = (0..ring)
                    .map(|k| {
                        let a = k as f32 / ring as f32 * 2.0 * PI;
                        [r * a.cos(), r * a.sin()]
                    })
                    .collect();
                if middle {
                    v.push([0.0, 0.0]);
                }
                v
            }
            1 => (0..n)
                .map(|k| {
                    let along = (k as f32 - (n - 1) as f32 / 2.0) * spacing;
                    [along, rng.random_range(-0.3..0.3)]
                })
                .collect(),
            _ => {
                let radius = spacing * (n as f32).sqrt() * 0.75;
                let mut v: Vec<[f32; 2]> = Vec::new();
                for _ in 0..300 {
                    if v.len() == n {
                        break;
                    }
                    let p = [rng.random_range(-radius..radius), rng.random_range(-radius..radius)];
                    if v.iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= spacing) {
                        v.push(p);
                    }
                }
                v
            }
        };
        let turn = rng.random_range(0.0..2.0 * PI);
        let (s, c) = turn.sin_cos();
        let reach = at.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f32::max) + 0.25;
        let centre = random_point(rng, half, MIN_GAP_M + reach);
        for p in &mut at {
            *p = [cm(centre[0] + c * p[0] - s * p[1]), cm(centre[1] + s * p[0] + c * p[1])];
        }
        let apart = at.iter().enumerate().all(|(i, p)| {
            at[i + 1..].iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= least + 0.005)
        });
        if !apart || at.len() < 3 {
            continue;
        }
        let people: Vec<ObstacleShape> = at
            .iter()
            .map(|&position| ObstacleShape::Person { position, height: person_height(rng) })
            .collect();
        let [boundary, _] = margins(&people);
        if room.add_spaced(None, &people, [boundary, between]) {
            placed += 1;
        }
    }
    // People alone, a column or two.
    let extra = rng.random_range(0..=5);
    scatter(rng, &mut room, extra, |rng| {
        let c = random_point(rng, half, MIN_GAP_M + 0.5).map(cm);
        if rng.random_range(0..4) == 0 {
            let radius = cm(rng.random_range(0.2..0.4));
            ObstacleShape::Cylinder { center: c, radius, height: CEILING_M }
        } else {
            ObstacleShape::Person { position: c, height: person_height(rng) }
        }
    });
    room.map
}

/// Regular rows of columns (round or square, one size a room): a full grid, staggered rows, or a
/// nave between two (or four) rows; at least [`TURN_ROOM_M`] from the boundary walls.
fn colonnade(rng: &mut impl Rng, name: String) -> Map {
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

/// An open hall; at one or both ends a wall across the room with one or two corridors (2.4–3 m
/// wide, 1.5–6 m long) through it into a strip 4.2–6 m deep behind (two corridors only where the
/// hall has one such wall); loose obstacles in the hall.
fn hall(rng: &mut impl Rng, name: String) -> Map {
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

/// An L-shaped room: a corner of the arena walled off (35–60 % of each side), sometimes a wall with
/// a doorway (1.6–3 m) into one wing; loose obstacles.
fn l_shaped(rng: &mut impl Rng, name: String) -> Map {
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

/// Two rooms: a wall across the arena, 2 m or more from the centre, with one or two doorways
/// (1.6–3 m); loose obstacles in both.
fn two_room(rng: &mut impl Rng, name: String) -> Map {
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

    /// How many obstacles of each role (`ROLE-n`, or their kind for loose ones).
    fn roles(map: &Map) -> HashMap<&str, usize> {
        let mut out = HashMap::new();
        for o in &map.obstacles {
            *out.entry(o.name.rsplit_once('-').map_or(o.name.as_str(), |(role, _)| role))
                .or_default() += 1;
        }
        out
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

    #[test]
    fn families_have_their_layouts_and_vary() {
        for family in Family::ALL {
            let rooms: Vec<Map> = (0..20).map(|seed| room(family, seed)).collect();
            let count = |map: &Map, role: &str| roles(map).get(role).copied().unwrap_or(0);
            let sides: Vec<f32> =
                rooms.iter().flat_map(|m| [m.arena.size_x, m.arena.size_y]).collect();
            let spread = |v: &[f32]| {
                v.iter().copied().fold(f32::NEG_INFINITY, f32::max)
                    - v.iter().copied().fold(f32::INFINITY, f32::min)
            };
            assert!(spread(&sides) >= 6.0, "{}: sides {sides:?}", family.name());
            let n: Vec<f32> = rooms.iter().map(|m| m.obstacles.len() as f32).collect();
            assert!(spread(&n) >= 5.0, "{}: obstacle counts {n:?}", family.name());
            for map in &rooms {
                let what = &map.name;
                match family {
                    Family::Aisles => assert!(count(map, "shelf") >= 4, "{what}: {:?}", roles(map)),
                    Family::Offices => assert!(count(map, "desk") >= 4, "{what}: {:?}", roles(map)),
                    Family::Crowd => {
                        let people = count(map, "person");
                        assert!(people >= 9 && people * 5 >= map.obstacles.len() * 4, "{what}");
                    }
                    Family::Colonnade => {
                        assert!(count(map, "column") >= 6, "{what}: {:?}", roles(map));
                    }
                    Family::HallCorridors => {
                        assert!(count(map, "hall-wall") >= 4, "{what}: {:?}", roles(map));
                    }
                    Family::LShaped => assert_eq!(count(map, "inner-wall"), 2, "{what}"),
                    Family::TwoRoom => {
                        let doors = doorways(map, "door-wall");
                        assert!(!doors.is_empty(), "{what}: no doorway");
                        assert!(doors.iter().all(|&d| d >= DOOR_MIN_M - 0.02), "{what}: {doors:?}");
                    }
                }
            }
            if family == Family::LShaped {
                let with_doors = rooms.iter().filter(|m| count(m, "door-wall") == 2).count();
                assert!(with_doors >= 3, "{with_doors} L-shaped rooms of 20 with a doorway");
                for map in &rooms {
                    let doors = doorways(map, "door-wall");
                    assert!(
                        doors.iter().all(|&d| d >= DOOR_MIN_M - 0.02),
                        "{}: {doors:?}",
                        map.name
                    );
                }
            }
        }
    }
}
