//! The validation suite, maps/validation/: eight rooms of each layout family
//! (`sitl::map::families`), written once by `sitl gen-suite` and kept fixed. Every file loads, is
//! named after itself, and follows the design rules the shipped maps follow (`sitl::map::rules`):
//! gaps closed or at least 1.2 m, 1.5 m free around the spawn at the centre, and a way on for ever
//! from the spawn facing any direction.

use std::path::{Path, PathBuf};

use sitl::map::families::{ALTITUDE_M, CEILING_M, Family};
use sitl::map::{Map, rules};

const PER_FAMILY: usize = 8;

fn suite_dir() -> PathBuf {
    Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../maps/validation")
}

/// Every room of `family`: loads, is named after its file, and follows the rules.
fn check_family(family: Family) {
    for k in 1..=PER_FAMILY {
        let name = format!("{}-{k}", family.name());
        let path = suite_dir().join(format!("{name}.toml"));
        let map = Map::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(map.name, name);
        assert_eq!(map.spawn.position, [0.0, 0.0], "{name}");
        assert_eq!(map.spawn.yaw, None, "{name}: a random heading per trial");
        assert_eq!((map.spawn.altitude, map.arena.ceiling), (ALTITUDE_M, CEILING_M), "{name}");
        let report = rules::check(&map);
        assert!(report.problems().is_empty(), "{name}: {:?}", report.problems());
    }
}

#[test]
fn the_suite_is_every_family_and_nothing_else() {
    let mut files: Vec<String> = std::fs::read_dir(suite_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".toml"))
        .collect();
    files.sort();
    let mut expected: Vec<String> = Family::ALL
        .iter()
        .flat_map(|f| (1..=PER_FAMILY).map(move |k| format!("{}-{k}.toml", f.name())))
        .collect();
    expected.sort();
    assert_eq!(files, expected);
}

#[test]
fn every_room_follows_the_rules() {
    // A family a thread: the viability check takes about half a second a room.
    std::thread::scope(|s| {
        for family in Family::ALL {
            s.spawn(move || check_family(family));
        }
    });
}
