//! Heading setpoints.
//!
//! Expected physics: a Heading setpoint turns the heading target toward it the short way round (across
//! ±π if that is shorter), at no more than `max_yaw_rate_rps`, and the vehicle settles on the heading.

use nalgebra::Vector3;
use sitl::vehicle::{ControllerGains, FrameParams, Quadrotor, Setpoint, YawSetpoint};

const DT: f32 = 0.005;

#[test]
fn heading_setpoint_turns_the_short_way_across_pi_and_settles() {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.0, 0.0, 1.5), 2.8);
    let target = -2.8; // 0.68 rad counter-clockwise through π, 5.6 rad the other way
    quad.set_setpoint(Setpoint {
        yaw: YawSetpoint::Heading { rad: target },
        ..Setpoint::hover(1.5)
    });
    let max_rate = quad.gains().max_yaw_rate_rps;
    let mut previous = quad.heading();
    for _ in 0..800 {
        quad.step(DT);
        let mut delta = quad.heading() - previous;
        if delta < -std::f32::consts::PI {
            delta += std::f32::consts::TAU;
        }
        previous = quad.heading();
        assert!(delta >= -1e-4, "turned clockwise (the long way)");
        assert!(delta / DT <= max_rate * 1.1, "yaw rate {} rad/s", delta / DT);
    }
    let error = (quad.heading() - target).abs();
    assert!(error < 0.01, "heading {} instead of {target}", quad.heading());
}
