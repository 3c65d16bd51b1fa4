//! Frame conventions.
//!
//! The simulator works in ENU (x east, y north, z up) with an FLU body frame (x forward, y left,
//! z up); yaw is counter-clockwise from east. MAVLink and ArduPilot use NED (x north, y east, z down)
//! with an FRD body frame; yaw is clockwise from north. These functions are the only place the two meet.

use std::f32::consts::FRAC_PI_2;

/// ENU position or velocity `[east, north, up]` → NED `[north, east, down]`.
pub fn enu_to_ned(v: [f32; 3]) -> [f32; 3] {
    [v[1], v[0], -v[2]]
}

/// NED `[north, east, down]` → ENU `[east, north, up]`.
pub fn ned_to_enu(v: [f32; 3]) -> [f32; 3] {
    [v[1], v[0], -v[2]]
}

/// FLU body vector `[forward, left, up]` ↔ FRD `[forward, right, down]` (the map is its own inverse).
pub fn flu_frd(v: [f32; 3]) -> [f32; 3] {
    [v[0], -v[1], -v[2]]
}

/// ENU yaw (rad, counter-clockwise from east) → NED heading (rad, clockwise from north), in (−π, π].
pub fn enu_yaw_to_ned(yaw_enu: f32) -> f32 {
    wrap_pi(FRAC_PI_2 - yaw_enu)
}

/// NED heading (rad, clockwise from north) → ENU yaw (rad, counter-clockwise from east), in (−π, π].
pub fn ned_yaw_to_enu(yaw_ned: f32) -> f32 {
    wrap_pi(FRAC_PI_2 - yaw_ned)
}

/// Wraps an angle into (−π, π].
pub fn wrap_pi(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let r = a.rem_euclid(TAU);
    if r > PI { r - TAU } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_trip() {
        let v = [1.0, 2.0, 3.0];
        assert_eq!(ned_to_enu(enu_to_ned(v)), v);
        assert_eq!(flu_frd(flu_frd(v)), v);
        for yaw in [-3.0f32, -1.0, 0.0, 0.5, 3.1] {
            assert!((ned_yaw_to_enu(enu_yaw_to_ned(yaw)) - yaw).abs() < 1e-5);
        }
    }

    #[test]
    fn east_is_ninety_degrees_in_ned() {
        assert!((enu_yaw_to_ned(0.0) - FRAC_PI_2).abs() < 1e-6);
        assert!(enu_yaw_to_ned(FRAC_PI_2).abs() < 1e-6);
    }
}
