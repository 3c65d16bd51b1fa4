//! MAVLink 1/2 frames in (the crate's reader) and MAVLink 2 frames out (our encoder).
//!
//! Each link owns a [`FrameReader`]: bytes go in as they arrive (TCP segments, UDP datagrams,
//! serial reads); whole frames with a valid checksum come out. The framing is the crate's own
//! incremental reader (`mavlink::MavlinkReader`): garbage and damaged frames are skipped one byte
//! at a time, so a frame marker inside them cannot hide the next real frame. Frames whose message
//! id this dialect does not know cannot be checked (the checksum needs the message's CRC_EXTRA) and
//! are skipped too, as ArduPilot does ([`KnownMessages`]).
//!
//! Frames stay raw ([`RawFrame`], the crate's raw frame): the generated decoder drops messages
//! with enum values it does not know (an unknown `MAV_CMD`, say), and ArduPilot must still answer
//! those. Signatures are not checked here: [`super::signing`] checks them with the crate, on the
//! crate's raw frame ([`RawFrame::signed_v2`]), so that it can say why a frame was refused.

use std::io::Read;

use mavlink::consts::v2::{IFLAG_SIGNED, IFLAG_SYSID32};
use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::{MessageReadError, ParserError};
use mavlink::{
    Dialect, MAV_STX_V2, MAVLinkMessageRaw, MAVLinkV1MessageRaw, MAVLinkV2MessageRaw,
    MavlinkReader, MavlinkVersion, Message, calculate_crc,
};

/// Largest frame on the wire, bytes (MAVLink 2, full payload, signed).
pub const MAX_FRAME: usize = mavlink::consts::MAX_FRAME_SIZE;
/// Read-ahead of a stream link's reader: a TCP segment or serial read of frames, bytes.
const STREAM_BUFFER: usize = 4096;

/// One checked MAVLink frame, not yet decoded: the crate's raw frame and its header.
#[derive(Clone)]
pub struct RawFrame {
    /// Protocol version of the frame.
    pub version: MavlinkVersion,
    /// Sequence number.
    pub sequence: u8,
    /// Sender's system id.
    pub system_id: u8,
    /// Sender's component id.
    pub component_id: u8,
    /// Message id.
    pub message_id: u32,
    raw: Raw,
}

/// The crate's raw frame of either version (its own enum is not `Clone`).
#[derive(Clone)]
enum Raw {
    V1(MAVLinkV1MessageRaw),
    V2(MAVLinkV2MessageRaw),
}

impl std::fmt::Debug for RawFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RawFrame")
            .field("version", &self.version)
            .field("system_id", &self.system_id)
            .field("component_id", &self.component_id)
            .field("message_id", &self.message_id)
            .field("payload_len", &self.payload().len())
            .finish()
    }
}

impl RawFrame {
    /// The crate's frame, unless it carries a 32-bit system id (ours are u8, as ArduPilot's).
    fn from_crate(raw: MAVLinkMessageRaw) -> Option<Self> {
        if let MAVLinkMessageRaw::V2(v2) = &raw
            && v2.incompatibility_flags() & IFLAG_SYSID32 != 0
        {
            return None;
        }
        Some(Self {
            version: raw.version(),
            sequence: raw.sequence(),
            system_id: u8::try_from(raw.system_id()).ok()?,
            component_id: raw.component_id(),
            message_id: raw.message_id(),
            raw: match raw {
                MAVLinkMessageRaw::V1(v1) => Raw::V1(v1),
                MAVLinkMessageRaw::V2(v2) => Raw::V2(v2),
            },
        })
    }

    /// The payload as sent (MAVLink 2 trims trailing zero bytes).
    pub fn payload(&self) -> &[u8] {
        match &self.raw {
            Raw::V1(v1) => v1.payload(),
            Raw::V2(v2) => v2.payload(),
        }
    }

    /// The payload zero-extended to 255 bytes, as the protocol defines a trimmed payload to read.
    pub fn padded_payload(&self) -> [u8; 255] {
        let mut padded = [0; 255];
        let payload = self.payload();
        padded[..payload.len()].copy_from_slice(payload);
        padded
    }

    /// The whole frame as received, start byte to checksum (and signature).
    pub fn bytes(&self) -> &[u8] {
        match &self.raw {
            Raw::V1(v1) => v1.raw_bytes(),
            Raw::V2(v2) => v2.raw_bytes(),
        }
    }

    /// The frame as the crate's raw MAVLink 2 frame if it is signed (what the crate's signature
    /// check takes, [`super::signing`]); `None` for unsigned and MAVLink 1 frames.
    pub fn signed_v2(&self) -> Option<&MAVLinkV2MessageRaw> {
        match &self.raw {
            Raw::V2(v2) if v2.incompatibility_flags() & IFLAG_SIGNED != 0 => Some(v2),
            _ => None,
        }
    }

