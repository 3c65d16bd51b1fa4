//! Depth latency delivers the frame taken N frames ago, also when N is raised mid-flight (a SITL
//! parameter), and never a frame that was not really taken.

mod common;

use std::sync::Arc;

use sitl::map::ObstacleShape;
use sitl::sim::{SimConfig, Simulator};
use sitl::vehicle::Setpoint;
use sitl::world::World;

fn world() -> Arc<World> {
    common::one_obstacle_room(
        "latency",
        "post",
        ObstacleShape::Pillar { center: [3.0, 0.0], size: [0.5, 0.5], yaw: 0.3, height: 3.0 },
    )
}

/// Turns in place so every frame differs; returns the frames delivered.
fn frames(
    sim: &mut Simulator,
    n: usize,
    raise_latency_at: Option<(usize, usize)>,
) -> Vec<Vec<f32>> {
    sim.reset_hovering([0.0, 0.0], 1.5, 0.0, 1);
    sim.set_setpoint(Setpoint::body(0.0, 0.5, 1.5));
    (0..n)
        .map(|i| {
            if let Some((at, latency)) = raise_latency_at
                && i == at
            {
                sim.noise_mut().depth_latency_frames = latency;
            }
            sim.step(0.2);
            sim.depth_frame().data.clone()
        })
        .collect()
}

#[test]
fn latency_raised_mid_flight_delays_by_that_many_real_frames() {
    let mut fresh = Simulator::new(world(), SimConfig::default(), 0);
    let truth = frames(&mut fresh, 12, None);
    for w in truth.windows(2) {
        assert_ne!(w[0], w[1], "turning must change the view");
    }
    let mut delayed = Simulator::new(world(), SimConfig::default(), 0);
    let got = frames(&mut delayed, 12, Some((5, 3)));
    assert_eq!(got[..5], truth[..5], "no latency before the change");
    // Right after the change only the frames already taken can be delivered: the oldest one kept
    // (one slot of history existed), then the delay builds up to 3 frames.
    for (i, frame) in got.iter().enumerate().skip(5) {
        let want = truth.iter().position(|t| t == frame).expect("delivered frame was really taken");
        assert!(want <= i && i - want <= 3, "frame {i} delivered the frame of step {want}");
    }
    assert_eq!(got[11], truth[8], "steady state: 3 frames late");
}
