//! The mission store and the MAVLink mission protocol (upload, download, clear), as ArduPilot's
//! `MissionItemProtocol` runs it: item 0 is home; an upload is one transaction with one link,
//! driven by the vehicle's MISSION_REQUEST_INT, re-requested when an item is late or out of order,
//! and ended by MISSION_ACK. Only the MISSION type is stored; fence and rally read as empty.
//!
//! Items are kept as they came (a download returns them unchanged) and decoded once, when stored,
//! into the autopilot's [`MissionCommand`]s ([`mission_command`]).

use mavlink::dialects::ardupilotmega::{
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_INT_DATA, MavCmd, MavMessage,
    MavMissionResult, MavMissionType,
};

use super::autopilot::MissionCommand;
use super::geo::GeoOrigin;
use super::mission_command::mission_command;
use super::outbox::{Destination, LinkId, Origin, Outbox, Payload};
use super::raw::MissionItem;

/// Most items a mission may hold (ArduPilot's limit on boards with little storage is about 700).
pub const MAX_ITEMS: usize = 700;
/// An item not received this long after it was requested is requested again, s.
pub const RETRY_S: f64 = 1.0;
/// Re-requests before an upload is given up.
pub const MAX_RETRIES: u32 = 5;

#[derive(Debug, Clone)]
struct Upload {
    from: Origin,
    count: u16,
    items: Vec<MissionItem>,
    last_request_s: f64,
    retries: u32,
}

/// The stored mission and any upload in progress.
#[derive(Debug, Clone)]
pub struct Missions {
    geo: GeoOrigin,
    items: Vec<MissionItem>,
    /// `items` decoded, one for one.
    commands: Vec<MissionCommand>,
    upload: Option<Upload>,
}

/// The home item (seq 0): a waypoint at home's latitude, longitude and AMSL altitude.
pub fn home_item(geo: &GeoOrigin) -> MissionItem {
    let (lat, lon) = geo.origin_e7();
    MissionItem {
        seq: 0,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT as u16,
        frame: 0,
        params: [0.0; 4],
        x: lat,
        y: lon,
        z: geo.alt_amsl_m as f32,
        current: 0,
        autocontinue: 1,
        mission_type: 0,
        target_system: 0,
        target_component: 0,
    }
}

fn ack(out: &mut Outbox, to: Origin, result: MavMissionResult, mission_type: MavMissionType) {
    out.message(
        Destination::Link(to.link),
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: to.system_id,
            target_component: to.component_id,
            mavtype: result,
            mission_type,
            opaque_id: 0,
        }),
    );
}

fn request(out: &mut Outbox, to: Origin, seq: u16) {
    out.message(
        Destination::Link(to.link),
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: to.system_id,
            target_component: to.component_id,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }),
    );
}

impl Missions {
    /// A mission holding only home.
    pub fn new(geo: &GeoOrigin) -> Self {
        let mut missions =
            Self { geo: *geo, items: Vec::new(), commands: Vec::new(), upload: None };
        missions.store(vec![home_item(geo)]);
        missions
    }

    fn store(&mut self, items: Vec<MissionItem>) {
        self.commands = items.iter().map(|i| mission_command(i, &self.geo)).collect();
        self.items = items;
    }

    fn clear(&mut self) {
        self.items.truncate(1);
        self.commands.truncate(1);
    }

    /// The items as stored, home first.
    pub fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// The items as the autopilot flies them, home first.
    pub fn commands(&self) -> &[MissionCommand] {
        &self.commands
    }

