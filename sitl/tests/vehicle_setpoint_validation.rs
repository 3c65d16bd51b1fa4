//! Non-finite setpoints: validating commands is the MAVLink layer's job, but a NaN or infinite value
//! reaching the vehicle must not turn its state into NaN. `set_setpoint` ignores such a setpoint and
//! keeps the previous one, so the flight carries on exactly as if it had never been sent.

use nalgebra::Vector3;
use sitl::vehicle::{
    ControllerGains, FrameParams, HorizontalSetpoint, Quadrotor, Setpoint, VerticalSetpoint,
    YawSetpoint,
};

const DT: f32 = 0.005;

fn state_is_finite(quad: &Quadrotor) -> bool {
    let s = quad.state();
    s.position.iter().chain(s.velocity.iter()).chain(s.body_rates.iter()).all(|v| v.is_finite())
        && s.attitude.coords.iter().all(|v| v.is_finite())
        && s.motor_thrust.iter().all(|v| v.is_finite())
}

#[test]
fn non_finite_setpoints_are_ignored_and_the_previous_one_kept() {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.0, 0.0, 1.5), 0.0);
    let good = Setpoint::body(0.8, 0.25, 1.5);
    quad.set_setpoint(good);
    let mut reference = quad.clone();

    let bad = [
        Setpoint::body(f32::NAN, 0.0, 1.5),
        Setpoint::body(0.4, f32::INFINITY, 1.5),
        Setpoint::body(0.4, 0.0, f32::NAN),
        Setpoint {
            horizontal: HorizontalSetpoint::Body { forward_mps: 0.4, left_mps: f32::NAN },
            ..good
        },
        Setpoint {
            horizontal: HorizontalSetpoint::World { east_mps: f32::NEG_INFINITY, north_mps: 0.0 },
            ..good
        },
        Setpoint {
            horizontal: HorizontalSetpoint::Position { east_m: 1.0, north_m: f32::NAN },
            ..good
        },
        Setpoint { vertical: VerticalSetpoint::ClimbRate { mps: f32::NAN }, ..good },
        Setpoint { yaw: YawSetpoint::Heading { rad: f32::NAN }, ..good },
    ];
    for setpoint in bad {
        assert!(!setpoint.is_finite());
        quad.set_setpoint(setpoint);
        assert_eq!(*quad.setpoint(), good, "{setpoint:?} replaced the setpoint");
        for _ in 0..40 {
            quad.step(DT);
            reference.step(DT);
        }
        assert!(state_is_finite(&quad));
        assert_eq!(quad.state(), reference.state());
    }
}

#[test]
fn non_finite_time_steps_do_nothing() {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.0, 0.0, 1.5), 0.0);
    let before = *quad.state();
    for dt in [f32::NAN, f32::INFINITY, 0.0, -0.005] {
        quad.step(dt);
    }
    assert_eq!(*quad.state(), before);
}

#[test]
fn extreme_finite_setpoints_are_capped_by_the_limits() {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.0, 0.0, 1.5), 0.0);
    quad.set_setpoint(Setpoint {
        horizontal: HorizontalSetpoint::Body { forward_mps: 1e30, left_mps: -1e30 },
        vertical: VerticalSetpoint::ClimbRate { mps: 1e30 },
        yaw: YawSetpoint::Rate { rps: -1e30 },
    });
    for _ in 0..400 {
        quad.step(DT);
        assert!(state_is_finite(&quad));
    }
    let gains = *quad.gains();
    assert!(quad.state().velocity.xy().norm() <= gains.max_speed_mps * 1.1);
    assert!(quad.state().velocity.z <= gains.max_climb_mps * 1.1);
}
