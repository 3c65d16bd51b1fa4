//! Map files: the TOML format, its parser and validator, and the in-memory map.

pub mod model;
pub mod prism;

pub use model::{Arena, Map, Obstacle, ObstacleShape, Spawn};
pub use prism::{Footprint, Prism};
