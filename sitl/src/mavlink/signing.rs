//! MAVLink 2 message signing on the SITL's links, as ArduPilot does it (`GCS_Signing.cpp`).
//!
//! With a key set (`--signing-key`, or SETUP_SIGNING from a link that already passes the check)
//! every incoming frame must carry a valid signature with a timestamp newer than the last one of
//! its stream (link id, system, component), or, for a stream not seen yet, no more than a minute
//! behind the newest timestamp known, the MAVLink replay rule. Unsigned frames (MAVLink 1
//! included) and badly signed ones are refused, except RADIO_STATUS (ArduPilot's accept list:
//! radios inject it unsigned). One stream table serves every link, as ArduPilot shares
//! `signing_streams` between channels, so a frame replayed onto another link is still refused.
//! Everything the vehicle sends is signed, each link with its own link id.
//!
//! The crate signs and checks (`mavlink::SigningData`: SHA-256 of key and frame, 6 bytes, and the
//! stream timestamps); this module holds the key, tells the refusals apart and counts them. Keys
//! never reach a log, an error or `Debug` output.

use std::collections::HashSet;
use std::fmt;

pub use depthnav_contract::signing_key::{KEY_LEN, KeyError, SigningKey};
// The header after the start byte, without a 32-bit system id (we never send one).
use mavlink::consts::v2::MIN_HEADER_SIZE as V2_HEADER;
use mavlink::consts::v2::{IFLAG_SIGNED, SIGNATURE_SIZE, SIGNATURE_VALUE_SIZE};
use mavlink::dialects::ardupilotmega::RADIO_STATUS_DATA;
use mavlink::{MAV_STX_V2, MAVLinkV2MessageRaw, MessageData, SigningConfig, SigningData};

use super::framing::{RawFrame, extra_crc};

/// At most one refusal report (STATUSTEXT) per this many seconds of the loop's clock.
pub const REPORT_INTERVAL_S: f64 = 2.0;

/// The key's secret as the crate signs and checks with it.
fn config(key: &SigningKey, link_id: u8, sign_outgoing: bool) -> SigningConfig {
    SigningConfig::new(key.secret(), link_id, sign_outgoing, false)
}

/// Why a frame was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not signed (or MAVLink 1, which cannot be).
    Unsigned,
    /// Signed, but not with our key (or altered on the way).
    BadSignature,
    /// Correctly signed, but its timestamp is not newer than its stream's last one: a replay.
    Replayed,
    /// Correctly signed, first of its stream, but more than a minute older than the newest
    /// timestamp known.
    TooOld,
}

/// Frames refused so far, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RefusalCounts {
    /// [`Refusal::Unsigned`].
    pub unsigned: u64,
    /// [`Refusal::BadSignature`].
    pub bad_signature: u64,
    /// [`Refusal::Replayed`].
    pub replayed: u64,
    /// [`Refusal::TooOld`].
    pub too_old: u64,
}

impl RefusalCounts {
    /// Every refusal.
    pub fn total(&self) -> u64 {
        self.unsigned + self.bad_signature + self.replayed + self.too_old
    }

    fn count(&mut self, refusal: Refusal) {
        let counter = match refusal {
            Refusal::Unsigned => &mut self.unsigned,
            Refusal::BadSignature => &mut self.bad_signature,
            Refusal::Replayed => &mut self.replayed,
            Refusal::TooOld => &mut self.too_old,
        };
        *counter += 1;
    }
}

impl fmt::Display for RefusalCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} refused: {} unsigned, {} bad signature, {} replayed, {} too old",
            self.total(),
            self.unsigned,
            self.bad_signature,
            self.replayed,
            self.too_old
        )
    }
}

/// Checks incoming frames against one key; one for every link (the stream table is shared).
pub struct Verifier {
    key: SigningKey,
    /// The crate's check: signature and stream timestamps.
    state: SigningData,
    /// Streams that have had a frame accepted: tells a replay from a new stream that is too old
    /// (the crate's table is private).
    streams: HashSet<(u8, u32, u8)>,
}

impl fmt::Debug for Verifier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Verifier").field("streams", &self.streams.len()).finish_non_exhaustive()
    }
}

