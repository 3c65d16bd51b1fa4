//! The vehicle's MAVLink protocol handlers, as ArduPilot's GCS_MAVLink splits them: one frame in,
//! dispatched by message to a handler that works on a [`Context`] (the state it may touch,
//! borrowed for that one message) and puts its replies in an [`Outbox`]. No sockets and no
//! physics here: the server builds the context, and does what a [`Followup`] asks.
//!
//! # Layout
//! - this file: [`Context`], [`Followup`], [`handle_frame`] (the dispatch, ArduPilot's
//!   `handle_message`) and [`report`] (the autopilot's events as STATUSTEXT, MISSION_CURRENT …).
//! - [`command`]: COMMAND_LONG/COMMAND_INT, one function per `MAV_CMD`, and SET_MODE;
//!   [`nav_command`]: those that change how it flies now (DO_CHANGE_SPEED, CONDITION_YAW,
//!   DO_REPOSITION) and where it returns to (DO_SET_HOME).
//! - [`param`]: PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET.
//! - [`mission`]: the MISSION_* protocol, into the mission store.
//! - [`guided`]: SET_POSITION_TARGET_LOCAL_NED/GLOBAL_INT and guided mission items;
//!   [`position_target`]: their frames and type masks.
//! - [`requests`]: what is asked of telemetry (REQUEST_DATA_STREAM, message intervals,
//!   REQUEST_MESSAGE) and TIMESYNC.
//! - [`ftp`]: MAVFTP, refused.
//! - [`proximity`]: OBSTACLE_DISTANCE from a MAVLink proximity sensor (the companion), for
//!   simple avoidance.
//! - [`manual`]: RC_CHANNELS_OVERRIDE and MANUAL_CONTROL, ignored with a (rate-limited) warning.

// SET_MODE, MISSION_REQUEST, MISSION_SET_CURRENT and REQUEST_DATA_STREAM are deprecated in
// MAVLink, but ArduCopter honours them and ground stations still send them.
#![allow(deprecated)]

pub mod command;
pub mod ftp;
pub mod guided;
pub mod manual;
pub mod mission;
pub mod nav_command;
pub mod param;
pub mod position_target;
pub mod proximity;
pub mod requests;

use mavlink::dialects::ardupilotmega::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA,
    MISSION_ITEM_REACHED_DATA, MavMessage, MavSeverity, STATUSTEXT_DATA,
};
use mavlink::{Message, MessageData};

use super::autopilot::{Autopilot, Event, VehicleView};
use super::copter;
use super::framing::RawFrame;
use super::geo::GeoOrigin;
use super::mission::Missions;
use super::outbox::{Destination, Origin, Outbox, addressed_to_us};
use super::params::Params;
use super::raw::{CommandRequest, MissionItem};
use super::streams::{StreamGroup, Streams};
use super::telemetry::{self, MissionStatus};

/// The state a handler works on, borrowed from the server for one message.
pub struct Context<'a> {
    /// The mode machine.
    pub autopilot: &'a mut Autopilot,
    /// The vehicle now.
    pub view: VehicleView,
    /// The origin's geodetic position (home's at boot).
    pub geo: GeoOrigin,
    /// The parameter table.
    pub params: &'a mut Params,
    /// The mission store.
    pub missions: &'a mut Missions,
    /// The stream rates of the link the message came in on (`None` when it has closed).
    pub streams: Option<&'a mut Streams>,
    /// Where replies go.
    pub out: &'a mut Outbox,
    /// Wall-clock seconds since start (mission upload timeouts, warnings' rate limit).
    pub wall_s: f64,
    /// When each link was last told its RC input is ignored.
    pub ignored_input: &'a mut manual::IgnoredInput,
}

impl Context<'_> {
    /// Reports the autopilot's events (see [`report`]).
    pub fn report(&mut self) {
        report(self.autopilot, self.missions, self.out);
    }
}

/// What the server does after a handler, with state the handlers do not hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Followup {
    /// Nothing.
    None,
    /// Send the message with this id, built from the vehicle's state now, to the sender's link
    /// (REQUEST_MESSAGE and its kin, after their ACK).
    Send(u32),
    /// The same to every link (HOME_POSITION after DO_SET_HOME, as ArduPilot's `set_home`
    /// sends it).
    Broadcast(u32),
    /// The parameter at this index was set (its PARAM_VALUE is queued): apply it to the
    /// simulator, send what is queued, then tell the fault injector (a SIM_LINK_CUT starts after
    /// the PARAM_VALUE that accepts it is out).
    ParamSet(usize),
    /// Reboot, once what is queued (the ACK) is sent.
    Reboot,
    /// REQUEST_DATA_STREAM asked for these groups at `hz` (0: off): set the sender's endpoint's
    /// `SRn_*` to it, and so every link of that endpoint, as ArduPilot sets the channel's rates.
    StreamRates {
        /// The groups.
        groups: &'static [StreamGroup],
        /// Hz.
        hz: u16,
    },
}

