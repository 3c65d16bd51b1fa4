//! The MAVLink 2 signing the companion does (`signing_key_file`), as the autopilot checks it
//! (ArduPilot, the SITL's `--signing-key`): the key file is read as the contract defines it
//! ([`depthnav_contract::signing_key`]: 32 raw bytes or a passphrase, owner-only permissions),
//! and the crate signs.

use mavlink::{SigningConfig, SigningData};

pub use depthnav_contract::signing_key::{KeyError, SigningKey};

/// The link id the companion signs as (it has one link, ArduPilot's channel 0 numbering).
pub const LINK_ID: u8 = 0;

/// The crate's signing state for sending: signs every frame as [`LINK_ID`].
pub fn signer(key: &SigningKey) -> SigningData {
    SigningData::from_config(SigningConfig::new(key.secret(), LINK_ID, true, false))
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
}
