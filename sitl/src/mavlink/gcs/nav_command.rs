//! The commands that change how the vehicle flies now, as ArduCopter's `GCS_MAVLINK_Copter`
//! handles them: DO_CHANGE_SPEED, CONDITION_YAW, DO_REPOSITION and DO_SET_HOME. Each decodes its params into
//! the autopilot's terms (m/s, a heading in rad ENU, a GUIDED position target) and refuses what
//! it cannot use before anything changes.

use depthnav_contract::frames::{enu_yaw_to_ned, ned_yaw_to_enu};
use mavlink::dialects::ardupilotmega::{
    MavDoRepositionFlags, MavFrame, MavResult, MavSeverity, SpeedType,
};
use num_traits::FromPrimitive;

use super::guided::{global_to_local_ned, home_up_m};
use super::position_target::{LocalTarget, Pose, interpret, mask};
use super::{Context, status_text};
use crate::mavlink::autopilot::Mode;
use crate::mavlink::mav_frame;
use crate::mavlink::raw::CommandRequest;

/// The largest speed DO_CHANGE_SPEED takes, m/s: WPNAV_SPEED's largest value (2000 cm/s).
pub const MAX_CHANGE_SPEED_MPS: f32 = 20.0;

fn refuse(cx: &mut Context, result: MavResult, text: &str) -> MavResult {
    status_text(cx.out, MavSeverity::MAV_SEVERITY_WARNING, text);
    result
}

/// DO_CHANGE_SPEED: param1 speed type (air- and groundspeed are the horizontal speed, as in
/// Copter), param2 the speed, m/s. DENIED for a speed that is not a positive number (NaN
/// included) or over [`MAX_CHANGE_SPEED_MPS`], or an unknown type; FAILED for climb and descent
/// speeds (not simulated) and outside GUIDED, AUTO and RTL (Copter's other modes refuse it).
pub fn change_speed(cx: &mut Context, cmd: &CommandRequest) -> MavResult {
    use SpeedType::*;
    let (kind, mps) = (cmd.param(1), cmd.param(2));
    // `mps > 0.0` is false for NaN.
    if !(mps > 0.0 && mps <= MAX_CHANGE_SPEED_MPS) {
        let text = format!("Change speed: {mps} m/s refused (0 < speed <= {MAX_CHANGE_SPEED_MPS})");
        return refuse(cx, MavResult::MAV_RESULT_DENIED, &text);
    }
    let kind = if kind.is_finite() && kind >= 0.0 { SpeedType::from_f32(kind) } else { None };
    match kind {
        Some(SPEED_TYPE_AIRSPEED | SPEED_TYPE_GROUNDSPEED) => {
            match cx.autopilot.set_position_speed(mps) {
                Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
                Err(reason) => refuse(cx, MavResult::MAV_RESULT_FAILED, &reason),
            }
        }
        Some(SPEED_TYPE_CLIMB_SPEED | SPEED_TYPE_DESCENT_SPEED) => {
            refuse(cx, MavResult::MAV_RESULT_FAILED, "Change speed: climb/descent not simulated")
        }
        None => refuse(cx, MavResult::MAV_RESULT_DENIED, "Change speed: unknown speed type"),
    }
}

/// CONDITION_YAW: param1 angle (deg, 0–360), param3 direction (−1 CCW, 1 CW, 0 shortest),
/// param4 1 = relative to the heading, 0 absolute (anything else FAILED, as in Copter). GUIDED in
/// flight only; the turn rate (param2) is the controller's.
pub fn condition_yaw(cx: &mut Context, cmd: &CommandRequest) -> MavResult {
    let (angle, direction, relative) = (cmd.param(1), cmd.param(3), cmd.param(4));
    if !(0.0..=360.0).contains(&angle) || !(relative == 0.0 || relative == 1.0) {
        return MavResult::MAV_RESULT_FAILED;
    }
    let heading_ned = if relative == 1.0 {
        let sign = if direction < 0.0 { -1.0 } else { 1.0 };
        enu_yaw_to_ned(cx.view.yaw) + sign * angle.to_radians()
    } else {
        angle.to_radians()
    };
    match cx.autopilot.condition_yaw(ned_yaw_to_enu(heading_ned), &cx.view) {
        Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
        Err(_) => MavResult::MAV_RESULT_FAILED,
    }
}

