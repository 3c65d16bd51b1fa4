//! Rendering: a trajectory CSV round-trips through the writer and the reader, and a map with it
//! drawn on top comes out as a PNG of the expected size that decodes.

use std::path::{Path, PathBuf};

use sitl::map::Map;
use sitl::render::{
    Trajectory, TrajectoryPoint, TrajectoryWriter, parse_trajectories, picture_size,
    read_trajectories, render_map,
};

fn out_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("render_map");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn point(trial: u32, i: usize) -> TrajectoryPoint {
    let t = i as f64 * 0.2;
    let yaw = 0.3 * t as f32;
    TrajectoryPoint {
        trial,
        time_s: t,
        x: 1.5 * yaw.sin() - 0.1,
        y: 1.5 - 1.5 * yaw.cos() + trial as f32,
        z: 1.5,
        yaw,
    }
}

#[test]
fn csv_round_trip_and_png() {
    let dir = out_dir();
    let csv = dir.join("flights.csv");
    let mut writer = TrajectoryWriter::create(&csv).unwrap();
    for i in 0..60 {
        writer.write(&point(0, i)).unwrap();
        // Trials may interleave in one file.
        if i < 40 {
            writer.write(&point(3, i)).unwrap();
        }
    }
    writer.write_collision(&point(3, 40)).unwrap();
    drop(writer);

    let trajectories = read_trajectories(&csv).unwrap();
    assert_eq!(trajectories.len(), 2);
    assert_eq!(
        (trajectories[0].trial, trajectories[0].points.len(), trajectories[0].collided),
        (0, 60, false)
    );
    assert_eq!(
        (trajectories[1].trial, trajectories[1].points.len(), trajectories[1].collided),
        (3, 41, true)
    );
    // Floats are written so that they read back exactly.
    let p = point(3, 17);
    assert_eq!(trajectories[1].points[17], [p.x, p.y]);

    let map = Map::load(
        &Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
            .join("../maps/map_a.toml"),
    )
    .unwrap();
    let png_path = dir.join("map_a.png");
    render_map(&map, &trajectories, &png_path).unwrap();

    // Points far outside the arena, or not numbers, are clipped or skipped, not a crash.
    let wild = Trajectory {
        trial: 9,
        points: vec![[0.0, 0.0], [1e30, -1e30], [f32::NAN, 1.0], [50.0, f32::INFINITY]],
        collided: true,
    };
    render_map(&map, &[wild], &dir.join("wild.png")).unwrap();
    let mut odd = map.clone();
    odd.obstacles[0].shape =
        sitl::map::ObstacleShape::Cylinder { center: [1e30, f32::NAN], radius: 1e20, height: 1.0 };
    odd.spawn.yaw = Some(f32::NAN);
    render_map(&odd, &[], &dir.join("odd.png")).unwrap();
    odd.arena.size_x = f32::NAN;
    let err = render_map(&odd, &[], &dir.join("odd.png")).unwrap_err();
    assert!(err.to_string().contains("arena size NaN × 18 m"), "{err}");

    let decoder = png::Decoder::new(std::fs::File::open(&png_path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    let [width, height] = picture_size(&map);
    assert_eq!((info.width, info.height), (width, height));
    // A square arena gives a plot as tall as it is wide plus the fixed borders.
    assert!(width > height);
    // Not blank: white background, coloured obstacles and lines.
    let distinct: std::collections::HashSet<&[u8]> = pixels.chunks(3).collect();
    assert!(distinct.len() > 20, "{} colours", distinct.len());
}

#[test]
fn bad_csv_lines_are_named() {
    let file = Path::new("t.csv");
    let err = |text: &str| parse_trajectories(text, file).unwrap_err().to_string();
    assert_eq!(
        err("trial,x,y\n"),
        "t.csv:1: header is \"trial,x,y\", expected \"trial,time_s,x,y,z,yaw,collided\""
    );
    assert_eq!(
        err("trial,time_s,x,y,z,yaw,collided\n0,0,1,2,1.5,0,0\n0,0.2,1,nan,1.5,0,0\n"),
        "t.csv:3: y \"nan\" is not a finite number"
    );
    assert_eq!(
        err("trial,time_s,x,y,z,yaw,collided\n0,0,1,2,1.5,0\n"),
        "t.csv:2: 6 fields, expected 7 (trial,time_s,x,y,z,yaw,collided)"
    );
    assert_eq!(
        err("trial,time_s,x,y,z,yaw,collided\n-1,0,1,2,1.5,0,0\n"),
        "t.csv:2: trial \"-1\" is not a whole number"
    );
    assert_eq!(
        err("trial,time_s,x,y,z,yaw,collided\n0,0,1,2,1.5,0,yes\n"),
        "t.csv:2: collided \"yes\" must be 0 or 1"
    );
    assert_eq!(
        err(""),
        "t.csv:1: empty file, expected the header \"trial,time_s,x,y,z,yaw,collided\""
    );
    let ok = parse_trajectories("trial,time_s,x,y,z,yaw,collided\n\n", file).unwrap();
    assert_eq!(ok, Vec::<Trajectory>::new());
}
