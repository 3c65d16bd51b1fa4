//! MAVFTP (FILE_TRANSFER_PROTOCOL): every request is refused (NAK, "file not found" for opens and
//! listings), so MAVProxy falls back to the parameter protocol at once instead of timing out.
//! The opcodes and error codes are MAVFTP's payload protocol, not MAVLink enums.

use mavlink::dialects::ardupilotmega::{FILE_TRANSFER_PROTOCOL_DATA, MavMessage};

use super::Context;
use crate::mavlink::outbox::{Destination, Origin};

/// MAVFTP opcode: the request failed.
const NAK: u8 = 129;
/// MAVFTP error: unknown failure.
const ERR_FAIL: u8 = 1;
/// MAVFTP error: no such file or directory.
const ERR_FILE_NOT_FOUND: u8 = 10;
/// The opcodes that name a file: ListDirectory (3), OpenFileRO (4), CreateFile (6),
/// OpenFileWO (11).
const NAMES_A_FILE: [u8; 4] = [3, 4, 6, 11];

/// Answers a MAVFTP request.
pub fn handle(cx: &mut Context, from: Origin, m: &FILE_TRANSFER_PROTOCOL_DATA) {
    cx.out.message(Destination::Link(from.link), nak(m, from));
}

/// The NAK for `request`: its sequence number + 1, its session and opcode, one error byte.
pub fn nak(request: &FILE_TRANSFER_PROTOCOL_DATA, from: Origin) -> MavMessage {
    let p = &request.payload;
    let seq = u16::from_le_bytes([p[0], p[1]]).wrapping_add(1);
    let opcode = p[3];
    let mut payload = [0u8; 251];
    payload[0..2].copy_from_slice(&seq.to_le_bytes());
    payload[2] = p[2]; // session
    payload[3] = NAK;
    payload[4] = 1; // size
    payload[5] = opcode;
    payload[12] = if NAMES_A_FILE.contains(&opcode) { ERR_FILE_NOT_FOUND } else { ERR_FAIL };
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: from.system_id,
        target_component: from.component_id,
        payload,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::gcs::harness::{GCS, Harness};

    fn request(seq: u16, session: u8, opcode: u8) -> FILE_TRANSFER_PROTOCOL_DATA {
        let mut payload = [0u8; 251];
        payload[0..2].copy_from_slice(&seq.to_le_bytes());
        payload[2] = session;
        payload[3] = opcode;
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 1,
            payload,
        }
    }

    #[test]
    fn opens_are_not_found_and_the_rest_fail() {
        let mut h = Harness::new();
        handle(&mut h.cx(), GCS, &request(41, 3, 4)); // OpenFileRO
        handle(&mut h.cx(), GCS, &request(u16::MAX, 0, 9)); // TruncateFile
        let naks: Vec<[u8; 251]> = h
            .messages()
            .into_iter()
            .map(|m| match m {
                MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                    assert_eq!((f.target_system, f.target_component), (255, 190));
                    f.payload
                }
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(&naks[0][..6], &[42, 0, 3, NAK, 1, 4]);
        assert_eq!(naks[0][12], ERR_FILE_NOT_FOUND);
        assert_eq!(&naks[1][..6], &[0, 0, 0, NAK, 1, 9], "the sequence wraps");
        assert_eq!(naks[1][12], ERR_FAIL);
    }
}
