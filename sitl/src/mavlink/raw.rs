//! Hand-written codecs for the messages that carry a `MAV_CMD`.
//!
//! The generated decoder refuses a COMMAND_LONG whose command id is not in its enum, so it could
//! never be answered UNSUPPORTED; a mission item with an unknown command would stall an upload the
//! same way. These messages are read and written here straight from the wire layout (MAVLink orders
//! base fields by size, extensions last), and the command stays a plain `u16`.

// MISSION_ITEM is deprecated in MAVLink, but ArduPilot and ground stations still use it.
#![allow(deprecated)]

use mavlink::MessageData;
use mavlink::dialects::ardupilotmega::{
    COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, MISSION_ITEM_DATA,
    MISSION_ITEM_INT_DATA, MavResult,
};

use super::framing::{RawFrame, Sender, encode_v2};
use super::mav_frame;

/// Whether a message is read here rather than by the generated decoder (it carries a `MAV_CMD`).
pub fn is_raw(message_id: u32) -> bool {
    matches!(
        message_id,
        COMMAND_LONG_DATA::ID
            | COMMAND_INT_DATA::ID
            | MISSION_ITEM_DATA::ID
            | MISSION_ITEM_INT_DATA::ID
    )
}

/// The target system and component of a message read raw (`None` for any other).
pub fn target(frame: &RawFrame) -> Option<(u8, u8)> {
    match frame.message_id {
        COMMAND_LONG_DATA::ID | COMMAND_INT_DATA::ID => {
            CommandRequest::from_frame(frame).map(|c| (c.target_system, c.target_component))
        }
        _ => MissionItem::from_frame(frame).map(|i| (i.target_system, i.target_component)),
    }
}

fn f32_at(p: &[u8; 255], at: usize) -> f32 {
    f32::from_le_bytes(p[at..at + 4].try_into().expect("4 bytes"))
}

fn i32_at(p: &[u8; 255], at: usize) -> i32 {
    i32::from_le_bytes(p[at..at + 4].try_into().expect("4 bytes"))
}

fn u16_at(p: &[u8; 255], at: usize) -> u16 {
    u16::from_le_bytes([p[at], p[at + 1]])
}

/// A COMMAND_LONG or COMMAND_INT, as the vehicle reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandRequest {
    /// `MAV_CMD` id.
    pub command: u16,
    /// param1..param4 as sent.
    pub params: [f32; 4],
    /// param5/x: for COMMAND_INT the integer x (latitude ×1e7 or local ×1e4) as f64, else param5.
    pub x: f64,
    /// param6/y, likewise.
    pub y: f64,
    /// param7/z.
    pub z: f32,
    /// Addressed system (0 = broadcast).
    pub target_system: u8,
    /// Addressed component (0 = broadcast).
    pub target_component: u8,
    /// COMMAND_INT's `MAV_FRAME` number; `None` for a COMMAND_LONG.
    pub frame: Option<u8>,
}

impl CommandRequest {
    /// Reads a COMMAND_LONG or COMMAND_INT frame; `None` for any other message.
    pub fn from_frame(frame: &RawFrame) -> Option<Self> {
        let p = &frame.padded_payload();
        match frame.message_id {
            COMMAND_LONG_DATA::ID => Some(Self {
                params: [f32_at(p, 0), f32_at(p, 4), f32_at(p, 8), f32_at(p, 12)],
                x: f32_at(p, 16) as f64,
                y: f32_at(p, 20) as f64,
                z: f32_at(p, 24),
                command: u16_at(p, 28),
                target_system: p[30],
                target_component: p[31],
                frame: None,
            }),
            COMMAND_INT_DATA::ID => Some(Self {
                params: [f32_at(p, 0), f32_at(p, 4), f32_at(p, 8), f32_at(p, 12)],
                x: i32_at(p, 16) as f64,
                y: i32_at(p, 20) as f64,
                z: f32_at(p, 24),
                command: u16_at(p, 28),
                target_system: p[30],
                target_component: p[31],
                frame: Some(p[32]),
            }),
            _ => None,
        }
    }

    /// param1..param7 as a COMMAND_LONG would carry them (x and y as floats).
    pub fn param(&self, n: usize) -> f32 {
        match n {
            1..=4 => self.params[n - 1],
            5 => self.x as f32,
            6 => self.y as f32,
            7 => self.z,
            _ => f32::NAN,
        }
    }
}

