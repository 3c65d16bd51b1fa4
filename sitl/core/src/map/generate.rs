//! Random rooms: maps laid out by a seeded generator, for training a policy that has to fly rooms
//! it has never seen (the unseen maps a, b and c are never generated, only their kinds of
//! obstacle: cylinders, walls, pillars and people, loose or in rows, and corridors).
//!
//! Every room is a valid map (the rules a map file follows, [`Map::validate`]) with the spawn at
//! its centre, a clear disc around it, and at least [`MIN_GAP_M`] between any two obstacles and
//! between an obstacle and the boundary walls (maps/README.md's rule for the shipped maps), so
//! there is no slot the body can fly into but not through.

use rand::{Rng, RngExt};

pub use super::layout::MIN_GAP_M;
use super::layout::{Fit, Room, random_point};
use super::model::{Map, ObstacleShape};

/// The ranges rooms are drawn from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomConfig {
    /// Arena side lengths, m (each side drawn separately).
    pub size_m: [f32; 2],
    /// Obstacles per square metre of arena.
    pub density: [f32; 2],
    /// Radius of the clear disc around the spawn point at the centre, m.
    pub spawn_clear_m: f32,
    /// Flight altitude, m.
    pub altitude_m: f32,
    /// Ceiling height, m.
    pub ceiling_m: f32,
    /// Chance that a room has a corridor (map c has one).
    pub corridor_prob: f32,
    /// Relative shares of the loose obstacles' kinds: cylinder, person, pillar, wall.
    pub kind_weights: [u32; 4],
}

impl Default for RoomConfig {
    fn default() -> Self {
        Self {
            size_m: [14.0, 24.0],
            density: [0.03, 0.09],
            spawn_clear_m: 1.5,
            altitude_m: 1.5,
            ceiling_m: 3.0,
            corridor_prob: 0.5,
            kind_weights: [35, 25, 20, 20],
        }
    }
}

/// One obstacle shape of a kind drawn with `weights` (cylinder, person, pillar, wall) somewhere in
/// the arena (not yet checked for room). The default weights sum to 100, the draw rooms were
/// first made with.
pub(crate) fn random_shape(
    rng: &mut impl Rng,
    half: [f32; 2],
    ceiling: f32,
    weights: [u32; 4],
) -> ObstacleShape {
    let point = |rng: &mut _, margin| random_point(rng, half, margin);
    let [cylinder, person, pillar, _] = weights;
    let draw = rng.random_range(0..weights.iter().sum::<u32>().max(1));
    match draw {
        d if d < cylinder => {
            let radius = rng.random_range(0.15..0.6);
            ObstacleShape::Cylinder { center: point(rng, radius), radius, height: ceiling }
        }
        d if d < cylinder + person => ObstacleShape::Person {
            position: point(rng, 0.3),
            // Children to tall adults: at 1.5 m the camera may see a head, a body or both.
            height: rng.random_range(1.1..1.95),
        },
        d if d < cylinder + person + pillar => {
            let size: [f32; 2] = [rng.random_range(0.3..1.3), rng.random_range(0.3..1.3)];
            let reach = 0.5 * size[0].hypot(size[1]);
            ObstacleShape::Pillar {
                center: point(rng, reach),
                size,
                yaw: rng.random_range(0.0..std::f32::consts::PI),
                height: ceiling,
            }
        }
        _ => {
            let length = rng.random_range(1.0..5.0);
            let from = point(rng, 0.2);
            let angle = rng.random_range(0.0..std::f32::consts::TAU);
            let to = [
                (from[0] + length * angle.cos()).clamp(-half[0] + 0.1, half[0] - 0.1),
                (from[1] + length * angle.sin()).clamp(-half[1] + 0.1, half[1] - 0.1),
            ];
            ObstacleShape::Wall { from, to, thickness: rng.random_range(0.1..0.3), height: ceiling }
        }
    }
}

/// A corridor: two parallel walls 2.4–3 m apart, 4–9 m long, somewhere in the room.
fn random_corridor(rng: &mut impl Rng, half: [f32; 2], ceiling: f32) -> [ObstacleShape; 2] {
    let length = rng.random_range(4.0..9.0f32).min(2.0 * half[0].min(half[1]) - 1.0);
    let width = rng.random_range(2.4..3.0);
    let along_x = rng.random::<bool>();
    let (l, w) = if along_x { (half[0], half[1]) } else { (half[1], half[0]) };
    let m = MIN_GAP_M + 0.2;
    let start = rng.random_range(-l + m..(l - m - length).max(-l + m + 0.1));
    let side = rng.random_range(-w + m..(w - m - width).max(-w + m + 0.1));
    let wall = |offset: f32| {
        let (from, to) = if along_x {
            ([start, side + offset], [start + length, side + offset])
        } else {
            ([side + offset, start], [side + offset, start + length])
        };
        ObstacleShape::Wall { from, to, thickness: 0.15, height: ceiling }
    };
    [wall(0.0), wall(width)]
}

/// True with probability `p`, from one `u32` compared as `random::<bool>()` compares it (sign
/// bit): at p = 0.5 the draw is that coin's, so the default rooms stay the rooms of earlier runs.
fn chance(rng: &mut impl Rng, p: f32) -> bool {
    f64::from(rng.next_u32()) >= (1.0 - f64::from(p.clamp(0.0, 1.0))) * 4_294_967_296.0
}

