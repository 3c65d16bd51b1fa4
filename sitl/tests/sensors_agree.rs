//! The column-wise depth caster and lidar give the same ranges as casting every ray through the
//! rapier world, to within millimetres, at any level pose — and the analytic values where a scene
//! has them (planar depth to a wall facing the camera is the same across the whole wall).
//!
//! parry casts rays on cylinders iteratively (GJK), to about a millimetre, and a ray that grazes a
//! silhouette edge can hit in one and miss in the other: so a handful of edge pixels in 150 000 may
//! differ, nothing else.

use std::sync::Arc;

use depthnav_contract::DepthImage;
use nalgebra::UnitQuaternion;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sitl::map::{Arena, Map, Obstacle, ObstacleShape, Spawn};
use sitl::sensors::{CameraConfig, DepthCamera, Lidar, LidarConfig};
use sitl::world::World;

/// A 12×12 m room with one obstacle of every kind, tall and short, rotated and not.
fn test_world() -> World {
    let obstacle = |name: &str, shape| Obstacle { name: name.into(), shape, line: 0 };
    World::from_map(Map {
        name: "sensor-test".into(),
        arena: Arena { size_x: 12.0, size_y: 12.0, ceiling: 3.0 },
        spawn: Spawn { position: [0.0, 0.0], altitude: 1.5, yaw: None },
        obstacles: vec![
            obstacle(
                "tall-cylinder",
                ObstacleShape::Cylinder { center: [3.0, 1.0], radius: 0.4, height: 3.0 },
            ),
            obstacle(
                "low-cylinder",
                ObstacleShape::Cylinder { center: [-2.5, 2.5], radius: 0.6, height: 0.9 },
            ),
            obstacle(
                "wall",
                ObstacleShape::Wall {
                    from: [-4.0, -3.0],
                    to: [1.0, -4.0],
                    thickness: 0.2,
                    height: 3.0,
                },
            ),
            obstacle(
                "low-wall",
                ObstacleShape::Wall {
                    from: [4.0, -4.0],
                    to: [4.0, -1.0],
                    thickness: 0.3,
                    height: 1.2,
                },
            ),
            obstacle(
                "pillar",
                ObstacleShape::Pillar {
                    center: [-4.0, 0.5],
                    size: [0.6, 0.9],
                    yaw: 0.7,
                    height: 3.0,
                },
            ),
            obstacle("person", ObstacleShape::Person { position: [1.5, 3.5], height: 1.7 }),
        ],
    })
}

fn random_free_pose(world: &World, rng: &mut ChaCha8Rng) -> ([f32; 3], f32) {
    loop {
        let p =
            [rng.random_range(-5.5..5.5), rng.random_range(-5.5..5.5), rng.random_range(0.4..2.6)];
        if world.contact(p, 0.3).is_none() {
            return (p, rng.random_range(-std::f32::consts::PI..std::f32::consts::PI));
        }
    }
}

#[test]
fn column_caster_matches_parry_at_random_level_poses() {
    let world = test_world();
    let mut camera = DepthCamera::new(CameraConfig::default());
    let (mut fast, mut general) = (camera.blank_image(), camera.blank_image());
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut pixels, mut off, mut sum) = (0usize, 0usize, 0.0f64);
    for _ in 0..50 {
        let (p, yaw) = random_free_pose(&world, &mut rng);
        camera.render_level(&world, p, yaw, &mut fast);
        camera.render_general(
            &world,
            p,
            &UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            &mut general,
        );
        for (a, b) in fast.data.iter().zip(&general.data) {
            let diff = (a - b).abs();
            pixels += 1;
            off += usize::from(diff > 5e-3);
            sum += diff as f64;
        }
    }
    assert!(off * 10_000 <= pixels, "{off} of {pixels} pixels differ by more than 5 mm");
    let mean = sum / pixels as f64;
    assert!(mean < 1e-4, "mean difference {mean} m");
}

#[test]
fn planar_depth_to_a_facing_wall_is_constant() {
    // An empty 12×12 m room; from the centre the east wall's inner face is 6 m ahead, the side
    // walls 6 m to either side, so the middle rows see only the east wall across the 90° view.
    let world = World::from_map(Map { obstacles: vec![], ..test_world().map().clone() });
    let mut camera = DepthCamera::new(CameraConfig::default());
    let mut img = camera.blank_image();
    camera.render_level(&world, [0.0, 0.0, 1.5], 0.0, &mut img);
    let row = |r: usize| &img.data[r * img.width..(r + 1) * img.width];
    let mid = row(img.height / 2 - 1);
    for &d in mid {
        assert!((d - 6.0).abs() < 1e-3, "wall pixel reads {d}, expected the planar 6 m");
    }
    // The bottom row sees the floor: planar depth z0 / tan(angle below the axis).
    let v = (img.height as f32 - 0.5 - img.height as f32 / 2.0) / 32.0;
    let floor = row(img.height - 1)[img.width / 2];
    assert!((floor - 1.5 / v).abs() < 1e-3, "floor pixel reads {floor}, expected {}", 1.5 / v);
}

#[test]
fn short_obstacles_are_seen_over_and_hit_on_top() {
    let world = test_world();
    let mut camera = DepthCamera::new(CameraConfig::default());
    let mut img = camera.blank_image();
    // Looking at the 0.9 m low cylinder from 2.4 m away at 1.5 m height: centre row passes over it.
    let p = [-2.5 + 2.4, 2.5, 1.5];
    camera.render_level(&world, p, std::f32::consts::PI, &mut img);
    let centre = img.data[(img.height / 2 - 1) * img.width + img.width / 2];
    assert!(centre > 3.0, "centre row must pass over a 0.9 m obstacle, read {centre}");
    let lowest = img.data[(img.height - 1) * img.width + img.width / 2];
    assert!(lowest < 2.4, "bottom row must hit the obstacle's top or side, read {lowest}");
}

#[test]
fn lidar_matches_parry_and_finds_the_nearest_surface() {
    let world = test_world();
    let mut lidar = Lidar::new(LidarConfig::default());
    let mut ranges = vec![0.0; 360];
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut off = 0;
    for _ in 0..30 {
        let (p, yaw) = random_free_pose(&world, &mut rng);
        let nearest = lidar.scan(&world, p, yaw, &mut ranges);
        for (i, &r) in ranges.iter().enumerate() {
            let a = yaw + i as f32 * std::f32::consts::TAU / 360.0;
            let parry = world.cast_ray(p, [a.cos(), a.sin(), 0.0], 12.0).map_or(12.0, |(t, _)| t);
            off += usize::from((r - parry).abs() > 5e-3);
        }
        assert_eq!(nearest, ranges.iter().copied().fold(f32::INFINITY, f32::min));
    }
    assert!(off <= 2, "{off} of 10800 beams differ from parry by more than 5 mm");
    // 1.1 m east of the tall cylinder's surface, level with it: nearest return ≈ 1.1 m.
    let nearest = lidar.scan(&world, [3.0 + 0.4 + 1.1, 1.0, 1.5], 0.3, &mut ranges);
    assert!((nearest - 1.1).abs() < 0.01, "nearest {nearest}");
}

#[test]
fn no_return_reads_max_range() {
    let world = test_world();
    let mut camera = DepthCamera::new(CameraConfig { max_range_m: 2.0, ..CameraConfig::default() });
    let mut img: DepthImage = camera.blank_image();
    camera.render_level(&world, [0.0, 0.0, 1.5], 1.2, &mut img);
    assert!(img.data.iter().all(|&d| (0.1..=2.0).contains(&d)));
    assert!(img.data.contains(&2.0));
    let _ = Arc::new(world);
}
