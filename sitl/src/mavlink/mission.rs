//! The mission and fence stores and the MAVLink mission protocol (upload, download, clear), as
//! ArduPilot's `MissionItemProtocol` runs it for MAV_MISSION_TYPE_MISSION and _FENCE: an upload
//! is one transaction with one link, driven by the vehicle's MISSION_REQUEST_INT, re-requested
//! when an item is late or out of order, and ended by MISSION_ACK. Rally points read as empty.
//!
//! Mission items are kept as they came (a download returns them unchanged; item 0 is home) and
//! decoded once, when stored, into the autopilot's [`MissionCommand`]s ([`mission_command`]).
//! Fence items (no home item) are read as each arrives and checked as a whole once the upload is
//! complete, then stored with the zones they make ([`fence_items`]): a refused fence leaves the
//! one before in place.

use mavlink::dialects::ardupilotmega::{
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_INT_DATA, MavCmd, MavMessage,
    MavMissionResult, MavMissionType, MavSeverity,
};

use num_traits::FromPrimitive;

use super::autopilot::{FenceZones, MissionCommand};
use super::fence_items::{FenceItem, MAX_FENCE_ITEMS, fence_zones};
use super::gcs::status_text;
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

/// Which store an upload or a clear changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stored {
    /// The mission: the autopilot's commands are new.
    Mission,
    /// The fence: its zones are new.
    Fence,
}

impl Stored {
    /// The store of `mission_type`, if it is one this vehicle keeps.
    fn of(mission_type: MavMissionType) -> Option<Self> {
        match mission_type {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(Stored::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(Stored::Fence),
            _ => None,
        }
    }

    fn mission_type(self) -> MavMissionType {
        match self {
            Stored::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            Stored::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
        }
    }

    fn max_items(self) -> usize {
        match self {
            Stored::Mission => MAX_ITEMS,
            Stored::Fence => MAX_FENCE_ITEMS,
        }
    }
}

/// The items an upload has received so far.
#[derive(Debug, Clone)]
enum Received {
    Mission(Vec<MissionItem>),
    Fence(Vec<FenceItem>),
}

impl Received {
    fn len(&self) -> usize {
        match self {
            Received::Mission(items) => items.len(),
            Received::Fence(items) => items.len(),
        }
    }
}

#[derive(Debug, Clone)]
struct Upload {
    from: Origin,
    store: Stored,
    count: u16,
    items: Received,
    last_request_s: f64,
    retries: u32,
}

/// The stored mission and fence, and any upload in progress.
#[derive(Debug, Clone)]
pub struct Missions {
    geo: GeoOrigin,
    items: Vec<MissionItem>,
    /// `items` decoded, one for one.
    commands: Vec<MissionCommand>,
    fence: Vec<FenceItem>,
    /// `fence` as the autopilot checks it.
    fence_zones: FenceZones,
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

fn request(out: &mut Outbox, to: Origin, seq: u16, mission_type: MavMissionType) {
    out.message(
        Destination::Link(to.link),
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: to.system_id,
            target_component: to.component_id,
            mission_type,
        }),
    );
}

impl Missions {
    /// A mission holding only home, and no fence.
    pub fn new(geo: &GeoOrigin) -> Self {
        let mut missions = Self {
            geo: *geo,
            items: Vec::new(),
            commands: Vec::new(),
            fence: Vec::new(),
            fence_zones: FenceZones::default(),
            upload: None,
        };
        missions.store(vec![home_item(geo)]);
        missions
    }

    /// Home moved to `from_origin` (`[east, north, up]` of the origin, m): item 0 is home at its
    /// new latitude, longitude and AMSL altitude, as ArduPilot's mission reads item 0 from the
    /// vehicle's home.
    pub fn set_home(&mut self, from_origin: [f32; 3]) {
        let (lat, lon, alt_mm) = self.geo.to_geodetic(from_origin);
        let home = MissionItem { x: lat, y: lon, z: alt_mm as f32 / 1000.0, ..self.items[0] };
        self.items[0] = home;
        self.commands[0] = mission_command(&home, &self.geo);
    }

