//! Map files: the TOML format, its parser and validator, and the in-memory map; random rooms for
//! training ([`generate`]).

pub mod generate;
pub mod model;
pub mod parse;
pub mod prism;
pub mod validate;

pub use model::{Arena, Map, Obstacle, ObstacleShape, Spawn};
pub use parse::{Location, MapError, MapErrorKind};
pub use prism::{Footprint, Prism};
