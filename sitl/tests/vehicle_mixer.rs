//! The X-layout motor mixer and its saturation handling.
//!
//! Expected physics: within the motors' range the mixer is exact (its thrusts reproduce the demanded
//! collective and torques); when a yaw demand does not fit, the yaw torque is cut and the collective
//! and roll/pitch torques are kept (thrust has priority over yaw).

use nalgebra::Vector3;
use sitl::vehicle::FrameParams;
use sitl::vehicle::mixer::{mix, motor_torque};

#[test]
fn unsaturated_demand_is_reproduced_exactly() {
    let params = FrameParams::default();
    let torque = Vector3::new(0.05, -0.03, 0.02);
    let thrust = mix(10.0, &torque, &params);
    let total: f32 = thrust.iter().sum();
    assert!((total - 10.0).abs() < 1e-4);
    assert!((motor_torque(&thrust, &params) - torque).norm() < 1e-5);
}

#[test]
fn yaw_gives_way_to_thrust_when_motors_saturate() {
    let params = FrameParams::default();
    let collective = 0.9 * 4.0 * params.max_thrust_per_motor_n;
    let torque = Vector3::new(0.0, 0.0, 1.0);
    let thrust = mix(collective, &torque, &params);
    let total: f32 = thrust.iter().sum();
    let produced = motor_torque(&thrust, &params);
    assert!((total - collective).abs() < 1e-3, "collective {total} N instead of {collective} N");
    assert!(produced.z > 0.0 && produced.z < torque.z, "yaw torque {}", produced.z);
    assert!(thrust.iter().all(|&t| (0.0..=params.max_thrust_per_motor_n).contains(&t)));
}
