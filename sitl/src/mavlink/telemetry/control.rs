//! What the controller is asked and what it does: POSITION_TARGET_LOCAL_NED (GUIDED's target),
//! RC_CHANNELS (the absent transmitter) and SERVO_OUTPUT_RAW (the simulated motors).

use mavlink::dialects::ardupilotmega::{
    MavFrame, MavMessage, POSITION_TARGET_LOCAL_NED_DATA, PositionTargetTypemask, RC_CHANNELS_DATA,
    SERVO_OUTPUT_RAW_DATA,
};

use depthnav_contract::frames::{enu_to_ned, enu_yaw_to_ned};

use super::Snapshot;
use crate::mavlink::autopilot::{GuidedTarget, YawTarget};

/// POSITION_TARGET_LOCAL_NED: in GUIDED, the target flown now (the takeoff climb's, the last
/// SET_POSITION_TARGET's, or the position held), in LOCAL_NED relative to home; `None` outside
/// GUIDED, as ArduCopter sends it only there. The type mask marks what means something: a position
/// or a velocity (a level velocity target's vz 0 holds the altitude), with its horizontal
/// acceleration where it carries one (afz 0: the controller feeds no vertical one forward); the
/// yaw or yaw rate the target carries, both ignored when it holds the heading. (ArduCopter always
/// marks yaw and yaw rate ignored and sends them as 0.)
pub(super) fn position_target_local_ned(s: &Snapshot) -> Option<MavMessage> {
    use PositionTargetTypemask as M;
    let accel_ignore = M::POSITION_TARGET_TYPEMASK_AX_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE;
    let mut type_mask = M::empty();
    let (mut position, mut velocity, mut accel) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    let yaw = match s.guided? {
        GuidedTarget::Position { position: p, yaw } => {
            position = s.relative_ned(p);
            type_mask |= accel_ignore
                | M::POSITION_TARGET_TYPEMASK_VX_IGNORE
                | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
                | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE;
            yaw
        }
        GuidedTarget::Velocity { velocity: v, accel: a, yaw } => {
            velocity = enu_to_ned(v);
            if a == [0.0; 2] {
                type_mask |= accel_ignore;
            } else {
                accel = enu_to_ned([a[0], a[1], 0.0]);
            }
            type_mask |= M::POSITION_TARGET_TYPEMASK_X_IGNORE
                | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
                | M::POSITION_TARGET_TYPEMASK_Z_IGNORE;
            yaw
        }
    };
    let (yaw, yaw_rate) = match yaw {
        YawTarget::Hold => {
            type_mask |= M::POSITION_TARGET_TYPEMASK_YAW_IGNORE
                | M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
            (0.0, 0.0)
        }
        YawTarget::Heading(enu) => {
            type_mask |= M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
            (enu_yaw_to_ned(enu), 0.0)
        }
        // Counter-clockwise (ENU) positive → clockwise (NED) positive.
        YawTarget::Rate(ccw) => {
            type_mask |= M::POSITION_TARGET_TYPEMASK_YAW_IGNORE;
            (0.0, -ccw)
        }
    };
    Some(MavMessage::POSITION_TARGET_LOCAL_NED(POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: s.time_boot_ms(),
        x: position[0],
        y: position[1],
        z: position[2],
        vx: velocity[0],
        vy: velocity[1],
        vz: velocity[2],
        afx: accel[0],
        afy: accel[1],
        afz: accel[2],
        yaw,
        yaw_rate,
        type_mask,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
    }))
}

/// PWM of a stick or switch at rest, µs.
const PWM_MIN: u16 = 1000;
const PWM_MID: u16 = 1500;
/// What RC_CHANNELS and SERVO_OUTPUT_RAW send for a channel that does not exist.
const UNUSED: u16 = u16::MAX;

/// RC_CHANNELS of a transmitter at rest, as none is connected: roll, pitch and yaw (channels 1,
/// 2, 4) centred, throttle (3) low, switches 5–8 low; 8 channels, RSSI 255 (unknown, as
/// ArduPilot reports it without an RSSI source). The autopilot reads none of them.
pub(super) fn rc_channels(s: &Snapshot) -> MavMessage {
    MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
        time_boot_ms: s.time_boot_ms(),
        chan1_raw: PWM_MID,
        chan2_raw: PWM_MID,
        chan3_raw: PWM_MIN,
        chan4_raw: PWM_MID,
        chan5_raw: PWM_MIN,
        chan6_raw: PWM_MIN,
        chan7_raw: PWM_MIN,
        chan8_raw: PWM_MIN,
        chan9_raw: UNUSED,
        chan10_raw: UNUSED,
        chan11_raw: UNUSED,
        chan12_raw: UNUSED,
        chan13_raw: UNUSED,
        chan14_raw: UNUSED,
        chan15_raw: UNUSED,
        chan16_raw: UNUSED,
        chan17_raw: UNUSED,
        chan18_raw: UNUSED,
        chancount: 8,
        rssi: u8::MAX,
    })
}

/// A motor's thrust share (0–1) as the PWM an ESC would be given, µs: 1000 + 1000 × share.
fn motor_pwm(share: f32) -> u16 {
    PWM_MIN + (share.clamp(0.0, 1.0) * 1000.0).round() as u16
}

