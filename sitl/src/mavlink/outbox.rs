//! What the protocol handlers ask to send, before it is framed for a link.
//!
//! Handlers are plain functions of state and message; they push [`Reply`]s here and the server
//! frames each one for the links it is addressed to (with that link's sequence numbers), as
//! the vehicle ([`vehicle`]: SYSID_THISMAV, component 1).

use mavlink::dialects::ardupilotmega::{MavMessage, MavResult};

use super::framing::{Sender, encode_message};
use super::raw::{MissionItem, encode_command_ack};

/// The vehicle's component: MAV_COMP_ID_AUTOPILOT1.
pub const COMPONENT_ID: u8 = 1;

/// The vehicle with system id `system_id` (SYSID_THISMAV; 1 by default), component 1.
pub fn vehicle(system_id: u8) -> Sender {
    Sender { system_id, component_id: COMPONENT_ID }
}

/// Whether target ids mean the vehicle whose system id is `own`: its own, or 0 (broadcast).
pub fn addressed_to_us(own: u8, system: u8, component: u8) -> bool {
    (system == 0 || system == own) && (component == 0 || component == COMPONENT_ID)
}

/// Identifies one link: a TCP client, a UDP peer, a serial port.
pub type LinkId = u64;

/// Where a reply goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Destination {
    /// The link the request came in on.
    Link(LinkId),
    /// Every link (status texts, parameter changes, as ArduPilot broadcasts them).
    All,
}

/// What is sent.
// Nearly every payload is a `Message`; boxing it would allocate per message for nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    /// A message the generated dialect can encode.
    Message(MavMessage),
    /// COMMAND_ACK, encoded by hand so unknown command ids can be acknowledged.
    CommandAck {
        /// Command id acknowledged.
        command: u16,
        /// The result.
        result: MavResult,
        /// Requester's system id.
        target_system: u8,
        /// Requester's component id.
        target_component: u8,
    },
    /// A mission item (MISSION_ITEM_INT, or MISSION_ITEM when `float`).
    MissionItem {
        /// The item.
        item: MissionItem,
        /// Send the float form.
        float: bool,
        /// Requester's system and component ids.
        target: (u8, u8),
    },
}

impl Payload {
    /// Appends this payload as one MAVLink 2 frame from `sender` with `sequence` to `out`.
    pub fn encode(&self, out: &mut Vec<u8>, sender: Sender, sequence: u8) {
        match self {
            Payload::Message(m) => encode_message(out, sender, sequence, m),
            Payload::CommandAck { command, result, target_system, target_component } => {
                encode_command_ack(
                    out,
                    sender,
                    sequence,
                    *command,
                    *result,
                    *target_system,
                    *target_component,
                )
            }
            Payload::MissionItem { item, float, target } => {
                item.encode(out, sender, sequence, *float, *target)
            }
        }
    }
}

/// One message to send.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// Where.
    pub to: Destination,
    /// What.
    pub payload: Payload,
}

/// Replies gathered while handling messages; drained by the server.
#[derive(Debug, Default)]
pub struct Outbox {
    replies: Vec<Reply>,
}

impl Outbox {
    /// Queues a message.
    pub fn message(&mut self, to: Destination, message: MavMessage) {
        self.replies.push(Reply { to, payload: Payload::Message(message) });
    }

    /// Queues any payload.
    pub fn push(&mut self, to: Destination, payload: Payload) {
        self.replies.push(Reply { to, payload });
    }

    /// Takes everything queued.
    pub fn drain(&mut self) -> std::vec::Drain<'_, Reply> {
        self.replies.drain(..)
    }
}

/// Who sent a message: the link it came in on and the sender's ids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Origin {
    /// The link.
    pub link: LinkId,
    /// Sender's system id.
    pub system_id: u8,
    /// Sender's component id.
    pub component_id: u8,
}
