//! What can be wrong with a map file: [`MapError`] (where) and [`MapErrorKind`] (what), shared by
//! the parser and the validator, which both build them.

use std::fmt;
use std::path::PathBuf;

/// Least distance from the spawn point to any obstacle or boundary wall, m. Here rather than in
/// [`super::validate`], which checks it, because [`MapErrorKind::SpawnBlocked`]'s message names it.
pub const SPAWN_CLEARANCE: f32 = 0.5;

/// Where in a map file a problem is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The map file, as the caller named it.
    pub file: PathBuf,
    /// 1-based line; `None` for problems with the file as a whole (cannot read it, missing table).
    pub line: Option<u32>,
    /// 1-based column in characters, when the problem is a particular key or value.
    pub column: Option<u32>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        Ok(())
    }
}

/// A map file that cannot be used. Displays as `FILE:LINE:COLUMN: what is wrong`.
#[derive(Debug, thiserror::Error)]
#[error("{location}: {kind}")]
pub struct MapError {
    /// File, line and column.
    pub location: Location,
    /// What is wrong.
    pub kind: MapErrorKind,
}

/// What is wrong with a map file.
#[derive(Debug, thiserror::Error)]
pub enum MapErrorKind {
    /// The file could not be read (missing, a directory, no permission).
    #[error("cannot read the map file: {0}")]
    Io(#[source] std::io::Error),
    /// The file holds bytes that are not UTF-8 (TOML is UTF-8 text).
    #[error("not UTF-8 text (TOML files must be UTF-8)")]
    NotUtf8,
    /// The text is not valid TOML.
    #[error("TOML syntax error: {0}")]
    Syntax(String),
    /// A key the format does not have here (a `radius` on a wall, a typo).
    #[error("unknown key \"{key}\" in {table} (allowed: {})", allowed.join(", "))]
    UnknownKey {
        /// The key as written.
        key: String,
        /// Where it appeared, e.g. `[spawn]` or `wall "wall-1"`.
        table: String,
        /// The keys allowed there.
        allowed: &'static [&'static str],
    },
    /// An obstacle `kind` the format does not have.
    #[error("unknown obstacle kind \"{0}\" (expected cylinder, wall, pillar or person)")]
    UnknownKind(String),
    /// A required key is absent.
    #[error("missing key \"{key}\" in {table}")]
    MissingKey {
        /// The key that is needed.
        key: String,
        /// Where it is needed, e.g. `[arena]` or `cylinder "cylinder-2"`.
        table: String,
    },
    /// A value of the wrong type (a string where a number goes, a number where a pair goes).
    #[error("\"{key}\" must be {expected}, found {found}")]
    WrongType {
        /// The key whose value is wrong.
        key: String,
        /// What the format wants there.
        expected: &'static str,
        /// What the file has, as written (shortened).
        found: String,
    },
    /// A number that is not acceptable: NaN, infinite, too large, or not positive where a size goes.
    #[error("\"{key}\" = {value}: {problem}")]
    BadNumber {
        /// The key whose value is wrong.
        key: String,
        /// The value as written.
        value: String,
        /// Why it is rejected.
        problem: &'static str,
    },
    /// A string that must not be empty is.
    #[error("\"{key}\" must not be empty")]
    Empty {
        /// The key.
        key: String,
    },
    /// A wall whose two ends are the same point.
    #[error("wall \"{name}\" has zero length (\"from\" and \"to\" are the same point)")]
    ZeroLengthWall {
        /// The wall's name.
        name: String,
    },
    /// Part of an obstacle lies outside the arena's boundary walls.
    #[error(
        "obstacle \"{name}\" extends outside the arena ({axis} reaches {reach:.2} m, the arena ends at {limit:.2} m)"
    )]
    OutsideArena {
        /// The obstacle's name.
        name: String,
        /// `'x'` or `'y'`.
        axis: char,
        /// How far the obstacle reaches along that axis, m.
        reach: f32,
        /// Where the arena ends on that side, m.
        limit: f32,
    },
    /// An obstacle taller than the room.
    #[error("obstacle \"{name}\" is {height:.2} m tall, above the {ceiling:.2} m ceiling")]
    AboveCeiling {
        /// The obstacle's name.
        name: String,
        /// Its height, m.
        height: f32,
        /// The ceiling, m.
        ceiling: f32,
    },
    /// Two obstacles share a name (collisions are reported by name).
    #[error("duplicate obstacle name \"{name}\" (first used on line {first_line})")]
    DuplicateName {
        /// The name.
        name: String,
        /// Line of the first obstacle that has it.
        first_line: usize,
    },
    /// The spawn point is not inside the arena.
    #[error(
        "spawn point ({:.2}, {:.2}) is outside the arena (x within ±{:.2} m, y within ±{:.2} m)",
        position[0], position[1], half[0], half[1]
    )]
    SpawnOutside {
        /// Spawn `[x, y]`, m.
        position: [f32; 2],
        /// Arena half-sizes `[x, y]`, m.
        half: [f32; 2],
    },
    /// The spawn point is inside an obstacle, or closer to one than [`SPAWN_CLEARANCE`].
    #[error(
        "spawn point ({:.2}, {:.2}) is {} obstacle \"{name}\" (it must be at least {:.1} m clear)",
        position[0], position[1], describe_distance(*distance), SPAWN_CLEARANCE
    )]
    SpawnBlocked {
        /// Spawn `[x, y]`, m.
        position: [f32; 2],
        /// The obstacle (or boundary wall, named `boundary-north` etc.).
        name: String,
        /// Signed distance from the spawn to it, m (negative = inside).
        distance: f32,
    },
    /// The flight altitude leaves too little room to the floor or the ceiling.
    #[error(
        "spawn altitude {altitude:.2} m is outside {min:.2}..{max:.2} m (0.5 m clear of floor and ceiling)"
    )]
    SpawnAltitude {
        /// Altitude, m.
        altitude: f32,
        /// Lowest allowed, m.
        min: f32,
        /// Highest allowed, m.
        max: f32,
    },
}

fn describe_distance(distance: f32) -> String {
    if distance < 0.0 { "inside".to_string() } else { format!("only {distance:.2} m from") }
}
