//! Altitude hold while flying the paper's actions.
//!
//! Expected physics: the collective is divided by the cosine of the actual tilt and the climb-rate PI
//! corrects what is left, so switching every 0.2 s between the ten actions (forward 0.8 or 0.4 m/s ×
//! yaw rate ±0.5, ±0.25, 0 rad/s), in a seeded random order for 30 s, keeps the body centre within
//! 0.1 m of the 1.5 m altitude setpoint.

use depthnav_contract::{ACTIONS, POLICY_PERIOD_S};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sitl::vehicle::{ControllerGains, FrameParams, Quadrotor, Setpoint};

const DT: f32 = 0.005;
const ALTITUDE_M: f32 = 1.5;

#[test]
fn altitude_stays_within_10cm_through_30s_of_random_actions() {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.0, 0.0, ALTITUDE_M), 0.0);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let substeps = (POLICY_PERIOD_S / DT).round() as usize;
    let policy_steps = (30.0 / POLICY_PERIOD_S).round() as usize;
    let mut worst_error_m = 0.0f32;
    let mut max_tilt_rad = 0.0f32;
    for _ in 0..policy_steps {
        let action = ACTIONS[rng.random_range(0..ACTIONS.len())];
        quad.set_setpoint(Setpoint::body(action.forward_mps, action.yaw_rate_rps, ALTITUDE_M));
        for _ in 0..substeps {
            quad.step(DT);
            worst_error_m = worst_error_m.max((quad.state().position.z - ALTITUDE_M).abs());
            let up = quad.state().attitude * Vector3::z();
            max_tilt_rad = max_tilt_rad.max(up.z.clamp(-1.0, 1.0).acos());
        }
    }
    println!(
        "random actions, 30 s: worst altitude error {:.1} mm, max tilt {:.1}°",
        worst_error_m * 1000.0,
        max_tilt_rad.to_degrees()
    );
    assert!(worst_error_m < 0.1, "altitude error reached {worst_error_m} m");
}
