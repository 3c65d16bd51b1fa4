//! RC_CHANNELS_OVERRIDE and MANUAL_CONTROL: this SITL has no RC input (no mode flies from sticks,
//! and ArduCopter's GUIDED does not either), so both are ignored, but never silently: the sender's
//! link hears so in a STATUSTEXT, at most once every [`WARN_EVERY_S`] per link and message.

use std::collections::HashMap;

use mavlink::MessageData;
use mavlink::dialects::ardupilotmega::{
    MANUAL_CONTROL_DATA, MavSeverity, RC_CHANNELS_OVERRIDE_DATA,
};

use super::{Context, status_text_to};
use crate::mavlink::outbox::{Destination, LinkId, Origin, addressed_to_us};

/// Wall-clock seconds between two warnings on one link for one message.
pub const WARN_EVERY_S: f64 = 5.0;

/// When each link was last told that a message is ignored (wall-clock s).
#[derive(Debug, Default)]
pub struct IgnoredInput {
    warned: HashMap<(LinkId, u32), f64>,
}

impl IgnoredInput {
    /// Whether `link` should be told about `message` at `wall_s` (and, if so, notes it).
    fn due(&mut self, link: LinkId, message: u32, wall_s: f64) -> bool {
        match self.warned.get(&(link, message)) {
            Some(&last) if wall_s - last < WARN_EVERY_S => false,
            _ => {
                self.warned.insert((link, message), wall_s);
                true
            }
        }
    }
}

fn warn(cx: &mut Context, from: Origin, message: u32, text: &str) {
    if !cx.ignored_input.due(from.link, message, cx.wall_s) {
        return;
    }
    status_text_to(cx.out, Destination::Link(from.link), MavSeverity::MAV_SEVERITY_WARNING, text);
}

/// RC_CHANNELS_OVERRIDE: ignored, with a warning.
pub fn rc_override(cx: &mut Context, from: Origin, _m: &RC_CHANNELS_OVERRIDE_DATA) {
    warn(cx, from, RC_CHANNELS_OVERRIDE_DATA::ID, "RC override ignored: no RC input in this SITL");
}

/// MANUAL_CONTROL: ignored, with a warning (when addressed to us).
pub fn manual_control(cx: &mut Context, from: Origin, m: &MANUAL_CONTROL_DATA) {
    if addressed_to_us(cx.params.system_id(), m.target, 0) {
        warn(cx, from, MANUAL_CONTROL_DATA::ID, "MANUAL_CONTROL ignored: no RC input in this SITL");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::gcs::harness::{GCS, Harness, text};
    use crate::mavlink::outbox::Payload;

    fn rc() -> RC_CHANNELS_OVERRIDE_DATA {
        RC_CHANNELS_OVERRIDE_DATA { target_system: 1, ..RC_CHANNELS_OVERRIDE_DATA::DEFAULT }
    }

    fn texts(h: &mut Harness) -> Vec<(Destination, String)> {
        h.replies()
            .into_iter()
            .filter_map(|r| match &r.payload {
                Payload::Message(m) => text(m).map(|t| (r.to, t)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn overrides_are_answered_once_per_interval_per_link() {
        let mut h = Harness::new();
        rc_override(&mut h.cx(), GCS, &rc());
        let said = texts(&mut h);
        assert_eq!(
            said,
            [(Destination::Link(GCS.link), "RC override ignored: no RC input in this SITL".into())]
        );
        h.wall_s = 4.0;
        rc_override(&mut h.cx(), GCS, &rc());
        assert!(texts(&mut h).is_empty(), "rate-limited");
        // Another link is told at once; MANUAL_CONTROL has its own warning.
        let other = Origin { link: 8, ..GCS };
        rc_override(&mut h.cx(), other, &rc());
        assert_eq!(texts(&mut h).len(), 1);
        let mc = MANUAL_CONTROL_DATA { target: 1, ..MANUAL_CONTROL_DATA::DEFAULT };
        manual_control(&mut h.cx(), GCS, &mc);
        let said = texts(&mut h);
        assert_eq!(said[0].1, "MANUAL_CONTROL ignored: no RC input in this SITL");
        // Not for us: not answered.
        h.wall_s = 20.0;
        manual_control(&mut h.cx(), GCS, &MANUAL_CONTROL_DATA { target: 9, ..mc });
        assert!(texts(&mut h).is_empty());
        h.wall_s = 5.0 + 0.1;
        rc_override(&mut h.cx(), GCS, &rc());
        assert_eq!(texts(&mut h).len(), 1, "again after {WARN_EVERY_S} s");
        // Nothing changed.
        assert!(!h.autopilot.armed());
    }
}
