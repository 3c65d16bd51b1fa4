//! What several simulator tests share: a small room with one obstacle.

use std::sync::Arc;

use sitl::map::{Arena, Map, Obstacle, ObstacleShape, Spawn};
use sitl::world::World;

/// A 10×10 m room, 3 m ceiling, spawn at the centre at 1.5 m, holding one obstacle.
pub fn one_obstacle_room(map_name: &str, obstacle_name: &str, shape: ObstacleShape) -> Arc<World> {
    Arc::new(World::from_map(Map {
        name: map_name.into(),
        arena: Arena { size_x: 10.0, size_y: 10.0, ceiling: 3.0 },
        spawn: Spawn { position: [0.0, 0.0], altitude: 1.5, yaw: None },
        obstacles: vec![Obstacle { name: obstacle_name.into(), shape, line: 0 }],
    }))
}
