//! The server's side of the links: each open link's outgoing queue, sequence numbers and stream
//! rates, and the routes learned across them ([`Router`]). Frames are encoded here, one sequence
//! per link, from the vehicle's system id (SYSID_THISMAV, [`LinkTable::set_system_id`]); the
//! caller's `lose` says whether the fault injector loses one (SIM_LINK_LOSS/SIM_LINK_CUT, by the
//! link's `--mavlink` endpoint). The `SRn_*` rates set so far apply to the links of endpoint n,
//! open or opened later ([`LinkTable::set_stream_rate`]). With a signing key
//! ([`LinkTable::set_signing_key`]) every frame encoded here is signed, each link as its own
//! link id, and [`LinkTable::verify`] checks what comes in ([`super::signing`]).

use std::collections::BTreeMap;

use mavlink::dialects::ardupilotmega::{HEARTBEAT_DATA, MavMessage};
use mavlink::{Message, MessageData};
use tokio::sync::mpsc;

use super::framing::{RawFrame, Sender};
use super::outbox::{LinkId, Origin, Payload, vehicle};
use super::raw;
use super::request_limits::RequestLimits;
use super::routing::Router;
use super::signing::{LinkSigning, Refusal, RefusalCounts, Signer, SigningKey};
use super::streams::{StreamGroup, Streams};

/// One link's state.
struct Link {
    /// Its writer's queue.
    tx: mpsc::Sender<Vec<u8>>,
    /// The next frame's sequence number.
    sequence: u8,
    /// Its stream rates.
    streams: Streams,
    /// Frames encoded this step, sent as one batch.
    pending: Vec<u8>,
    /// For logs.
    name: String,
    /// Index of its `--mavlink` endpoint (SIM_LINK_MASK).
    endpoint: usize,
    /// Signs its frames while signing is on.
    signer: Option<Signer>,
    /// Its allowance of expensive requests.
    requests: RequestLimits,
}

impl Link {
    fn encode(
        &mut self,
        sender: Sender,
        payload: &Payload,
        lose: impl FnOnce(usize) -> bool,
    ) -> Option<usize> {
        let Self { pending, sequence, endpoint, signer, .. } = self;
        encode(pending, sequence, *endpoint, sender, payload, signer.as_ref(), lose)
    }
}

/// The signing link id of link `id`: ArduPilot signs with its channel number; ours are counted
/// from 1 and wrap (timestamps, not link ids, keep a reused id's frames apart).
fn signing_link_id(id: LinkId) -> u8 {
    (id % 256) as u8
}

/// Appends `payload` from `sender` to a link's `pending` bytes with its next `sequence` number;
/// signed by `signer` if given; returns where it starts, or `None` (the frame removed, its
/// sequence number skipped) when `lose` loses it.
fn encode(
    pending: &mut Vec<u8>,
    sequence: &mut u8,
    endpoint: usize,
    sender: Sender,
    payload: &Payload,
    signer: Option<&Signer>,
    lose: impl FnOnce(usize) -> bool,
) -> Option<usize> {
    let start = pending.len();
    payload.encode(pending, sender, *sequence);
    if let Some(signer) = signer {
        signer.sign_tail(pending, start);
    }
    *sequence = sequence.wrapping_add(1);
    if lose(endpoint) {
        pending.truncate(start);
        None
    } else {
        Some(start)
    }
}

/// Every open link, by id, and the routes between them.
pub struct LinkTable {
    links: BTreeMap<LinkId, Link>,
    router: Router,
    /// Scratch: the links a routed frame goes to.
    forward_to: Vec<LinkId>,
    /// Who the frames are from.
    sender: Sender,
    /// The `SRn_*` rates set since boot: (endpoint, group) → Hz.
    stream_rates: BTreeMap<(usize, StreamGroup), f32>,
    /// The key, the check of incoming frames, the refusals.
    signing: LinkSigning,
    /// Requests refused and frames not forwarded by [`RequestLimits`] on links since closed.
    closed_requests_refused: u64,
    closed_not_forwarded: u64,
}

impl Default for LinkTable {
    fn default() -> Self {
        let sender = vehicle(1);
        Self {
            links: BTreeMap::new(),
            router: Router::new(sender.system_id, sender.component_id),
            forward_to: Vec::new(),
            sender,
            stream_rates: BTreeMap::new(),
            signing: LinkSigning::default(),
            closed_requests_refused: 0,
            closed_not_forwarded: 0,
        }
    }
}

impl LinkTable {
    /// A link opened: frames for it go to `tx`.
    pub fn open(&mut self, id: LinkId, tx: mpsc::Sender<Vec<u8>>, name: String, endpoint: usize) {
        println!("sitl: link {id} open: {name}");
        let streams = self.streams_for(endpoint, 0.0);
        let pending = Vec::with_capacity(1024);
        let signer = self.signing.key().map(|key| Signer::new(key, signing_link_id(id)));
        // Full allowances: a bucket's clock starts at 0 and only refills up to its burst.
        let requests = RequestLimits::new(0.0);
        let link = Link { tx, sequence: 0, streams, pending, name, endpoint, signer, requests };
        self.links.insert(id, link);
    }