    /// Decodes the payload with the generated ardupilotmega dialect; `None` when it does not
    /// decode (for example an enum value the dialect does not know).
    pub fn decode(&self) -> Option<MavMessage> {
        MavMessage::parse(self.version, self.message_id, self.payload()).ok()
    }
}

/// The ardupilotmega dialect as the reader's checksum table, but only for the ids it knows:
/// the generated table answers 0 for unknown ids, which would let a frame of an unknown id
/// with a CRC_EXTRA of 0 through as if it were checked.
pub struct KnownMessages;

impl Dialect for KnownMessages {
    type Message = MavMessage;
    type EncodeError = std::convert::Infallible;

    fn message_id(&self, message: &MavMessage) -> u32 {
        message.message_id()
    }

    fn extra_crc(&self, message_id: u32) -> Option<u8> {
        extra_crc(message_id)
    }

    fn decode(
        &self,
        version: MavlinkVersion,
        message_id: u32,
        payload: &[u8],
    ) -> Result<MavMessage, ParserError> {
        MavMessage::parse(version, message_id, payload)
    }

    fn encode(
        &self,
        version: MavlinkVersion,
        message: &MavMessage,
        payload: &mut [u8],
    ) -> Result<usize, Self::EncodeError> {
        Ok(message.ser(version, payload))
    }
}

/// Bytes pushed by the link, read by the crate's reader; reading past them is the end of what
/// has arrived so far (the reader keeps a partial frame until more is pushed).
#[derive(Default)]
struct Arrived {
    bytes: Vec<u8>,
    read: usize,
}

impl Read for Arrived {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        let n = out.len().min(self.bytes.len() - self.read);
        out[..n].copy_from_slice(&self.bytes[self.read..self.read + n]);
        self.read += n;
        Ok(n)
    }
}

/// Splits a byte stream into checked MAVLink frames, with the crate's reader.
pub struct FrameReader {
    reader: MavlinkReader<Arrived>,
}

impl Default for FrameReader {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameReader {
    /// An empty reader.
    pub fn new() -> Self {
        Self { reader: MavlinkReader::with_capacity(STREAM_BUFFER, Arrived::default()) }
    }

    /// Appends bytes received from the link.
    pub fn push(&mut self, bytes: &[u8]) {
        let arrived = self.reader.get_mut();
        arrived.bytes.drain(..arrived.read);
        arrived.read = 0;
        arrived.bytes.extend_from_slice(bytes);
    }

    /// The next whole, checked frame; `None` when more bytes are needed.
    pub fn next_frame(&mut self) -> Option<RawFrame> {
        loop {
            match self.reader.read_any_raw_message_with_dialect(&KnownMessages) {
                Ok(raw) => match RawFrame::from_crate(raw) {
                    Some(frame) => return Some(frame),
                    None => continue,
                },
                // The end of what has arrived (the only error reading from memory gives).
                Err(MessageReadError::Io(_)) => return None,
                Err(MessageReadError::Parse(_)) => continue,
            }
        }
    }
}

/// CRC_EXTRA of a message id the dialect knows.
pub fn extra_crc(message_id: u32) -> Option<u8> {
    // The generated table returns 0 for ids it does not know; id 0 (HEARTBEAT) is known.
    MavMessage::default_message_from_id(message_id).map(|_| MavMessage::extra_crc(message_id))
}

/// Who sends: the vehicle's system and component ids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sender {
    /// System id (1, as ArduPilot's default SYSID_THISMAV).
    pub system_id: u8,
    /// Component id (1, MAV_COMP_ID_AUTOPILOT1).
    pub component_id: u8,
}

/// Appends one MAVLink 2 frame carrying `payload` (trailing zeros are trimmed here) to `out`.
pub fn encode_v2(
    out: &mut Vec<u8>,
    sender: Sender,
    sequence: u8,
    message_id: u32,
    payload: &[u8],
    extra_crc: u8,
) {
    let mut len = payload.len().min(255);
    while len > 1 && payload[len - 1] == 0 {
        len -= 1;
    }
    let start = out.len();
    let id = message_id.to_le_bytes();
    out.extend_from_slice(&[
        MAV_STX_V2,
        len as u8,
        0,
        0,
        sequence,
        sender.system_id,
        sender.component_id,
        id[0],
        id[1],
        id[2],
    ]);
    out.extend_from_slice(&payload[..len]);
    let crc = calculate_crc(&out[start + 1..], extra_crc);
    out.extend_from_slice(&crc.to_le_bytes());
}

