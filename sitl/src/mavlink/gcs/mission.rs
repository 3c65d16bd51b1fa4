//! The MISSION_* messages, into the mission and fence stores
//! ([`Missions`](crate::mavlink::mission::Missions), which runs the upload and download protocol);
//! the autopilot is told when the stored mission or fence changes, and MISSION_SET_CURRENT moves
//! AUTO to another item.

use mavlink::dialects::ardupilotmega::{MISSION_COUNT_DATA, MavMissionType};

use super::Context;
use crate::mavlink::mission::Stored;
use crate::mavlink::outbox::Origin;
use crate::mavlink::raw::MissionItem;

/// Gives the autopilot what an upload or a clear changed.
fn stored(cx: &mut Context, changed: Option<Stored>) {
    match changed {
        Some(Stored::Mission) => cx.autopilot.mission_changed(cx.missions.commands()),
        Some(Stored::Fence) => cx.autopilot.fence_changed(cx.missions.fence_zones()),
        None => {}
    }
}

/// MISSION_COUNT: starts an upload (a count of 0 clears the mission or fence).
pub fn count(cx: &mut Context, from: Origin, m: &MISSION_COUNT_DATA) {
    let changed = cx.missions.on_count(cx.out, from, m, cx.wall_s);
    stored(cx, changed);
}

/// MISSION_ITEM_INT or MISSION_ITEM of an upload.
pub fn item(cx: &mut Context, from: Origin, item: &MissionItem) {
    let changed = cx.missions.on_item(cx.out, from, item, cx.wall_s);
    stored(cx, changed);
}

/// MISSION_REQUEST_LIST: the count.
pub fn request_list(cx: &mut Context, from: Origin, mission_type: MavMissionType) {
    cx.missions.on_request_list(cx.out, from, mission_type);
}

/// MISSION_REQUEST_INT (or MISSION_REQUEST, `float`): one item, marked current if AUTO flies it
/// next.
pub fn request(
    cx: &mut Context,
    from: Origin,
    seq: u16,
    mission_type: MavMissionType,
    float: bool,
) {
    let current = cx.autopilot.mission_seq();
    cx.missions.on_request(cx.out, from, seq, mission_type, float, current);
}

/// MISSION_CLEAR_ALL: only home stays in the mission; the fence goes.
pub fn clear_all(cx: &mut Context, from: Origin, mission_type: MavMissionType) {
    let changed = cx.missions.on_clear(cx.out, from, mission_type);
    stored(cx, changed);
}