    /// Signs and checks every link's frames with `key` from now on (`--signing-key`, an accepted
    /// SETUP_SIGNING); `None` or the all-zero key turn signing off.
    pub fn set_signing_key(&mut self, key: Option<&SigningKey>) {
        self.signing.set_key(key);
        let key = self.signing.key();
        for (id, link) in &mut self.links {
            link.signer = key.map(|key| Signer::new(key, signing_link_id(*id)));
        }
    }

    /// Whether frames are signed and checked.
    pub fn signing_on(&self) -> bool {
        self.signing.key().is_some()
    }

    /// Whether an incoming frame may be used (always, while signing is off); a refusal is
    /// counted.
    pub fn verify(&mut self, frame: &RawFrame) -> Result<(), Refusal> {
        self.signing.check(frame)
    }

    /// Frames refused by signing so far.
    pub fn refused(&self) -> RefusalCounts {
        self.signing.refused()
    }

    /// A report of refusals not yet reported, rate-limited on `now_s` ([`LinkSigning::report_due`]).
    pub fn refusal_report(&mut self, now_s: f64) -> Option<String> {
        self.signing.report_due(now_s)
    }

    /// The streams a link of `endpoint` starts with: the defaults, then its `SRn_*` set so far.
    fn streams_for(&self, endpoint: usize, now_s: f64) -> Streams {
        let mut streams = Streams::default();
        for ((_, group), hz) in self.stream_rates.iter().filter(|((e, _), _)| *e == endpoint) {
            streams.set_group(*group, *hz, now_s);
        }
        streams
    }

    /// Frames are sent from system `system_id` from now on (SYSID_THISMAV), and the routes
    /// treat it as this vehicle.
    pub fn set_system_id(&mut self, system_id: u8) {
        self.sender = vehicle(system_id);
        self.router.set_own(self.sender.system_id, self.sender.component_id);
    }

    /// Who the frames are from.
    pub fn sender(&self) -> Sender {
        self.sender
    }

    /// `SRn_<group>` = `hz` for `endpoint`: every link of it streams the group at that rate, now
    /// and when it opens later.
    pub fn set_stream_rate(&mut self, endpoint: usize, group: StreamGroup, hz: f32, now_s: f64) {
        self.stream_rates.insert((endpoint, group), hz);
        for link in self.links.values_mut().filter(|l| l.endpoint == endpoint) {
            link.streams.set_group(group, hz, now_s);
        }
    }

    /// A link closed: it and its routes are forgotten.
    pub fn close(&mut self, id: LinkId) {
        if let Some(l) = self.links.remove(&id) {
            println!("sitl: link {id} closed: {}", l.name);
            self.closed_requests_refused += l.requests.refused();
            self.closed_not_forwarded += l.requests.not_forwarded();
        }
        self.router.link_closed(id);
    }

    /// Whether a request `message_id` from link `id` at `now_s` is within the link's allowance
    /// ([`RequestLimits`]); a refusal is counted.
    pub fn allow_request(&mut self, id: LinkId, message_id: u32, now_s: f64) -> bool {
        self.links.get_mut(&id).is_none_or(|l| l.requests.allow(message_id, now_s))
    }

    /// Requests refused and frames not forwarded by the rate limits since boot, on every link.
    pub fn rate_limited(&self) -> (u64, u64) {
        let open = self.links.values().map(|l| (l.requests.refused(), l.requests.not_forwarded()));
        open.fold((self.closed_requests_refused, self.closed_not_forwarded), |(r, f), (a, b)| {
            (r + a, f + b)
        })
    }

    /// The `--mavlink` endpoint link `id` belongs to.
    pub fn endpoint(&self, id: LinkId) -> Option<usize> {
        self.links.get(&id).map(|l| l.endpoint)
    }

    /// Link `id`'s stream rates.
    pub fn streams_mut(&mut self, id: LinkId) -> Option<&mut Streams> {
        self.links.get_mut(&id).map(|l| &mut l.streams)
    }

    /// Every link back to the default rates and its endpoint's `SRn_*` (a reboot).
    pub fn reset_streams(&mut self) {
        let fresh: Vec<(LinkId, Streams)> =
            self.links.iter().map(|(id, l)| (*id, self.streams_for(l.endpoint, 0.0))).collect();
        for (id, streams) in fresh {
            if let Some(link) = self.links.get_mut(&id) {
                link.streams = streams;
            }
        }
    }

