//! MAVLink 1/2 frame boundaries on a byte stream, and MAVLink 2 frame encoding.
//!
//! Each link owns a [`FrameReader`]: bytes go in as they arrive (TCP segments, UDP datagrams,
//! serial reads); whole frames with a valid checksum come out. Garbage and damaged frames are
//! skipped one byte at a time, so a frame marker inside them cannot hide the next real frame.
//! Frames whose message id this dialect does not know cannot be checked (the checksum needs the
//! message's CRC_EXTRA) and are skipped too, as ArduPilot does.
//!
//! Frames stay raw ([`RawFrame`]): the generated decoder drops messages with enum values it does
//! not know (an unknown `MAV_CMD`, say), and ArduPilot must still answer those. Signatures are
//! not checked here: [`super::signing`] checks them with the crate, on the crate's raw frame
//! ([`RawFrame::signed_v2`]).

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::{MAV_STX, MAV_STX_V2, MavlinkVersion, Message, calculate_crc};

/// MAVLink 2 header length after the start byte, bytes.
const V2_HEADER: usize = 9;
/// MAVLink 1 header length after the start byte, bytes.
const V1_HEADER: usize = 5;
/// Signature trailer of a signed MAVLink 2 frame, bytes.
const SIGNATURE: usize = 13;
/// Incompatibility flag: the frame carries a signature.
const IFLAG_SIGNED: u8 = 0x01;
/// Largest frame on the wire, bytes (MAVLink 2, full payload, signed).
pub const MAX_FRAME: usize = 1 + V2_HEADER + 255 + 2 + SIGNATURE;

/// One checked MAVLink frame, not yet decoded.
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
    payload: [u8; 255],
    payload_len: u8,
    bytes: [u8; MAX_FRAME],
    len: u16,
}

impl std::fmt::Debug for RawFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RawFrame")
            .field("version", &self.version)
            .field("system_id", &self.system_id)
            .field("component_id", &self.component_id)
            .field("message_id", &self.message_id)
            .field("payload_len", &self.payload_len)
            .finish()
    }
}

impl RawFrame {
    /// The payload as sent (MAVLink 2 trims trailing zero bytes).
    pub fn payload(&self) -> &[u8] {
        &self.payload[..self.payload_len as usize]
    }

    /// The payload zero-extended to 255 bytes, as the protocol defines a trimmed payload to read.
    pub fn padded_payload(&self) -> &[u8; 255] {
        &self.payload
    }

    /// The whole frame as received, start byte to checksum (and signature).
    pub fn bytes(&self) -> &[u8] {
        &self.bytes[..self.len as usize]
    }

    /// The frame as the crate's raw MAVLink 2 frame if it is signed (what the crate's signature
    /// check takes, [`super::signing`]); `None` for unsigned and MAVLink 1 frames.
    pub fn signed_v2(&self) -> Option<mavlink::MAVLinkV2MessageRaw> {
        let bytes = self.bytes();
        if self.version != MavlinkVersion::V2 || bytes[2] & IFLAG_SIGNED == 0 {
            return None;
        }
        let mut raw = mavlink::MAVLinkV2MessageRaw::new();
        raw.as_mut_slice()[..bytes.len()].copy_from_slice(bytes);
        Some(raw)
    }

    /// Decodes the payload with the generated ardupilotmega dialect; `None` when it does not
    /// decode (for example an enum value the dialect does not know).
    pub fn decode(&self) -> Option<MavMessage> {
        MavMessage::parse(self.version, self.message_id, self.payload()).ok()
    }
}

/// Counts of what a [`FrameReader`] threw away, for diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FramingStats {
    /// Frames with a valid checksum.
    pub frames: u64,
    /// Bytes skipped because they did not start a valid frame.
    pub skipped_bytes: u64,
}

/// Splits a byte stream into checked MAVLink frames.
pub struct FrameReader {
    buf: Vec<u8>,
    start: usize,
    stats: FramingStats,
}

impl Default for FrameReader {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameReader {
    /// An empty reader.
    pub fn new() -> Self {
        Self { buf: Vec::with_capacity(4 * MAX_FRAME), start: 0, stats: FramingStats::default() }
    }