/// MISSION_SET_CURRENT: AUTO flies item `seq` next (a bad one is ignored).
pub fn set_current(cx: &mut Context, seq: u16) {
    let _ = cx.autopilot.set_mission_current(seq, cx.missions.commands());
    cx.report();
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{MavMessage, MavMissionResult};

    use super::*;
    use crate::mavlink::autopilot::{Mode, NavItem};
    use crate::mavlink::gcs::harness::{GCS, Harness};
    use crate::mavlink::geo::GeoOrigin;
    use crate::mavlink::mission::home_item;
    use crate::mavlink::outbox::Payload;

    const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

    fn mission_count(n: u16) -> MISSION_COUNT_DATA {
        MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
            opaque_id: 0,
        }
    }

    fn wire_item(seq: u16, command: u16) -> MissionItem {
        MissionItem { seq, command, z: 1.5, frame: 3, ..home_item(&GeoOrigin::default()) }
    }

    /// The MISSION_REQUEST_INT seqs and MISSION_ACK results queued, in order.
    fn protocol(h: &mut Harness) -> (Vec<u16>, Vec<MavMissionResult>) {
        let (mut requests, mut acks) = (Vec::new(), Vec::new());
        for m in h.messages() {
            match m {
                MavMessage::MISSION_REQUEST_INT(r) => requests.push(r.seq),
                MavMessage::MISSION_ACK(a) => acks.push(a.mavtype),
                _ => {}
            }
        }
        (requests, acks)
    }

    #[test]
    fn an_upload_reaches_the_autopilot() {
        let mut h = Harness::airborne();
        count(&mut h.cx(), GCS, &mission_count(3));
        assert_eq!(protocol(&mut h), (vec![0], vec![]));
        item(&mut h.cx(), GCS, &wire_item(0, 16));
        item(&mut h.cx(), GCS, &wire_item(1, 22));
        assert_eq!(protocol(&mut h), (vec![1, 2], vec![]));
        assert_eq!(h.missions.commands().len(), 1, "stored only when complete");
        item(&mut h.cx(), GCS, &wire_item(2, 21));
        assert_eq!(protocol(&mut h), (vec![], vec![MavMissionResult::MAV_MISSION_ACCEPTED]));
        assert!(matches!(h.missions.commands()[2].item, NavItem::Land { .. }));
        // AUTO now has a mission to fly; MISSION_SET_CURRENT moves it.
        let commands = h.missions.commands().to_vec();
        h.autopilot.set_mode(Mode::Auto, &h.view, &commands).unwrap();
        h.autopilot.drain_events().for_each(drop);
        set_current(&mut h.cx(), 2);
        assert_eq!(h.autopilot.mission_seq(), 2);
        let current: Vec<u16> = h
            .messages()
            .into_iter()
            .filter_map(|m| match m {
                MavMessage::MISSION_CURRENT(c) => Some(c.seq),
                _ => None,
            })
            .collect();
        assert_eq!(current, [2]);
        set_current(&mut h.cx(), 9);
        assert_eq!(h.autopilot.mission_seq(), 2, "no item 9");
    }

    #[test]
    fn download_marks_the_current_item_and_clear_keeps_home() {
        let mut h = Harness::new();
        request_list(&mut h.cx(), GCS, MISSION);
        request(&mut h.cx(), GCS, 0, MISSION, true);
        let replies: Vec<Payload> = h.replies().into_iter().map(|r| r.payload).collect();
        assert!(
            matches!(&replies[0], Payload::Message(MavMessage::MISSION_COUNT(c)) if c.count == 1)
        );
        assert!(
            matches!(&replies[1], Payload::MissionItem { item, float: true, target: (255, 190) }
            if item.seq == 0 && item.current == 0)
        );
        clear_all(&mut h.cx(), GCS, MISSION);
        assert_eq!(protocol(&mut h).1, [MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert_eq!(h.missions.items().len(), 1);
    }

    #[test]
    fn rally_is_unsupported() {
        let mut h = Harness::new();
        let rally = MISSION_COUNT_DATA {
            mission_type: MavMissionType::MAV_MISSION_TYPE_RALLY,
            ..mission_count(2)
        };
        count(&mut h.cx(), GCS, &rally);
        assert_eq!(protocol(&mut h).1, [MavMissionResult::MAV_MISSION_UNSUPPORTED]);
    }

    #[test]
    fn an_uploaded_fence_reaches_the_autopilot_and_a_clear_removes_it() {
        use mavlink::dialects::ardupilotmega::MavCmd;
        let mut h = Harness::new();
        let fence = MavMissionType::MAV_MISSION_TYPE_FENCE;
        count(&mut h.cx(), GCS, &MISSION_COUNT_DATA { mission_type: fence, ..mission_count(1) });
        let (x, y) = GeoOrigin::default().to_global([1.0, 0.0]);
        let circle = MissionItem {
            command: MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION as u16,
            params: [0.5, 0.0, 0.0, 0.0],
            x,
            y,
            mission_type: fence as u8,
            ..wire_item(0, 0)
        };
        item(&mut h.cx(), GCS, &circle);
        assert_eq!(protocol(&mut h), (vec![0], vec![MavMissionResult::MAV_MISSION_ACCEPTED]));
        let zones = h.autopilot.fence_zones();
        assert_eq!(zones.exclusion_circles.len(), 1);
        assert!((zones.exclusion_circles[0].centre_m[0] - 1.0).abs() < 0.01);
        clear_all(&mut h.cx(), GCS, fence);
        assert_eq!(h.autopilot.fence_zones().count(), 0);
    }
}