/// DO_REPOSITION (COMMAND_INT): fly to x/y (latitude/longitude ×1e7) at z (m, by the frame) in
/// GUIDED, switching to GUIDED first when param2 has MAV_DO_REPOSITION_FLAGS_CHANGE_MODE.
/// DENIED outside GUIDED without that flag, for a frame without latitude/longitude, a bad or
/// 0/0 position, a NaN altitude or 0 above home (Copter's `Location::sanitize` refusals), or a
/// target over 10 km away; FAILED on the floor (GUIDED here flies targets only in the air) or
/// when GUIDED cannot be entered. Speed (param1) and yaw (param4) are ignored, as in Copter.
/// A COMMAND_LONG is UNSUPPORTED.
pub fn reposition(cx: &mut Context, cmd: &CommandRequest) -> MavResult {
    let Some(frame) = cmd.frame else {
        return MavResult::MAV_RESULT_UNSUPPORTED;
    };
    let flags = cmd.param(2);
    let change_mode = flags.is_finite()
        && MavDoRepositionFlags::from_bits_truncate(flags as u16)
            .contains(MavDoRepositionFlags::MAV_DO_REPOSITION_FLAGS_CHANGE_MODE);
    let in_guided = cx.autopilot.mode() == Mode::Guided;
    if !in_guided && !change_mode {
        return refuse(cx, MavResult::MAV_RESULT_DENIED, "Reposition: not in GUIDED");
    }
    let (lat, lon) = (cmd.x, cmd.y);
    let text = if !mav_frame::is_global(frame) {
        Some(format!("Reposition: frame {frame} has no latitude/longitude"))
    } else if lat.abs() > 90e7 || lon.abs() > 180e7 || (lat == 0.0 && lon == 0.0) {
        Some(format!("Reposition: bad position {lat}, {lon}"))
    } else if !cmd.z.is_finite() || (cmd.z == 0.0 && !mav_frame::is_amsl(frame)) {
        Some(format!("Reposition: bad altitude {}", cmd.z))
    } else {
        None
    };
    if let Some(text) = text {
        return refuse(cx, MavResult::MAV_RESULT_DENIED, &text);
    }
    let target = LocalTarget {
        frame: MavFrame::MAV_FRAME_LOCAL_NED as u8,
        type_mask: mask::VELOCITY | mask::ACCELERATION | mask::YAW | mask::YAW_RATE,
        position: global_to_local_ned(&cx.geo, home_up_m(cx), frame, lat as i32, lon as i32, cmd.z),
        velocity: [0.0; 3],
        acceleration: [0.0; 3],
        yaw: 0.0,
        yaw_rate: 0.0,
    };
    let pose = Pose { position: cx.view.position, yaw: cx.view.yaw };
    let target = match interpret(&target, pose, cx.autopilot.origin()) {
        Ok(t) => t,
        Err(reason) => {
            return refuse(cx, MavResult::MAV_RESULT_DENIED, &format!("Reposition: {reason}"));
        }
    };
    if !cx.autopilot.armed() || cx.autopilot.landed() {
        return refuse(cx, MavResult::MAV_RESULT_FAILED, "Reposition: not flying");
    }
    if !in_guided && cx.autopilot.set_mode(Mode::Guided, &cx.view, cx.missions.commands()).is_err()
    {
        return MavResult::MAV_RESULT_FAILED;
    }
    if cx.autopilot.guided_target(Ok(target), &cx.view) {
        MavResult::MAV_RESULT_ACCEPTED
    } else {
        MavResult::MAV_RESULT_FAILED
    }
}

/// The farthest DO_SET_HOME puts home from the origin, m: ArduPilot refuses a home over 50 km
/// from the EKF origin (`AP_AHRS::set_home`, `far_from_EKF_origin`).
pub const MAX_HOME_FROM_ORIGIN_M: f32 = 50_000.0;