    /// What the reader has seen so far.
    pub fn stats(&self) -> FramingStats {
        self.stats
    }

    /// Appends bytes received from the link.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 && self.start == self.buf.len() {
            self.buf.clear();
            self.start = 0;
        } else if self.start > self.buf.capacity() / 2 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// Drops buffered bytes (a datagram link calls this after each datagram: frames do not span
    /// datagrams, and a cut one would otherwise swallow the start of the next).
    pub fn discard_partial(&mut self) {
        self.stats.skipped_bytes += (self.buf.len() - self.start) as u64;
        self.buf.clear();
        self.start = 0;
    }

    /// The next whole, checked frame; `None` when more bytes are needed.
    pub fn next_frame(&mut self) -> Option<RawFrame> {
        loop {
            let pending = &self.buf[self.start..];
            let Some(offset) = pending.iter().position(|&b| b == MAV_STX_V2 || b == MAV_STX) else {
                self.stats.skipped_bytes += pending.len() as u64;
                self.start = self.buf.len();
                return None;
            };
            self.stats.skipped_bytes += offset as u64;
            self.start += offset;
            match check(&self.buf[self.start..]) {
                Check::Incomplete => return None,
                Check::Bad => {
                    self.stats.skipped_bytes += 1;
                    self.start += 1;
                }
                Check::Frame(frame) => {
                    self.start += frame.len as usize;
                    self.stats.frames += 1;
                    return Some(*frame);
                }
            }
        }
    }
}

enum Check {
    Incomplete,
    Bad,
    Frame(Box<RawFrame>),
}

/// Checks whether `buf` (starting at a frame marker) begins with a valid frame.
fn check(buf: &[u8]) -> Check {
    let v2 = buf[0] == MAV_STX_V2;
    let header = if v2 { V2_HEADER } else { V1_HEADER };
    if buf.len() < 3 {
        return Check::Incomplete;
    }
    let payload_len = buf[1] as usize;
    let flags = if v2 { buf[2] } else { 0 };
    // Unknown incompatibility flags (or a 32-bit system id, which ArduPilot never sends) mean we
    // cannot read the frame.
    if v2 && flags & !IFLAG_SIGNED != 0 {
        return Check::Bad;
    }
    let signature = if flags & IFLAG_SIGNED != 0 { SIGNATURE } else { 0 };
    let len = 1 + header + payload_len + 2 + signature;
    if buf.len() < len {
        return Check::Incomplete;
    }
    let (sequence, system_id, component_id, message_id) = if v2 {
        (buf[4], buf[5], buf[6], u32::from_le_bytes([buf[7], buf[8], buf[9], 0]))
    } else {
        (buf[2], buf[3], buf[4], buf[5] as u32)
    };
    let Some(extra_crc) = extra_crc(message_id) else {
        return Check::Bad;
    };
    let crc_end = 1 + header + payload_len;
    let got = u16::from_le_bytes([buf[crc_end], buf[crc_end + 1]]);
    if calculate_crc(&buf[1..crc_end], extra_crc) != got {
        return Check::Bad;
    }
    let mut frame = Box::new(RawFrame {
        version: if v2 { MavlinkVersion::V2 } else { MavlinkVersion::V1 },
        sequence,
        system_id,
        component_id,
        message_id,
        payload: [0; 255],
        payload_len: payload_len as u8,
        bytes: [0; MAX_FRAME],
        len: len as u16,
    });
    frame.payload[..payload_len].copy_from_slice(&buf[1 + header..crc_end]);
    frame.bytes[..len].copy_from_slice(&buf[..len]);
    Check::Frame(frame)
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
        assert_eq!(reader.stats().skipped_bytes as usize, stream.len() - one.len());
    }

    #[test]
    fn truncated_frame_waits_then_is_discarded_on_a_datagram() {
        let mut one = Vec::new();
        encode_message(&mut one, GCS, 1, &heartbeat());
        let mut reader = FrameReader::new();
        reader.push(&one[..one.len() - 4]);
        assert!(reader.next_frame().is_none());
        reader.discard_partial();
        reader.push(&one);
        assert!(reader.next_frame().is_some());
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
