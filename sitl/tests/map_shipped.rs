//! The four shipped maps load, and are built for a policy that cannot stop or reverse: it always
//! flies forward at 0.4 or 0.8 m/s, turns at most 0.5 rad/s (a 0.8 m turning radius at 0.4 m/s)
//! and is 0.3 m in radius. So gaps between obstacles are either closed or at least 1.2 m, the
//! spawn has 1.5 m of free space around it, and from the spawn, facing any direction, the vehicle
//! can keep flying forever (a viability check on a grid of positions and headings): the rules of
//! `sitl::map::rules`, which the validation suite (`map_validation.rs`) follows too.

use std::path::{Path, PathBuf};

use sitl::map::validate::nearest_obstacle;
use sitl::map::{Map, ObstacleShape, rules};

const MAPS: [&str; 4] = ["train", "map_a", "map_b", "map_c"];
const SPAWN_FREE_RADIUS: f32 = rules::MIN_SPAWN_CLEARANCE_M;

fn map_path(name: &str) -> PathBuf {
    Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../maps")
        .join(format!("{name}.toml"))
}

fn load(name: &str) -> Map {
    Map::load(&map_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn all_maps_load_with_their_names() {
    for name in MAPS {
        let map = load(name);
        assert_eq!(map.name, name);
        assert!(!map.obstacles.is_empty());
        assert_eq!(map.arena.ceiling, 3.0);
        assert_eq!(map.spawn.altitude, 1.5);
        assert!(map.validate().is_ok());
    }
}

#[test]
fn train_has_every_kind_and_a_clear_centre() {
    let map = load("train");
    let count =
        |f: fn(&ObstacleShape) -> bool| map.obstacles.iter().filter(|o| f(&o.shape)).count();
    assert!(count(|s| matches!(s, ObstacleShape::Cylinder { .. })) >= 3);
    assert!(count(|s| matches!(s, ObstacleShape::Wall { .. })) >= 3);
    assert!(count(|s| matches!(s, ObstacleShape::Pillar { .. })) >= 3);
    assert!(count(|s| matches!(s, ObstacleShape::Person { .. })) >= 3);
    assert!(map.arena.size_x >= 20.0 && map.arena.size_y >= 20.0);
    assert_eq!(map.spawn.position, [0.0, 0.0]);
    let (_, free) = nearest_obstacle(&map, [0.0, 0.0]).unwrap();
    assert!(free >= 2.0, "free radius at the centre {free:.2} m");
}

#[test]
fn maps_rise_in_clutter() {
    let counts: Vec<usize> =
        ["map_a", "map_b", "map_c"].iter().map(|n| load(n).obstacles.len()).collect();
    assert!(counts[0] < counts[1] && counts[1] <= counts[2], "{counts:?}");
}

#[test]
fn spawns_have_room_to_turn() {
    for name in MAPS {
        let map = load(name);
        let (nearest, free) = nearest_obstacle(&map, map.spawn.position).unwrap();
        assert!(free >= SPAWN_FREE_RADIUS, "{name}: spawn {free:.2} m from {nearest}");
    }
}

#[test]
fn gaps_are_closed_or_wide_enough_to_fly_through() {
    for name in MAPS {
        let map = load(name);
        // Joined (touching or overlapping) is fine; a slit the body cannot pass is not.
        let slots = rules::slots(&map);
        assert!(slots.is_empty(), "{name}: {slots:?}");
        let report = rules::check(&map);
        println!("{name}: narrowest gap {:.2} m", report.narrowest_m);
    }
}

/// The shipped maps lose less to corners than generated rooms may ([`rules::MIN_OPEN_SHARE`]).
const MIN_OPEN_SHARE: f32 = 0.97;

#[test]
fn the_vehicle_can_fly_forever_from_the_spawn_in_any_direction() {
    for name in MAPS {
        let map = load(name);
        let report = rules::check(&map);
        let viability = &report.viability;
        let (share, open_share) = (viability.share(), viability.open_share());
        let stuck = &report.stuck_at_spawn;
        assert!(stuck.is_empty(), "{name}: no way on from the spawn facing heading bins {stuck:?}");
        // Share of free space, and of free positions at least a turning circle from anything,
        // from which there is a way on. Pockets and dead ends show up as losses in the second.
        println!(
            "{name}: {}×{} cells, viable {:.1}% of free states, {:.1}% of open cells in every direction",
            viability.cells[0],
            viability.cells[1],
            share * 100.0,
            open_share * 100.0
        );
        assert!(report.problems().is_empty(), "{name}: {:?}", report.problems());
        assert!(
            open_share > MIN_OPEN_SHARE,
            "{name}: {:.1}% of open cells viable in every direction",
            open_share * 100.0
        );
        dump_pgm(name, viability);
    }
}

/// With DEPTHNAV_VIABILITY_DIR set, writes a picture per map: black = obstacle, grey level = share
/// of headings with a way on (white = all). For designing maps.
fn dump_pgm(name: &str, viability: &rules::Viability) {
    let Some(dir) = std::env::var_os("DEPTHNAV_VIABILITY_DIR") else { return };
    std::fs::write(Path::new(&dir).join(format!("{name}_viability.pgm")), viability.to_pgm())
        .unwrap();
}
