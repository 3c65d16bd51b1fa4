//! The motor mixer: collective thrust and body torques → four motor thrusts, with ArduCopter-style
//! saturation handling (roll/pitch first, then collective, yaw gets what headroom is left).

use nalgebra::Vector3;

use super::frame::{FrameParams, MOTOR_YAW_SIGN};

/// Splits `collective_n` (N, along body +z) and `torque_nm` (N·m, body FLU) into per-motor thrust
/// commands, N, each in `[0, max_thrust_per_motor_n]`.
///
/// When the demand does not fit the motors: roll/pitch torque is kept (scaled down only if it alone
/// exceeds the motors' range), the collective is then moved just enough to make room for it, and the
/// yaw torque is scaled down to whatever headroom remains, so that thrust has priority over yaw.
pub fn mix(collective_n: f32, torque_nm: &Vector3<f32>, params: &FrameParams) -> [f32; 4] {
    let max = params.max_thrust_per_motor_n;
    let positions = params.motor_positions_m();
    // Columns of the X-layout allocation matrix are orthogonal: Σx² = Σy² = 4d², Σsign² = 4.
    let four_d_squared = 2.0 * params.arm_length_m * params.arm_length_m;
    let yaw_scale = 1.0 / (4.0 * params.yaw_torque_per_thrust_m);

    let mut roll_pitch = [0.0f32; 4];
    let mut yaw = [0.0f32; 4];
    for i in 0..4 {
        let [x, y] = positions[i];
        roll_pitch[i] = (torque_nm.x * y - torque_nm.y * x) / four_d_squared;
        yaw[i] = torque_nm.z * MOTOR_YAW_SIGN[i] * yaw_scale;
    }

    let (mut low, mut high) = min_max(&roll_pitch);
    if high - low > max {
        let shrink = max / (high - low);
        roll_pitch.iter_mut().for_each(|t| *t *= shrink);
        (low, high) = min_max(&roll_pitch);
    }
    let base = (collective_n / 4.0).clamp(-low, max - high);

    let mut yaw_fraction = 1.0f32;
    for i in 0..4 {
        let without_yaw = base + roll_pitch[i];
        if yaw[i] > 0.0 {
            yaw_fraction = yaw_fraction.min((max - without_yaw) / yaw[i]);
        } else if yaw[i] < 0.0 {
            yaw_fraction = yaw_fraction.min(-without_yaw / yaw[i]);
        }
    }
    let yaw_fraction = yaw_fraction.max(0.0);

    let mut command = [0.0f32; 4];
    for i in 0..4 {
        command[i] = (base + roll_pitch[i] + yaw_fraction * yaw[i]).clamp(0.0, max);
    }
    command
}

/// Body torque, N·m (FLU), that four motor thrusts (N) produce: the mixer's forward model.
pub fn motor_torque(thrust_n: &[f32; 4], params: &FrameParams) -> Vector3<f32> {
    let positions = params.motor_positions_m();
    let mut torque = Vector3::zeros();
    for i in 0..4 {
        let [x, y] = positions[i];
        torque.x += y * thrust_n[i];
        torque.y -= x * thrust_n[i];
        torque.z += MOTOR_YAW_SIGN[i] * params.yaw_torque_per_thrust_m * thrust_n[i];
    }
    torque
}

fn min_max(values: &[f32; 4]) -> (f32, f32) {
    values.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
}
