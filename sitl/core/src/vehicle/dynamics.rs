//! Rigid-body dynamics of the quadrotor and its contact with the floor (ArduPilot's `SIM_Multicopter`).

use nalgebra::{UnitQuaternion, Vector3};

use super::frame::FrameParams;
use super::mixer::motor_torque;
use super::motor::spin_motors;
use super::state::{VehicleState, heading_of};

/// Advances `state` by `dt` seconds under the motor thrust commands `command_n` (N, motor order):
/// motor lag → forces and torques → semi-implicit Euler (velocities first, then position and attitude,
/// the quaternion renormalised) → floor contact.
///
/// Forces, world ENU: thrust along body +z, gravity, linear drag `−c·v`. Torques, body FLU: the motors'
/// roll/pitch moments and rotor-drag yaw torque, angular drag `−c·ω`, and the gyroscopic term `−ω×Iω`.
pub fn step(state: &mut VehicleState, command_n: &[f32; 4], params: &FrameParams, dt: f32) {
    spin_motors(&mut state.motor_thrust, command_n, params, dt);
    let total_thrust: f32 = state.motor_thrust.iter().sum();
    let thrust_world = state.attitude * Vector3::new(0.0, 0.0, total_thrust);

    let mut force = thrust_world - state.velocity * params.linear_drag_n_per_mps;
    force.z -= params.weight_n();
    state.velocity += force * (dt / params.mass_kg);
    state.position += state.velocity * dt;

    let inertia = params.inertia_kgm2;
    let rates = state.body_rates;
    let torque = motor_torque(&state.motor_thrust, params)
        - rates * params.angular_drag_nm_per_rps
        - rates.cross(&inertia.component_mul(&rates));
    state.body_rates += torque.component_div(&inertia) * dt;
    state.attitude *= UnitQuaternion::from_scaled_axis(state.body_rates * dt);
    state.attitude.renormalize();

    floor_contact(state, params, thrust_world.z, dt);
}

/// The floor at z = 0 holds the body centre at `gear_height_m`: it stops downward motion, levels the
/// vehicle (keeping its heading) and brakes horizontal and yaw motion with Coulomb friction from the
/// part of the weight the thrust does not carry. Touching the floor is not a crash.
fn floor_contact(state: &mut VehicleState, params: &FrameParams, thrust_up_n: f32, dt: f32) {
    if state.position.z > params.gear_height_m {
        state.on_ground = false;
        return;
    }
    state.on_ground = true;
    state.position.z = params.gear_height_m;
    state.velocity.z = state.velocity.z.max(0.0);
    state.attitude =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading_of(&state.attitude));
    state.body_rates.x = 0.0;
    state.body_rates.y = 0.0;

    let friction_n = params.ground_friction * (params.weight_n() - thrust_up_n).max(0.0);
    let speed_loss = friction_n / params.mass_kg * dt;
    let speed = state.velocity.xy().norm();
    let keep = if speed > speed_loss { (speed - speed_loss) / speed } else { 0.0 };
    state.velocity.x *= keep;
    state.velocity.y *= keep;

    // The gear's feet sit about an arm length from the centre.
    let yaw_rate_loss = friction_n * params.arm_length_m / params.inertia_kgm2.z * dt;
    let yaw_rate = state.body_rates.z;
    state.body_rates.z = if yaw_rate.abs() > yaw_rate_loss {
        yaw_rate - yaw_rate_loss.copysign(yaw_rate)
    } else {
        0.0
    };
}