    /// Frames `payload` for link `id`; returns the frame's bytes unless `lose` lost it.
    pub fn send(
        &mut self,
        id: LinkId,
        payload: &Payload,
        lose: impl FnOnce(usize) -> bool,
    ) -> Option<&[u8]> {
        let link = self.links.get_mut(&id)?;
        let start = link.encode(self.sender, payload, lose)?;
        Some(&link.pending[start..])
    }

    /// Frames `payload` for every link, in id order.
    pub fn broadcast(&mut self, payload: &Payload, mut lose: impl FnMut(usize) -> bool) {
        for link in self.links.values_mut() {
            link.encode(self.sender, payload, &mut lose);
        }
    }

    /// Frames the telemetry each link has due at `now_s` (simulated), built by `build` (which
    /// may have nothing to say), link by link in id order.
    pub fn stream(
        &mut self,
        now_s: f64,
        mut build: impl FnMut(u32) -> Option<MavMessage>,
        mut lose: impl FnMut(usize) -> bool,
    ) {
        let sender = self.sender;
        for link in self.links.values_mut() {
            let Link { streams, pending, sequence, endpoint, signer, .. } = link;
            streams.due(now_s, |id| {
                if let Some(msg) = build(id) {
                    let payload = Payload::Message(msg);
                    let signer = signer.as_ref();
                    encode(pending, sequence, *endpoint, sender, &payload, signer, &mut lose);
                }
            });
        }
    }

    /// Passes a frame from `from` on to the other links that should see it (a companion's
    /// STATUSTEXT and HEARTBEAT reach the ground stations), as ArduPilot routes, unchanged (a
    /// signed frame keeps its sender's signature, as ArduPilot resends it), within the sending
    /// link's forwarding allowance at `now_s` ([`RequestLimits::allow_forward`]).
    /// `msg` is the frame decoded, if it was.
    pub fn route(
        &mut self,
        from: Origin,
        frame: &RawFrame,
        msg: Option<&MavMessage>,
        now_s: f64,
        mut lose: impl FnMut(usize) -> bool,
    ) {
        self.router.learn(from.link, from.system_id, from.component_id);
        self.router.forward(
            from.link,
            (from.system_id, from.component_id),
            frame.message_id == HEARTBEAT_DATA::ID,
            frame_target(frame, msg),
            self.links.keys().copied(),
            &mut self.forward_to,
        );
        if !self.forward_to.is_empty()
            && let Some(source) = self.links.get_mut(&from.link)
            && !source.requests.allow_forward(now_s)
        {
            return;
        }
        for id in &self.forward_to {
            if let Some(link) = self.links.get_mut(id)
                && !lose(link.endpoint)
            {
                link.pending.extend_from_slice(frame.bytes());
            }
        }
    }

    /// Sends what each link has pending, one batch per link. A full queue (a client that stopped
    /// reading) drops the batch.
    pub fn flush(&mut self) {
        for link in self.links.values_mut() {
            if link.pending.is_empty() {
                continue;
            }
            let batch = std::mem::replace(&mut link.pending, Vec::with_capacity(1024));
            let _ = link.tx.try_send(batch);
        }
    }
}

