//! The setpoints the modes share: hold, climb, land, fly to, and the spin-idle on the floor.

use depthnav_contract::frames::wrap_pi;

use super::types::{Settings, VehicleView};
use crate::vehicle::{HorizontalSetpoint, Setpoint, VerticalSetpoint, YawSetpoint};

/// How close to a target height counts as there, m.
pub const HEIGHT_TOLERANCE_M: f32 = 0.1;

/// Armed on the floor: ArduCopter's spin-idle. Demanding a descent keeps the thrust low, so the vehicle
/// neither hops nor looks airborne to the land detector.
pub fn ground_idle() -> Setpoint {
    Setpoint {
        horizontal: HorizontalSetpoint::World { east_mps: 0.0, north_mps: 0.0 },
        vertical: VerticalSetpoint::ClimbRate { mps: -1.0 },
        yaw: YawSetpoint::Rate { rps: 0.0 },
    }
}

/// Holds position and height `p`, heading kept.
pub fn hold_at(p: [f32; 3]) -> Setpoint {
    Setpoint {
        horizontal: HorizontalSetpoint::Position { east_m: p[0], north_m: p[1] },
        vertical: VerticalSetpoint::Altitude { metres: p[2] },
        yaw: YawSetpoint::Rate { rps: 0.0 },
    }
}

/// Climbs (or descends) to `p` and holds there.
pub fn climb_to(p: [f32; 3]) -> Setpoint {
    hold_at(p)
}

/// Descends at LAND_SPEED over `xy`.
pub fn land_at(xy: [f32; 2], settings: &Settings) -> Setpoint {
    Setpoint {
        horizontal: HorizontalSetpoint::Position { east_m: xy[0], north_m: xy[1] },
        vertical: VerticalSetpoint::ClimbRate { mps: -settings.land_speed_mps.abs() },
        yaw: YawSetpoint::Rate { rps: 0.0 },
    }
}

/// Flies to `target` facing it while farther than a metre (ArduCopter's WP_YAW_BEHAVIOR 2).
pub fn fly_to(target: [f32; 3], view: &VehicleView) -> Setpoint {
    let (de, dn) = (target[0] - view.position[0], target[1] - view.position[1]);
    let yaw = if (de * de + dn * dn).sqrt() > 1.0 {
        YawSetpoint::Heading { rad: wrap_pi(dn.atan2(de)) }
    } else {
        YawSetpoint::Rate { rps: 0.0 }
    };
    Setpoint {
        horizontal: HorizontalSetpoint::Position { east_m: target[0], north_m: target[1] },
        vertical: VerticalSetpoint::Altitude { metres: target[2] },
        yaw,
    }
}

/// Distance from `p` to `xy` in the horizontal plane, m.
pub fn horizontal_distance(p: [f32; 3], xy: [f32; 2]) -> f32 {
    ((p[0] - xy[0]).powi(2) + (p[1] - xy[1]).powi(2)).sqrt()
}

/// Distance between two points, m.
pub fn distance(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
