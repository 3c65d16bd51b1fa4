//! GUIDED targets from the wire: SET_POSITION_TARGET_LOCAL_NED, SET_POSITION_TARGET_GLOBAL_INT
//! (latitude, longitude and altitude made local), and a MISSION_ITEM_INT with `current` 2 (fly
//! there) or 3 (change altitude) outside an upload, as MAVProxy's `guided` command sends it,
//! answered with MISSION_ACK. Each is interpreted ([`position_target`](super::position_target))
//! and handed to the autopilot, which ignores it outside GUIDED and on the floor.

use mavlink::dialects::ardupilotmega::{
    MISSION_ACK_DATA, MavFrame, MavMessage, MavMissionResult, MavMissionType,
    SET_POSITION_TARGET_GLOBAL_INT_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA,
};

use super::Context;
use super::position_target::{LocalTarget, Pose, interpret};
use crate::mavlink::autopilot::{GuidedTarget, YawTarget};
use crate::mavlink::geo::GeoOrigin;
use crate::mavlink::mav_frame;
use crate::mavlink::outbox::{Destination, Origin};
use crate::mavlink::raw::MissionItem;

/// Whether a mission item is a GUIDED goto (`current` 2) or altitude change (3) rather than part
/// of an upload.
pub fn is_guided_item(item: &MissionItem) -> bool {
    item.current == 2 || item.current == 3
}

fn fly(cx: &mut Context, target: &LocalTarget) {
    let pose = Pose { position: cx.view.position, yaw: cx.view.yaw };
    let interpreted = interpret(target, pose, cx.autopilot.origin());
    cx.autopilot.guided_target(interpreted, &cx.view);
    cx.report();
}

/// SET_POSITION_TARGET_LOCAL_NED.
pub fn local_ned(cx: &mut Context, m: &SET_POSITION_TARGET_LOCAL_NED_DATA) {
    let target = LocalTarget {
        frame: m.coordinate_frame as u8,
        type_mask: m.type_mask.bits(),
        position: [m.x, m.y, m.z],
        velocity: [m.vx, m.vy, m.vz],
        acceleration: [m.afx, m.afy, m.afz],
        yaw: m.yaw,
        yaw_rate: m.yaw_rate,
    };
    fly(cx, &target);
}

/// SET_POSITION_TARGET_GLOBAL_INT: a local target relative to the origin (lat/lon to metres,
/// altitude to z); any global frame becomes LOCAL_NED, others stay as they are (and are refused).
pub fn global_int(cx: &mut Context, m: &SET_POSITION_TARGET_GLOBAL_INT_DATA) {
    let frame = m.coordinate_frame as u8;
    let target = LocalTarget {
        frame: if mav_frame::is_global(frame) {
            MavFrame::MAV_FRAME_LOCAL_NED as u8
        } else {
            frame
        },
        type_mask: m.type_mask.bits(),
        position: global_to_local_ned(&cx.geo, home_up_m(cx), frame, m.lat_int, m.lon_int, m.alt),
        velocity: [m.vx, m.vy, m.vz],
        acceleration: [m.afx, m.afy, m.afz],
        yaw: m.yaw,
        yaw_rate: m.yaw_rate,
    };
    fly(cx, &target);
}

/// Home's height above the origin, m (0 until DO_SET_HOME or arming elsewhere moves it).
pub fn home_up_m(cx: &Context) -> f32 {
    cx.autopilot.home()[2] - cx.autopilot.origin()[2]
}

/// A global position (latitude/longitude ×1e7, altitude by `frame`: above home, which is
/// `home_up_m` above the origin, or AMSL) as the local NED position relative to the origin that
/// [`LocalTarget`] takes.
pub fn global_to_local_ned(
    geo: &GeoOrigin,
    home_up_m: f32,
    frame: u8,
    lat_e7: i32,
    lon_e7: i32,
    alt: f32,
) -> [f32; 3] {
    let [east, north] = geo.to_local(lat_e7, lon_e7);
    let up = if mav_frame::is_amsl(frame) { alt - geo.alt_amsl_m as f32 } else { alt + home_up_m };
    [north, east, -up]
}

/// A GUIDED mission item: fly to its position (global frames) at its altitude, or (`current` 3,
/// or a local frame) change altitude here.
pub fn mission_item(cx: &mut Context, from: Origin, item: &MissionItem) {
    let (home, origin) = (cx.autopilot.home(), cx.autopilot.origin());
    let z = if mav_frame::is_amsl(item.frame) {
        origin[2] + item.z - cx.geo.alt_amsl_m as f32
    } else {
        home[2] + item.z
    };
    let position = if item.current == 3 || !mav_frame::is_global(item.frame) {
        [cx.view.position[0], cx.view.position[1], z]
    } else {
        let [e, n] = cx.geo.to_local(item.x, item.y);
        [origin[0] + e, origin[1] + n, z]
    };
    let target = if z.is_finite() {
        Ok(GuidedTarget::Position { position, yaw: YawTarget::Hold })
    } else {
        Err(format!("altitude {} is not a number", item.z))
    };
    let used = cx.autopilot.guided_target(target, &cx.view);
    cx.report();
    let result = if used {
        MavMissionResult::MAV_MISSION_ACCEPTED
    } else {
        MavMissionResult::MAV_MISSION_ERROR
    };
    cx.out.message(
        Destination::Link(from.link),
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: from.system_id,
            target_component: from.component_id,
            mavtype: result,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }),
    );
}