/// Handles one frame from `from`. `msg` is the frame decoded (`None` for the messages read raw,
/// [`raw::is_raw`](super::raw::is_raw), and for those this dialect cannot decode). Messages
/// addressed to another system or component are ignored.
pub fn handle_frame(
    cx: &mut Context,
    from: Origin,
    frame: &RawFrame,
    msg: Option<MavMessage>,
) -> Followup {
    match frame.message_id {
        COMMAND_LONG_DATA::ID | COMMAND_INT_DATA::ID => match CommandRequest::from_frame(frame) {
            Some(cmd)
                if addressed_to_us(
                    cx.params.system_id(),
                    cmd.target_system,
                    cmd.target_component,
                ) =>
            {
                command::handle(cx, from, &cmd)
            }
            _ => Followup::None,
        },
        MISSION_ITEM_DATA::ID | MISSION_ITEM_INT_DATA::ID => {
            if let Some(item) = MissionItem::from_frame(frame)
                && addressed_to_us(cx.params.system_id(), item.target_system, item.target_component)
            {
                if guided::is_guided_item(&item) && !cx.missions.uploading() {
                    guided::mission_item(cx, from, &item);
                } else {
                    mission::item(cx, from, &item);
                }
            }
            Followup::None
        }
        _ => match msg {
            Some(msg) if is_for_us(cx.params.system_id(), &msg) => handle_message(cx, from, msg),
            _ => Followup::None,
        },
    }
}

/// Whether a decoded message is addressed to the vehicle with system id `own` (or has no target).
fn is_for_us(own: u8, msg: &MavMessage) -> bool {
    match msg.target_system_id() {
        Some(system) => addressed_to_us(own, system, msg.target_component_id().unwrap_or(0)),
        None => true,
    }
}

fn handle_message(cx: &mut Context, from: Origin, msg: MavMessage) -> Followup {
    match msg {
        MavMessage::SET_MODE(m) => command::set_mode(cx, from, &m),
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => guided::local_ned(cx, &m),
        MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) => guided::global_int(cx, &m),
        MavMessage::PARAM_REQUEST_LIST(_) => param::request_list(cx, from),
        MavMessage::PARAM_REQUEST_READ(m) => param::request_read(cx, from, &m),
        MavMessage::PARAM_SET(m) => return param::set(cx, &m),
        MavMessage::MISSION_COUNT(m) => mission::count(cx, from, &m),
        MavMessage::MISSION_REQUEST_LIST(m) => mission::request_list(cx, from, m.mission_type),
        MavMessage::MISSION_REQUEST_INT(m) => {
            mission::request(cx, from, m.seq, m.mission_type, false)
        }
        MavMessage::MISSION_REQUEST(m) => mission::request(cx, from, m.seq, m.mission_type, true),
        MavMessage::MISSION_CLEAR_ALL(m) => mission::clear_all(cx, from, m.mission_type),
        MavMessage::MISSION_SET_CURRENT(m) => mission::set_current(cx, m.seq),
        MavMessage::REQUEST_DATA_STREAM(m) => return requests::request_data_stream(cx, &m),
        MavMessage::TIMESYNC(m) => requests::timesync(cx, from, &m),
        MavMessage::FILE_TRANSFER_PROTOCOL(m) => ftp::handle(cx, from, &m),
        MavMessage::RC_CHANNELS_OVERRIDE(m) => manual::rc_override(cx, from, &m),
        MavMessage::MANUAL_CONTROL(m) => manual::manual_control(cx, from, &m),
        MavMessage::OBSTACLE_DISTANCE(m) => proximity::obstacle_distance(cx, &m),
        _ => {}
    }
    Followup::None
}

/// Queues a STATUSTEXT for every link (and prints it, as SITL's console does).
pub fn status_text(out: &mut Outbox, severity: MavSeverity, text: &str) {
    status_text_to(out, Destination::All, severity, text);
}