    fn store(&mut self, items: Vec<MissionItem>) {
        self.commands = items.iter().map(|i| mission_command(i, &self.geo)).collect();
        self.items = items;
    }

    fn clear(&mut self, store: Stored) {
        match store {
            Stored::Mission => {
                self.items.truncate(1);
                self.commands.truncate(1);
            }
            Stored::Fence => {
                self.fence.clear();
                self.fence_zones = FenceZones::default();
            }
        }
    }

    /// The items as stored, home first.
    pub fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// The items as the autopilot flies them, home first.
    pub fn commands(&self) -> &[MissionCommand] {
        &self.commands
    }

    /// The fence items as stored.
    pub fn fence(&self) -> &[FenceItem] {
        &self.fence
    }

    /// The stored fence's zones, as the autopilot checks them.
    pub fn fence_zones(&self) -> &FenceZones {
        &self.fence_zones
    }

    /// Whether an upload is in progress.
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }

    /// MISSION_COUNT: starts an upload of `count` items (a mission's home included). Returns the
    /// store that changed (a count of 0 clears it).
    pub fn on_count(
        &mut self,
        out: &mut Outbox,
        from: Origin,
        m: &MISSION_COUNT_DATA,
        now_s: f64,
    ) -> Option<Stored> {
        let Some(store) = Stored::of(m.mission_type) else {
            ack(out, from, MavMissionResult::MAV_MISSION_UNSUPPORTED, m.mission_type);
            return None;
        };
        if let Some(up) = &self.upload
            && up.from.link != from.link
            && now_s - up.last_request_s < RETRY_S * MAX_RETRIES as f64
        {
            ack(out, from, MavMissionResult::MAV_MISSION_DENIED, m.mission_type);
            return None;
        }
        if m.count as usize > store.max_items() {
            ack(out, from, MavMissionResult::MAV_MISSION_NO_SPACE, m.mission_type);
            let text = format!("Only {} items are supported", store.max_items());
            status_text(out, MavSeverity::MAV_SEVERITY_WARNING, &text);
            return None;
        }
        if m.count == 0 {
            self.clear(store);
            self.upload = None;
            ack(out, from, MavMissionResult::MAV_MISSION_ACCEPTED, m.mission_type);
            return Some(store);
        }
        let capacity = m.count as usize;
        let items = match store {
            Stored::Mission => Received::Mission(Vec::with_capacity(capacity)),
            Stored::Fence => Received::Fence(Vec::with_capacity(capacity)),
        };
        let (count, last_request_s) = (m.count, now_s);
        self.upload = Some(Upload { from, store, count, items, last_request_s, retries: 0 });
        request(out, from, 0, m.mission_type);
        None
    }

    /// MISSION_ITEM_INT or MISSION_ITEM during an upload. Returns the store that changed when the
    /// upload completed and was accepted.
    pub fn on_item(
        &mut self,
        out: &mut Outbox,
        from: Origin,
        item: &MissionItem,
        now_s: f64,
    ) -> Option<Stored> {
        let mission_type: MavMissionType = FromPrimitive::from_u8(item.mission_type)?;
        let store = Stored::of(mission_type)?;
        let Some(up) =
            self.upload.as_mut().filter(|u| u.from.link == from.link && u.store == store)
        else {
            // ArduPilot answers an item outside a transaction with an error.
            ack(out, from, MavMissionResult::MAV_MISSION_ERROR, mission_type);
            return None;
        };
        let expected = up.items.len() as u16;
        if item.seq != expected {
            // A repeat of the previous item (our request crossed its resend) or one out of order:
            // ask again for the one we need.
            up.last_request_s = now_s;
            request(out, from, expected, mission_type);
            return None;
        }
        let read = match &mut up.items {
            Received::Mission(items) => {
                let mut stored = *item;
                stored.target_system = 0;
                stored.target_component = 0;
                stored.current = 0;
                items.push(stored);
                Ok(())
            }
            Received::Fence(items) => FenceItem::from_mission_item(item).map(|f| items.push(f)),
        };
        if let Err(result) = read {
            // ArduPilot ends the upload at an item it cannot read.
            self.upload = None;
            ack(out, from, result, mission_type);
            return None;
        }
        up.retries = 0;
        up.last_request_s = now_s;
        if up.items.len() < up.count as usize {
            request(out, from, expected + 1, mission_type);
            return None;
        }
        let upload = self.upload.take().expect("the upload just completed");
        let result = self.complete(out, upload.items);
        ack(out, from, result, mission_type);
        (result == MavMissionResult::MAV_MISSION_ACCEPTED).then_some(store)
    }

    /// Stores a complete upload; returns the MISSION_ACK result (a fence ArduPilot would refuse
    /// is not stored, and its reason is sent as a STATUSTEXT).
    fn complete(&mut self, out: &mut Outbox, items: Received) -> MavMissionResult {
        match items {
            Received::Mission(mut items) => {
                // Home stays the vehicle's own: the uploaded item 0 is a placeholder, as in
                // ArduPilot.
                items[0] = self.items[0];
                self.store(items);
            }
            Received::Fence(items) => match fence_zones(&items, &self.geo) {
                Ok(zones) => {
                    self.fence = items;
                    self.fence_zones = zones;
                }
                Err(reason) => {
                    status_text(out, MavSeverity::MAV_SEVERITY_WARNING, &reason);
                    status_text(out, MavSeverity::MAV_SEVERITY_WARNING, "Fence validation failed");
                    return MavMissionResult::MAV_MISSION_ERROR;
                }
            },
        }
        MavMissionResult::MAV_MISSION_ACCEPTED
    }

    /// Re-requests a late item; gives the upload up after [`MAX_RETRIES`].
    pub fn tick(&mut self, out: &mut Outbox, now_s: f64) {
        let Some(up) = self.upload.as_mut() else { return };
        if now_s - up.last_request_s < RETRY_S {
            return;
        }
        let mission_type = up.store.mission_type();
        if up.retries >= MAX_RETRIES {
            let (from, store) = (up.from, up.store);
            self.upload = None;
            let what = if store == Stored::Fence { "Fence" } else { "Mission" };
            status_text(out, MavSeverity::MAV_SEVERITY_WARNING, &format!("{what} upload timeout"));
            ack(out, from, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED, mission_type);
            return;
        }
        up.retries += 1;
        up.last_request_s = now_s;
        request(out, up.from, up.items.len() as u16, mission_type);
    }

    /// A link went away: an upload it was running is dropped.
    pub fn link_closed(&mut self, link: LinkId) {
        if self.upload.as_ref().is_some_and(|u| u.from.link == link) {
            self.upload = None;
        }
    }

    /// MISSION_REQUEST_LIST: the count (rally: 0).
    pub fn on_request_list(&self, out: &mut Outbox, from: Origin, mission_type: MavMissionType) {
        let count = match Stored::of(mission_type) {
            Some(Stored::Mission) => self.items.len(),
            Some(Stored::Fence) => self.fence.len(),
            None => 0,
        };
        out.message(
            Destination::Link(from.link),
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: count as u16,
                target_system: from.system_id,
                target_component: from.component_id,
                mission_type,
                opaque_id: 0,
            }),
        );
    }

    /// MISSION_REQUEST_INT (`float` false) or MISSION_REQUEST (`float` true) for item `seq`;
    /// `current` marks the mission item AUTO flies.
    pub fn on_request(
        &self,
        out: &mut Outbox,
        from: Origin,
        seq: u16,
        mission_type: MavMissionType,
        float: bool,
        current: u16,
    ) {
        let item = match Stored::of(mission_type) {
            Some(Stored::Mission) => self.items.get(seq as usize).map(|item| MissionItem {
                seq,
                current: u8::from(seq == current),
                ..*item
            }),
            Some(Stored::Fence) => self.fence.get(seq as usize).map(|f| f.to_mission_item(seq)),
            None => {
                ack(out, from, MavMissionResult::MAV_MISSION_UNSUPPORTED, mission_type);
                return;
            }
        };
        let Some(item) = item else {
            ack(out, from, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, mission_type);
            return;
        };
        out.push(
            Destination::Link(from.link),
            Payload::MissionItem { item, float, target: (from.system_id, from.component_id) },
        );
    }

    /// MISSION_CLEAR_ALL: the mission keeps only home, the fence goes. Returns the store that
    /// changed.
    pub fn on_clear(
        &mut self,
        out: &mut Outbox,
        from: Origin,
        mission_type: MavMissionType,
    ) -> Option<Stored> {
        let store = Stored::of(mission_type);
        if let Some(store) = store {
            self.clear(store);
            if self.upload.as_ref().is_some_and(|u| u.store == store) {
                self.upload = None;
            }
        }
        ack(out, from, MavMissionResult::MAV_MISSION_ACCEPTED, mission_type);
        store
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::autopilot::NavItem;
    use crate::mavlink::fence_items::FenceItemKind;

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
        assert_eq!(m.on_count(&mut out, GCS, &count(3), 0.0), None);
        assert_eq!(requested(&mut out), vec![0]);
        assert_eq!(m.on_item(&mut out, GCS, &item(0, 16), 0.1), None);
        assert_eq!(requested(&mut out), vec![1]);
        // A duplicate of item 0 re-requests 1.
        m.on_item(&mut out, GCS, &item(0, 16), 0.2);
        assert_eq!(requested(&mut out), vec![1]);
        m.on_item(&mut out, GCS, &item(1, 22), 0.3);
        assert_eq!(requested(&mut out), vec![2]);
        assert_eq!(m.on_item(&mut out, GCS, &item(2, 21), 0.4), Some(Stored::Mission));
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
        let cleared = m.on_clear(&mut out, GCS, MavMissionType::MAV_MISSION_TYPE_MISSION);
        assert_eq!(cleared, Some(Stored::Mission));
        assert_eq!((m.items().len(), m.commands().len()), (1, 1));
        assert!(!m.uploading());
    }

    const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;

    /// A fence vertex (`command`, param1 `vertex_count`) `east_north_m` from home.
    fn fence_item(seq: u16, command: MavCmd, param1: f32, east_north_m: [f32; 2]) -> MissionItem {
        let (x, y) = GeoOrigin::default().to_global(east_north_m);
        let params = [param1, 0.0, 0.0, 0.0];
        MissionItem { seq, command: command as u16, params, x, y, mission_type: 1, ..item(seq, 0) }
    }

    /// A square of `vertex_count`-vertex items, 2 m each way from home (4 corners).
    fn square(vertex_count: f32) -> Vec<MissionItem> {
        let corners = [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]];
        let inclusion = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
        (0..4).map(|i| fence_item(i as u16, inclusion, vertex_count, corners[i])).collect()
    }

    /// Uploads `items` as a fence; returns what the last item's answer stored.
    fn upload_fence(m: &mut Missions, out: &mut Outbox, items: &[MissionItem]) -> Option<Stored> {
        let fence_count = MISSION_COUNT_DATA { mission_type: FENCE, ..count(items.len() as u16) };
        m.on_count(out, GCS, &fence_count, 0.0);
        items.iter().map(|i| m.on_item(out, GCS, i, 0.1)).last().flatten()
    }

    /// The MISSION_ACK results and STATUSTEXTs queued, in order.
    fn acks_and_texts(out: &mut Outbox) -> (Vec<MavMissionResult>, Vec<String>) {
        let (mut results, mut texts) = (Vec::new(), Vec::new());
        for r in out.drain() {
            match r.payload {
                Payload::Message(MavMessage::MISSION_ACK(a)) => results.push(a.mavtype),
                Payload::Message(MavMessage::STATUSTEXT(t)) => {
                    texts.push(t.text.to_str().unwrap().to_string())
                }
                _ => {}
            }
        }
        (results, texts)
    }

    #[test]
    fn a_fence_uploads_downloads_and_clears_beside_the_mission() {
        let mut m = Missions::new(&GeoOrigin::default());
        let mut out = Outbox::default();
        m.on_count(&mut out, GCS, &MISSION_COUNT_DATA { mission_type: FENCE, ..count(4) }, 0.0);
        let first: Vec<_> = out.drain().map(|r| r.payload).collect();
        assert!(
            matches!(&first[..], [Payload::Message(MavMessage::MISSION_REQUEST_INT(r))]
            if r.seq == 0 && r.mission_type == FENCE),
            "{first:?}"
        );
        let fence = square(4.0);
        for i in &fence[..3] {
            assert_eq!(m.on_item(&mut out, GCS, i, 0.1), None);
        }
        assert_eq!(requested(&mut out), [1, 2, 3]);
        assert_eq!(m.on_item(&mut out, GCS, &fence[3], 0.2), Some(Stored::Fence));
        let replies: Vec<_> = out.drain().map(|r| r.payload).collect();
        assert!(matches!(&replies[..], [Payload::Message(MavMessage::MISSION_ACK(a))]
            if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED && a.mission_type == FENCE));
        assert_eq!((m.fence().len(), m.fence_zones().inclusion_polygons.len()), (4, 1));
        assert_eq!(m.items().len(), 1, "the mission is untouched");

        m.on_request_list(&mut out, GCS, FENCE);
        m.on_request(&mut out, GCS, 2, FENCE, false, 0);
        m.on_request(&mut out, GCS, 4, FENCE, false, 0);
        let replies: Vec<_> = out.drain().map(|r| r.payload).collect();
        assert!(
            matches!(&replies[0], Payload::Message(MavMessage::MISSION_COUNT(c)) if c.count == 4 && c.mission_type == FENCE)
        );
        let Payload::MissionItem { item, .. } = &replies[1] else { panic!("{replies:?}") };
        assert_eq!((item.seq, item.command, item.params[0], item.mission_type), (2, 5001, 4.0, 1));
        assert_eq!((item.x, item.y), (fence[2].x, fence[2].y));
        assert!(matches!(&replies[2], Payload::Message(MavMessage::MISSION_ACK(a))
            if a.mavtype == MavMissionResult::MAV_MISSION_INVALID_SEQUENCE));

        assert_eq!(m.on_clear(&mut out, GCS, FENCE), Some(Stored::Fence));
        assert_eq!(m.fence_zones().count(), 0);
        assert_eq!(acks(&mut out), [MavMissionResult::MAV_MISSION_ACCEPTED]);
        let too_many = MISSION_COUNT_DATA { mission_type: FENCE, ..count(71) };
        assert_eq!(m.on_count(&mut out, GCS, &too_many, 1.0), None);
        let (results, said) = acks_and_texts(&mut out);
        assert_eq!(results, [MavMissionResult::MAV_MISSION_NO_SPACE]);
        assert_eq!(said, ["Only 70 items are supported"]);
    }

    #[test]
    fn a_malformed_fence_is_refused_as_ardupilot_refuses_it_and_the_old_one_stays() {
        let mut m = Missions::new(&GeoOrigin::default());
        let mut out = Outbox::default();
        assert_eq!(upload_fence(&mut m, &mut out, &square(4.0)), Some(Stored::Fence));
        out.drain();
        // Four vertices that say they are five: checked once complete.
        assert_eq!(upload_fence(&mut m, &mut out, &square(5.0)), None);
        let (results, said) = acks_and_texts(&mut out);
        assert_eq!(results, [MavMissionResult::MAV_MISSION_ERROR]);
        assert_eq!(said, ["Incorrect item count", "Fence validation failed"]);
        assert_eq!(m.fence()[0].kind, FenceItemKind::InclusionVertex { vertex_count: 4 }, "kept");
        // An item in a local frame ends the upload at once.
        let mut local = square(4.0);
        local[1].frame = 1;
        upload_fence(&mut m, &mut out, &local[..2]);
        assert_eq!(acks(&mut out), [MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME]);
        assert!(!m.uploading());
        m.on_item(&mut out, GCS, &local[2], 0.3);
        assert_eq!(acks(&mut out), [MavMissionResult::MAV_MISSION_ERROR], "no upload now");
        assert_eq!(m.fence().len(), 4);
    }
}
