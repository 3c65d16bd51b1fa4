//! The in-memory map: what a map file describes once parsed and validated.
//!
//! Coordinates are the simulator's world frame: x east, y north (metres, the top-down plot's axes),
//! heights up from the floor. The arena is centred on the origin.

/// A validated map.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    /// Map name, for logs and plots.
    pub name: String,
    /// The room: floor, ceiling and boundary walls.
    pub arena: Arena,
    /// Where the vehicle starts and the altitude it flies at.
    pub spawn: Spawn,
    /// Obstacles, in file order.
    pub obstacles: Vec<Obstacle>,
}

/// The room the vehicle flies in: `[-size_x/2, size_x/2] × [-size_y/2, size_y/2]`, floor at 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arena {
    /// East–west extent, m (typically 20).
    pub size_x: f32,
    /// North–south extent, m (typically 20).
    pub size_y: f32,
    /// Ceiling height above the floor, m (typically 3).
    pub ceiling: f32,
}

/// Start pose and flight altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spawn {
    /// Start position on the floor `[x, y]`, m. Episodes start here.
    pub position: [f32; 2],
    /// Flight altitude above the floor, m (typically 1.5).
    pub altitude: f32,
    /// Start yaw, rad, counter-clockwise from east; `None` = random per episode.
    pub yaw: Option<f32>,
}

/// One obstacle.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Unique name, reported in collisions ("pillar-3", or what the file says).
    pub name: String,
    /// Geometry.
    pub shape: ObstacleShape,
    /// 1-based line of the map file where it is defined (0 when built in code).
    pub line: usize,
}

/// The kinds of obstacle the paper trains on. All stand on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObstacleShape {
    /// An upright cylinder (a column, a bin, a tree trunk).
    Cylinder {
        /// Axis position `[x, y]`, m.
        center: [f32; 2],
        /// Radius, m.
        radius: f32,
        /// Height, m (the ceiling when the file leaves it out).
        height: f32,
    },
    /// A straight wall segment of some thickness.
    Wall {
        /// One end of the centre line `[x, y]`, m.
        from: [f32; 2],
        /// Other end of the centre line `[x, y]`, m.
        to: [f32; 2],
        /// Thickness, m (typically 0.2).
        thickness: f32,
        /// Height, m (the ceiling when the file leaves it out).
        height: f32,
    },
    /// A rectangular pillar, possibly rotated.
    Pillar {
        /// Centre `[x, y]`, m.
        center: [f32; 2],
        /// Full size `[along x, along y]` before rotation, m.
        size: [f32; 2],
        /// Rotation about the vertical, rad, counter-clockwise.
        yaw: f32,
        /// Height, m (the ceiling when the file leaves it out).
        height: f32,
    },
    /// A standing person: a 0.5 m wide body up to the shoulders and a head, 1.7 m tall by default.
    Person {
        /// Where they stand `[x, y]`, m.
        position: [f32; 2],
        /// Height, m (typically 1.7).
        height: f32,
    },
}
