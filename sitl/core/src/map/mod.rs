//! Map files: the TOML format, its parser, validator, errors and writer, and the in-memory map;
//! random rooms for training ([`generate`]), the validation suite's layout families
//! ([`families`]), and the design rules that keep a room flyable ([`rules`]).

mod error;
pub mod families;
pub mod generate;
mod layout;
pub mod model;
pub mod parse;
pub mod prism;
pub mod rules;
pub mod validate;
mod write;

pub use error::{Location, MapError, MapErrorKind};
pub use model::{Arena, Map, Obstacle, ObstacleShape, Spawn};
pub use prism::{Footprint, Prism};