/// Queues a STATUSTEXT for `to` (and prints it).
pub fn status_text_to(out: &mut Outbox, to: Destination, severity: MavSeverity, text: &str) {
    println!("sitl: {text}");
    out.message(
        to,
        MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity,
            text: text.into(),
            id: 0,
            chunk_seq: 0,
        }),
    );
}

/// Queues the autopilot's events for every link: status texts, MISSION_ITEM_REACHED, and
/// MISSION_CURRENT (of a mission of `mission_count` items) when the current item changed.
pub fn report(autopilot: &mut Autopilot, missions: &mut Missions, out: &mut Outbox) {
    let mission_count = missions.items().len();
    let events: Vec<Event> = autopilot.drain_events().collect();
    for e in events {
        match e {
            Event::Text { severity, text } => status_text(out, copter::severity(severity), &text),
            Event::MissionItemReached(seq) => out.message(
                Destination::All,
                MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq }),
            ),
            Event::HomeMoved => {
                let (home, origin) = (autopilot.home(), autopilot.origin());
                missions.set_home([home[0] - origin[0], home[1] - origin[1], home[2] - origin[2]]);
            }
            Event::MissionCurrent(_) => {
                let status = MissionStatus::of(autopilot, mission_count);
                out.message(Destination::All, telemetry::mission_current(&status));
            }
        }
    }
}

