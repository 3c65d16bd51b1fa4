//! The four shipped maps load, and are built for a policy that cannot stop or reverse: it always
//! flies forward at 0.4 or 0.8 m/s, turns at most 0.5 rad/s (a 0.8 m turning radius at 0.4 m/s)
//! and is 0.3 m in radius. So gaps between obstacles are either closed or at least 1.2 m, the
//! spawn has 1.5 m of free space around it, and from the spawn, facing any direction, the vehicle
//! can keep flying forever (a viability check on a grid of positions and headings).

use std::path::{Path, PathBuf};

use sitl::map::validate::nearest_obstacle;
use sitl::map::{Footprint, Map, ObstacleShape, Prism};

const MAPS: [&str; 4] = ["train", "map_a", "map_b", "map_c"];
const BODY_RADIUS: f32 = 0.3;
const MIN_GAP: f32 = 1.2;
const SPAWN_FREE_RADIUS: f32 = 1.5;

fn map_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps").join(format!("{name}.toml"))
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

/// Every prism seen from above, with its obstacle's name; boundary walls included.
fn footprints(map: &Map) -> Vec<(String, Prism)> {
    let mut all: Vec<(String, Prism)> = ["north", "south", "east", "west"]
        .iter()
        .zip(map.arena.boundary_prisms())
        .map(|(side, p)| (format!("boundary-{side}"), p))
        .collect();
    for o in &map.obstacles {
        all.extend(o.shape.prisms().into_iter().take(1).map(|p| (o.name.clone(), p)));
    }
    all
}

/// Points along a footprint's outline, about 1 cm apart.
fn outline(f: &Footprint) -> Vec<[f32; 2]> {
    match *f {
        Footprint::Circle { center, radius } => {
            let n = ((std::f32::consts::TAU * radius / 0.01) as usize).max(16);
            (0..n)
                .map(|i| {
                    let a = i as f32 / n as f32 * std::f32::consts::TAU;
                    [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
                })
                .collect()
        }
        Footprint::Rect { center, half, yaw } => {
            let (s, c) = yaw.sin_cos();
            let corners = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [1.0, 1.0]].map(
                |[sx, sy]: [f32; 2]| {
                    let (lx, ly) = (sx * half[0], sy * half[1]);
                    [center[0] + c * lx - s * ly, center[1] + s * lx + c * ly]
                },
            );
            let mut points = Vec::new();
            for pair in corners.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                let n = (((b[0] - a[0]).hypot(b[1] - a[1]) / 0.01) as usize).max(1);
                for i in 0..n {
                    let t = i as f32 / n as f32;
                    points.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                }
            }
            points
        }
    }
}

#[test]
fn gaps_are_closed_or_wide_enough_to_fly_through() {
    for name in MAPS {
        let map = load(name);
        let all = footprints(&map);
        let mut narrowest = f32::INFINITY;
        for (i, (name_a, a)) in all.iter().enumerate() {
            let points = outline(&a.footprint);
            for (name_b, b) in &all[i + 1..] {
                let gap = points
                    .iter()
                    .map(|&p| b.footprint.signed_distance(p))
                    .fold(f32::INFINITY, f32::min);
                // Joined (touching or overlapping) is fine; a slit the body cannot pass is not.
                assert!(
                    gap <= 0.01 || gap >= MIN_GAP - 0.01,
                    "{name}: {name_a} and {name_b} are {gap:.2} m apart"
                );
                if gap > 0.01 {
                    narrowest = narrowest.min(gap);
                }
            }
        }
        println!("{name}: narrowest gap {narrowest:.2} m");
    }
}

/// Grid cell, m.
const CELL: f32 = 0.1;
/// Heading bins; with `STEP_S` a full-rate turn moves exactly 3 bins.
const HEADINGS: usize = 36;
const TURN_RATE: f32 = 0.5;
const SPEED: f32 = 0.4;
const STEP_S: f32 = 3.0 * (std::f32::consts::TAU / HEADINGS as f32) / TURN_RATE;
/// Extra clearance on top of the body radius, m: covers the grid's rounding of positions.
const MARGIN: f32 = 0.1;

