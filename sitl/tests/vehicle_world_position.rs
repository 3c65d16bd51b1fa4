//! World-frame velocity and position setpoints.
//!
//! Expected physics: a World velocity setpoint is tracked regardless of the heading (the velocity PI
//! works in ENU); a Position setpoint goes through P on the position error, capped at `max_speed_mps`,
//! and the vehicle comes to rest within 0.1 m of the point while holding altitude.

use nalgebra::Vector3;
use sitl::vehicle::{ControllerGains, FrameParams, HorizontalSetpoint, Quadrotor, Setpoint};

const DT: f32 = 0.005;

fn hovering() -> Quadrotor {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.0, 0.0, 1.5), 1.0);
    quad
}

#[test]
fn world_velocity_is_tracked_whatever_the_heading() {
    let mut quad = hovering();
    let mut setpoint = Setpoint::hover(1.5);
    setpoint.horizontal = HorizontalSetpoint::World { east_mps: -0.6, north_mps: 0.3 };
    quad.set_setpoint(setpoint);
    for _ in 0..600 {
        quad.step(DT);
    }
    let v = quad.state().velocity;
    println!("world velocity (-0.6, 0.3): at 3 s ({:.3}, {:.3}) m/s", v.x, v.y);
    assert!((v.x + 0.6).abs() < 0.03 && (v.y - 0.3).abs() < 0.03, "velocity {v:?}");
    assert!((quad.heading() - 1.0).abs() < 0.02, "heading moved to {}", quad.heading());
}

#[test]
fn position_setpoint_is_reached_within_10cm() {
    let mut quad = hovering();
    let mut setpoint = Setpoint::hover(1.5);
    setpoint.horizontal = HorizontalSetpoint::Position { east_m: 3.0, north_m: -2.0 };
    quad.set_setpoint(setpoint);
    let mut max_speed = 0.0f32;
    let mut reached_s = None;
    for i in 1..=3000 {
        quad.step(DT);
        let p = quad.state().position;
        max_speed = max_speed.max(quad.state().velocity.xy().norm());
        if reached_s.is_none() && (p.x - 3.0).hypot(p.y + 2.0) < 0.1 {
            reached_s = Some(i as f32 * DT);
        }
    }
    let p = quad.state().position;
    let error_m = (p.x - 3.0).hypot(p.y + 2.0);
    println!(
        "position (3, -2): within 10 cm at {reached_s:?} s, error at 15 s {error_m:.4} m, max speed {max_speed:.2} m/s"
    );
    assert!(reached_s.is_some(), "never within 10 cm");
    assert!(error_m < 0.1, "{error_m} m off after 15 s");
    assert!(max_speed <= quad.gains().max_speed_mps * 1.1, "flew at {max_speed} m/s");
    assert!((p.z - 1.5).abs() < 0.1);
}

#[test]
fn max_speed_limit_caps_the_body_velocity() {
    let mut quad = hovering();
    quad.gains_mut().max_speed_mps = 0.5;
    quad.set_setpoint(Setpoint::body(0.8, 0.0, 1.5));
    for _ in 0..800 {
        quad.step(DT);
    }
    let speed = quad.state().velocity.xy().norm();
    assert!((speed - 0.5).abs() < 0.03, "speed {speed} m/s under a 0.5 m/s limit");
}