/// Appends a COMMAND_ACK (with its MAVLink 2 extension fields) to `out`.
pub fn encode_command_ack(
    out: &mut Vec<u8>,
    sender: Sender,
    sequence: u8,
    command: u16,
    result: MavResult,
    target_system: u8,
    target_component: u8,
) {
    let mut p = [0u8; 10];
    p[0..2].copy_from_slice(&command.to_le_bytes());
    p[2] = result as u8;
    // progress (3) and result_param2 (4..8) stay 0.
    p[8] = target_system;
    p[9] = target_component;
    encode_v2(out, sender, sequence, COMMAND_ACK_DATA::ID, &p, COMMAND_ACK_DATA::EXTRA_CRC);
}

/// One mission item as stored: MISSION_ITEM_INT's fields, command as a plain id.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionItem {
    /// Index in the mission (0 is home).
    pub seq: u16,
    /// `MAV_CMD` id.
    pub command: u16,
    /// Coordinate frame (`MAV_FRAME`).
    pub frame: u8,
    /// param1..param4.
    pub params: [f32; 4],
    /// Latitude ×1e7 (global frames) or x ×1e4 m (local frames).
    pub x: i32,
    /// Longitude ×1e7 or y ×1e4 m.
    pub y: i32,
    /// Altitude (m) or z (m).
    pub z: f32,
    /// Current-item flag as sent.
    pub current: u8,
    /// Continue to the next item when done (1) or stop (0).
    pub autocontinue: u8,
    /// `MAV_MISSION_TYPE` (0 = mission).
    pub mission_type: u8,
    /// Addressed system of the frame it came in.
    pub target_system: u8,
    /// Addressed component of the frame it came in.
    pub target_component: u8,
}

impl MissionItem {
    /// Reads a MISSION_ITEM_INT or MISSION_ITEM (float x/y converted to the integer form).
    pub fn from_frame(frame: &RawFrame) -> Option<Self> {
        let p = &frame.padded_payload();
        let (x, y) = match frame.message_id {
            MISSION_ITEM_INT_DATA::ID => (i32_at(p, 16), i32_at(p, 20)),
            MISSION_ITEM_DATA::ID => {
                let (fx, fy) = (f32_at(p, 16) as f64, f32_at(p, 20) as f64);
                let scale = if mav_frame::is_global(p[34]) { 1e7 } else { 1e4 };
                ((fx * scale).round() as i32, (fy * scale).round() as i32)
            }
            _ => return None,
        };
        Some(Self {
            params: [f32_at(p, 0), f32_at(p, 4), f32_at(p, 8), f32_at(p, 12)],
            x,
            y,
            z: f32_at(p, 24),
            seq: u16_at(p, 28),
            command: u16_at(p, 30),
            target_system: p[32],
            target_component: p[33],
            frame: p[34],
            current: p[35],
            autocontinue: p[36],
            mission_type: p[37],
        })
    }

    /// Appends this item as MISSION_ITEM_INT (or MISSION_ITEM when `float` is set) to `out`,
    /// addressed to `target_system`/`target_component`.
    pub fn encode(
        &self,
        out: &mut Vec<u8>,
        sender: Sender,
        sequence: u8,
        float: bool,
        target: (u8, u8),
    ) {
        let mut p = [0u8; 38];
        for (i, v) in self.params.iter().enumerate() {
            p[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
        }
        if float {
            let scale = if mav_frame::is_global(self.frame) { 1e-7 } else { 1e-4 };
            p[16..20].copy_from_slice(&((self.x as f64 * scale) as f32).to_le_bytes());
            p[20..24].copy_from_slice(&((self.y as f64 * scale) as f32).to_le_bytes());
        } else {
            p[16..20].copy_from_slice(&self.x.to_le_bytes());
            p[20..24].copy_from_slice(&self.y.to_le_bytes());
        }
        p[24..28].copy_from_slice(&self.z.to_le_bytes());
        p[28..30].copy_from_slice(&self.seq.to_le_bytes());
        p[30..32].copy_from_slice(&self.command.to_le_bytes());
        p[32] = target.0;
        p[33] = target.1;
        p[34] = self.frame;
        p[35] = self.current;
        p[36] = self.autocontinue;
        p[37] = self.mission_type;
        let (id, extra_crc) = if float {
            (MISSION_ITEM_DATA::ID, MISSION_ITEM_DATA::EXTRA_CRC)
        } else {
            (MISSION_ITEM_INT_DATA::ID, MISSION_ITEM_INT_DATA::EXTRA_CRC)
        };
        encode_v2(out, sender, sequence, id, &p, extra_crc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::framing::{FrameReader, encode_message};
    use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame, MavMessage, MavMissionType};

    const GCS: Sender = Sender { system_id: 255, component_id: 190 };

    fn one_frame(bytes: &[u8]) -> RawFrame {
        let mut r = FrameReader::new();
        r.push(bytes);
        r.next_frame().expect("a frame")
    }

    #[test]
    fn command_long_matches_the_generated_layout() {
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 1.0,
            param2: 21196.0,
            param3: 3.0,
            param4: 4.0,
            param5: 5.0,
            param6: 6.0,
            param7: 7.5,
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            target_system: 1,
            target_component: 1,
            confirmation: 2,
        });
        let mut out = Vec::new();
        encode_message(&mut out, GCS, 0, &msg);
        let c = CommandRequest::from_frame(&one_frame(&out)).unwrap();
        assert_eq!(c.command, 400);
        assert_eq!(c.params, [1.0, 21196.0, 3.0, 4.0]);
        assert_eq!((c.param(5), c.param(6), c.param(7)), (5.0, 6.0, 7.5));
        assert_eq!((c.target_system, c.target_component), (1, 1));
        assert_eq!(c.frame, None);
    }

