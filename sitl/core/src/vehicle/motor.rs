//! Motors as first-order lags from commanded to produced thrust (ArduPilot's `SIM_Motor`).

use super::frame::FrameParams;

/// Advances the four motors by `dt` seconds: each thrust (N) moves toward its command (clamped to
/// `[0, max_thrust_per_motor_n]`) with the frame's motor time constant.
pub fn spin_motors(thrust_n: &mut [f32; 4], command_n: &[f32; 4], params: &FrameParams, dt: f32) {
    let blend = if params.motor_time_constant_s > 0.0 {
        1.0 - (-dt / params.motor_time_constant_s).exp()
    } else {
        1.0
    };
    for (thrust, &command) in thrust_n.iter_mut().zip(command_n) {
        let target = command.clamp(0.0, params.max_thrust_per_motor_n);
        *thrust += (target - *thrust) * blend;
    }
}