impl Verifier {
    /// A verifier for `key` that has seen no stream yet.
    pub fn new(key: &SigningKey) -> Self {
        Self {
            key: key.clone(),
            state: SigningData::from_config(config(key, 0, false)),
            streams: HashSet::new(),
        }
    }

    /// Whether `frame` may be used.
    pub fn check(&mut self, frame: &RawFrame) -> Result<(), Refusal> {
        // ArduPilot's accept list: consulted before the signature, so any RADIO_STATUS passes.
        if frame.message_id == RADIO_STATUS_DATA::ID {
            return Ok(());
        }
        let Some(raw) = frame.signed_v2() else {
            return Err(Refusal::Unsigned);
        };
        let stream = (raw.signature_link_id(), raw.system_id(), raw.component_id());
        if self.state.verify_signature(raw) {
            self.streams.insert(stream);
            return Ok(());
        }
        let mut expected = [0u8; SIGNATURE_VALUE_SIZE];
        raw.calculate_signature(&self.key.secret(), &mut expected);
        Err(if expected != raw.signature_value() {
            Refusal::BadSignature
        } else if self.streams.contains(&stream) {
            Refusal::Replayed
        } else {
            Refusal::TooOld
        })
    }
}

/// Signs what the vehicle sends on one link.
pub struct Signer {
    state: SigningData,
}

impl fmt::Debug for Signer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Signer(<secret>)")
    }
}

impl Signer {
    /// Signs with `key`, as link `link_id` (ArduPilot: the channel number).
    pub fn new(key: &SigningKey, link_id: u8) -> Self {
        Self { state: SigningData::from_config(config(key, link_id, true)) }
    }

    /// Signs the one unsigned MAVLink 2 frame that `out` holds from `start` on, in place: the
    /// signed flag set, the checksum redone over the new flags, the crate's signature appended.
    /// Anything else (a signed or MAVLink 1 frame, an unknown message id) is left as it is.
    pub fn sign_tail(&self, out: &mut Vec<u8>, start: usize) {
        let frame = &out[start..];
        if frame.len() < 1 + V2_HEADER + 2 || frame[0] != MAV_STX_V2 || frame[2] != 0 {
            return;
        }
        let body_end = 1 + V2_HEADER + frame[1] as usize;
        if frame.len() != body_end + 2 {
            return;
        }
        let Some(crc_extra) = extra_crc(u32::from_le_bytes([frame[7], frame[8], frame[9], 0]))
        else {
            return;
        };
        let mut raw = MAVLinkV2MessageRaw::new();
        let bytes = raw.as_mut_slice();
        bytes[..body_end].copy_from_slice(&out[start..start + body_end]);
        bytes[2] = IFLAG_SIGNED;
        let crc = mavlink::calculate_crc(&bytes[1..body_end], crc_extra);
        bytes[body_end..body_end + 2].copy_from_slice(&crc.to_le_bytes());
        self.state.sign_message(&mut raw);
        out.truncate(start);
        out.extend_from_slice(raw.raw_bytes());
        debug_assert_eq!(out.len() - start, body_end + 2 + SIGNATURE_SIZE);
    }
}

/// The links' signing: the key (if any), the shared verifier, and what it refused.
#[derive(Debug, Default)]
pub struct LinkSigning {
    key: Option<SigningKey>,
    verifier: Option<Verifier>,
    refused: RefusalCounts,
    /// Refusals already reported, and when the last report went out (the loop's clock, s).
    reported: u64,
    last_report_s: Option<f64>,
}

impl LinkSigning {
    /// Signing with `key` from now on; `None` or the all-zero key turn it off. Streams seen under
    /// an earlier key are forgotten (ArduPilot reloads its key the same way).
    pub fn set_key(&mut self, key: Option<&SigningKey>) {
        self.key = key.filter(|k| !k.is_zero()).cloned();
        self.verifier = self.key.as_ref().map(Verifier::new);
    }

    /// The key, while signing is on.
    pub fn key(&self) -> Option<&SigningKey> {
        self.key.as_ref()
    }