/// A vehicle on the floor with its handlers' state, for the handlers' unit tests.
#[cfg(test)]
pub(crate) mod harness {
    use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame, MavResult};

    use super::*;
    use crate::mavlink::autopilot::{Mode, Settings};
    use crate::mavlink::outbox::{Payload, Reply};
    use crate::mavlink::params::default_params;

    /// A ground station on link 7.
    pub const GCS: Origin = Origin { link: 7, system_id: 255, component_id: 190 };
    /// Home, world ENU, m.
    pub const HOME: [f32; 3] = [-5.0, -5.0, 0.1];

    /// The state a [`Context`] borrows.
    pub struct Harness {
        pub autopilot: Autopilot,
        pub view: VehicleView,
        pub params: Params,
        pub missions: Missions,
        pub streams: Streams,
        pub out: Outbox,
        pub wall_s: f64,
        pub ignored_input: manual::IgnoredInput,
    }

    impl Harness {
        /// Disarmed in STABILIZE on the floor at [`HOME`].
        pub fn new() -> Self {
            Self {
                autopilot: Autopilot::new(HOME),
                view: VehicleView {
                    time_s: 1.0,
                    position: HOME,
                    velocity: [0.0; 3],
                    yaw: 0.0,
                    landed: true,
                },
                params: default_params(),
                missions: Missions::new(&GeoOrigin::default()),
                streams: Streams::default(),
                out: Outbox::default(),
                wall_s: 0.0,
                ignored_input: manual::IgnoredInput::default(),
            }
        }

        /// GUIDED, armed, in the air at 1.6 m over home (nothing queued).
        pub fn airborne() -> Self {
            let mut h = Self::new();
            let commands = h.missions.commands().to_vec();
            h.autopilot.set_mode(Mode::Guided, &h.view, &commands).unwrap();
            h.autopilot.arm(&h.view, false, &Settings::default()).unwrap();
            h.autopilot.takeoff(1.5, &h.view).unwrap();
            h.view.position[2] = 1.6;
            h.view.landed = false;
            h.autopilot.update(&h.view, &Settings::default(), &commands);
            h.autopilot.drain_events().for_each(drop);
            h
        }

        /// The context over this state.
        pub fn cx(&mut self) -> Context<'_> {
            Context {
                autopilot: &mut self.autopilot,
                view: self.view,
                geo: GeoOrigin::default(),
                params: &mut self.params,
                missions: &mut self.missions,
                streams: Some(&mut self.streams),
                out: &mut self.out,
                wall_s: self.wall_s,
                ignored_input: &mut self.ignored_input,
            }
        }

        /// Sends a COMMAND_LONG with param1..param7 `p`.
        pub fn command(&mut self, command: MavCmd, p: [f32; 7]) -> Followup {
            self.command_id(command as u16, p)
        }

        /// Sends a COMMAND_LONG with any id.
        pub fn command_id(&mut self, command: u16, p: [f32; 7]) -> Followup {
            let cmd = CommandRequest {
                command,
                params: [p[0], p[1], p[2], p[3]],
                x: p[4] as f64,
                y: p[5] as f64,
                z: p[6],
                target_system: 1,
                target_component: 1,
                frame: None,
            };
            command::handle(&mut self.cx(), GCS, &cmd)
        }

        /// Sends a COMMAND_INT in `frame` with param1..param4 `p`, x and y (×1e7 degrees or
        /// ×1e4 m) and z.
        pub fn command_int(
            &mut self,
            command: MavCmd,
            frame: MavFrame,
            p: [f32; 4],
            xy: [i32; 2],
            z: f32,
        ) -> Followup {
            let cmd = CommandRequest {
                command: command as u16,
                params: p,
                x: xy[0] as f64,
                y: xy[1] as f64,
                z,
                target_system: 1,
                target_component: 1,
                frame: Some(frame as u8),
            };
            command::handle(&mut self.cx(), GCS, &cmd)
        }

        /// Takes everything queued.
        pub fn replies(&mut self) -> Vec<Reply> {
            self.out.drain().collect()
        }

        /// Takes everything queued; returns the COMMAND_ACKs (command id, result).
        pub fn acks(&mut self) -> Vec<(u16, MavResult)> {
            self.replies()
                .into_iter()
                .filter_map(|r| match r.payload {
                    Payload::CommandAck { command, result, target_system, .. } => {
                        assert_eq!(r.to, Destination::Link(GCS.link), "to the sender");
                        assert_eq!(target_system, GCS.system_id);
                        Some((command, result))
                    }
                    _ => None,
                })
                .collect()
        }

        /// Takes everything queued; returns the messages in order.
        pub fn messages(&mut self) -> Vec<MavMessage> {
            self.replies()
                .into_iter()
                .filter_map(|r| match r.payload {
                    Payload::Message(m) => Some(m),
                    _ => None,
                })
                .collect()
        }
    }

    /// The text of a STATUSTEXT.
    pub fn text(m: &MavMessage) -> Option<String> {
        match m {
            MavMessage::STATUSTEXT(s) => s.text.to_str().ok().map(str::to_string),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        COMMAND_LONG_DATA, MavCmd, MavResult, PARAM_REQUEST_READ_DATA, TIMESYNC_DATA,
    };

    use super::harness::{GCS, Harness};
    use super::*;
    use crate::mavlink::framing::{FrameReader, Sender, encode_message};
    use crate::mavlink::outbox::Payload;

    fn frame(msg: &MavMessage) -> RawFrame {
        let mut bytes = Vec::new();
        encode_message(&mut bytes, Sender { system_id: 255, component_id: 190 }, 0, msg);
        let mut r = FrameReader::new();
        r.push(&bytes);
        r.next_frame().unwrap()
    }

    fn arm_to(target_system: u8, target_component: u8) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 1.0,
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            target_system,
            target_component,
            ..COMMAND_LONG_DATA::DEFAULT
        })
    }

    #[test]
    fn frames_for_another_system_or_component_are_ignored() {
        let mut h = Harness::new();
        for (s, c) in [(2, 1), (1, 191)] {
            let f = frame(&arm_to(s, c));
            assert_eq!(handle_frame(&mut h.cx(), GCS, &f, None), Followup::None);
            assert!(h.replies().is_empty(), "({s}, {c})");
        }
        let read = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: 0,
            target_system: 9,
            target_component: 1,
            param_id: "".into(),
        });
        handle_frame(&mut h.cx(), GCS, &frame(&read), Some(read.clone()));
        assert!(h.replies().is_empty());
    }

    #[test]
    fn commands_are_read_raw_and_broadcasts_are_ours() {
        let mut h = Harness::new();
        let f = frame(&arm_to(0, 0));
        handle_frame(&mut h.cx(), GCS, &f, None);
        let acks: Vec<_> = h
            .replies()
            .into_iter()
            .filter_map(|r| match r.payload {
                Payload::CommandAck { command, result, .. } => Some((command, result)),
                _ => None,
            })
            .collect();
        assert_eq!(acks, [(400, MavResult::MAV_RESULT_ACCEPTED)]);
        assert!(h.autopilot.armed());
    }

    #[test]
    fn timesync_requests_are_answered_with_the_simulated_clock() {
        let mut h = Harness::new();
        let ts = MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: 0,
            ts1: 42,
            target_system: 0,
            target_component: 0,
        });
        handle_frame(&mut h.cx(), GCS, &frame(&ts), Some(ts.clone()));
        match &h.messages()[..] {
            [MavMessage::TIMESYNC(t)] => {
                assert_eq!((t.tc1, t.ts1), (1_000_000_000, 42));
                assert_eq!((t.target_system, t.target_component), (255, 190));
            }
            other => panic!("{other:?}"),
        }
    }
}
