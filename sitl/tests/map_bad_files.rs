//! Every kind of broken map file gets an error naming the file, the line (and column) and what is
//! wrong. One fixture per kind in tests/fixtures/bad_maps/.

use std::path::{Path, PathBuf};

use sitl::map::{Map, MapErrorKind};

fn fixture(name: &str) -> PathBuf {
    Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("tests/fixtures/bad_maps")
        .join(name)
}

/// Loads `name`, expects an error at `line:column` (or the whole file when `None`) with exactly
/// `message`, and returns the error's kind for further checks.
fn expect_error(name: &str, at: Option<(usize, usize)>, message: &str) -> MapErrorKind {
    let path = fixture(name);
    let err = Map::load(&path).expect_err(name);
    let location = match at {
        Some((line, column)) => format!("{}:{line}:{column}", path.display()),
        None => path.display().to_string(),
    };
    assert_eq!(err.to_string(), format!("{location}: {message}"), "fixture {name}");
    assert_eq!(err.location.file, path);
    assert_eq!(err.location.line, at.map(|(line, _)| line as u32));
    err.kind
}

#[test]
fn syntax_error() {
    let kind = expect_error(
        "syntax.toml",
        Some((5, 1)),
        "TOML syntax error: missing comma between array elements, expected `,`",
    );
    assert!(matches!(kind, MapErrorKind::Syntax(_)));
}

#[test]
fn unknown_key_in_a_table() {
    let kind = expect_error(
        "unknown_key.toml",
        Some((11, 1)),
        "unknown key \"heading\" in [spawn] (allowed: position, altitude, yaw_deg)",
    );
    assert!(matches!(kind, MapErrorKind::UnknownKey { .. }));
}

#[test]
fn unknown_key_depends_on_the_obstacle_kind() {
    // "radius" is fine on the cylinder above it, not on a wall.
    let kind = expect_error(
        "unknown_key_obstacle.toml",
        Some((21, 1)),
        "unknown key \"radius\" in wall \"wall-1\" (allowed: kind, name, from, to, thickness, height)",
    );
    assert!(matches!(kind, MapErrorKind::UnknownKey { .. }));
}

#[test]
fn unknown_obstacle_kind() {
    let kind = expect_error(
        "unknown_kind.toml",
        Some((17, 8)),
        "unknown obstacle kind \"box\" (expected cylinder, wall, pillar or person)",
    );
    assert!(matches!(kind, MapErrorKind::UnknownKind(k) if k == "box"));
}

#[test]
fn missing_key_points_at_the_obstacle_header() {
    let kind = expect_error(
        "missing_key.toml",
        Some((11, 1)),
        "missing key \"radius\" in cylinder \"cylinder-1\"",
    );
    assert!(matches!(kind, MapErrorKind::MissingKey { .. }));
}

#[test]
fn missing_table_names_the_file() {
    let kind = expect_error("missing_table.toml", None, "missing key \"spawn\" in the top level");
    assert!(matches!(kind, MapErrorKind::MissingKey { .. }));
}

#[test]
fn string_where_a_number_goes() {
    let kind = expect_error(
        "wrong_type.toml",
        Some((14, 10)),
        "\"radius\" must be a number, found string \"0.4\"",
    );
    assert!(matches!(kind, MapErrorKind::WrongType { .. }));
}

#[test]
fn nan_is_rejected() {
    let kind = expect_error("nan.toml", Some((14, 10)), "\"radius\" = nan: NaN is not allowed");
    assert!(matches!(kind, MapErrorKind::BadNumber { .. }));
}

#[test]
fn infinity_is_rejected() {
    let kind = expect_error("infinite.toml", Some((4, 9)), "\"size\" = inf: must be finite");
    assert!(matches!(kind, MapErrorKind::BadNumber { .. }));
}