    /// Whether `frame` may be used: always while signing is off; otherwise the refusal is
    /// counted.
    pub fn check(&mut self, frame: &RawFrame) -> Result<(), Refusal> {
        let Some(verifier) = &mut self.verifier else { return Ok(()) };
        verifier.check(frame).inspect_err(|r| self.refused.count(*r))
    }

    /// What has been refused so far.
    pub fn refused(&self) -> RefusalCounts {
        self.refused
    }

    /// A STATUSTEXT's worth (≤ 50 characters) about refusals not yet reported, at most once per
    /// [`REPORT_INTERVAL_S`] of `now_s`; replays and stale streams count as "old".
    pub fn report_due(&mut self, now_s: f64) -> Option<String> {
        let r = self.refused;
        let quiet = self.last_report_s.is_some_and(|t| now_s - t < REPORT_INTERVAL_S);
        if r.total() == self.reported || quiet {
            return None;
        }
        self.reported = r.total();
        self.last_report_s = Some(now_s);
        Some(format!(
            "Signing: refused {} unsigned, {} bad, {} old",
            r.unsigned,
            r.bad_signature,
            r.replayed + r.too_old
        ))
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        COMMAND_LONG_DATA, HEARTBEAT_DATA, MavCmd, MavMessage, RADIO_STATUS_DATA,
    };
    use mavlink::{MavHeader, MavlinkVersion};

    use super::*;
    use crate::mavlink::framing::{FrameReader, Sender, encode_message};

    const GCS: MavHeader = MavHeader { system_id: 255, component_id: 190, sequence: 0 };

    fn key(byte: u8) -> SigningKey {
        SigningKey::from_bytes([byte; KEY_LEN])
    }

