//! The level depth frame over many poses, as a table: 1,000 level poses spread over map C (26×16 m,
//! 34 obstacles; a 40×25 grid at 1.5 m, each facing its own way), rendered `--rounds` times; the
//! per-frame mean of each round and the best. Deterministic work, so `valgrind --tool=callgrind`
//! counts the same instructions every run (docs/simulator.md, "Speed").
//!
//! `cargo bench -p sitl --bench depth_frames [-- --rounds 5]`

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use sitl::sensors::{CameraConfig, DepthCamera};
use sitl::world::World;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rounds = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|i| args.get(i + 1)?.parse().ok())
        .unwrap_or(5usize);
    let path = Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../maps/map_c.toml");
    let world = World::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let a = world.map().arena;
    let poses: Vec<([f32; 3], f32)> = (0..1000)
        .map(|k| {
            let (i, j) = ((k % 40) as f32, (k / 40) as f32);
            let x = -a.size_x / 2.0 + (i + 0.5) * a.size_x / 40.0;
            let y = -a.size_y / 2.0 + (j + 0.5) * a.size_y / 25.0;
            ([x, y, 1.5], k as f32 * 2.399)
        })
        .collect();
    let mut camera = DepthCamera::new(CameraConfig::default());
    let mut image = camera.blank_image();
    let mut checksum = 0.0f64;
    let mut means = Vec::new();
    println!("| round | frames | mean per frame |\n|--:|--:|--:|");
    for round in 1..=rounds {
        // Only the frame is timed: the checksum, a chain of 3,072 dependent additions, took
        // 3–4 µs a frame when it was inside the timed loop.
        let mut elapsed = std::time::Duration::ZERO;
        for &(at, yaw) in &poses {
            let start = Instant::now();
            camera.render_level(&world, at, yaw, &mut image);
            elapsed += start.elapsed();
            checksum += black_box(&image).data.iter().map(|&d| d as f64).sum::<f64>();
        }
        let us = elapsed.as_secs_f64() * 1e6 / poses.len() as f64;
        println!("| {round} | {} | {us:.1} µs |", poses.len());
        means.push(us);
    }
    let best = means.iter().copied().fold(f64::INFINITY, f64::min);
    println!("\nbest round: {best:.1} µs per frame; depth checksum {checksum:.3}");
}
