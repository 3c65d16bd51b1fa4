//! SET_POSITION_TARGET_LOCAL_NED as ArduCopter reads it (`GCS_MAVLINK_Copter::
//! handle_message_set_position_target_local_ned`): frame, type_mask, and what the vehicle is asked
//! to do, turned into a world-frame [`GuidedTarget`].
//!
//! - Frames LOCAL_NED (1, relative to the origin, ArduPilot's EKF origin), LOCAL_OFFSET_NED (7, position relative to the vehicle,
//!   velocity in NED), BODY_NED (8) and BODY_OFFSET_NED (9) (both: position and velocity in the
//!   vehicle's yaw-aligned frame, position relative to the vehicle; yaw relative to the heading).
//!   Body vectors are rotated by the heading when the message arrives, as ArduPilot does.
//! - type_mask: position is ignored only when all three position bits are set (likewise velocity,
//!   acceleration); velocity alone (3527: yaw held; 1479: with yaw rate), velocity and
//!   acceleration (1031: with yaw rate; ArduCopter's `set_velaccel`: the horizontal acceleration
//!   is rotated like the velocity, fed forward and moves the held velocity on as it ages; the
//!   vertical one is checked but not fed forward), position alone, or position and velocity.
//!   Force targets, and acceleration alone or with a position, are refused.
//! - A NaN, infinite or implausible value in a field that is used refuses the whole message; the
//!   caller stops the vehicle and reports the reason.

// The body frames are deprecated in MAVLink (2019) but are what ArduPilot reads and the companion
// sends.
#![allow(deprecated)]

use depthnav_contract::frames::{ned_yaw_to_enu, wrap_pi};
use mavlink::dialects::ardupilotmega::MavFrame;

use crate::mavlink::autopilot::{GuidedTarget, YawTarget};
use crate::mavlink::mav_frame;

/// Vehicle state a setpoint is interpreted against (world ENU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Body centre, m, ENU.
    pub position: [f32; 3],
    /// Heading, rad, ENU (counter-clockwise from east).
    pub yaw: f32,
}

/// SET_POSITION_TARGET_LOCAL_NED's fields that matter, as numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalTarget {
    /// `MAV_FRAME` number (an unsupported one is refused by its number).
    pub frame: u8,
    /// `POSITION_TARGET_TYPEMASK` bits.
    pub type_mask: u16,
    /// Position x, y, z, m (NED or FRD by frame).
    pub position: [f32; 3],
    /// Velocity, m/s (NED or FRD by frame).
    pub velocity: [f32; 3],
    /// Acceleration, m/s².
    pub acceleration: [f32; 3],
    /// Yaw, rad (NED heading, or relative for body frames).
    pub yaw: f32,
    /// Yaw rate, rad/s, clockwise positive (NED).
    pub yaw_rate: f32,
}

/// Type mask bits, from the crate's `POSITION_TARGET_TYPEMASK`.
pub mod mask {
    use mavlink::dialects::ardupilotmega::PositionTargetTypemask as T;

    /// All three position bits.
    pub const POSITION: u16 = T::POSITION_TARGET_TYPEMASK_X_IGNORE.bits()
        | T::POSITION_TARGET_TYPEMASK_Y_IGNORE.bits()
        | T::POSITION_TARGET_TYPEMASK_Z_IGNORE.bits();
    /// All three velocity bits.
    pub const VELOCITY: u16 = T::POSITION_TARGET_TYPEMASK_VX_IGNORE.bits()
        | T::POSITION_TARGET_TYPEMASK_VY_IGNORE.bits()
        | T::POSITION_TARGET_TYPEMASK_VZ_IGNORE.bits();
    /// All three acceleration bits.
    pub const ACCELERATION: u16 = T::POSITION_TARGET_TYPEMASK_AX_IGNORE.bits()
        | T::POSITION_TARGET_TYPEMASK_AY_IGNORE.bits()
        | T::POSITION_TARGET_TYPEMASK_AZ_IGNORE.bits();
    /// Acceleration is a force.
    pub const FORCE: u16 = T::POSITION_TARGET_TYPEMASK_FORCE_SET.bits();
    /// Ignore yaw.
    pub const YAW: u16 = T::POSITION_TARGET_TYPEMASK_YAW_IGNORE.bits();
    /// Ignore yaw rate.
    pub const YAW_RATE: u16 = T::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE.bits();
}