/// SERVO_OUTPUT_RAW, outputs 1–4 the four motors (ArduCopter's QUAD/X order) from the thrust the
/// simulated motors produce now: 1000 µs at no thrust (disarmed, once the motors have spun down),
/// about 1450 in a hover, 2000 at full thrust. The share is mapped linearly: this is not what
/// ArduCopter would output (it applies MOT_THST_EXPO, MOT_SPIN_MIN and the battery voltage), only
/// a faithful picture of each motor's thrust. Outputs 5–16 are not assigned (0, as ArduPilot).
pub(super) fn servo_output_raw(s: &Snapshot) -> MavMessage {
    let [m1, m2, m3, m4] = s.motor_share.map(motor_pwm);
    MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
        // µs since boot in 32 bits: wraps after 71 minutes, as on ArduPilot.
        time_usec: (s.time_s * 1e6) as u64 as u32,
        servo1_raw: m1,
        servo2_raw: m2,
        servo3_raw: m3,
        servo4_raw: m4,
        servo5_raw: 0,
        servo6_raw: 0,
        servo7_raw: 0,
        servo8_raw: 0,
        port: 0,
        servo9_raw: 0,
        servo10_raw: 0,
        servo11_raw: 0,
        servo12_raw: 0,
        servo13_raw: 0,
        servo14_raw: 0,
        servo15_raw: 0,
        servo16_raw: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::super::tests::snapshot;
    use super::*;

    fn target(s: &Snapshot) -> POSITION_TARGET_LOCAL_NED_DATA {
        match position_target_local_ned(s) {
            Some(MavMessage::POSITION_TARGET_LOCAL_NED(t)) => t,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn position_target_reports_a_velocity() {
        assert_eq!(position_target_local_ned(&snapshot()), None, "not in GUIDED");
        let velocity = GuidedTarget::Velocity {
            velocity: [0.5, 1.0, 0.0],
            accel: [0.0; 2],
            yaw: YawTarget::Hold,
        };
        let t = target(&Snapshot { guided: Some(velocity), ..snapshot() });
        // Velocity only, heading held: the mask a velocity-only setpoint carries (3527).
        assert_eq!(t.type_mask.bits(), 3527);
        assert_eq!((t.vx, t.vy, t.vz), (1.0, 0.5, -0.0));
        assert_eq!(t.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED);
        assert_eq!(t.time_boot_ms, 12_500);
    }

    #[test]
    fn position_target_reports_the_acceleration_a_target_carries() {
        // East 0.8 m/s turning left: the turn's 0.4 m/s² to the north.
        let turning = GuidedTarget::Velocity {
            velocity: [0.8, 0.0, 0.0],
            accel: [0.0, 0.4],
            yaw: YawTarget::Rate(0.5),
        };
        let t = target(&Snapshot { guided: Some(turning), ..snapshot() });
        assert_eq!(t.type_mask.bits(), 1031, "velocity + acceleration + yaw rate");
        assert_eq!((t.afx, t.afy, t.afz), (0.4, 0.0, -0.0), "NED: north first");
    }

    #[test]
    fn position_target_carries_yaw_rate_or_heading() {
        let rate = GuidedTarget::Velocity {
            velocity: [0.0, 0.8, 0.2],
            accel: [0.0; 2],
            yaw: YawTarget::Rate(0.3),
        };
        let t = target(&Snapshot { guided: Some(rate), ..snapshot() });
        assert_eq!(t.type_mask.bits(), 1479, "velocity + yaw rate");
        assert_eq!((t.vx, t.vy, t.vz, t.yaw_rate), (0.8, 0.0, -0.2, -0.3));
        // A position relative to home (0, 0, 0.1), facing north (ENU π/2 = NED 0).
        let north = std::f32::consts::FRAC_PI_2;
        let position =
            GuidedTarget::Position { position: [3.0, 4.0, 1.6], yaw: YawTarget::Heading(north) };
        let t = target(&Snapshot { guided: Some(position), ..snapshot() });
        use PositionTargetTypemask as M;
        assert_eq!(
            t.type_mask,
            M::POSITION_TARGET_TYPEMASK_VX_IGNORE
                | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
                | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE
                | M::POSITION_TARGET_TYPEMASK_AX_IGNORE
                | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
                | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE
                | M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
        );
        assert_eq!((t.x, t.y), (4.0, 3.0));
        assert!((t.z + 1.5).abs() < 1e-6 && t.yaw.abs() < 1e-6, "{t:?}");
    }

    #[test]
    fn sticks_centred_throttle_low() {
        let MavMessage::RC_CHANNELS(rc) = rc_channels(&snapshot()) else { panic!() };
        assert_eq!(
            [rc.chan1_raw, rc.chan2_raw, rc.chan3_raw, rc.chan4_raw],
            [1500, 1500, 1000, 1500]
        );
        assert_eq!((rc.chancount, rc.chan9_raw, rc.rssi), (8, u16::MAX, 255));
    }

    #[test]
    fn servo_outputs_follow_the_motors() {
        let s = Snapshot { motor_share: [0.0, 0.45, 1.0, 1.5], ..snapshot() };
        let MavMessage::SERVO_OUTPUT_RAW(o) = servo_output_raw(&s) else { panic!() };
        assert_eq!(
            [o.servo1_raw, o.servo2_raw, o.servo3_raw, o.servo4_raw],
            [1000, 1450, 2000, 2000]
        );
        assert_eq!((o.servo5_raw, o.port, o.time_usec), (0, 0, 12_500_000));
    }
}
