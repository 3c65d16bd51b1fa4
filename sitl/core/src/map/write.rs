//! Writing maps: [`Map::to_toml`], the map file format of maps/README.md, read back by
//! [`Map::parse`] to the same map.
//!
//! Keys the format lets a file leave out are left out where the map has the default (a name
//! `<kind>-<n>`, a height of the ceiling or a person's 1.7 m, a pillar's yaw of 0), and every
//! number is written as the shortest decimal that reads back to the same `f32`.

use std::fmt::Write as _;

use super::layout::kind_name;
use super::model::{Map, ObstacleShape};
use super::parse::PERSON_DEFAULT_HEIGHT;

impl Map {
    /// The map as a map file. `Map::parse` reads it back to an equal map, but for the obstacles'
    /// `line`, which says where they stand in the file, and for a heading that no `f32` number
    /// of degrees gives (as a random room's pillar may have): that one reads back as the nearest
    /// that does, within an `f32` step.
    pub fn to_toml(&self) -> String {
        let mut out = String::new();
        let a = &self.arena;
        let _ = writeln!(out, "name = {}", string(&self.name));
        out.push_str("\n[arena]\n");
        let _ = writeln!(out, "size = {}", pair([a.size_x, a.size_y]));
        let _ = writeln!(out, "ceiling = {}", number(a.ceiling));
        out.push_str("\n[spawn]\n");
        let _ = writeln!(out, "position = {}", pair(self.spawn.position));
        let _ = writeln!(out, "altitude = {}", number(self.spawn.altitude));
        if let Some(yaw) = self.spawn.yaw {
            let _ = writeln!(out, "yaw_deg = {}", degrees(yaw));
        }
        let mut counters = [0usize; 4];
        for o in &self.obstacles {
            let kind = kind_name(&o.shape);
            let index = ["cylinder", "wall", "pillar", "person"].iter().position(|k| *k == kind);
            let n = &mut counters[index.unwrap_or(0)];
            *n += 1;
            out.push_str("\n[[obstacle]]\n");
            let _ = writeln!(out, "kind = \"{kind}\"");
            if o.name != format!("{kind}-{n}") {
                let _ = writeln!(out, "name = {}", string(&o.name));
            }
            let (height, default_height) = match o.shape {
                ObstacleShape::Cylinder { center, radius, height } => {
                    let _ = writeln!(out, "center = {}", pair(center));
                    let _ = writeln!(out, "radius = {}", number(radius));
                    (height, a.ceiling)
                }
                ObstacleShape::Wall { from, to, thickness, height } => {
                    let _ = writeln!(out, "from = {}", pair(from));
                    let _ = writeln!(out, "to = {}", pair(to));
                    let _ = writeln!(out, "thickness = {}", number(thickness));
                    (height, a.ceiling)
                }
                ObstacleShape::Pillar { center, size, yaw, height } => {
                    let _ = writeln!(out, "center = {}", pair(center));
                    let _ = writeln!(out, "size = {}", pair(size));
                    if yaw != 0.0 {
                        let _ = writeln!(out, "yaw_deg = {}", degrees(yaw));
                    }
                    (height, a.ceiling)
                }
                ObstacleShape::Person { position, height } => {
                    let _ = writeln!(out, "position = {}", pair(position));
                    (height, PERSON_DEFAULT_HEIGHT)
                }
            };
            if height != default_height {
                let _ = writeln!(out, "height = {}", number(height));
            }
        }
        out
    }
}

/// How the parser reads a number: as `f64`, then to `f32`.
fn read(text: &str) -> Option<f32> {
    text.parse::<f64>().ok().map(|v| v as f32)
}

/// `v` as TOML: the shortest decimal that reads back to `v`, always with a decimal point.
fn number(v: f32) -> String {
    let mut text = v.to_string();
    if !text.contains('.') {
        text.push_str(".0");
    }
    if read(&text) == Some(v) {
        return text;
    }
    // Through f64 the shortest f32 text can, rarely, round to the neighbouring f32; the exact
    // value as an f64 cannot.
    format!("{:?}", f64::from(v))
}

/// An angle in radians as the degrees that read back to it (`yaw_deg`: parsed, then
/// `to_radians()` in `f32`), with the fewest decimals; where no `f32` number of degrees gives
/// exactly that angle (a random room's heading may fall between two), the nearest.
fn degrees(rad: f32) -> String {
    let back = |text: &str| read(text).map(f32::to_radians);
    let deg = rad.to_degrees();
    for decimals in 0..=9 {
        let text = format!("{deg:.decimals$}");
        if back(&text) == Some(rad) {
            return if text.contains('.') { text } else { format!("{text}.0") };
        }
    }
    // The neighbours of the plain conversion, a few steps each way: the nearest.
    let (mut candidate, mut best) = (deg, (number(deg), f32::INFINITY));
    for _ in 0..8 {
        candidate = candidate.next_down();
    }
    for _ in 0..17 {
        let text = number(candidate);
        let off = back(&text).map_or(f32::INFINITY, |b| (b - rad).abs());
        if off < best.1 {
            best = (text, off);
        }
        candidate = candidate.next_up();
    }
    best.0
}

