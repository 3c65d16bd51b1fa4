//! What the room generators share ([`super::generate`]'s random rooms and [`super::families`]'
//! layout families): a spawn-centred room under construction and the fit check that keeps every
//! free-standing obstacle [`MIN_GAP_M`] clear of every other obstacle and of the boundary walls.
//!
//! The random rooms check on conservative covers: discs that contain an obstacle seen from above,
//! so a gap measured between covers is never wider than the real one; the families on the exact
//! footprints.

use rand::{Rng, RngExt};

use super::model::{Arena, Map, Obstacle, ObstacleShape, Spawn};
use super::prism::Footprint;

/// Least free distance between two obstacles, or an obstacle and a boundary wall, m: the vehicle
/// (0.6 m across) passes with room to spare.
pub const MIN_GAP_M: f32 = 1.2;

/// Gaps up to this are closed (two obstacles that touch), m: rounding in the geometry.
pub const TOUCH_M: f32 = 0.01;

/// Discs `(centre, radius)` that together contain a shape seen from above.
pub(crate) type Cover = Vec<([f32; 2], f32)>;

/// A conservative outline of an obstacle seen from above: discs that cover it.
pub(crate) fn cover(shape: &ObstacleShape) -> Cover {
    match *shape {
        ObstacleShape::Cylinder { center, radius, .. } => vec![(center, radius)],
        ObstacleShape::Person { position, .. } => {
            vec![(position, super::prism::PERSON_BODY_RADIUS)]
        }
        ObstacleShape::Pillar { center, size, .. } => {
            vec![(center, 0.5 * size[0].hypot(size[1]))]
        }
        ObstacleShape::Wall { from, to, thickness, .. } => {
            let length = (to[0] - from[0]).hypot(to[1] - from[1]);
            let n = (length / thickness.max(0.1)).ceil() as usize + 1;
            (0..n)
                .map(|i| {
                    let t = i as f32 / (n - 1).max(1) as f32;
                    let p = [from[0] + t * (to[0] - from[0]), from[1] + t * (to[1] - from[1])];
                    (p, 0.5 * thickness + 0.5 * length / (n - 1).max(1) as f32)
                })
                .collect()
        }
    }
}

/// Least gap between two covers, m (negative when they overlap).
pub(crate) fn gap(a: &[([f32; 2], f32)], b: &[([f32; 2], f32)]) -> f32 {
    let mut least = f32::INFINITY;
    for (pa, ra) in a {
        for (pb, rb) in b {
            least = least.min((pa[0] - pb[0]).hypot(pa[1] - pb[1]) - ra - rb);
        }
    }
    least
}

/// A point at least `margin` inside the arena of half-sizes `half`.
pub(crate) fn random_point(rng: &mut impl Rng, half: [f32; 2], margin: f32) -> [f32; 2] {
    [
        rng.random_range(-half[0] + margin..half[0] - margin),
        rng.random_range(-half[1] + margin..half[1] - margin),
    ]
}

/// The obstacle kind's name as map files write it.
pub(crate) fn kind_name(shape: &ObstacleShape) -> &'static str {
    match shape {
        ObstacleShape::Cylinder { .. } => "cylinder",
        ObstacleShape::Wall { .. } => "wall",
        ObstacleShape::Pillar { .. } => "pillar",
        ObstacleShape::Person { .. } => "person",
    }
}

/// How a room measures whether a shape fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Fit {
    /// On the shapes' [`cover`]s (the random rooms: their draws depend on it).
    Covers,
    /// On the shapes' exact footprints at flight level ([`Footprint::gap`]).
    Exact,
}

/// A shape or an area seen from above, as the room's [`Fit`] measures it.
#[derive(Debug, Clone)]
pub(crate) enum Outline {
    Covers(Cover),
    Exact(Vec<Footprint>),
}

