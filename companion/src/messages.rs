//! The MAVLink messages the companion sends: its heartbeat, operator messages and body-frame
//! velocity setpoints.

use depthnav_contract::Action;
use depthnav_contract::frames::flu_frd;
use mavlink::dialects::common::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavFrame, MavMessage, MavModeFlag,
    MavSeverity, MavState, MavType, PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA,
    STATUSTEXT_DATA, TIMESYNC_DATA,
};
use num_traits::FromPrimitive;

/// MAV_COMP_ID_ONBOARD_COMPUTER: the component id a companion computer uses.
pub const COMPANION_COMPONENT_ID: u8 = 191;

/// ArduPilot's "velocity + acceleration + yaw rate" type_mask (1031): position and yaw ignored.
pub const TYPE_MASK_VELOCITY_ACCEL_YAW_RATE: PositionTargetTypemask = {
    use PositionTargetTypemask as T;
    T::POSITION_TARGET_TYPEMASK_X_IGNORE
        .union(T::POSITION_TARGET_TYPEMASK_Y_IGNORE)
        .union(T::POSITION_TARGET_TYPEMASK_Z_IGNORE)
        .union(T::POSITION_TARGET_TYPEMASK_YAW_IGNORE)
};

/// ArduPilot's "velocity + yaw rate" type_mask (1479): position, acceleration and yaw ignored.
pub const TYPE_MASK_VELOCITY_YAW_RATE: PositionTargetTypemask = {
    use PositionTargetTypemask as T;
    T::POSITION_TARGET_TYPEMASK_X_IGNORE
        .union(T::POSITION_TARGET_TYPEMASK_Y_IGNORE)
        .union(T::POSITION_TARGET_TYPEMASK_Z_IGNORE)
        .union(T::POSITION_TARGET_TYPEMASK_AX_IGNORE)
        .union(T::POSITION_TARGET_TYPEMASK_AY_IGNORE)
        .union(T::POSITION_TARGET_TYPEMASK_AZ_IGNORE)
        .union(T::POSITION_TARGET_TYPEMASK_YAW_IGNORE)
};

/// A velocity command in MAVLink's BODY_NED frame: FRD axes (forward, right, down), heading-aligned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyVelocity {
    /// Forward, m/s.
    pub forward_mps: f32,
    /// Right, m/s.
    pub right_mps: f32,
    /// Down, m/s (0 holds altitude).
    pub down_mps: f32,
    /// Yaw rate, rad/s, positive clockwise seen from above (MAVLink's sign).
    pub yaw_rate_cw_rps: f32,
    /// Acceleration to the right, m/s², fed forward (0: the velocity alone is sent).
    pub right_accel_mps2: f32,
}

impl BodyVelocity {
    /// Hover in place: zero velocity, zero yaw rate.
    pub const STOP: Self = Self {
        forward_mps: 0.0,
        right_mps: 0.0,
        down_mps: 0.0,
        yaw_rate_cw_rps: 0.0,
        right_accel_mps2: 0.0,
    };

    /// The command for a policy action (FLU, counter-clockwise yaw), with a vertical speed
    /// `down_mps`; with `accel_feedforward`, the turn's centripetal acceleration ω × v.
    ///
    /// Why the acceleration: ArduCopter's GUIDED turns a body-frame velocity into a north/east one
    /// when it arrives and holds it there, so in a turn the course lags the heading (a chord where
    /// the policy learned an arc). With the acceleration it moves the held velocity on and feeds
    /// the acceleration forward, and the vehicle flies the arc (docs/sitl-mavlink.md).
    pub fn from_action(action: &Action, down_mps: f32, accel_feedforward: bool) -> Self {
        let [forward_mps, right_mps, _] = flu_frd([action.forward_mps, 0.0, 0.0]);
        // Angular velocity maps between FLU and FRD like any body vector.
        let [_, _, yaw_rate_cw_rps] = flu_frd([0.0, 0.0, action.yaw_rate_rps]);
        // (0, 0, ω) × (v, 0, 0) = (0, ω v, 0): to the right for a clockwise turn.
        let right_accel_mps2 = if accel_feedforward { yaw_rate_cw_rps * forward_mps } else { 0.0 };
        Self { forward_mps, right_mps, down_mps, yaw_rate_cw_rps, right_accel_mps2 }
    }
}

/// A TIMESYNC request stamped `local_ns` (this side's clock): the autopilot answers with its own
/// time in `tc1` and `ts1` echoed (crate::clock).
pub fn timesync_request(local_ns: i64, target: (u8, u8)) -> MavMessage {
    MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: 0,
        ts1: local_ns,
        target_system: target.0,
        target_component: target.1,
    })
}