/// A room drawn from `config` with `rng`; its name says which (`room-NAME`).
pub fn random_room(rng: &mut impl Rng, config: &RoomConfig, name: &str) -> Map {
    // Sizes to the decimetre, as a person would write them.
    let mut side = || (rng.random_range(config.size_m[0]..=config.size_m[1]) * 10.0).round() / 10.0;
    let size = [side(), side()];
    let (half, ceiling) = ([size[0] / 2.0, size[1] / 2.0], config.ceiling_m);
    let name = format!("room-{name}");
    let heights = [ceiling, config.altitude_m, config.spawn_clear_m];
    let mut room = Room::new(name, size, heights, Fit::Covers);
    let target = (size[0] * size[1] * rng.random_range(config.density[0]..=config.density[1]))
        .round() as usize;
    if chance(rng, config.corridor_prob) {
        for _ in 0..20 {
            if room.add(&random_corridor(rng, half, ceiling)) {
                break;
            }
        }
    }
    let draw = |rng: &mut _| random_shape(rng, half, ceiling, config.kind_weights);
    room.fill(rng, target, draw, |_| [MIN_GAP_M; 2]);
    room.map
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn rooms_are_valid_varied_and_reproducible() {
        let config = RoomConfig::default();
        let mut kinds = [0usize; 4];
        let mut corridors = 0;
        for seed in 0..50 {
            let room = random_room(&mut ChaCha8Rng::seed_from_u64(seed), &config, "t");
            room.validate().unwrap_or_else(|e| panic!("room {seed}: {e}"));
            let area = room.arena.size_x * room.arena.size_y;
            let n = room.obstacles.len() as f32;
            assert!(n >= 0.5 * config.density[0] * area, "room {seed}: only {n} obstacles");
            for o in &room.obstacles {
                let i = match o.shape {
                    ObstacleShape::Cylinder { .. } => 0,
                    ObstacleShape::Wall { .. } => 1,
                    ObstacleShape::Pillar { .. } => 2,
                    ObstacleShape::Person { .. } => 3,
                };
                kinds[i] += 1;
                // The spawn disc is clear.
                for prism in o.shape.prisms() {
                    assert!(
                        prism.footprint.signed_distance([0.0, 0.0]) >= config.spawn_clear_m - 1e-3
                    );
                }
            }
            let walls =
                room.obstacles.iter().filter(|o| matches!(o.shape, ObstacleShape::Wall { .. }));
            corridors += (walls.count() >= 2) as usize;
            let again = random_room(&mut ChaCha8Rng::seed_from_u64(seed), &config, "t");
            assert_eq!(room, again, "room {seed} is not reproducible");
        }
        assert!(kinds.iter().all(|&k| k >= 20), "every kind appears: {kinds:?}");
        assert!(corridors >= 10, "{corridors} rooms with two or more walls");
    }

    #[test]
    fn corridor_chance_is_the_old_coin_at_one_half_and_follows_the_setting() {
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(5), ChaCha8Rng::seed_from_u64(5));
        for _ in 0..1000 {
            assert_eq!(chance(&mut a, 0.5), b.random::<bool>());
        }
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        assert!((0..1000).all(|_| chance(&mut rng, 1.0)));
        assert!((0..1000).all(|_| !chance(&mut rng, 0.0)));
        let hits = (0..10_000).filter(|_| chance(&mut rng, 0.9)).count();
        assert!((8_800..9_200).contains(&hits), "{hits} of 10000 at p = 0.9");
        // Rooms with corridor_prob 1 all have their two corridor walls.
        let config = RoomConfig { corridor_prob: 1.0, ..RoomConfig::default() };
        let with_walls = (0..20)
            .filter(|&seed| {
                let room = random_room(&mut ChaCha8Rng::seed_from_u64(seed), &config, "t");
                let walls = room.obstacles.iter().filter(|o| {
                    matches!(o.shape, ObstacleShape::Wall { thickness, .. } if thickness == 0.15)
                });
                walls.count() >= 2
            })
            .count();
        assert!(with_walls >= 18, "{with_walls} of 20 rooms have a corridor");
    }

    #[test]
    fn kind_weights_set_the_mix_of_obstacles() {
        let people_only =
            RoomConfig { kind_weights: [0, 1, 0, 0], corridor_prob: 0.0, ..RoomConfig::default() };
        let room = random_room(&mut ChaCha8Rng::seed_from_u64(3), &people_only, "t");
        assert!(room.obstacles.len() >= 5);
        assert!(room.obstacles.iter().all(|o| matches!(o.shape, ObstacleShape::Person { .. })));
        let count = |weights, kind: fn(&ObstacleShape) -> bool| {
            let config = RoomConfig { kind_weights: weights, ..RoomConfig::default() };
            (0..20u64)
                .map(|seed| random_room(&mut ChaCha8Rng::seed_from_u64(seed), &config, "t"))
                .map(|room| room.obstacles.iter().filter(|o| kind(&o.shape)).count())
                .sum::<usize>()
        };
        let person = |s: &ObstacleShape| matches!(s, ObstacleShape::Person { .. });
        let default = count(RoomConfig::default().kind_weights, person);
        let more = count([20, 50, 15, 15], person);
        assert!(more as f32 > 1.5 * default as f32, "{more} people against {default}");
    }

    #[test]
    fn neighbours_keep_the_minimum_gap() {
        for seed in 0..10 {
            let room =
                random_room(&mut ChaCha8Rng::seed_from_u64(seed), &RoomConfig::default(), "t");
            // Measured on the exact footprints, between obstacles and from the boundary walls:
            // none touch.
            for g in super::super::rules::gaps(&room) {
                assert!(
                    g.gap >= MIN_GAP_M - 0.05,
                    "room {seed}, {} and {}: {:.2} m",
                    g.a,
                    g.b,
                    g.gap
                );
            }
        }
    }
}