#[test]
fn sizes_must_be_positive() {
    let kind = expect_error(
        "not_positive.toml",
        Some((20, 13)),
        "\"thickness\" = 0.0: must be greater than 0",
    );
    assert!(matches!(kind, MapErrorKind::BadNumber { .. }));
}

#[test]
fn obstacle_outside_the_arena() {
    // The third pillar, 0.8 m wide at x = 10, reaches 0.4 m past the east wall.
    let kind = expect_error(
        "outside_arena.toml",
        Some((22, 1)),
        "obstacle \"pillar-3\" extends outside the arena (x reaches 10.40 m, the arena ends at 10.00 m)",
    );
    assert!(matches!(kind, MapErrorKind::OutsideArena { axis: 'x', .. }));
}

#[test]
fn obstacle_above_the_ceiling() {
    let kind = expect_error(
        "above_ceiling.toml",
        Some((19, 10)),
        "obstacle \"person-1\" is 3.50 m tall, above the 3.00 m ceiling",
    );
    assert!(matches!(kind, MapErrorKind::AboveCeiling { .. }));
}

#[test]
fn spawn_outside_the_arena() {
    let kind = expect_error(
        "spawn_outside.toml",
        Some((8, 12)),
        "spawn point (12.00, 0.00) is outside the arena (x within ±10.00 m, y within ±10.00 m)",
    );
    assert!(matches!(kind, MapErrorKind::SpawnOutside { .. }));
}

#[test]
fn spawn_inside_an_obstacle() {
    let kind = expect_error(
        "spawn_in_obstacle.toml",
        Some((8, 12)),
        "spawn point (0.00, 0.00) is inside obstacle \"desk\" (it must be at least 0.5 m clear)",
    );
    assert!(matches!(kind, MapErrorKind::SpawnBlocked { distance, .. } if distance < 0.0));
}

#[test]
fn spawn_too_close_to_an_obstacle() {
    // A person's body is 0.25 m in radius: 0.6 m away leaves 0.35 m.
    let kind = expect_error(
        "spawn_near_obstacle.toml",
        Some((8, 12)),
        "spawn point (0.00, 0.00) is only 0.35 m from obstacle \"person-1\" (it must be at least 0.5 m clear)",
    );
    assert!(matches!(kind, MapErrorKind::SpawnBlocked { distance, .. } if distance > 0.0));
}

#[test]
fn spawn_altitude_too_close_to_the_ceiling() {
    let kind = expect_error(
        "spawn_altitude.toml",
        Some((9, 12)),
        "spawn altitude 2.80 m is outside 0.50..2.50 m (0.5 m clear of floor and ceiling)",
    );
    assert!(matches!(kind, MapErrorKind::SpawnAltitude { .. }));
}

#[test]
fn duplicate_names() {
    let kind = expect_error(
        "duplicate_name.toml",
        Some((19, 8)),
        "duplicate obstacle name \"bin\" (first used on line 11)",
    );
    assert!(matches!(kind, MapErrorKind::DuplicateName { first_line: 11, .. }));
}

#[test]
fn zero_length_wall() {
    let kind = expect_error(
        "zero_length_wall.toml",
        Some((14, 6)),
        "wall \"wall-1\" has zero length (\"from\" and \"to\" are the same point)",
    );
    assert!(matches!(kind, MapErrorKind::ZeroLengthWall { .. }));
}

#[test]
fn not_utf8() {
    // The Latin-1 é of "café" on line 8, column 6.
    let kind =
        expect_error("not_utf8.toml", Some((8, 6)), "not UTF-8 text (TOML files must be UTF-8)");
    assert!(matches!(kind, MapErrorKind::NotUtf8));
}

#[test]
fn file_that_does_not_exist() {
    let path = fixture("no_such_map.toml");
    let err = Map::load(&path).expect_err("missing file");
    assert!(matches!(err.kind, MapErrorKind::Io(_)));
    let text = err.to_string();
    assert!(text.starts_with(&format!("{}: cannot read the map file: ", path.display())), "{text}");
}