/// SET_POSITION_TARGET_LOCAL_NED in BODY_NED with velocity + yaw rate (type_mask 1479), and the
/// acceleration where there is one (1031).
// MAVLink deprecates BODY_NED for BODY_FRD, but ArduPilot accepts only BODY_NED (8) for this message.
#[allow(deprecated)]
pub fn setpoint(v: &BodyVelocity, target: (u8, u8), time_boot_ms: u32) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms,
        target_system: target.0,
        target_component: target.1,
        coordinate_frame: MavFrame::MAV_FRAME_BODY_NED,
        type_mask: if v.right_accel_mps2 == 0.0 {
            TYPE_MASK_VELOCITY_YAW_RATE
        } else {
            TYPE_MASK_VELOCITY_ACCEL_YAW_RATE
        },
        vx: v.forward_mps,
        vy: v.right_mps,
        vz: v.down_mps,
        afy: v.right_accel_mps2,
        yaw_rate: v.yaw_rate_cw_rps,
        ..Default::default()
    })
}

/// The companion's 1 Hz heartbeat as an onboard controller.
pub fn heartbeat(active: bool) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: if active {
            MavState::MAV_STATE_ACTIVE
        } else {
            MavState::MAV_STATE_STANDBY
        },
        mavlink_version: 3,
    })
}

/// MAV_CMD_SET_MESSAGE_INTERVAL (511): stream message `id` every `interval_s` seconds.
pub fn message_interval(target: (u8, u8), id: u32, interval_s: f32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        target_system: target.0,
        target_component: target.1,
        param1: id as f32,
        param2: interval_s * 1e6,
        ..Default::default()
    })
}

/// A STATUSTEXT (at most 50 bytes are sent; longer text is cut).
pub fn statustext(severity: u8, text: &str) -> MavMessage {
    // Out-of-range severities read as the least severe, DEBUG.
    let severity = MavSeverity::from_u8(severity).unwrap_or(MavSeverity::MAV_SEVERITY_DEBUG);
    let mut end = text.len().min(50);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: text[..end].into(),
        id: 0,
        chunk_seq: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthnav_contract::ACTIONS;

    #[test]
    fn left_turn_is_negative_mavlink_yaw_rate() {
        // ACTIONS[0] turns left (counter-clockwise) at 0.5 rad/s.
        let v = BodyVelocity::from_action(&ACTIONS[0], 0.0, false);
        assert_eq!(
            v,
            BodyVelocity {
                forward_mps: 0.8,
                right_mps: 0.0,
                down_mps: 0.0,
                yaw_rate_cw_rps: -0.5,
                right_accel_mps2: 0.0,
            }
        );
        let v = BodyVelocity::from_action(&ACTIONS[9], 0.0, false);
        assert_eq!(v.yaw_rate_cw_rps, 0.5);
        assert_eq!(v.forward_mps, 0.4);
    }

    #[test]
    fn the_turns_acceleration_points_into_the_turn() {
        // Left at 0.5 rad/s, 0.8 m/s: 0.4 m/s² to the left; right at 0.5 rad/s, 0.4 m/s: 0.2 to
        // the right; straight on: none, and the velocity-only mask.
        assert_eq!(BodyVelocity::from_action(&ACTIONS[0], 0.0, true).right_accel_mps2, -0.4);
        assert_eq!(BodyVelocity::from_action(&ACTIONS[9], 0.0, true).right_accel_mps2, 0.2);
        let turning = setpoint(&BodyVelocity::from_action(&ACTIONS[0], 0.0, true), (1, 1), 0);
        let straight = setpoint(&BodyVelocity::from_action(&ACTIONS[2], 0.0, true), (1, 1), 0);
        let (
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(t),
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(s),
        ) = (turning, straight)
        else {
            panic!("wrong message")
        };
        assert_eq!((t.type_mask.bits(), t.afx, t.afy, t.afz), (1031, 0.0, -0.4, 0.0));
        assert_eq!((s.type_mask.bits(), s.afy), (1479, 0.0));
    }

    #[test]
    #[allow(deprecated)]
    fn setpoint_is_body_ned_velocity_and_yaw_rate() {
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) =
            setpoint(&BodyVelocity::from_action(&ACTIONS[3], 0.0, false), (1, 1), 42)
        else {
            panic!("wrong message")
        };
        assert_eq!(m.type_mask.bits(), 1479);
        assert_eq!(m.coordinate_frame, MavFrame::MAV_FRAME_BODY_NED);
        assert_eq!((m.vx, m.vy, m.vz, m.yaw_rate), (0.8, 0.0, 0.0, 0.25));
        assert_eq!((m.target_system, m.target_component), (1, 1));
    }

    #[test]
    fn statustext_is_cut_at_a_char_boundary() {
        let MavMessage::STATUSTEXT(m) = statustext(4, &"é".repeat(40)) else {
            panic!("wrong message")
        };
        assert_eq!(m.text.to_str().unwrap().len(), 50);
    }
}
