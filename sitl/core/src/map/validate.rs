//! The rules a parsed map must follow, checked on the geometry of [`super::prism`].

use std::collections::HashMap;

use super::error::MapErrorKind;
pub use super::error::SPAWN_CLEARANCE;
use super::model::{Map, ObstacleShape};

/// Least room between the flight altitude and the floor or the ceiling, m.
pub const ALTITUDE_MARGIN: f32 = 0.5;

/// How far an obstacle may poke past the arena or the ceiling, m: rounding in the geometry (a wall
/// ending exactly on the boundary), not a real overlap.
const TOLERANCE: f32 = 1e-3;

/// Names of the boundary walls, in the order of [`super::model::Arena::boundary_prisms`].
pub const BOUNDARY_NAMES: [&str; 4] =
    ["boundary-north", "boundary-south", "boundary-east", "boundary-west"];

/// Which part of the file a violation is about, so the parser can point at its line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Culprit {
    /// `[spawn] position`.
    SpawnPosition,
    /// `[spawn] altitude`.
    SpawnAltitude,
    /// The obstacle at this index, at this key.
    Obstacle { index: usize, key: ObstacleKey },
}

/// Which line of an obstacle a violation points at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ObstacleKey {
    /// The `[[obstacle]]` header.
    Header,
    /// `height` (the header when the height is the default).
    Height,
    /// `name` (the header when the name is the default).
    Name,
}

/// The first rule `map` breaks, in file order: each obstacle inside the arena and under the
/// ceiling, unique names, then the spawn point's altitude, position and clearance.
pub(crate) fn check(map: &Map) -> Result<(), (Culprit, MapErrorKind)> {
    let arena = &map.arena;
    let (hx, hy) = (arena.size_x / 2.0, arena.size_y / 2.0);
    let mut first_line: HashMap<&str, usize> = HashMap::new();
    for (index, obstacle) in map.obstacles.iter().enumerate() {
        let at = |key| Culprit::Obstacle { index, key };
        let wall_zero_length =
            matches!(obstacle.shape, ObstacleShape::Wall { from, to, .. } if from == to);
        if wall_zero_length {
            let kind = MapErrorKind::ZeroLengthWall { name: obstacle.name.clone() };
            return Err((at(ObstacleKey::Header), kind));
        }
        for prism in obstacle.shape.prisms() {
            let [min_x, min_y, max_x, max_y] = prism.footprint.bounds();
            let outside = |axis, reach, limit| {
                let name = obstacle.name.clone();
                Err((
                    at(ObstacleKey::Header),
                    MapErrorKind::OutsideArena { name, axis, reach, limit },
                ))
            };
            // The checks are written so that NaN (impossible from a file) counts as outside.
            if max_x > hx + TOLERANCE || max_x.is_nan() {
                return outside('x', max_x, hx);
            }
            if min_x < -hx - TOLERANCE || min_x.is_nan() {
                return outside('x', min_x, -hx);
            }
            if max_y > hy + TOLERANCE || max_y.is_nan() {
                return outside('y', max_y, hy);
            }
            if min_y < -hy - TOLERANCE || min_y.is_nan() {
                return outside('y', min_y, -hy);
            }
        }
        let height = match obstacle.shape {
            ObstacleShape::Cylinder { height, .. }
            | ObstacleShape::Wall { height, .. }
            | ObstacleShape::Pillar { height, .. }
            | ObstacleShape::Person { height, .. } => height,
        };
        if height > arena.ceiling + TOLERANCE || height.is_nan() {
            let kind = MapErrorKind::AboveCeiling {
                name: obstacle.name.clone(),
                height,
                ceiling: arena.ceiling,
            };
            return Err((at(ObstacleKey::Height), kind));
        }
        if let Some(&first_line) = first_line.get(obstacle.name.as_str()) {
            let kind = MapErrorKind::DuplicateName { name: obstacle.name.clone(), first_line };
            return Err((at(ObstacleKey::Name), kind));
        }
        first_line.insert(&obstacle.name, obstacle.line);
    }

    let spawn = &map.spawn;
    let (min_alt, max_alt) = (ALTITUDE_MARGIN, arena.ceiling - ALTITUDE_MARGIN);
    if !(min_alt..=max_alt).contains(&spawn.altitude) {
        let kind =
            MapErrorKind::SpawnAltitude { altitude: spawn.altitude, min: min_alt, max: max_alt };
        return Err((Culprit::SpawnAltitude, kind));
    }
    let [x, y] = spawn.position;
    if x.abs() >= hx || y.abs() >= hy || x.is_nan() || y.is_nan() {
        let kind = MapErrorKind::SpawnOutside { position: spawn.position, half: [hx, hy] };
        return Err((Culprit::SpawnPosition, kind));
    }
    if let Some((name, distance)) = nearest_obstacle(map, spawn.position)
        && distance < SPAWN_CLEARANCE
    {
        let kind = MapErrorKind::SpawnBlocked {
            position: spawn.position,
            name: name.to_string(),
            distance,
        };
        return Err((Culprit::SpawnPosition, kind));
    }
    Ok(())
}

/// The obstacle or boundary wall nearest to `p` seen from above, and the signed distance to it, m
/// (negative inside). Every prism counts, whatever its height.
pub fn nearest_obstacle(map: &Map, p: [f32; 2]) -> Option<(&str, f32)> {
    let boundary = map
        .arena
        .boundary_prisms()
        .into_iter()
        .zip(BOUNDARY_NAMES)
        .map(|(prism, name)| (name, prism.footprint.signed_distance(p)));
    let obstacles = map.obstacles.iter().flat_map(|o| {
        o.shape
            .prisms()
            .into_iter()
            .map(move |prism| (o.name.as_str(), prism.footprint.signed_distance(p)))
    });
    boundary.chain(obstacles).min_by(|a, b| a.1.total_cmp(&b.1))
}