fn pair(v: [f32; 2]) -> String {
    format!("[{}, {}]", number(v[0]), number(v[1]))
}

/// A TOML basic string.
fn string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::map::families::{Family, family_room};
    use crate::map::generate::{RoomConfig, random_room};
    use crate::map::{Obstacle, Spawn};

    /// `map` written and read back, with the lines the parser records cleared.
    fn round_trip(map: &Map) -> Map {
        let text = map.to_toml();
        let mut back =
            Map::parse(&text, Path::new("written.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"));
        for o in &mut back.obstacles {
            o.line = 0;
        }
        back
    }

    fn without_lines(map: &Map) -> Map {
        let mut map = map.clone();
        for o in &mut map.obstacles {
            o.line = 0;
        }
        map
    }

    #[test]
    fn shipped_maps_read_back_equal() {
        for name in ["train", "map_a", "map_b", "map_c"] {
            let path = Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
                .join(format!("../../maps/{name}.toml"));
            let map = Map::load(&path).unwrap();
            assert_eq!(round_trip(&map), without_lines(&map), "{name}");
        }
    }

    /// Whether two headings are the same within an `f32` step.
    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 2.0 * f32::EPSILON * a.abs().max(1.0)
    }

    #[test]
    fn generated_rooms_read_back_equal() {
        for seed in 0..40 {
            let room =
                random_room(&mut ChaCha8Rng::seed_from_u64(seed), &RoomConfig::default(), "t");
            let mut back = round_trip(&room);
            // Random headings in radians: equal within a step, then set equal.
            for (b, o) in back.obstacles.iter_mut().zip(&room.obstacles) {
                if let (
                    ObstacleShape::Pillar { yaw: read, .. },
                    ObstacleShape::Pillar { yaw: drawn, .. },
                ) = (&mut b.shape, &o.shape)
                {
                    assert!(close(*read, *drawn), "room {seed}: {read} for {drawn}");
                    *read = *drawn;
                }
            }
            assert_eq!(back, room, "room {seed}");
            // The families' headings are whole degrees: exact.
            for family in Family::ALL {
                let room = family_room(&mut ChaCha8Rng::seed_from_u64(seed), family, "t");
                assert_eq!(round_trip(&room), room, "{} {seed}", family.name());
            }
        }
    }

    #[test]
    fn odd_values_names_and_headings_read_back_equal() {
        let mut map = random_room(&mut ChaCha8Rng::seed_from_u64(3), &RoomConfig::default(), "t");
        map.name = "a \"quoted\" \\ name\twith ☃".into();
        map.spawn = Spawn { position: [0.1, -0.3], altitude: 1.25, yaw: Some(-2.0) };
        map.obstacles.retain(|o| !matches!(o.shape, ObstacleShape::Pillar { .. }));
        map.obstacles.push(Obstacle {
            name: "odd-cylinder".into(),
            shape: ObstacleShape::Cylinder { center: [1e-7, 0.3], radius: 0.1, height: 1.0 },
            line: 0,
        });
        map.obstacles.push(Obstacle {
            name: "person-9".into(),
            shape: ObstacleShape::Person { position: [-0.5, 4.0], height: 1.7 },
            line: 0,
        });
        assert_eq!(round_trip(&map), map);
        // Headings and numbers on a fine sweep.
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..2000 {
            use rand::RngExt;
            let yaw: f32 = rng.random_range(-7.0..7.0);
            let back = read(&degrees(yaw)).map(f32::to_radians).unwrap();
            assert!(close(back, yaw), "{yaw} reads back as {back}");
            let whole = (rng.random_range(-360..360) as f32).to_radians();
            assert_eq!(read(&degrees(whole)).map(f32::to_radians), Some(whole), "{whole}");
            let v: f32 = rng.random_range(-30.0..30.0);
            assert_eq!(read(&number(v)), Some(v), "{v}");
        }
    }

    #[test]
    fn defaults_are_left_out() {
        let map = Map::load(
            &Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
                .join("../../maps/map_a.toml"),
        );
        let text = map.unwrap().to_toml();
        assert!(text.starts_with("name = \"map_a\"\n\n[arena]\nsize = [18.0, 18.0]\n"), "{text}");
        assert!(text.contains("yaw_deg = "), "map a has a fixed start heading");
    }
}