/// DO_SET_HOME (COMMAND_LONG or COMMAND_INT), as ArduPilot's `handle_command_do_set_home`:
/// param1 1, or latitude and longitude both 0, puts home where the vehicle is; otherwise at
/// x/y (a COMMAND_LONG's param5/param6 in degrees with param7 AMSL, as ArduPilot converts it; a
/// COMMAND_INT's ×1e7 with z by its frame). Home is then locked: arming no longer moves it. RTL
/// flies to it, heights above home and the circle fence are measured from it, mission item 0
/// and HOME_POSITION (sent to every link after the ACK) report it; the LOCAL_NED frames and
/// GPS_GLOBAL_ORIGIN keep the origin. DENIED for a frame without latitude/longitude, a position
/// off the globe or a non-finite altitude; FAILED over 50 km from the origin.
pub fn set_home(cx: &mut Context, cmd: &CommandRequest) -> MavResult {
    let origin = cx.autopilot.origin();
    let here = cmd.param(1) == 1.0 || (cmd.x == 0.0 && cmd.y == 0.0);
    let home = if here {
        cx.view.position
    } else {
        let (lat, lon, frame) = match cmd.frame {
            Some(frame) => (cmd.x, cmd.y, frame),
            None => (cmd.x * 1e7, cmd.y * 1e7, MavFrame::MAV_FRAME_GLOBAL as u8),
        };
        let text = if !mav_frame::is_global(frame) {
            Some(format!("SetHome: frame {frame} has no latitude/longitude"))
        } else if !(lat.abs() <= 90e7 && lon.abs() <= 180e7) {
            Some(format!("SetHome: bad position {lat}, {lon}"))
        } else if !cmd.z.is_finite() {
            Some(format!("SetHome: bad altitude {}", cmd.z))
        } else {
            None
        };
        if let Some(text) = text {
            return refuse(cx, MavResult::MAV_RESULT_DENIED, &text);
        }
        let [n, e, d] =
            global_to_local_ned(&cx.geo, home_up_m(cx), frame, lat as i32, lon as i32, cmd.z);
        [origin[0] + e, origin[1] + n, origin[2] - d]
    };
    let from_origin = [home[0] - origin[0], home[1] - origin[1], home[2] - origin[2]];
    if from_origin[0].hypot(from_origin[1]) > MAX_HOME_FROM_ORIGIN_M {
        return refuse(cx, MavResult::MAV_RESULT_FAILED, "SetHome: over 50 km from the origin");
    }
    // Mission item 0 follows when the handler's report takes the autopilot's HomeMoved.
    cx.autopilot.set_home(home);
    MavResult::MAV_RESULT_ACCEPTED
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::MavCmd;

    use crate::mavlink::autopilot::{GuidedTarget, Mode, YawTarget};
    use crate::mavlink::gcs::Followup;
    use crate::mavlink::gcs::command::HOME_POSITION_ID;
    use crate::mavlink::gcs::harness::{HOME, Harness, text};
    use crate::mavlink::geo::GeoOrigin;

    use super::*;

    const ACCEPTED: MavResult = MavResult::MAV_RESULT_ACCEPTED;
    const DENIED: MavResult = MavResult::MAV_RESULT_DENIED;
    const FAILED: MavResult = MavResult::MAV_RESULT_FAILED;
    const RELATIVE: MavFrame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT;

    fn speed(h: &mut Harness, kind: f32, mps: f32) -> MavResult {
        h.command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, [kind, mps, -1.0, 0.0, 0.0, 0.0, 0.0]);
        let acks = h.acks();
        assert_eq!(acks.len(), 1);
        assert_eq!(acks[0].0, 178);
        acks[0].1
    }

    #[test]
    fn change_speed_sets_guided_position_speed_until_the_mode_changes() {
        let mut h = Harness::airborne();
        assert_eq!(h.autopilot.position_speed_mps(), None);
        assert_eq!(speed(&mut h, 1.0, 0.8), ACCEPTED);
        assert_eq!(h.autopilot.position_speed_mps(), Some(0.8));
        // Airspeed is groundspeed, as in Copter.
        assert_eq!(speed(&mut h, 0.0, 1.2), ACCEPTED);
        assert_eq!(h.autopilot.position_speed_mps(), Some(1.2));
        h.command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        h.acks();
        assert_eq!(h.autopilot.position_speed_mps(), None, "LOITER: WPNAV_SPEED");
        assert_eq!(speed(&mut h, 1.0, 1.0), FAILED, "not in LOITER");
        assert_eq!(h.autopilot.position_speed_mps(), None);
        h.command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        h.acks();
        assert_eq!(h.autopilot.position_speed_mps(), None, "a new GUIDED starts at WPNAV_SPEED");
    }

    #[test]
    fn bad_speeds_are_denied_and_change_nothing() {
        let mut h = Harness::airborne();
        assert_eq!(speed(&mut h, 1.0, 1.5), ACCEPTED);
        for bad in [f32::NAN, 0.0, -1.0, f32::INFINITY, 20.5, 1e9] {
            assert_eq!(speed(&mut h, 1.0, bad), DENIED, "{bad}");
            assert_eq!(h.autopilot.position_speed_mps(), Some(1.5), "{bad}");
        }
        assert_eq!(speed(&mut h, 4.0, 1.0), DENIED, "unknown type");
        assert_eq!(speed(&mut h, f32::NAN, 1.0), DENIED, "NaN type");
        assert_eq!(speed(&mut h, 2.0, 1.0), FAILED, "climb speed");
        assert_eq!(h.autopilot.position_speed_mps(), Some(1.5));
        h.command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, [1.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let messages = h.messages();
        let said = text(&messages[0]).unwrap();
        assert!(said.starts_with("Change speed: NaN m/s refused"), "{said}");
    }

    #[test]
    fn condition_yaw_takes_only_relative_0_or_1() {
        let mut h = Harness::airborne();
        h.command(MavCmd::MAV_CMD_CONDITION_YAW, [90.0, 0.0, 1.0, 0.5, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks(), [(115, FAILED)]);
        h.command(MavCmd::MAV_CMD_CONDITION_YAW, [f32::NAN, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks(), [(115, FAILED)]);
        // Facing east (ENU 0): 30° clockwise relative is NED 120°, ENU -30°.
        h.command(MavCmd::MAV_CMD_CONDITION_YAW, [30.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks(), [(115, ACCEPTED)]);
        match h.autopilot.guided_now() {
            Some(GuidedTarget::Position { yaw: YawTarget::Heading(rad), .. }) => {
                assert!((rad + 30f32.to_radians()).abs() < 1e-5, "{rad}");
            }
            other => panic!("{other:?}"),
        }
    }

    /// Latitude/longitude ×1e7 of `[east, north]` metres from home.
    fn lat_lon(east: f64, north: f64) -> [i32; 2] {
        let g = GeoOrigin::default();
        let lat = g.lat_deg + north / 111_319.5;
        let lon = g.lon_deg + east / (111_319.5 * g.lat_deg.to_radians().cos());
        [(lat * 1e7).round() as i32, (lon * 1e7).round() as i32]
    }

    fn reposition(h: &mut Harness, frame: MavFrame, flags: f32, xy: [i32; 2], z: f32) -> MavResult {
        h.command_int(MavCmd::MAV_CMD_DO_REPOSITION, frame, [-1.0, flags, 0.0, f32::NAN], xy, z);
        let acks = h.acks();
        assert_eq!(acks.len(), 1);
        assert_eq!(acks[0].0, 192);
        acks[0].1
    }

    fn guided_position(h: &Harness) -> [f32; 3] {
        match h.autopilot.guided_now() {
            Some(GuidedTarget::Position { position, .. }) => position,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn reposition_flies_to_the_position_in_guided() {
        let mut h = Harness::airborne();
        assert_eq!(reposition(&mut h, RELATIVE, 0.0, lat_lon(3.0, -2.0), 2.0), ACCEPTED);
        let p = guided_position(&h);
        assert!((p[0] - (HOME[0] + 3.0)).abs() < 0.05, "{p:?}");
        assert!((p[1] - (HOME[1] - 2.0)).abs() < 0.05, "{p:?}");
        assert!((p[2] - (HOME[2] + 2.0)).abs() < 1e-4, "{p:?}");
        // AMSL altitude (GLOBAL): 585.5 m is 1.5 m above home's floor.
        let amsl = MavFrame::MAV_FRAME_GLOBAL;
        assert_eq!(reposition(&mut h, amsl, 0.0, lat_lon(1.0, 1.0), 585.5), ACCEPTED);
        assert!((guided_position(&h)[2] - (HOME[2] + 1.5)).abs() < 1e-3);
    }

    #[test]
    fn set_home_here_moves_home_not_the_origin_and_broadcasts_home_position() {
        let mut h = Harness::airborne();
        let here = h.view.position;
        let followup = h.command(MavCmd::MAV_CMD_DO_SET_HOME, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks(), [(179, ACCEPTED)]);
        assert_eq!(followup, Followup::Broadcast(HOME_POSITION_ID));
        assert_eq!(h.autopilot.home(), here);
        assert_eq!(h.autopilot.origin(), HOME);
        // Mission item 0 is the new home: its latitude/longitude and AMSL altitude.
        let item = h.missions.items()[0];
        let geo = GeoOrigin::default();
        let [e, n] = geo.to_local(item.x, item.y);
        assert!((e - (here[0] - HOME[0])).abs() < 0.02 && (n - (here[1] - HOME[1])).abs() < 0.02);
        let up = item.z - geo.alt_amsl_m as f32;
        assert!((up - (here[2] - HOME[2])).abs() < 1e-3, "{up}");
    }

    #[test]
    fn arming_elsewhere_moves_home_and_mission_item_0_with_it() {
        let mut h = Harness::new();
        h.command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        h.view.position[0] += 2.0;
        h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks().last(), Some(&(400, ACCEPTED)));
        assert_eq!(h.autopilot.home(), h.view.position);
        let item = h.missions.items()[0];
        let [e, _] = GeoOrigin::default().to_local(item.x, item.y);
        assert!((e - 2.0).abs() < 0.02, "item 0 is {e} m east of the origin");
    }

    #[test]
    fn set_home_takes_a_location_in_either_command_and_refuses_bad_ones() {
        let mut h = Harness::airborne();
        // COMMAND_INT, above the current home (GLOBAL_RELATIVE_ALT): 3 m east, 1 m south.
        let xy = lat_lon(3.0, -1.0);
        h.command_int(MavCmd::MAV_CMD_DO_SET_HOME, RELATIVE, [0.0; 4], xy, 0.0);
        assert_eq!(h.acks(), [(179, ACCEPTED)]);
        let home = h.autopilot.home();
        assert!(
            (home[0] - (HOME[0] + 3.0)).abs() < 0.05 && (home[1] - (HOME[1] - 1.0)).abs() < 0.05
        );
        assert!((home[2] - HOME[2]).abs() < 1e-4, "{home:?}");
        // COMMAND_LONG: degrees in param5/6, AMSL in param7 (585.5 m: 1.5 m over the origin).
        let g = GeoOrigin::default();
        let (lat, lon) = ((g.lat_deg + 2.0 / 111_319.5) as f32, g.lon_deg as f32);
        h.command(MavCmd::MAV_CMD_DO_SET_HOME, [0.0, 0.0, 0.0, 0.0, lat, lon, 585.5]);
        assert_eq!(h.acks(), [(179, ACCEPTED)]);
        let home = h.autopilot.home();
        // f32 degrees carry about a metre at this latitude: the altitude is exact.
        assert!(
            (home[1] - (HOME[1] + 2.0)).abs() < 1.5 && (home[2] - (HOME[2] + 1.5)).abs() < 1e-3
        );
        let before = h.autopilot.home();
        let body = MavFrame::MAV_FRAME_BODY_NED;
        h.command_int(MavCmd::MAV_CMD_DO_SET_HOME, body, [0.0; 4], xy, 0.0);
        assert_eq!(h.acks(), [(179, DENIED)], "no latitude/longitude");
        h.command_int(MavCmd::MAV_CMD_DO_SET_HOME, RELATIVE, [0.0; 4], [910_000_000, 1], 0.0);
        assert_eq!(h.acks(), [(179, DENIED)], "off the globe");
        h.command_int(MavCmd::MAV_CMD_DO_SET_HOME, RELATIVE, [0.0; 4], xy, f32::NAN);
        assert_eq!(h.acks(), [(179, DENIED)], "NaN altitude");
        h.command(MavCmd::MAV_CMD_DO_SET_HOME, [0.0, 0.0, 0.0, 0.0, lat + 1.0, lon, 585.5]);
        assert_eq!(h.acks(), [(179, FAILED)], "111 km from the origin");
        assert_eq!(h.autopilot.home(), before, "a refusal changes nothing");
    }

    #[test]
    fn after_set_home_rtl_flies_there_and_local_ned_keeps_the_origin() {
        let mut h = Harness::airborne();
        let xy = lat_lon(2.0, 2.0);
        h.command_int(MavCmd::MAV_CMD_DO_SET_HOME, RELATIVE, [0.0; 4], xy, 0.0);
        assert_eq!(h.acks(), [(179, ACCEPTED)]);
        // A LOCAL_NED position is from the origin, not from the new home.
        let target = LocalTarget {
            frame: MavFrame::MAV_FRAME_LOCAL_NED as u8,
            type_mask: mask::VELOCITY | mask::ACCELERATION | mask::YAW | mask::YAW_RATE,
            position: [1.0, 1.0, -1.5],
            velocity: [0.0; 3],
            acceleration: [0.0; 3],
            yaw: 0.0,
            yaw_rate: 0.0,
        };
        let pose = Pose { position: h.view.position, yaw: h.view.yaw };
        let GuidedTarget::Position { position, .. } =
            interpret(&target, pose, h.autopilot.origin()).unwrap()
        else {
            panic!()
        };
        assert_eq!(position, [HOME[0] + 1.0, HOME[1] + 1.0, HOME[2] + 1.5]);
        h.command(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [0.0; 7]);
        assert_eq!(h.acks(), [(20, ACCEPTED)]);
        assert_eq!(h.autopilot.mode(), Mode::Rtl);
    }

    #[test]
    fn reposition_changes_mode_only_when_asked() {
        let mut h = Harness::airborne();
        h.command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        h.acks();
        assert_eq!(reposition(&mut h, RELATIVE, 0.0, lat_lon(1.0, 1.0), 2.0), DENIED);
        assert_eq!(h.autopilot.mode(), Mode::Loiter);
        let change = MavDoRepositionFlags::MAV_DO_REPOSITION_FLAGS_CHANGE_MODE.bits() as f32;
        assert_eq!(reposition(&mut h, RELATIVE, change, lat_lon(1.0, 1.0), 2.0), ACCEPTED);
        assert_eq!(h.autopilot.mode(), Mode::Guided);
        assert!((guided_position(&h)[0] - (HOME[0] + 1.0)).abs() < 0.05);
        // On the floor: nothing to fly, the mode stays.
        let mut h = Harness::new();
        assert_eq!(reposition(&mut h, RELATIVE, change, lat_lon(1.0, 1.0), 2.0), FAILED);
        assert_eq!(h.autopilot.mode(), Mode::Stabilize);
    }

    #[test]
    fn bad_repositions_are_denied_and_change_nothing() {
        let mut h = Harness::airborne();
        let before = h.autopilot.guided_now();
        let good = lat_lon(1.0, 1.0);
        let local = MavFrame::MAV_FRAME_LOCAL_NED;
        for (frame, xy, z) in [
            (local, good, 2.0),
            (RELATIVE, [0, 0], 2.0),
            (RELATIVE, [910_000_000, good[1]], 2.0),
            (RELATIVE, good, f32::NAN),
            (RELATIVE, good, 0.0),
            (RELATIVE, lat_lon(20_000.0, 0.0), 2.0),
        ] {
            assert_eq!(reposition(&mut h, frame, 0.0, xy, z), DENIED, "{frame:?} {xy:?} {z}");
            assert_eq!(h.autopilot.guided_now(), before);
        }
        // A COMMAND_LONG DO_REPOSITION stays unsupported.
        h.command(MavCmd::MAV_CMD_DO_REPOSITION, [0.0; 7]);
        assert_eq!(h.acks(), [(192, MavResult::MAV_RESULT_UNSUPPORTED)]);
    }
}