    /// Whether an upload is in progress.
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }

    /// MISSION_COUNT: starts an upload of `count` items (home included). Returns `true` when the
    /// stored mission changed (a count of 0 clears it).
    pub fn on_count(
        &mut self,
        out: &mut Outbox,
        from: Origin,
        m: &MISSION_COUNT_DATA,
        now_s: f64,
    ) -> bool {
        if m.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            ack(out, from, MavMissionResult::MAV_MISSION_UNSUPPORTED, m.mission_type);
            return false;
        }
        if let Some(up) = &self.upload
            && up.from.link != from.link
            && now_s - up.last_request_s < RETRY_S * MAX_RETRIES as f64
        {
            ack(out, from, MavMissionResult::MAV_MISSION_DENIED, m.mission_type);
            return false;
        }
        if m.count as usize > MAX_ITEMS {
            ack(out, from, MavMissionResult::MAV_MISSION_NO_SPACE, m.mission_type);
            return false;
        }
        if m.count == 0 {
            self.clear();
            self.upload = None;
            ack(out, from, MavMissionResult::MAV_MISSION_ACCEPTED, m.mission_type);
            return true;
        }
        self.upload = Some(Upload {
            from,
            count: m.count,
            items: Vec::with_capacity(m.count as usize),
            last_request_s: now_s,
            retries: 0,
        });
        request(out, from, 0);
        false
    }

    /// MISSION_ITEM_INT or MISSION_ITEM during an upload. Returns `true` when the upload completed
    /// and the stored mission changed.
    pub fn on_item(
        &mut self,
        out: &mut Outbox,
        from: Origin,
        item: &MissionItem,
        now_s: f64,
    ) -> bool {
        if item.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION as u8 {
            return false;
        }
        let Some(up) = self.upload.as_mut().filter(|u| u.from.link == from.link) else {
            // ArduPilot answers an item outside a transaction with an error.
            ack(
                out,
                from,
                MavMissionResult::MAV_MISSION_ERROR,
                MavMissionType::MAV_MISSION_TYPE_MISSION,
            );
            return false;
        };
        let expected = up.items.len() as u16;
        if item.seq != expected {
            // A repeat of the previous item (our request crossed its resend) or one out of order:
            // ask again for the one we need.
            up.last_request_s = now_s;
            request(out, from, expected);
            return false;
        }
        let mut stored = *item;
        stored.target_system = 0;
        stored.target_component = 0;
        stored.current = 0;
        up.items.push(stored);
        up.retries = 0;
        up.last_request_s = now_s;
        if up.items.len() < up.count as usize {
            request(out, from, expected + 1);
            return false;
        }
        let mut items = std::mem::take(&mut up.items);
        self.upload = None;
        // Home stays the vehicle's own: the uploaded item 0 is a placeholder, as in ArduPilot.
        items[0] = self.items[0];
        self.store(items);
        ack(
            out,
            from,
            MavMissionResult::MAV_MISSION_ACCEPTED,
            MavMissionType::MAV_MISSION_TYPE_MISSION,
        );
        true
    }

    /// Re-requests a late item; gives the upload up after [`MAX_RETRIES`].
    pub fn tick(&mut self, out: &mut Outbox, now_s: f64) {
        let Some(up) = self.upload.as_mut() else { return };
        if now_s - up.last_request_s < RETRY_S {
            return;
        }
        if up.retries >= MAX_RETRIES {
            let from = up.from;
            self.upload = None;
            ack(
                out,
                from,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                MavMissionType::MAV_MISSION_TYPE_MISSION,
            );
            return;
        }
        up.retries += 1;
        up.last_request_s = now_s;
        request(out, up.from, up.items.len() as u16);
    }

    /// A link went away: an upload it was running is dropped.
    pub fn link_closed(&mut self, link: LinkId) {
        if self.upload.as_ref().is_some_and(|u| u.from.link == link) {
            self.upload = None;
        }
    }

    /// MISSION_REQUEST_LIST: the count (fence and rally: 0).
    pub fn on_request_list(&self, out: &mut Outbox, from: Origin, mission_type: MavMissionType) {
        let count = if mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION {
            self.items.len() as u16
        } else {
            0
        };
        out.message(
            Destination::Link(from.link),
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: from.system_id,
                target_component: from.component_id,
                mission_type,
                opaque_id: 0,
            }),
        );
    }

    /// MISSION_REQUEST_INT (`float` false) or MISSION_REQUEST (`float` true) for item `seq`;
    /// `current` marks the item AUTO flies.
    pub fn on_request(
        &self,
        out: &mut Outbox,
        from: Origin,
        seq: u16,
        mission_type: MavMissionType,
        float: bool,
        current: u16,
    ) {
        if mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            ack(out, from, MavMissionResult::MAV_MISSION_UNSUPPORTED, mission_type);
            return;
        }
        let Some(item) = self.items.get(seq as usize) else {
            ack(out, from, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, mission_type);
            return;
        };
        let mut item = *item;
        item.seq = seq;
        item.current = u8::from(seq == current);
        out.push(
            Destination::Link(from.link),
            Payload::MissionItem { item, float, target: (from.system_id, from.component_id) },
        );
    }

    /// MISSION_CLEAR_ALL: keeps only home. Returns `true` when the mission changed.
    pub fn on_clear(
        &mut self,
        out: &mut Outbox,
        from: Origin,
        mission_type: MavMissionType,
    ) -> bool {
        if mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            ack(out, from, MavMissionResult::MAV_MISSION_ACCEPTED, mission_type);
            return false;
        }
        self.clear();
        self.upload = None;
        ack(out, from, MavMissionResult::MAV_MISSION_ACCEPTED, mission_type);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::autopilot::NavItem;

    const GCS: Origin = Origin { link: 7, system_id: 255, component_id: 190 };

    fn item(seq: u16, command: u16) -> MissionItem {
        MissionItem { seq, command, z: 1.5, frame: 3, ..home_item(&GeoOrigin::default()) }
    }

    fn count(n: u16) -> MISSION_COUNT_DATA {
        MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }
    }

    fn requested(out: &mut Outbox) -> Vec<u16> {
        out.drain()
            .filter_map(|r| match r.payload {
                Payload::Message(MavMessage::MISSION_REQUEST_INT(m)) => Some(m.seq),
                _ => None,
            })
            .collect()
    }

    fn acks(out: &mut Outbox) -> Vec<MavMissionResult> {
        out.drain()
            .filter_map(|r| match r.payload {
                Payload::Message(MavMessage::MISSION_ACK(m)) => Some(m.mavtype),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn upload_then_download() {
        let geo = GeoOrigin::default();
        let mut m = Missions::new(&geo);
        let mut out = Outbox::default();
        assert!(!m.on_count(&mut out, GCS, &count(3), 0.0));
        assert_eq!(requested(&mut out), vec![0]);
        assert!(!m.on_item(&mut out, GCS, &item(0, 16), 0.1));
        assert_eq!(requested(&mut out), vec![1]);
        // A duplicate of item 0 re-requests 1.
        m.on_item(&mut out, GCS, &item(0, 16), 0.2);
        assert_eq!(requested(&mut out), vec![1]);
        m.on_item(&mut out, GCS, &item(1, 22), 0.3);
        assert_eq!(requested(&mut out), vec![2]);
        assert!(m.on_item(&mut out, GCS, &item(2, 21), 0.4));
        assert_eq!(acks(&mut out), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert_eq!(m.items().len(), 3);
        assert_eq!(m.items()[0], home_item(&geo));
        assert_eq!(m.items()[1].command, 22);
        assert_eq!(m.commands()[1].item, NavItem::Takeoff { up_m: 1.5 });

        m.on_request_list(&mut out, GCS, MavMissionType::MAV_MISSION_TYPE_MISSION);
        m.on_request(&mut out, GCS, 2, MavMissionType::MAV_MISSION_TYPE_MISSION, false, 2);
        m.on_request(&mut out, GCS, 9, MavMissionType::MAV_MISSION_TYPE_MISSION, false, 2);
        let replies: Vec<_> = out.drain().map(|r| r.payload).collect();
        assert!(
            matches!(&replies[0], Payload::Message(MavMessage::MISSION_COUNT(c)) if c.count == 3)
        );
        assert!(
            matches!(&replies[1], Payload::MissionItem { item, .. } if item.command == 21 && item.current == 1)
        );
        assert!(matches!(&replies[2], Payload::Message(MavMessage::MISSION_ACK(a))
            if a.mavtype == MavMissionResult::MAV_MISSION_INVALID_SEQUENCE));
    }

    #[test]
    fn late_items_are_requested_again_then_given_up() {
        let mut m = Missions::new(&GeoOrigin::default());
        let mut out = Outbox::default();
        m.on_count(&mut out, GCS, &count(2), 0.0);
        out.drain();
        m.tick(&mut out, 0.5);
        assert_eq!(out.drain().count(), 0);
        for i in 1..=MAX_RETRIES {
            m.tick(&mut out, i as f64 * 1.01);
            assert_eq!(requested(&mut out), vec![0]);
        }
        m.tick(&mut out, 100.0);
        assert_eq!(acks(&mut out), vec![MavMissionResult::MAV_MISSION_OPERATION_CANCELLED]);
        assert!(!m.uploading());
    }

    #[test]
    fn a_second_link_is_denied_and_clear_keeps_home() {
        let mut m = Missions::new(&GeoOrigin::default());
        let mut out = Outbox::default();
        m.on_count(&mut out, GCS, &count(2), 0.0);
        out.drain();
        let other = Origin { link: 8, ..GCS };
        m.on_count(&mut out, other, &count(2), 0.1);
        assert_eq!(acks(&mut out), vec![MavMissionResult::MAV_MISSION_DENIED]);
        assert!(m.on_clear(&mut out, GCS, MavMissionType::MAV_MISSION_TYPE_MISSION));
        assert_eq!((m.items().len(), m.commands().len()), (1, 1));
        assert!(!m.uploading());
    }
}