/// The frame's target system and component, `None` for a message without target fields (or one
/// this build cannot decode, which ArduPilot also treats as a broadcast). `msg` is the frame
/// decoded (the messages that carry a `MAV_CMD` are read from the raw frame instead).
fn frame_target(frame: &RawFrame, msg: Option<&MavMessage>) -> Option<(u8, u8)> {
    if raw::is_raw(frame.message_id) {
        return raw::target(frame);
    }
    let msg = msg?;
    Some((msg.target_system_id()?, msg.target_component_id().unwrap_or(0)))
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        ATTITUDE_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavAutopilot, MavModeFlag,
        MavState, MavType, STATUSTEXT_DATA,
    };

    use super::*;
    use crate::mavlink::framing::{FrameReader, Sender, encode_message};

    fn table() -> (LinkTable, Vec<mpsc::Receiver<Vec<u8>>>) {
        let mut t = LinkTable::default();
        let mut rxs = Vec::new();
        for id in 1..=2 {
            let (tx, rx) = mpsc::channel(8);
            t.open(id, tx, format!("test {id}"), id as usize - 1);
            rxs.push(rx);
        }
        (t, rxs)
    }

    fn frames(bytes: &[u8]) -> Vec<RawFrame> {
        let mut r = FrameReader::new();
        r.push(bytes);
        std::iter::from_fn(|| r.next_frame()).collect()
    }

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    #[test]
    fn each_link_has_its_own_sequence_and_a_lost_frame_skips_one() {
        let (mut t, mut rxs) = table();
        let p = Payload::Message(heartbeat());
        t.broadcast(&p, |_| false);
        assert!(t.send(1, &p, |_| true).is_none(), "lost");
        assert!(t.send(1, &p, |_| false).is_some());
        assert!(t.send(9, &p, |_| false).is_none(), "no such link");
        t.flush();
        let seqs = |rx: &mut mpsc::Receiver<Vec<u8>>| {
            frames(&rx.try_recv().unwrap()).iter().map(|f| f.sequence).collect::<Vec<_>>()
        };
        assert_eq!(seqs(&mut rxs[0]), [0, 2]);
        assert_eq!(seqs(&mut rxs[1]), [0]);
        assert!(rxs[0].try_recv().is_err(), "one batch per flush");
    }

    #[test]
    fn a_companions_statustext_is_routed_to_the_ground_station() {
        let (mut t, mut rxs) = table();
        let gcs = Origin { link: 1, system_id: 255, component_id: 190 };
        let companion = Origin { link: 2, system_id: 1, component_id: 191 };
        let mut bytes = Vec::new();
        encode_message(&mut bytes, Sender { system_id: 255, component_id: 190 }, 0, &heartbeat());
        let hb = frames(&bytes).remove(0);
        t.route(gcs, &hb, Some(&heartbeat()), 0.0, |_| false);
        let text = MavMessage::STATUSTEXT(STATUSTEXT_DATA::DEFAULT);
        let mut bytes = Vec::new();
        encode_message(&mut bytes, Sender { system_id: 1, component_id: 191 }, 0, &text);
        let st = frames(&bytes).remove(0);
        t.route(companion, &st, Some(&text), 0.0, |_| false);
        t.flush();
        let to_gcs = frames(&rxs[0].try_recv().unwrap());
        assert_eq!(to_gcs.len(), 1);
        assert_eq!((to_gcs[0].system_id, to_gcs[0].component_id), (1, 191));
        let to_companion = frames(&rxs[1].try_recv().unwrap());
        assert_eq!(to_companion.len(), 1, "the ground station's heartbeat");
        t.close(1);
        assert_eq!(t.endpoint(1), None);
    }

    #[test]
    fn with_a_key_every_link_signs_as_its_own_link_id() {
        use crate::mavlink::signing::{SigningKey, Verifier};
        let (mut t, mut rxs) = table();
        let key = SigningKey::from_bytes([9; 32]);
        t.set_signing_key(Some(&key));
        assert!(t.signing_on());
        let (tx, mut later) = mpsc::channel(8);
        t.open(3, tx, "later".into(), 0);
        t.broadcast(&Payload::Message(heartbeat()), |_| false);
        t.stream(0.0, |_| Some(heartbeat()), |_| false);
        t.flush();
        let mut verifier = Verifier::new(&key);
        for (link_id, rx) in [(1, &mut rxs[0]), (3, &mut later)] {
            let got = frames(&rx.try_recv().unwrap());
            assert!(!got.is_empty());
            for f in &got {
                assert_eq!(f.signed_v2().expect("signed").signature_link_id(), link_id);
                assert_eq!(verifier.check(f), Ok(()));
            }
        }
        t.set_signing_key(None);
        t.broadcast(&Payload::Message(heartbeat()), |_| false);
        t.flush();
        assert!(frames(&rxs[1].try_recv().unwrap()).iter().any(|f| f.signed_v2().is_some()));
        assert!(frames(&rxs[1].try_recv().unwrap())[0].signed_v2().is_none(), "off again");
    }

    #[test]
    fn the_system_id_and_stream_rates_apply_from_the_set_on() {
        let (mut t, mut rxs) = table();
        t.set_system_id(7);
        t.broadcast(&Payload::Message(heartbeat()), |_| false);
        t.set_stream_rate(1, StreamGroup::Position, 10.0, 0.0);
        t.flush();
        let f = frames(&rxs[0].try_recv().unwrap());
        assert_eq!((f[0].system_id, f[0].component_id), (7, 1));
        let interval =
            |t: &mut LinkTable, id| t.streams_mut(id).unwrap().interval_us(ATTITUDE_DATA::ID);
        let position = |t: &mut LinkTable, id| {
            t.streams_mut(id).unwrap().interval_us(LOCAL_POSITION_NED_DATA::ID)
        };
        assert_eq!(position(&mut t, 1), 250_000, "endpoint 0 keeps the default");
        assert_eq!(position(&mut t, 2), 100_000, "endpoint 1 has SR1_POSITION");
        assert_eq!(interval(&mut t, 2), 250_000, "another group");
        let (tx, _rx) = mpsc::channel(8);
        t.open(3, tx, "later".into(), 1);
        assert_eq!(position(&mut t, 3), 100_000, "a link opened later");
        t.streams_mut(2).unwrap().set_interval(LOCAL_POSITION_NED_DATA::ID, -1.0, 1.0);
        t.reset_streams();
        assert_eq!(position(&mut t, 2), 100_000, "a reboot keeps SRn");
        drop(rxs);
    }
}
