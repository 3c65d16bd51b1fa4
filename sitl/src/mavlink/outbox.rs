//! What the protocol handlers ask to send, before it is framed for a link.
//!
//! Handlers are plain functions of state and message; they push [`Reply`]s here and the server
//! frames each one for the links it is addressed to (with that link's sequence numbers).

use mavlink::dialects::ardupilotmega::MavMessage;

use super::raw::MissionItem;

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
        /// `MAV_RESULT`.
        result: u8,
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

    /// Whether nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.replies.is_empty()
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
