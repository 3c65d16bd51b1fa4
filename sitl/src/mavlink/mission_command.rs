//! Mission items as the autopilot flies them: each stored MISSION_ITEM(_INT) decoded once into a
//! [`MissionCommand`], as ArduPilot's `AP_Mission::mavlink_int_to_mission_cmd` does, so that
//! MAV_CMD ids and mission frames are read here and nowhere else.

use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame};
use num_traits::FromPrimitive;

use super::autopilot::{Location, MissionCommand, NavItem};
use super::geo::GeoOrigin;
use super::mav_frame;
use super::raw::MissionItem;

/// DO commands with nothing to do in the simulator (speed, relay, servo, camera and mount
/// commands), skipped without a message.
// DO_SET_ROI is deprecated in MAVLink; old missions still carry it.
#[allow(deprecated)]
fn is_quiet(command: MavCmd) -> bool {
    use MavCmd::*;
    matches!(
        command,
        MAV_CMD_DO_CHANGE_SPEED
            | MAV_CMD_DO_SET_RELAY
            | MAV_CMD_DO_REPEAT_RELAY
            | MAV_CMD_DO_SET_SERVO
            | MAV_CMD_DO_REPEAT_SERVO
            | MAV_CMD_DO_CONTROL_VIDEO
            | MAV_CMD_DO_SET_ROI
            | MAV_CMD_DO_DIGICAM_CONFIGURE
            | MAV_CMD_DO_DIGICAM_CONTROL
            | MAV_CMD_DO_MOUNT_CONFIGURE
            | MAV_CMD_DO_MOUNT_CONTROL
            | MAV_CMD_DO_SET_CAM_TRIGG_DIST
    )
}

/// Where an item points: its altitude by frame (AMSL for GLOBAL and down for LOCAL_NED, both from
/// the origin; above home otherwise), and its horizontal position (latitude/longitude in the global frames,
/// 0/0 meaning "here"; north/east ×1e4 m in LOCAL_NED; here in any other frame).
fn location(item: &MissionItem, geo: &GeoOrigin) -> Location {
    let local_ned = mav_frame::of(item.frame) == Some(MavFrame::MAV_FRAME_LOCAL_NED);
    let up_m = if mav_frame::is_amsl(item.frame) {
        item.z - geo.alt_amsl_m as f32
    } else if local_ned {
        -item.z
    } else {
        item.z
    };
    let offset = if mav_frame::is_global(item.frame) {
        (item.x != 0 || item.y != 0).then(|| geo.to_local(item.x, item.y))
    } else if local_ned {
        Some([item.y as f32 * 1e-4, item.x as f32 * 1e-4])
    } else {
        None
    };
    let absolute = mav_frame::is_amsl(item.frame) || local_ned;
    Location { offset, up_m, absolute }
}

/// A stored item as the autopilot flies it.
pub fn mission_command(item: &MissionItem, geo: &GeoOrigin) -> MissionCommand {
    // param1 of a waypoint or a loiter: seconds to wait there.
    let hold_s = item.params[0].max(0.0);
    let hold_s = if hold_s.is_finite() { hold_s } else { 0.0 };
    let nav_item = match MavCmd::from_u16(item.command) {
        Some(MavCmd::MAV_CMD_NAV_TAKEOFF) => NavItem::Takeoff { up_m: location(item, geo).up_m },
        Some(MavCmd::MAV_CMD_NAV_WAYPOINT) => NavItem::Waypoint { at: location(item, geo), hold_s },
        Some(MavCmd::MAV_CMD_NAV_LOITER_TIME) => NavItem::LoiterTime {
            at: (item.x != 0 || item.y != 0).then(|| location(item, geo)),
            hold_s,
        },
        Some(MavCmd::MAV_CMD_NAV_LAND) => NavItem::Land { offset: location(item, geo).offset },
        Some(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH) => NavItem::Rtl,
        // MAV_CMD ids below MAV_CMD_NAV_LAST are navigation commands.
        _ if item.command < MavCmd::MAV_CMD_NAV_LAST as u16 => NavItem::OtherNav(item.command),
        command => NavItem::Do { id: item.command, quiet: command.is_some_and(is_quiet) },
    };
    MissionCommand { item: nav_item, autocontinue: item.autocontinue != 0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::mission::home_item;

    fn item(seq: u16, command: u16) -> MissionItem {
        MissionItem { seq, command, z: 1.5, frame: 3, ..home_item(&GeoOrigin::default()) }
    }

    #[test]
    fn items_are_decoded_once_by_command_and_frame() {
        let geo = GeoOrigin::default();
        let decode = |command: u16, frame: u8, x: i32, y: i32, z: f32| {
            let i = MissionItem { command, frame, x, y, z, ..home_item(&geo) };
            mission_command(&i, &geo).item
        };
        let (lat, lon) = geo.to_global([3.0, -2.0]);
        let NavItem::Waypoint { at, hold_s } = decode(16, 3, lat, lon, 1.5) else { panic!() };
        let [e, n] = at.offset.unwrap();
        assert!(
            (e - 3.0).abs() < 0.01 && (n + 2.0).abs() < 0.01 && at.up_m == 1.5 && hold_s == 0.0
        );
        // Global 0/0 is "here"; GLOBAL is above sea level; LOCAL_NED is north/east ×1e4, z down.
        assert_eq!(
            decode(16, 6, 0, 0, 2.0),
            NavItem::Waypoint {
                at: Location { offset: None, up_m: 2.0, absolute: false },
                hold_s: 0.0
            }
        );
        assert_eq!(decode(22, 0, 0, 0, 586.0), NavItem::Takeoff { up_m: 2.0 });
        assert_eq!(
            decode(16, 1, 20_000, 10_000, -1.5),
            NavItem::Waypoint {
                at: Location { offset: Some([1.0, 2.0]), up_m: 1.5, absolute: true },
                hold_s: 0.0
            }
        );
        assert_eq!(decode(19, 3, 0, 0, 1.0), NavItem::LoiterTime { at: None, hold_s: 0.0 });
        assert_eq!(decode(21, 3, 0, 0, 0.0), NavItem::Land { offset: None });
        assert_eq!(decode(20, 3, 0, 0, 0.0), NavItem::Rtl);
        assert_eq!(decode(17, 3, 0, 0, 0.0), NavItem::OtherNav(17));
        assert_eq!(decode(183, 3, 0, 0, 0.0), NavItem::Do { id: 183, quiet: true });
        assert_eq!(decode(177, 3, 0, 0, 0.0), NavItem::Do { id: 177, quiet: false });
        assert_eq!(decode(31_000, 3, 0, 0, 0.0), NavItem::Do { id: 31_000, quiet: false });
        let wait = MissionItem { params: [f32::INFINITY, 0.0, 0.0, 0.0], ..item(1, 16) };
        assert!(matches!(mission_command(&wait, &geo).item, NavItem::Waypoint { hold_s: 0.0, .. }));
        let stop = MissionItem { autocontinue: 0, ..item(1, 16) };
        assert!(!mission_command(&stop, &geo).autocontinue);
    }
}
