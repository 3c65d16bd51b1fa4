//! The map file parser, as the simulator, the trainer and `render-map` load a map: raw bytes
//! through [`Map::from_bytes`].

use std::path::Path;

use depthnav_sim::map::Map;

/// The file name errors name.
const FILE: &str = "fuzz.toml";

/// Checks: an accepted map passes [`Map::validate`], is finite, and [`Map::to_toml`] writes a file
/// that parses back to a map written out the same again (the writer's documented round trip,
/// which leaves out only the obstacles' line numbers and rounds a pillar's heading); a refused one
/// names the file.
pub fn map_toml(data: &[u8]) {
    let map = match Map::from_bytes(data, Path::new(FILE)) {
        Ok(map) => map,
        Err(e) => {
            let text = e.to_string();
            assert!(text.starts_with(FILE), "an error that does not name the file: {text}");
            return;
        }
    };
    map.validate().expect("an accepted map is valid");
    let a = &map.arena;
    let s = &map.spawn;
    let numbers = [a.size_x, a.size_y, a.ceiling, s.position[0], s.position[1], s.altitude];
    assert!(numbers.iter().all(|v| v.is_finite()), "non-finite arena or spawn: {map:?}");
    assert!(s.yaw.is_none_or(f32::is_finite));
    for prism in map.obstacles.iter().flat_map(|o| o.shape.prisms()) {
        let b = prism.footprint.bounds();
        let finite = b.iter().chain([&prism.z_min, &prism.z_max]).all(|v| v.is_finite());
        assert!(finite && prism.z_min <= prism.z_max, "a bad obstacle prism {prism:?}");
    }
    let written = map.to_toml();
    let back = Map::parse(&written, Path::new(FILE))
        .unwrap_or_else(|e| panic!("to_toml wrote a map that does not parse: {e}\n{written}"));
    assert_eq!(back.obstacles.len(), map.obstacles.len());
    assert_eq!(back.to_toml(), written, "the map does not survive a round trip");
}