/// Largest speed component accepted, m/s: more is a bug in the sender, not a command.
pub const MAX_SPEED_MPS: f32 = 30.0;
/// Largest position or offset component accepted, m.
pub const MAX_DISTANCE_M: f32 = 10_000.0;
/// Largest acceleration component accepted, m/s².
pub const MAX_ACCEL_MPS2: f32 = 100.0;
/// Largest yaw rate accepted, rad/s.
pub const MAX_YAW_RATE_RPS: f32 = 10.0;

fn check(name: &str, values: &[f32], limit: f32) -> Result<(), String> {
    for (axis, v) in ["x", "y", "z"].iter().zip(values) {
        let label = if values.len() == 1 { name.to_string() } else { format!("{name} {axis}") };
        if !v.is_finite() {
            return Err(format!("{label} is {v}"));
        }
        if v.abs() > limit {
            return Err(format!("{label} {v} beyond ±{limit}"));
        }
    }
    Ok(())
}

/// Rotates a yaw-aligned `[forward, right]` vector (FRD) to world `[east, north]`.
fn body_frd_to_en(v: [f32; 2], yaw_enu: f32) -> [f32; 2] {
    let (forward, left) = (v[0], -v[1]);
    let (s, c) = yaw_enu.sin_cos();
    [c * forward - s * left, s * forward + c * left]
}