/// Appends one generated message as a MAVLink 2 frame to `out`.
pub fn encode_message(out: &mut Vec<u8>, sender: Sender, sequence: u8, message: &MavMessage) {
    let mut payload = [0u8; 255];
    let n = message.ser(MavlinkVersion::V2, &mut payload);
    let id = message.message_id();
    encode_v2(out, sender, sequence, id, &payload[..n], MavMessage::extra_crc(id));
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{
        HEARTBEAT_DATA, MavAutopilot, MavModeFlag, MavState, MavType,
    };

    const GCS: Sender = Sender { system_id: 255, component_id: 190 };

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 4,
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    #[test]
    fn round_trip_through_the_crate() {
        let mut out = Vec::new();
        encode_message(&mut out, GCS, 7, &heartbeat());
        let mut reader = FrameReader::new();
        reader.push(&out);
        let frame = reader.next_frame().expect("a frame");
        assert_eq!((frame.system_id, frame.component_id, frame.sequence), (255, 190, 7));
        assert_eq!(frame.bytes(), &out[..]);
        match frame.decode() {
            Some(MavMessage::HEARTBEAT(h)) => assert_eq!(h.custom_mode, 4),
            other => panic!("decoded {other:?}"),
        }
        // The crate's own reader accepts what we encode.
        let mut reader = mavlink::MavlinkReader::new(std::io::Cursor::new(out));
        let (hdr, msg) = reader.read_message::<MavMessage>(MavlinkVersion::V2).unwrap();
        assert_eq!(hdr.sequence, 7);
        assert_eq!(msg, heartbeat());
    }

    #[test]
    fn garbage_and_damage_are_skipped_byte_by_byte() {
        let mut one = Vec::new();
        encode_message(&mut one, GCS, 1, &heartbeat());
        let mut damaged = one.clone();
        let last = damaged.len() - 3;
        damaged[last] ^= 0xff;
        let mut stream = b"\xfd\xfe garbage \xfd".to_vec();
        stream.extend_from_slice(&damaged);
        stream.extend_from_slice(&one);
        let mut reader = FrameReader::new();
        // Byte by byte, the worst case for a stream.
        let mut got = Vec::new();
        for b in &stream {
            reader.push(std::slice::from_ref(b));
            while let Some(f) = reader.next_frame() {
                got.push(f);
            }
        }
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].bytes(), &one[..]);
    }

    #[test]
    fn a_32_bit_system_id_is_skipped() {
        let mut out = Vec::new();
        encode_message(&mut out, GCS, 1, &heartbeat());
        let mut wide = out.clone();
        // The flag, then the three extra system id bytes the proposal puts after the sysid.
        wide[2] |= IFLAG_SYSID32;
        wide.splice(6..6, [0, 0, 1]);
        let end = wide.len() - 2;
        let crc = calculate_crc(&wide[1..end], MavMessage::extra_crc(0));
        wide[end..].copy_from_slice(&crc.to_le_bytes());
        wide.extend_from_slice(&out);
        let mut reader = FrameReader::new();
        reader.push(&wide);
        let frame = reader.next_frame().expect("the ordinary frame");
        assert_eq!(frame.bytes(), &out[..]);
        assert!(reader.next_frame().is_none());
    }

    #[test]
    fn a_frame_split_across_reads_comes_out_whole() {
        let mut one = Vec::new();
        encode_message(&mut one, GCS, 1, &heartbeat());
        let mut reader = FrameReader::new();
        reader.push(&one[..one.len() - 4]);
        assert!(reader.next_frame().is_none());
        reader.push(&one[one.len() - 4..]);
        assert_eq!(reader.next_frame().expect("the frame").bytes(), &one[..]);
        assert!(reader.next_frame().is_none());
    }

    #[test]
    fn mavlink1_frames_are_read() {
        let mut raw = mavlink::MAVLinkV1MessageRaw::new();
        raw.serialize_message(
            mavlink::MavHeader { system_id: 255, component_id: 0, sequence: 3 },
            &heartbeat(),
        );
        let mut reader = FrameReader::new();
        reader.push(raw.raw_bytes());
        let frame = reader.next_frame().expect("a v1 frame");
        assert_eq!(frame.version, MavlinkVersion::V1);
        assert!(matches!(frame.decode(), Some(MavMessage::HEARTBEAT(_))));
    }

    #[test]
    fn unknown_message_ids_are_skipped() {
        let mut out = Vec::new();
        encode_v2(&mut out, GCS, 0, 0x00ff_fff0, &[1, 2, 3], 0);
        encode_message(&mut out, GCS, 1, &heartbeat());
        let mut reader = FrameReader::new();
        reader.push(&out);
        let frame = reader.next_frame().unwrap();
        assert_eq!(frame.message_id, 0);
    }
}