impl Outline {
    fn of(fit: Fit, shape: &ObstacleShape) -> Outline {
        match fit {
            Fit::Covers => Outline::Covers(cover(shape)),
            // The body of a person (the head on it is narrower).
            Fit::Exact => {
                Outline::Exact(shape.prisms().into_iter().take(1).map(|p| p.footprint).collect())
            }
        }
    }

    fn area(fit: Fit, area: Footprint) -> Outline {
        match (fit, area) {
            (Fit::Exact, _) => Outline::Exact(vec![area]),
            (Fit::Covers, Footprint::Circle { center, radius }) => {
                Outline::Covers(vec![(center, radius)])
            }
            (Fit::Covers, Footprint::Rect { center, half, yaw }) => {
                let (s, c) = yaw.sin_cos();
                let (l, t) =
                    if half[0] >= half[1] { (half[0], half[1]) } else { (half[1], half[0]) };
                let (dx, dy) = if half[0] >= half[1] { (c * l, s * l) } else { (-s * l, c * l) };
                let wall = ObstacleShape::Wall {
                    from: [center[0] - dx, center[1] - dy],
                    to: [center[0] + dx, center[1] + dy],
                    thickness: 2.0 * t,
                    height: 1.0,
                };
                Outline::Covers(cover(&wall))
            }
        }
    }

    /// Least gap between two outlines measured the same way, m (negative when they overlap).
    fn gap(&self, other: &Outline) -> f32 {
        match (self, other) {
            (Outline::Covers(a), Outline::Covers(b)) => gap(a, b),
            (Outline::Exact(a), Outline::Exact(b)) => a
                .iter()
                .flat_map(|fa| b.iter().map(move |fb| fa.gap(fb)))
                .fold(f32::INFINITY, f32::min),
            _ => unreachable!("a room measures everything one way"),
        }
    }

    /// Least distance to the boundary walls of an arena of half-sizes `half`, m.
    fn inside_by(&self, half: [f32; 2]) -> f32 {
        match self {
            Outline::Covers(c) => c
                .iter()
                .map(|(p, r)| (half[0] - p[0].abs()).min(half[1] - p[1].abs()) - r)
                .fold(f32::INFINITY, f32::min),
            Outline::Exact(prints) => prints
                .iter()
                .map(|f| {
                    let [x0, y0, x1, y1] = f.bounds();
                    (half[0] - x1).min(x0 + half[0]).min(half[1] - y1).min(y0 + half[1])
                })
                .fold(f32::INFINITY, f32::min),
        }
    }
}

/// A room being laid out: the map so far, the outlines of what is in it, and the areas that must
/// stay free (the disc around the spawn point at the centre, doorways, corridor mouths).
pub(crate) struct Room {
    /// The map so far (always valid).
    pub map: Map,
    /// Half of the arena's sides, m.
    pub half: [f32; 2],
    fit: Fit,
    placed: Vec<Outline>,
    keep_clear: Vec<Outline>,
}

impl Room {
    /// An empty `size` room named `name` with the spawn at the centre, a random heading, and a
    /// clear disc of `spawn_clear` m around it; shapes fit as `fit` measures them.
    pub fn new(
        name: String,
        size: [f32; 2],
        [ceiling, altitude, spawn_clear]: [f32; 3],
        fit: Fit,
    ) -> Room {
        let spawn_disc = Footprint::Circle { center: [0.0, 0.0], radius: spawn_clear };
        Room {
            map: Map {
                name,
                arena: Arena { size_x: size[0], size_y: size[1], ceiling },
                spawn: Spawn { position: [0.0, 0.0], altitude, yaw: None },
                obstacles: Vec::new(),
            },
            half: [size[0] / 2.0, size[1] / 2.0],
            fit,
            placed: Vec::new(),
            keep_clear: vec![Outline::area(fit, spawn_disc)],
        }
    }

    /// Keeps `area` free of every obstacle added from now on.
    pub fn keep_clear(&mut self, area: Footprint) {
        self.keep_clear.push(Outline::area(self.fit, area));
    }