    #[test]
    fn command_int_matches_the_generated_layout() {
        let msg = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            param1: 0.5,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            x: -353_632_610,
            y: 1_491_652_300,
            z: 12.0,
            command: MavCmd::MAV_CMD_DO_REPOSITION,
            target_system: 1,
            target_component: 0,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            current: 0,
            autocontinue: 0,
        });
        let mut out = Vec::new();
        encode_message(&mut out, GCS, 0, &msg);
        let c = CommandRequest::from_frame(&one_frame(&out)).unwrap();
        assert_eq!(c.command, 192);
        assert_eq!((c.x, c.y, c.z), (-353_632_610.0, 1_491_652_300.0, 12.0));
        assert_eq!(c.target_component, 0);
        assert_eq!(c.frame, Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT as u8));
    }

    #[test]
    fn ack_decodes_with_the_crate_including_extensions() {
        let mut out = Vec::new();
        let vehicle = Sender { system_id: 1, component_id: 1 };
        encode_command_ack(&mut out, vehicle, 9, 400, MavResult::MAV_RESULT_FAILED, 255, 190);
        match one_frame(&out).decode() {
            Some(MavMessage::COMMAND_ACK(a)) => {
                assert_eq!(a.command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
                assert_eq!(a.result, MavResult::MAV_RESULT_FAILED);
                assert_eq!((a.target_system, a.target_component), (255, 190));
            }
            other => panic!("{other:?}"),
        }
        // An id the dialect does not know still goes out, readable raw.
        let mut out = Vec::new();
        encode_command_ack(
            &mut out,
            vehicle,
            0,
            31_337,
            MavResult::MAV_RESULT_UNSUPPORTED,
            255,
            190,
        );
        let f = one_frame(&out);
        assert_eq!(f.message_id, COMMAND_ACK_DATA::ID);
        assert_eq!(u16::from_le_bytes([f.payload()[0], f.payload()[1]]), 31_337);
    }

    #[test]
    fn mission_item_round_trips_int_and_float() {
        let msg = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            param1: 2.0,
            param2: 0.0,
            param3: 0.0,
            param4: f32::NAN,
            x: -353_632_610,
            y: 1_491_652_300,
            z: 1.5,
            seq: 3,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            current: 0,
            autocontinue: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        let mut out = Vec::new();
        encode_message(&mut out, GCS, 0, &msg);
        let item = MissionItem::from_frame(&one_frame(&out)).unwrap();
        assert_eq!((item.seq, item.command, item.frame, item.autocontinue), (3, 16, 6, 1));
        assert_eq!((item.x, item.y, item.z), (-353_632_610, 1_491_652_300, 1.5));
        let mut back = Vec::new();
        item.encode(&mut back, GCS, 0, false, (1, 1));
        assert_eq!(back, out);
        let mut float = Vec::new();
        item.encode(&mut float, GCS, 0, true, (1, 1));
        let again = MissionItem::from_frame(&one_frame(&float)).unwrap();
        // f32 latitude keeps about 1e-6 degrees near 35°, ~0.1 m.
        assert!((again.x - item.x).abs() < 20, "{} vs {}", again.x, item.x);
        assert_eq!(again.command, 16);
    }
}