/// Interprets a SET_POSITION_TARGET_LOCAL_NED against the vehicle's pose and the local origin
/// (ArduPilot's EKF origin, world ENU). `Err` says why it was refused.
pub fn interpret(t: &LocalTarget, pose: Pose, origin: [f32; 3]) -> Result<GuidedTarget, String> {
    use MavFrame::*;
    let frame = match mav_frame::of(t.frame) {
        Some(
            f @ (MAV_FRAME_LOCAL_NED
            | MAV_FRAME_LOCAL_OFFSET_NED
            | MAV_FRAME_BODY_NED
            | MAV_FRAME_BODY_OFFSET_NED),
        ) => f,
        _ => return Err(format!("frame {} not supported", t.frame)),
    };
    let body = matches!(frame, MAV_FRAME_BODY_NED | MAV_FRAME_BODY_OFFSET_NED);
    let m = t.type_mask;
    let pos_ignore = m & mask::POSITION == mask::POSITION;
    let vel_ignore = m & mask::VELOCITY == mask::VELOCITY;
    let acc_ignore = m & mask::ACCELERATION == mask::ACCELERATION;
    if m & mask::FORCE != 0 {
        return Err("force targets not supported".into());
    }
    let velocity_alone = pos_ignore && !vel_ignore;
    if !acc_ignore && !velocity_alone {
        return Err("acceleration is supported with a velocity alone".into());
    }
    if pos_ignore && vel_ignore {
        return Err(format!("type_mask {m} sets neither position nor velocity"));
    }

    let yaw = if m & mask::YAW == 0 {
        check("yaw", &[t.yaw], 4.0 * std::f32::consts::PI)?;
        let enu = if body { wrap_pi(pose.yaw - t.yaw) } else { ned_yaw_to_enu(t.yaw) };
        YawTarget::Heading(enu)
    } else if m & mask::YAW_RATE == 0 {
        check("yaw rate", &[t.yaw_rate], MAX_YAW_RATE_RPS)?;
        // NED yaw rate is clockwise positive; ENU counter-clockwise.
        YawTarget::Rate(-t.yaw_rate)
    } else {
        YawTarget::Hold
    };

    if !pos_ignore {
        check("position", &t.position, MAX_DISTANCE_M)?;
        let [n, e, d] = t.position;
        let position = match frame {
            MAV_FRAME_LOCAL_NED => [origin[0] + e, origin[1] + n, origin[2] - d],
            MAV_FRAME_LOCAL_OFFSET_NED => {
                [pose.position[0] + e, pose.position[1] + n, pose.position[2] - d]
            }
            _ => {
                let [de, dn] = body_frd_to_en([n, e], pose.yaw);
                [pose.position[0] + de, pose.position[1] + dn, pose.position[2] - d]
            }
        };
        if !vel_ignore {
            check("velocity", &t.velocity, MAX_SPEED_MPS)?;
        }
        return Ok(GuidedTarget::Position { position, yaw });
    }

    check("velocity", &t.velocity, MAX_SPEED_MPS)?;
    let to_en = |[n, e]: [f32; 2]| if body { body_frd_to_en([n, e], pose.yaw) } else { [e, n] };
    let [vn, ve, vd] = t.velocity;
    let [east, north] = to_en([vn, ve]);
    let accel = if acc_ignore {
        [0.0; 2]
    } else {
        check("acceleration", &t.acceleration, MAX_ACCEL_MPS2)?;
        to_en([t.acceleration[0], t.acceleration[1]])
    };
    Ok(GuidedTarget::Velocity { velocity: [east, north, -vd], accel, yaw })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    const MAV_FRAME_LOCAL_NED: u8 = MavFrame::MAV_FRAME_LOCAL_NED as u8;
    const MAV_FRAME_LOCAL_OFFSET_NED: u8 = MavFrame::MAV_FRAME_LOCAL_OFFSET_NED as u8;
    const MAV_FRAME_BODY_NED: u8 = MavFrame::MAV_FRAME_BODY_NED as u8;
    const MAV_FRAME_BODY_OFFSET_NED: u8 = MavFrame::MAV_FRAME_BODY_OFFSET_NED as u8;

    const VELOCITY_ONLY: u16 = 3527;
    const VELOCITY_YAW_RATE: u16 = 1479;
    const VELOCITY_ACCEL_YAW_RATE: u16 = 1031;
    const POSITION_ONLY: u16 = 3576;

    fn target(frame: u8, type_mask: u16) -> LocalTarget {
        LocalTarget {
            frame,
            type_mask,
            position: [0.0; 3],
            velocity: [0.0; 3],
            acceleration: [0.0; 3],
            yaw: 0.0,
            yaw_rate: 0.0,
        }
    }

    fn close(a: [f32; 3], b: [f32; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    // Facing north (ENU yaw π/2) at (1, 2, 1.6), home on the floor at (0, 0, 0.1).
    const POSE: Pose = Pose { position: [1.0, 2.0, 1.6], yaw: FRAC_PI_2 };
    const HOME: [f32; 3] = [0.0, 0.0, 0.1];

    #[test]
    fn body_velocity_is_rotated_by_the_heading() {
        let mut t = target(MAV_FRAME_BODY_OFFSET_NED, VELOCITY_YAW_RATE);
        t.velocity = [1.0, 0.5, 0.0]; // forward 1, right 0.5
        t.yaw_rate = 0.3; // clockwise
        match interpret(&t, POSE, HOME).unwrap() {
            GuidedTarget::Velocity { velocity, accel, yaw } => {
                // Facing north: forward = north, right = east.
                assert!(close(velocity, [0.5, 1.0, 0.0]), "{velocity:?}");
                assert_eq!(accel, [0.0; 2]);
                assert_eq!(yaw, YawTarget::Rate(-0.3));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn body_acceleration_is_rotated_with_the_velocity() {
        // What the companion sends turning right: forward 0.8 m/s, the turn's 0.4 m/s² to the
        // right (0.5 rad/s clockwise × 0.8 m/s).
        let mut t = target(MAV_FRAME_BODY_NED, VELOCITY_ACCEL_YAW_RATE);
        t.velocity = [0.8, 0.0, 0.0];
        t.acceleration = [0.0, 0.4, 0.0];
        t.yaw_rate = 0.5;
        let GuidedTarget::Velocity { velocity, accel, yaw } = interpret(&t, POSE, HOME).unwrap()
        else {
            panic!()
        };
        // Facing north: forward = north, right = east.
        assert!(close(velocity, [0.0, 0.8, 0.0]), "{velocity:?}");
        assert!(close([accel[0], accel[1], 0.0], [0.4, 0.0, 0.0]), "{accel:?}");
        assert_eq!(yaw, YawTarget::Rate(-0.5));
        // LOCAL_NED: north, east as given.
        t.frame = MAV_FRAME_LOCAL_NED;
        let GuidedTarget::Velocity { accel, .. } = interpret(&t, POSE, HOME).unwrap() else {
            panic!()
        };
        assert_eq!(accel, [0.4, 0.0]);
        // Checked like the velocity; refused alone, with a position, or as a force.
        t.acceleration[1] = f32::NAN;
        assert_eq!(interpret(&t, POSE, HOME).unwrap_err(), "acceleration y is NaN");
        let alone = target(MAV_FRAME_LOCAL_NED, VELOCITY_ACCEL_YAW_RATE | mask::VELOCITY);
        assert!(interpret(&alone, POSE, HOME).unwrap_err().contains("velocity alone"));
        let with_position = target(MAV_FRAME_LOCAL_NED, VELOCITY_ACCEL_YAW_RATE & !mask::POSITION);
        assert!(interpret(&with_position, POSE, HOME).is_err());
        let force = target(MAV_FRAME_LOCAL_NED, VELOCITY_ACCEL_YAW_RATE | mask::FORCE);
        assert_eq!(interpret(&force, POSE, HOME).unwrap_err(), "force targets not supported");
    }

    #[test]
    fn local_ned_velocity_and_yaw_hold() {
        let mut t = target(MAV_FRAME_LOCAL_NED, VELOCITY_ONLY);
        t.velocity = [1.0, 2.0, -0.5];
        assert_eq!(
            interpret(&t, POSE, HOME).unwrap(),
            GuidedTarget::Velocity {
                velocity: [2.0, 1.0, 0.5],
                accel: [0.0; 2],
                yaw: YawTarget::Hold
            }
        );
    }

    #[test]
    fn positions_by_frame() {
        let mut t = target(MAV_FRAME_LOCAL_NED, POSITION_ONLY);
        t.position = [3.0, 4.0, -1.5];
        let GuidedTarget::Position { position, .. } = interpret(&t, POSE, HOME).unwrap() else {
            panic!()
        };
        assert!(close(position, [4.0, 3.0, 1.6]));
        t.frame = MAV_FRAME_LOCAL_OFFSET_NED;
        let GuidedTarget::Position { position, .. } = interpret(&t, POSE, HOME).unwrap() else {
            panic!()
        };
        assert!(close(position, [5.0, 5.0, 3.1]));
        t.frame = MAV_FRAME_BODY_NED;
        t.position = [1.0, 0.0, 0.0]; // one metre ahead = north
        let GuidedTarget::Position { position, .. } = interpret(&t, POSE, HOME).unwrap() else {
            panic!()
        };
        assert!(close(position, [1.0, 3.0, 1.6]), "{position:?}");
    }

    #[test]
    fn yaw_is_absolute_ned_or_relative_in_body_frames() {
        let mut t = target(MAV_FRAME_LOCAL_NED, POSITION_ONLY & !mask::YAW);
        t.yaw = 0.0; // north
        let GuidedTarget::Position { yaw, .. } = interpret(&t, POSE, HOME).unwrap() else {
            panic!()
        };
        assert_eq!(yaw, YawTarget::Heading(FRAC_PI_2));
        t.frame = MAV_FRAME_BODY_NED;
        t.yaw = FRAC_PI_2; // 90° clockwise of the heading = east
        let GuidedTarget::Position { yaw, .. } = interpret(&t, POSE, HOME).unwrap() else {
            panic!()
        };
        assert_eq!(yaw, YawTarget::Heading(0.0));
    }

    #[test]
    fn bad_values_are_refused_with_a_reason() {
        let mut t = target(MAV_FRAME_BODY_NED, VELOCITY_ONLY);
        t.velocity[0] = f32::NAN;
        assert_eq!(interpret(&t, POSE, HOME).unwrap_err(), "velocity x is NaN");
        t.velocity[0] = f32::INFINITY;
        assert!(interpret(&t, POSE, HOME).unwrap_err().contains("inf"));
        t.velocity[0] = 500.0;
        assert!(interpret(&t, POSE, HOME).unwrap_err().contains("beyond"));
        // An unused field may hold anything (ArduPilot ignores it too).
        t.velocity[0] = 1.0;
        t.position = [f32::NAN; 3];
        assert!(interpret(&t, POSE, HOME).is_ok());
        let mut r = target(MAV_FRAME_BODY_NED, VELOCITY_YAW_RATE);
        r.yaw_rate = f32::NAN;
        assert_eq!(interpret(&r, POSE, HOME).unwrap_err(), "yaw rate is NaN");
    }

    #[test]
    fn mask_bits_are_mavlinks() {
        assert_eq!((mask::POSITION, mask::VELOCITY, mask::ACCELERATION), (7, 56, 448));
        assert_eq!((mask::FORCE, mask::YAW, mask::YAW_RATE), (512, 1024, 2048));
    }

    #[test]
    fn unsupported_frames_and_masks_are_refused() {
        assert!(interpret(&target(6, VELOCITY_ONLY), POSE, HOME).is_err());
        assert!(interpret(&target(MAV_FRAME_LOCAL_NED, 0xffff), POSE, HOME).is_err());
        // Acceleration with a position (velocity ignored), and a force.
        assert!(interpret(&target(MAV_FRAME_LOCAL_NED, 0b110_000_111_000), POSE, HOME).is_err());
        assert!(interpret(&target(MAV_FRAME_LOCAL_NED, 0b111_000_000_111), POSE, HOME).is_err());
        // Velocity and acceleration, yaw and yaw rate ignored: ArduCopter's set_velaccel.
        assert!(interpret(&target(MAV_FRAME_LOCAL_NED, 0b110_000_000_111), POSE, HOME).is_ok());
    }
}
