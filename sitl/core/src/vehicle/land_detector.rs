//! The land detector, as ArduCopter's: landed once the vehicle has sat on the floor with low thrust
//! for a second.

use super::frame::FrameParams;
use super::state::VehicleState;

/// Seconds the landed condition must hold before the vehicle counts as landed.
pub const LAND_DETECT_S: f32 = 1.0;
/// Total thrust below this fraction of the weight counts as "low thrust".
pub const LANDED_THRUST_FRACTION: f32 = 0.25;

/// Times how long the vehicle has rested on the floor with low thrust.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LandDetector {
    /// Time the landed condition has held, s, capped at [`LAND_DETECT_S`].
    landed_for_s: f32,
}

impl LandDetector {
    /// A detector that already reports landed (a vehicle placed on the floor).
    pub fn landed() -> Self {
        Self { landed_for_s: LAND_DETECT_S }
    }

    /// A detector that reports flying (a vehicle placed in the air).
    pub fn flying() -> Self {
        Self { landed_for_s: 0.0 }
    }

    /// Updates with the state after a physics step of `dt` seconds.
    pub fn update(&mut self, state: &VehicleState, params: &FrameParams, dt: f32) {
        let thrust: f32 = state.motor_thrust.iter().sum();
        if state.on_ground && thrust < LANDED_THRUST_FRACTION * params.weight_n() {
            self.landed_for_s = (self.landed_for_s + dt).min(LAND_DETECT_S);
        } else {
            self.landed_for_s = 0.0;
        }
    }

    /// True once the landed condition has held for [`LAND_DETECT_S`].
    pub fn is_landed(&self) -> bool {
        // The sum of f32 steps may fall a hair short of the exact second.
        self.landed_for_s >= LAND_DETECT_S * 0.999
    }
}
