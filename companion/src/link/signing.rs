//! The MAVLink 2 signing the companion does (`signing_key_file`), as the autopilot checks it
//! (ArduPilot, the SITL's `--signing-key`): the key file is read as the contract defines it
//! ([`depthnav_contract::signing_key`]: 32 raw bytes or a passphrase, owner-only permissions),
//! and the crate signs. The same key checks what the autopilot sends ([`verifier`]): with a key,
//! an unsigned or badly signed frame from the link is dropped and counted, so that a spoofed
//! HEARTBEAT or COMMAND_ACK cannot keep the companion flying on a link it cannot trust.

use mavlink::{SigningConfig, SigningData};

pub use depthnav_contract::signing_key::{KeyError, SigningKey};

/// The link id the companion signs as (it has one link, ArduPilot's channel 0 numbering).
pub const LINK_ID: u8 = 0;

/// The crate's signing state for sending: signs every frame as [`LINK_ID`].
pub fn signer(key: &SigningKey) -> SigningData {
    SigningData::from_config(SigningConfig::new(key.secret(), LINK_ID, true, false))
}

/// The crate's signing state for receiving: checks every frame's signature and its stream's
/// timestamp (a replay is refused); unsigned frames and MAVLink 1 are refused.
pub fn verifier(key: &SigningKey) -> SigningData {
    SigningData::from_config(SigningConfig::new(key.secret(), LINK_ID, false, false))
}

/// Whether `frame` passes `verifier` (a signed MAVLink 2 frame with a good signature, newer
/// than its stream's last).
pub fn accepts(verifier: &SigningData, frame: &mavlink::MAVLinkMessageRaw) -> bool {
    match frame {
        mavlink::MAVLinkMessageRaw::V2(v2) => verifier.verify_signature(v2),
        mavlink::MAVLinkMessageRaw::V1(_) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_the_signer_writes_is_signed_as_link_0() {
        let key = SigningKey::from_passphrase(b"x");
        let header = mavlink::MavHeader { system_id: 1, component_id: 191, sequence: 0 };
        let msg = crate::messages::heartbeat(true);
        let mut out = Vec::new();
        let version = mavlink::MavlinkVersion::V2;
        mavlink::write_versioned_msg_signed(&mut out, version, header, &msg, Some(&signer(&key)))
            .unwrap();
        let raw = mavlink::MAVLinkV2MessageRaw::from_bytes_unparsed({
            let mut b = [0u8; mavlink::consts::MAX_FRAME_SIZE];
            b[..out.len()].copy_from_slice(&out);
            b
        });
        assert_eq!(raw.incompatibility_flags(), mavlink::consts::v2::IFLAG_SIGNED);
        assert_eq!(raw.signature_link_id(), LINK_ID);
        let checker = SigningData::from_config(SigningConfig::new(key.secret(), 9, false, false));
        assert!(checker.verify_signature(&raw));
        let wrong = SigningData::from_config(SigningConfig::new([1; 32], 9, false, false));
        assert!(!wrong.verify_signature(&raw));
    }

    #[test]
    fn the_verifier_takes_a_signed_frame_once_and_no_unsigned_one() {
        let key = SigningKey::from_passphrase(b"x");
        let header = mavlink::MavHeader { system_id: 1, component_id: 1, sequence: 0 };
        let msg = crate::messages::heartbeat(true);
        let raw = |signing: Option<&SigningData>| {
            let mut out = Vec::new();
            mavlink::write_versioned_msg_signed(
                &mut out,
                mavlink::MavlinkVersion::V2,
                header,
                &msg,
                signing,
            )
            .unwrap();
            let mut reader = mavlink::MavlinkReader::new(std::io::Cursor::new(out));
            reader.read_any_raw_message::<mavlink::dialects::common::MavMessage>().unwrap()
        };
        let autopilot = SigningData::from_config(SigningConfig::new(key.secret(), 3, true, false));
        let signed = raw(Some(&autopilot));
        let check = verifier(&key);
        assert!(accepts(&check, &signed));
        assert!(!accepts(&check, &signed), "the same frame again is a replay");
        assert!(accepts(&check, &raw(Some(&autopilot))), "the next one passes");
        assert!(!accepts(&check, &raw(None)), "unsigned");
        let other = SigningData::from_config(SigningConfig::new([7; 32], 3, true, false));
        assert!(!accepts(&check, &raw(Some(&other))), "another key");
    }
}
