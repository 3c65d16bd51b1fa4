//! Simulator cost on one core, on the training map (a 20×20 m room, every obstacle kind):
//! physics steps, depth frames (column-wise and parry), lidar scans, and one whole 0.2 s policy step.
//!
//! `cargo bench -p sitl --bench sim`

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use depthnav_contract::POLICY_PERIOD_S;
use nalgebra::UnitQuaternion;
use sitl::sensors::{CameraConfig, DepthCamera, Lidar, LidarConfig};
use sitl::sim::{SimConfig, Simulator};
use sitl::vehicle::Setpoint;
use sitl::world::World;

fn training_world() -> Arc<World> {
    let path = Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../maps/train.toml");
    Arc::new(World::load(&path).unwrap_or_else(|e| panic!("{e}")))
}

fn benches(c: &mut Criterion) {
    let world = training_world();
    let spawn = world.map().spawn;
    let at = [spawn.position[0], spawn.position[1], spawn.altitude];
    let camera_config = CameraConfig::default();
    let pixels = (camera_config.width * camera_config.height) as u64;

    let mut group = c.benchmark_group("sensors");
    let mut camera = DepthCamera::new(camera_config);
    let mut image = camera.blank_image();
    group.throughput(Throughput::Elements(pixels));
    group.bench_function("depth_frame_64x48_columns", |b| {
        let mut yaw = 0.0f32;
        b.iter(|| {
            yaw += 0.1;
            camera.render_level(&world, at, yaw, &mut image);
            black_box(&image);
        })
    });
    group.bench_function("depth_frame_64x48_parry", |b| {
        let mut yaw = 0.0f32;
        b.iter(|| {
            yaw += 0.1;
            camera.render_general(
                &world,
                at,
                &UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
                &mut image,
            );
            black_box(&image);
        })
    });
    let mut lidar = Lidar::new(LidarConfig::default());
    let mut ranges = vec![0.0; lidar.config().beams];
    group.throughput(Throughput::Elements(ranges.len() as u64));
    group.bench_function("lidar_scan_360", |b| {
        let mut yaw = 0.0f32;
        b.iter(|| {
            yaw += 0.1;
            black_box(lidar.scan(&world, at, yaw, &mut ranges))
        })
    });
    group.finish();

    let mut group = c.benchmark_group("physics");
    let config = SimConfig::default();
    let hz = config.physics_hz;
    let mut sim = Simulator::new(world.clone(), config, 1);
    sim.reset_hovering(spawn.position, spawn.altitude, 0.0, 1);
    sim.set_setpoint(Setpoint::body(0.0, 0.5, spawn.altitude));
    group.throughput(Throughput::Elements(1));
    group.bench_function("physics_step_with_contact_test", |b| {
        b.iter(|| black_box(sim.step(1.0 / hz as f32)))
    });
    let mut vehicle = sim.vehicle().clone();
    group.bench_function("vehicle_step_only", |b| {
        b.iter(|| {
            vehicle.step(1.0 / hz as f32);
            black_box(vehicle.state());
        })
    });
    group.finish();

    let mut group = c.benchmark_group("policy");
    group.throughput(Throughput::Elements(1));
    group.bench_function("policy_step_0.2s", |b| {
        let mut sim = Simulator::new(world.clone(), SimConfig::default(), 2);
        sim.reset_hovering(spawn.position, spawn.altitude, 0.0, 2);
        // Turning on the spot at the centre keeps the vehicle in free space for any run length.
        sim.set_setpoint(Setpoint::body(0.0, 0.5, spawn.altitude));
        b.iter(|| {
            sim.step(POLICY_PERIOD_S);
            black_box(sim.depth_frame());
            black_box(sim.lidar_min_m())
        })
    });
    group.finish();
}

criterion_group!(sim, benches);
criterion_main!(sim);
