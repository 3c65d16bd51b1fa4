//! The same world, seed and commands give a bit-identical trajectory, sensors included (noise on),
//! and a clone taken mid-flight continues exactly like the original.

mod common;

use std::sync::Arc;

use depthnav_contract::ACTIONS;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sitl::map::ObstacleShape;
use sitl::sensors::NoiseConfig;
use sitl::sim::{SimConfig, Simulator};
use sitl::vehicle::Setpoint;
use sitl::world::World;

fn world() -> Arc<World> {
    common::one_obstacle_room(
        "determinism",
        "post",
        ObstacleShape::Cylinder { center: [3.0, 0.5], radius: 0.3, height: 3.0 },
    )
}

/// Flies 40 seeded random actions and records every state bit, depth pixel and lidar range.
fn fly(sim: &mut Simulator, seed: u64) -> Vec<u32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut trace = Vec::new();
    for _ in 0..40 {
        let a = ACTIONS[rng.random_range(0..ACTIONS.len())];
        sim.set_setpoint(Setpoint::body(a.forward_mps, a.yaw_rate_rps, 1.5));
        sim.step(0.2);
        let s = *sim.state();
        trace.extend(s.position.iter().chain(s.velocity.iter()).map(|v| v.to_bits()));
        trace.extend(s.attitude.coords.iter().map(|v| v.to_bits()));
        trace.extend(sim.depth_frame().data.iter().map(|v| v.to_bits()));
        trace.push(sim.lidar_min_m().to_bits());
    }
    trace
}

fn noisy() -> SimConfig {
    SimConfig {
        noise: NoiseConfig {
            depth_std_m: 0.01,
            depth_dropout: 0.02,
            depth_latency_frames: 1,
            lidar_std_m: 0.02,
            invalid: sitl::sensors::InvalidPixels {
                pixel_max: 0.05,
                blob_prob: 0.3,
                band_prob: 0.3,
                blank_prob: 0.05,
            },
        },
        ..SimConfig::default()
    }
}

#[test]
fn same_seed_same_trajectory_bit_for_bit() {
    let mut a = Simulator::new(world(), noisy(), 1);
    let mut b = Simulator::new(world(), noisy(), 1);
    a.reset_hovering([0.0, 0.0], 1.5, 0.4, 99);
    b.reset_hovering([0.0, 0.0], 1.5, 0.4, 99);
    assert_eq!(fly(&mut a, 5), fly(&mut b, 5));
}

#[test]
fn a_different_noise_seed_changes_the_sensors() {
    let mut a = Simulator::new(world(), noisy(), 1);
    let mut b = Simulator::new(world(), noisy(), 1);
    a.reset_hovering([0.0, 0.0], 1.5, 0.4, 99);
    b.reset_hovering([0.0, 0.0], 1.5, 0.4, 100);
    assert_ne!(fly(&mut a, 5), fly(&mut b, 5));
}

#[test]
fn a_clone_continues_like_the_original() {
    let mut a = Simulator::new(world(), noisy(), 1);
    a.reset_hovering([0.0, 0.0], 1.5, 0.4, 3);
    fly(&mut a, 8);
    let mut b = a.clone();
    assert_eq!(fly(&mut a, 9), fly(&mut b, 9));
}

#[test]
fn reset_makes_an_episode_repeatable() {
    let mut sim = Simulator::new(world(), noisy(), 1);
    sim.reset_hovering([0.0, 0.0], 1.5, -1.0, 4);
    let first = fly(&mut sim, 2);
    sim.reset_hovering([0.0, 0.0], 1.5, -1.0, 4);
    assert_eq!(first, fly(&mut sim, 2));
}

#[test]
fn clean_twins_change_nothing_and_show_the_frame_without_noise() {
    let mut plain = Simulator::new(world(), noisy(), 1);
    let mut kept = Simulator::new(world(), noisy(), 1);
    kept.keep_clean_frames(true);
    let quiet = SimConfig {
        noise: NoiseConfig { depth_latency_frames: 1, ..NoiseConfig::default() },
        ..SimConfig::default()
    };
    let mut clean = Simulator::new(world(), quiet, 1);
    for sim in [&mut plain, &mut kept, &mut clean] {
        sim.reset_hovering([0.0, 0.0], 1.5, 0.4, 99);
    }
    assert_eq!(fly(&mut plain, 5), fly(&mut kept, 5), "the noisy stream is the same");
    assert!(plain.clean_depth_frame().is_none(), "no twins unless asked for");
    fly(&mut clean, 5);
    // The same poses without noise: the twin is that frame, latency included.
    let mut noisy_differs = false;
    for k in 0..10 {
        for sim in [&mut kept, &mut clean] {
            sim.set_setpoint(Setpoint::body(0.4, if k < 5 { 0.5 } else { -0.25 }, 1.5));
            sim.step(0.2);
        }
        let seen = kept.depth_frame().data.clone();
        let twin = kept.clean_depth_frame().expect("kept").data.clone();
        assert_eq!(twin, clean.depth_frame().data, "frame {k}");
        noisy_differs |= seen != twin;
    }
    assert!(noisy_differs, "the noise did change the frames the vehicle saw");
}
