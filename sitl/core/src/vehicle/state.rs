//! The vehicle's physical state, the plain struct the model, controller and front ends share.

use nalgebra::{UnitQuaternion, Vector3};

/// Rigid-body and motor state of the quadrotor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    /// Body centre, m, world ENU (x east, y north, z up; the floor is z = 0).
    pub position: Vector3<f32>,
    /// Velocity of the body centre, m/s, world ENU.
    pub velocity: Vector3<f32>,
    /// Rotation from body FLU (x forward, y left, z up) to world ENU.
    pub attitude: UnitQuaternion<f32>,
    /// Angular velocity, rad/s, body FLU (x roll, y pitch, z yaw; right-handed).
    pub body_rates: Vector3<f32>,
    /// Thrust each motor produces, N, after the motor lag (motor order of [`super::FrameParams`]).
    pub motor_thrust: [f32; 4],
    /// True while the landing gear rests on the floor (the floor held the vehicle up this step).
    pub on_ground: bool,
}

impl VehicleState {
    /// At rest on the floor: body centre at `position`, level, facing `yaw` (rad, ENU), motors off.
    pub fn at_rest(position: Vector3<f32>, yaw: f32) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            body_rates: Vector3::zeros(),
            motor_thrust: [0.0; 4],
            on_ground: true,
        }
    }

    /// Yaw, rad, counter-clockwise from east, in (−π, π]: the heading of the body x axis projected on
    /// the horizontal plane.
    pub fn heading(&self) -> f32 {
        heading_of(&self.attitude)
    }
}

/// Yaw of an attitude, rad, in (−π, π].
pub(crate) fn heading_of(attitude: &UnitQuaternion<f32>) -> f32 {
    let q = attitude.quaternion();
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    if yaw <= -std::f32::consts::PI { std::f32::consts::PI } else { yaw }
}