    /// Adds free-standing `shapes` (named by their kind) if each fits: out of the areas kept
    /// clear, and [`MIN_GAP_M`] from the boundary walls and from everything already in the room
    /// (not from each other: a group's members may touch).
    pub fn add(&mut self, shapes: &[ObstacleShape]) -> bool {
        self.add_as(None, shapes)
    }

    /// [`Room::add`], naming the obstacles `ROLE-n` (default: their kind).
    pub fn add_as(&mut self, role: Option<&str>, shapes: &[ObstacleShape]) -> bool {
        self.add_spaced(role, shapes, [MIN_GAP_M, MIN_GAP_M])
    }

    /// [`Room::add_as`] with other least gaps: `[to the boundary walls, to other obstacles]`.
    pub fn add_spaced(
        &mut self,
        role: Option<&str>,
        shapes: &[ObstacleShape],
        [boundary, others]: [f32; 2],
    ) -> bool {
        let new: Vec<Outline> = shapes.iter().map(|s| Outline::of(self.fit, s)).collect();
        let fits = new.iter().all(|o| {
            self.keep_clear.iter().all(|k| o.gap(k) >= 0.0)
                && o.inside_by(self.half) >= boundary
                && self.placed.iter().all(|p| o.gap(p) >= others)
        });
        fits && self.push(role, shapes, new)
    }

    /// Adds `shapes` that may reach the boundary walls (walls joined to them, partitions, the
    /// sides of a corridor), if each stays out of the areas kept clear and either touches what is
    /// already in the room or leaves [`MIN_GAP_M`] to it. The caller keeps them joined or
    /// [`MIN_GAP_M`] apart, and joined to the boundary walls or [`MIN_GAP_M`] from them. For rooms
    /// that fit [`Fit::Exact`]: covers cannot tell touching from overlapping.
    pub fn add_structure(&mut self, role: &str, shapes: &[ObstacleShape]) -> bool {
        let new: Vec<Outline> = shapes.iter().map(|s| Outline::of(self.fit, s)).collect();
        let fits = new.iter().all(|o| {
            self.keep_clear.iter().all(|k| o.gap(k) >= 0.0)
                && self.placed.iter().all(|p| {
                    let gap = o.gap(p);
                    (-TOUCH_M..=TOUCH_M).contains(&gap) || gap >= MIN_GAP_M
                })
        });
        fits && self.push(Some(role), shapes, new)
    }

    /// Appends the obstacles, named `ROLE-n` with n their place in the map, unless that makes
    /// the map invalid.
    fn push(&mut self, role: Option<&str>, shapes: &[ObstacleShape], new: Vec<Outline>) -> bool {
        let map = &mut self.map;
        let before = map.obstacles.len();
        for shape in shapes {
            let name = format!("{}-{}", role.unwrap_or(kind_name(shape)), map.obstacles.len() + 1);
            map.obstacles.push(Obstacle { name, shape: *shape, line: 0 });
        }
        if map.validate().is_err() {
            map.obstacles.truncate(before);
            return false;
        }
        self.placed.extend(new);
        true
    }

    /// Draws shapes with `draw` and adds those that fit ([`Room::add_spaced`], with the least
    /// gaps `margins` gives for the shape) until the room holds `target` obstacles or `40 ×
    /// target` draws have been made.
    pub fn fill<R: Rng>(
        &mut self,
        rng: &mut R,
        target: usize,
        mut draw: impl FnMut(&mut R) -> ObstacleShape,
        margins: impl Fn(&ObstacleShape) -> [f32; 2],
    ) {
        let mut tries = 0;
        while self.map.obstacles.len() < target && tries < 40 * target.max(1) {
            tries += 1;
            let shape = draw(rng);
            self.add_spaced(None, &[shape], margins(&shape));
        }
    }
}