#[cfg(test)]
// The body frames are deprecated in MAVLink but are what the companion sends.
#[allow(deprecated)]
mod tests {
    use mavlink::dialects::ardupilotmega::PositionTargetTypemask;

    use super::*;
    use crate::mavlink::autopilot::Settings;
    use crate::mavlink::gcs::harness::{GCS, HOME, Harness, text};
    use crate::mavlink::geo::GeoOrigin;
    use crate::mavlink::mission::home_item;

    /// Forward 0.5 m/s, yaw rate 0.2 rad/s, altitude held: what the companion sends.
    fn body_velocity(vx: f32) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
        SET_POSITION_TARGET_LOCAL_NED_DATA {
            vx,
            yaw_rate: 0.2,
            coordinate_frame: MavFrame::MAV_FRAME_BODY_OFFSET_NED,
            type_mask: PositionTargetTypemask::from_bits_retain(1479),
            target_system: 1,
            target_component: 1,
            ..SET_POSITION_TARGET_LOCAL_NED_DATA::DEFAULT
        }
    }

    /// The vehicle's velocity demand after one autopilot step.
    fn demand(h: &mut Harness) -> crate::vehicle::Setpoint {
        let commands = h.missions.commands().to_vec();
        h.autopilot.update(&h.view, &Settings::default(), &commands)
    }

    #[test]
    fn a_body_velocity_is_flown_in_guided() {
        let mut h = Harness::airborne();
        local_ned(&mut h.cx(), &body_velocity(0.5));
        assert!(h.replies().is_empty(), "no reply");
        let sp = demand(&mut h);
        assert_eq!(
            sp.horizontal,
            crate::vehicle::HorizontalSetpoint::World { east_mps: 0.5, north_mps: 0.0 },
            "facing east"
        );
        assert_eq!(sp.yaw, crate::vehicle::YawSetpoint::Rate { rps: -0.2 });
    }

    #[test]
    fn nan_stops_the_vehicle_and_says_why_and_is_ignored_on_the_floor() {
        let mut h = Harness::airborne();
        local_ned(&mut h.cx(), &body_velocity(0.5));
        local_ned(&mut h.cx(), &body_velocity(f32::NAN));
        let texts: Vec<String> = h.messages().iter().filter_map(text).collect();
        // STATUSTEXT carries 50 bytes of "Guided: setpoint refused (velocity x is NaN), stopping".
        assert_eq!(texts, ["Guided: setpoint refused (velocity x is NaN), stop"]);
        let sp = demand(&mut h);
        assert_eq!(
            sp.horizontal,
            crate::vehicle::HorizontalSetpoint::Position { east_m: HOME[0], north_m: HOME[1] },
            "holds where it was"
        );

        let mut h = Harness::new();
        local_ned(&mut h.cx(), &body_velocity(f32::NAN));
        assert!(h.replies().is_empty(), "on the floor and not in GUIDED: ignored silently");
    }

    #[test]
    fn global_targets_are_relative_to_home() {
        let mut h = Harness::airborne();
        let geo = GeoOrigin::default();
        let (lat, lon) = geo.to_global([2.0, 1.0]);
        let m = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: lat,
            lon_int: lon,
            alt: 586.0,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_INT,
            type_mask: PositionTargetTypemask::from_bits_retain(3576),
            target_system: 1,
            target_component: 1,
            ..SET_POSITION_TARGET_GLOBAL_INT_DATA::DEFAULT
        };
        global_int(&mut h.cx(), &m);
        let crate::vehicle::VerticalSetpoint::Altitude { metres } = demand(&mut h).vertical else {
            panic!()
        };
        assert!((metres - (HOME[2] + 2.0)).abs() < 1e-4, "AMSL 586 m is 2 m over home: {metres}");
    }

    #[test]
    fn a_guided_mission_item_is_acknowledged() {
        let geo = GeoOrigin::default();
        let (lat, lon) = geo.to_global([1.0, 1.0]);
        let goto = MissionItem { current: 2, frame: 3, x: lat, y: lon, z: 2.0, ..home_item(&geo) };
        assert!(is_guided_item(&goto));
        let ack = |h: &mut Harness| match &h.messages()[..] {
            [MavMessage::MISSION_ACK(a)] => a.mavtype,
            other => panic!("{other:?}"),
        };
        let mut h = Harness::new();
        mission_item(&mut h.cx(), GCS, &goto);
        assert_eq!(ack(&mut h), MavMissionResult::MAV_MISSION_ERROR, "not flying");
        let mut h = Harness::airborne();
        mission_item(&mut h.cx(), GCS, &goto);
        assert_eq!(ack(&mut h), MavMissionResult::MAV_MISSION_ACCEPTED);
        let crate::vehicle::HorizontalSetpoint::Position { east_m, north_m } =
            demand(&mut h).horizontal
        else {
            panic!()
        };
        assert!(
            (east_m - (HOME[0] + 1.0)).abs() < 0.02 && (north_m - (HOME[1] + 1.0)).abs() < 0.02
        );
    }
}