    fn arm() -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system: 1,
            target_component: 1,
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            param1: 1.0,
            ..COMMAND_LONG_DATA::DEFAULT
        })
    }

    /// `msg` as the crate writes it, signed by `signer` when given.
    fn wire(msg: &MavMessage, signer: Option<&SigningData>) -> Vec<u8> {
        let mut out = Vec::new();
        mavlink::write_versioned_msg_signed(&mut out, MavlinkVersion::V2, GCS, msg, signer)
            .unwrap();
        out
    }

    fn frame(bytes: &[u8]) -> RawFrame {
        let mut reader = FrameReader::new();
        reader.push(bytes);
        reader.next_frame().expect("a frame")
    }

    fn gcs_signer(key: &SigningKey) -> SigningData {
        SigningData::from_config(config(key, 7, true))
    }

    #[test]
    fn a_frame_signed_with_the_key_passes_once() {
        let mut v = Verifier::new(&key(1));
        let gcs = gcs_signer(&key(1));
        let first = wire(&arm(), Some(&gcs));
        assert_eq!(v.check(&frame(&first)), Ok(()));
        assert_eq!(v.check(&frame(&wire(&arm(), Some(&gcs)))), Ok(()), "the next one");
        assert_eq!(v.check(&frame(&first)), Err(Refusal::Replayed), "the first again");
    }

    #[test]
    fn unsigned_and_mavlink1_frames_are_refused() {
        let mut v = Verifier::new(&key(1));
        assert_eq!(v.check(&frame(&wire(&arm(), None))), Err(Refusal::Unsigned));
        let mut v1 = Vec::new();
        mavlink::write_versioned_msg(&mut v1, MavlinkVersion::V1, GCS, &arm()).unwrap();
        assert_eq!(v.check(&frame(&v1)), Err(Refusal::Unsigned));
    }

    #[test]
    fn a_wrong_key_or_an_altered_frame_is_a_bad_signature() {
        let mut v = Verifier::new(&key(1));
        assert_eq!(
            v.check(&frame(&wire(&arm(), Some(&gcs_signer(&key(2)))))),
            Err(Refusal::BadSignature)
        );
        // A flipped signature byte keeps the checksum valid but breaks the signature.
        let mut altered = wire(&arm(), Some(&gcs_signer(&key(1))));
        *altered.last_mut().unwrap() ^= 1;
        assert_eq!(v.check(&frame(&altered)), Err(Refusal::BadSignature));
    }

    #[test]
    fn a_new_stream_more_than_a_minute_old_is_refused() {
        let mut v = Verifier::new(&key(1));
        let gcs = gcs_signer(&key(1));
        // A frame signed now, then its timestamp set 61 s back (in 10 µs units) and re-signed.
        let mut raw = *frame(&wire(&arm(), Some(&gcs))).signed_v2().unwrap();
        let old = raw.signature_timestamp() - 61 * 100_000;
        raw.signature_timestamp_bytes_mut().copy_from_slice(&old.to_le_bytes()[..6]);
        let mut sig = [0u8; SIGNATURE_VALUE_SIZE];
        raw.calculate_signature(&[1; KEY_LEN], &mut sig);
        raw.signature_value_mut().copy_from_slice(&sig);
        assert_eq!(v.check(&frame(raw.raw_bytes())), Err(Refusal::TooOld));
        // 59 s back is still a new stream's allowance.
        let recent = old + 2 * 100_000;
        raw.signature_timestamp_bytes_mut().copy_from_slice(&recent.to_le_bytes()[..6]);
        raw.calculate_signature(&[1; KEY_LEN], &mut sig);
        raw.signature_value_mut().copy_from_slice(&sig);
        assert_eq!(v.check(&frame(raw.raw_bytes())), Ok(()));
    }

    #[test]
    fn radio_status_passes_unsigned() {
        let mut v = Verifier::new(&key(1));
        let radio = MavMessage::RADIO_STATUS(RADIO_STATUS_DATA::DEFAULT);
        assert_eq!(v.check(&frame(&wire(&radio, None))), Ok(()));
        let heartbeat = MavMessage::HEARTBEAT(HEARTBEAT_DATA::DEFAULT);
        assert_eq!(v.check(&frame(&wire(&heartbeat, None))), Err(Refusal::Unsigned));
    }

    #[test]
    fn what_the_vehicle_signs_the_crate_and_the_verifier_accept() {
        let signer = Signer::new(&key(3), 5);
        let mut out = vec![0xAA]; // something before the frame stays
        encode_message(&mut out, Sender { system_id: 1, component_id: 1 }, 9, &arm());
        signer.sign_tail(&mut out, 1);
        assert_eq!(out[0], 0xAA);
        let f = frame(&out[1..]);
        assert!(matches!(f.decode(), Some(MavMessage::COMMAND_LONG(_))));
        let raw = f.signed_v2().expect("signed");
        assert_eq!(raw.signature_link_id(), 5);
        assert!(SigningData::from_config(config(&key(3), 0, false)).verify_signature(raw));
        assert_eq!(Verifier::new(&key(3)).check(&f), Ok(()));
        // Signed twice is signed once.
        let before = out.clone();
        signer.sign_tail(&mut out, 1);
        assert_eq!(out, before);
    }

    #[test]
    fn the_verifier_never_prints_its_key() {
        let key = SigningKey::from_passphrase(b"hello");
        let shown = format!("{key:?} {:?}", Verifier::new(&key));
        assert!(!shown.contains("44") && shown.contains("<secret>"), "{shown}");
    }

    #[test]
    fn refusals_are_counted_and_reported_at_most_every_interval() {
        let mut s = LinkSigning::default();
        let unsigned = frame(&wire(&arm(), None));
        assert_eq!(s.check(&unsigned), Ok(()), "off: everything passes");
        s.set_key(Some(&key(1)));
        for _ in 0..3 {
            assert_eq!(s.check(&unsigned), Err(Refusal::Unsigned));
        }
        assert_eq!(
            s.report_due(10.0).as_deref(),
            Some("Signing: refused 3 unsigned, 0 bad, 0 old")
        );
        assert_eq!(s.check(&unsigned), Err(Refusal::Unsigned));
        assert_eq!(s.report_due(11.0), None, "too soon");
        assert!(s.report_due(12.0).unwrap().contains("4 unsigned"));
        assert_eq!(s.report_due(20.0), None, "nothing new");
        assert_eq!(s.refused().total(), 4);
        s.set_key(Some(&SigningKey::from_bytes([0; KEY_LEN])));
        assert!(s.key().is_none(), "the zero key turns signing off");
    }
}
