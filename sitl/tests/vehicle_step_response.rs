//! Step responses of the cascaded controller from a level hover at 1.5 m, 200 Hz physics.
//!
//! Expected physics: a 0.8 m/s forward step tilts the vehicle forward, reaches 95% of the speed within
//! 1 s and overshoots by less than 15% (the velocity PI's I term only has to cancel linear drag); a yaw
//! rate step is tracked through the heading target's feedforward, so after the rate loop settles
//! (0.5 s) the measured yaw rate stays within 10% of the setpoint.

use nalgebra::Vector3;
use sitl::vehicle::{ControllerGains, FrameParams, Quadrotor, Setpoint};

const DT: f32 = 0.005;
const ALTITUDE_M: f32 = 1.5;

fn hovering(yaw: f32) -> Quadrotor {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.0, 0.0, ALTITUDE_M), yaw);
    quad
}

/// Speed along the heading, m/s.
fn forward_speed(quad: &Quadrotor) -> f32 {
    let (sin, cos) = quad.heading().sin_cos();
    quad.state().velocity.x * cos + quad.state().velocity.y * sin
}

fn unwrap_delta(delta: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    if delta > PI {
        delta - TAU
    } else if delta < -PI {
        delta + TAU
    } else {
        delta
    }
}

#[test]
fn forward_step_reaches_95_percent_within_1s_with_under_15_percent_overshoot() {
    let mut quad = hovering(0.3);
    quad.set_setpoint(Setpoint::body(0.8, 0.0, ALTITUDE_M));
    let mut rise_time_s = None;
    let mut max_speed = f32::MIN;
    for i in 1..=1000 {
        quad.step(DT);
        let speed = forward_speed(&quad);
        if rise_time_s.is_none() && speed >= 0.76 {
            rise_time_s = Some(i as f32 * DT);
        }
        max_speed = max_speed.max(speed);
    }
    let final_speed = forward_speed(&quad);
    println!(
        "forward 0.8 m/s: 95% at {rise_time_s:?} s, max {max_speed:.3} m/s ({:.1}% overshoot), at 5 s {final_speed:.3} m/s",
        (max_speed / 0.8 - 1.0) * 100.0
    );
    let rise_time_s = rise_time_s.expect("never reached 0.76 m/s");
    assert!(rise_time_s <= 1.0, "95% reached at {rise_time_s} s");
    assert!(max_speed < 0.92, "max forward speed {max_speed} m/s");
    assert!((final_speed - 0.8).abs() < 0.02, "speed at 5 s {final_speed} m/s");
}

#[test]
fn forward_step_at_400hz_matches_200hz() {
    let speeds_at = |dt: f32| {
        let mut quad = hovering(0.3);
        quad.set_setpoint(Setpoint::body(0.8, 0.0, ALTITUDE_M));
        let steps_per_100ms = (0.1 / dt).round() as usize;
        (0..20)
            .map(|_| {
                (0..steps_per_100ms).for_each(|_| quad.step(dt));
                forward_speed(&quad)
            })
            .collect::<Vec<f32>>()
    };
    let (slow, fast) = (speeds_at(DT), speeds_at(DT / 2.0));
    for (i, (a, b)) in slow.iter().zip(&fast).enumerate() {
        assert!(
            (a - b).abs() < 0.02,
            "at {:.1} s: {a} m/s at 200 Hz, {b} m/s at 400 Hz",
            (i + 1) as f32 * 0.1
        );
    }
}

/// Measured yaw rate (heading change per step) over 3 s after 0.5 s of settling: (min, max), rad/s.
fn settled_yaw_rate_range(rate_rps: f32) -> (f32, f32) {
    let mut quad = hovering(3.0); // close to ±π, so the wrap is crossed
    quad.set_setpoint(Setpoint::body(0.0, rate_rps, ALTITUDE_M));
    let mut previous = quad.heading();
    let (mut low, mut high) = (f32::MAX, f32::MIN);
    for i in 1..=700 {
        quad.step(DT);
        let rate = unwrap_delta(quad.heading() - previous) / DT;
        previous = quad.heading();
        if i > 100 {
            low = low.min(rate);
            high = high.max(rate);
        }
    }
    println!("yaw rate {rate_rps} rad/s: measured {low:.4}..{high:.4} rad/s from 0.5 s to 3.5 s");
    (low, high)
}

#[test]
fn yaw_rate_half_radian_per_second_is_tracked_within_10_percent() {
    let (low, high) = settled_yaw_rate_range(0.5);
    assert!(low >= 0.45 && high <= 0.55, "measured {low}..{high} rad/s");
}

#[test]
fn yaw_rate_minus_quarter_radian_per_second_is_tracked_within_10_percent() {
    let (low, high) = settled_yaw_rate_range(-0.25);
    assert!(low >= -0.275 && high <= -0.225, "measured {low}..{high} rad/s");
}