/// States (cell, heading) from which some sequence of slow left / straight / right moves flies
/// forever without coming within body radius + margin of anything. Returns the grid's size, the
/// viability of each state, and whether each cell is free at all.
fn viable_states(map: &Map) -> (usize, usize, Vec<bool>, Vec<bool>) {
    let (nx, ny) =
        ((map.arena.size_x / CELL).round() as usize, (map.arena.size_y / CELL).round() as usize);
    let centre = |ix: usize, iy: usize| {
        [
            -map.arena.size_x / 2.0 + (ix as f32 + 0.5) * CELL,
            -map.arena.size_y / 2.0 + (iy as f32 + 0.5) * CELL,
        ]
    };
    let mut free = vec![false; nx * ny];
    for iy in 0..ny {
        for ix in 0..nx {
            let (_, d) = nearest_obstacle(map, centre(ix, iy)).unwrap();
            free[iy * nx + ix] = d >= BODY_RADIUS + MARGIN;
        }
    }
    let cell_of = |p: [f32; 2]| -> Option<usize> {
        let fx = (p[0] + map.arena.size_x / 2.0) / CELL;
        let fy = (p[1] + map.arena.size_y / 2.0) / CELL;
        if fx < 0.0 || fy < 0.0 || fx >= nx as f32 || fy >= ny as f32 {
            return None;
        }
        Some(fy as usize * nx + fx as usize)
    };
    const NONE: u32 = u32::MAX;
    let turns = [TURN_RATE, 0.0, -TURN_RATE];
    let mut successors = vec![NONE; nx * ny * HEADINGS * 3];
    for iy in 0..ny {
        for ix in 0..nx {
            if !free[iy * nx + ix] {
                continue;
            }
            let p0 = centre(ix, iy);
            for h in 0..HEADINGS {
                let yaw0 = h as f32 / HEADINGS as f32 * std::f32::consts::TAU;
                'action: for (a, &w) in turns.iter().enumerate() {
                    let mut end = None;
                    for k in 1..=8 {
                        let t = STEP_S * k as f32 / 8.0;
                        let p = if w == 0.0 {
                            [p0[0] + SPEED * t * yaw0.cos(), p0[1] + SPEED * t * yaw0.sin()]
                        } else {
                            let r = SPEED / w;
                            let yaw = yaw0 + w * t;
                            [
                                p0[0] + r * (yaw.sin() - yaw0.sin()),
                                p0[1] - r * (yaw.cos() - yaw0.cos()),
                            ]
                        };
                        match cell_of(p) {
                            Some(c) if free[c] => end = Some(c),
                            _ => continue 'action,
                        }
                    }
                    let dh = [3, 0, HEADINGS - 3][a];
                    let state = end.unwrap() * HEADINGS + (h + dh) % HEADINGS;
                    successors[((iy * nx + ix) * HEADINGS + h) * 3 + a] = state as u32;
                }
            }
        }
    }
    let mut viable: Vec<bool> = (0..nx * ny * HEADINGS).map(|s| free[s / HEADINGS]).collect();
    loop {
        let mut changed = false;
        for s in 0..viable.len() {
            if viable[s]
                && !successors[s * 3..s * 3 + 3].iter().any(|&n| n != NONE && viable[n as usize])
            {
                viable[s] = false;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    (nx, ny, viable, free)
}

#[test]
fn the_vehicle_can_fly_forever_from_the_spawn_in_any_direction() {
    for name in MAPS {
        let map = load(name);
        let (nx, ny, viable, free) = viable_states(&map);
        let fx = ((map.spawn.position[0] + map.arena.size_x / 2.0) / CELL) as usize;
        let fy = ((map.spawn.position[1] + map.arena.size_y / 2.0) / CELL) as usize;
        let spawn = fy * nx + fx;
        let stuck: Vec<usize> = (0..HEADINGS).filter(|h| !viable[spawn * HEADINGS + h]).collect();
        assert!(stuck.is_empty(), "{name}: no way on from the spawn facing heading bins {stuck:?}");

        // Share of free space, and of free positions at least a turning circle from anything,
        // from which there is a way on. Pockets and dead ends show up as losses in the second.
        let free_states = free.iter().filter(|&&f| f).count() * HEADINGS;
        let viable_count = viable.iter().filter(|&&v| v).count();
        let share = viable_count as f32 / free_states as f32;
        let open: Vec<usize> = (0..nx * ny)
            .filter(|&c| {
                let p = [
                    -map.arena.size_x / 2.0 + ((c % nx) as f32 + 0.5) * CELL,
                    -map.arena.size_y / 2.0 + ((c / nx) as f32 + 0.5) * CELL,
                ];
                nearest_obstacle(&map, p).unwrap().1 >= 1.3
            })
            .collect();
        let open_all_headings =
            open.iter().filter(|&&c| (0..HEADINGS).all(|h| viable[c * HEADINGS + h])).count();
        let open_share = open_all_headings as f32 / open.len() as f32;
        println!(
            "{name}: {nx}×{ny} cells, viable {:.1}% of free states, {:.1}% of open cells in every direction",
            share * 100.0,
            open_share * 100.0
        );
        assert!(share > 0.6, "{name}: only {:.1}% of free states can fly on", share * 100.0);
        assert!(
            open_share > 0.97,
            "{name}: {:.1}% of open cells viable in every direction",
            open_share * 100.0
        );
        dump_pgm(name, nx, ny, &viable, &free);
    }
}

/// With DEPTHNAV_VIABILITY_DIR set, writes a picture per map: black = obstacle, grey level = share
/// of headings with a way on (white = all). For designing maps.
fn dump_pgm(name: &str, nx: usize, ny: usize, viable: &[bool], free: &[bool]) {
    let Some(dir) = std::env::var_os("DEPTHNAV_VIABILITY_DIR") else { return };
    let mut out = format!("P2\n{nx} {ny}\n255\n");
    for iy in (0..ny).rev() {
        for ix in 0..nx {
            let c = iy * nx + ix;
            let v = if free[c] {
                60 + 195 * (0..HEADINGS).filter(|h| viable[c * HEADINGS + h]).count() / HEADINGS
            } else {
                0
            };
            out.push_str(&format!("{v} "));
        }
        out.push('\n');
    }
    std::fs::write(Path::new(&dir).join(format!("{name}_viability.pgm")), out).unwrap();
}
