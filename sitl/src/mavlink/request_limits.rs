//! Per-link rate limits on requests whose answer costs far more than the request: one
//! PARAM_REQUEST_LIST of a few bytes makes the vehicle send every parameter, so a client repeating
//! it could make us send thousands of frames for each one it sends. Ground stations send these
//! once per connection and retry after a second or more (MAVProxy, QGroundControl, MAVSDK), so a
//! small burst and a slow refill never touch them; a flood is answered at the refill rate.
//!
//! Forwarding is limited the same way: a frame from one link that routing passes on to the others
//! ([`super::routing`]) is copied to every other link, so a flood of broadcast frames (a
//! HEARTBEAT storm from a broken client) would reach every ground station and the companion too.
//! Each link may have [`FORWARD`] of its frames forwarded; the vehicle still handles the rest.
//!
//! The clock is the vehicle loop's ([`super::server::Clock`]): wall time in the SITL, simulated
//! time in the fuzz target.

use mavlink::MessageData;
use mavlink::dialects::ardupilotmega::{MISSION_REQUEST_LIST_DATA, PARAM_REQUEST_LIST_DATA};

/// A limited request: the message, how many may come at once, and how fast that allowance
/// comes back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// The request's message id.
    pub message_id: u32,
    /// Requests answered back to back.
    pub burst: f64,
    /// Requests the allowance regains per second.
    pub per_s: f64,
}

/// The limits every link has (docs/sitl-mavlink.md, "Bounded inputs").
pub const LIMITS: [Limit; 2] = [
    // Each answer is the whole parameter table (~150 PARAM_VALUEs).
    Limit { message_id: PARAM_REQUEST_LIST_DATA::ID, burst: 3.0, per_s: 0.5 },
    // Each answer is one MISSION_COUNT, but it restarts the link's download.
    Limit { message_id: MISSION_REQUEST_LIST_DATA::ID, burst: 10.0, per_s: 5.0 },
];

/// Frames of one link forwarded to the others (a companion's HEARTBEAT and STATUSTEXT, a ground
/// station's messages for the companion: tens a second).
pub const FORWARD: Limit = Limit { message_id: u32::MAX, burst: 1000.0, per_s: 1000.0 };

/// A token bucket: `burst` tokens, refilled at `per_s`; a request takes one.
#[derive(Debug, Clone)]
struct Bucket {
    limit: Limit,
    tokens: f64,
    /// When `tokens` was last brought up to date, s on the loop's clock.
    at_s: f64,
}

impl Bucket {
    fn new(limit: Limit, now_s: f64) -> Self {
        Self { limit, tokens: limit.burst, at_s: now_s }
    }

    fn take(&mut self, now_s: f64) -> bool {
        let elapsed = (now_s - self.at_s).max(0.0);
        self.tokens = (self.tokens + elapsed * self.limit.per_s).min(self.limit.burst);
        self.at_s = now_s;
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// One link's allowances.
#[derive(Debug, Clone)]
pub struct RequestLimits {
    buckets: Vec<Bucket>,
    refused: u64,
    forward: Bucket,
    not_forwarded: u64,
}

impl RequestLimits {
    /// Full allowances, as of `now_s`.
    pub fn new(now_s: f64) -> Self {
        Self {
            buckets: LIMITS.iter().map(|l| Bucket::new(*l, now_s)).collect(),
            refused: 0,
            forward: Bucket::new(FORWARD, now_s),
            not_forwarded: 0,
        }
    }

    /// Whether a frame of this link that routing would pass on at `now_s` is forwarded; one that
    /// is not is counted.
    pub fn allow_forward(&mut self, now_s: f64) -> bool {
        let allowed = self.forward.take(now_s);
        self.not_forwarded += u64::from(!allowed);
        allowed
    }

    /// Frames not forwarded so far.
    pub fn not_forwarded(&self) -> u64 {
        self.not_forwarded
    }

    /// Whether a message `message_id` arriving at `now_s` is answered; unlimited messages always
    /// are, a limited one takes from its allowance, and a refusal is counted.
    pub fn allow(&mut self, message_id: u32, now_s: f64) -> bool {
        let Some(bucket) = self.buckets.iter_mut().find(|b| b.limit.message_id == message_id)
        else {
            return true;
        };
        let allowed = bucket.take(now_s);
        self.refused += u64::from(!allowed);
        allowed
    }

    /// Requests refused so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::HEARTBEAT_DATA;

    const PARAMS: u32 = PARAM_REQUEST_LIST_DATA::ID;

    #[test]
    fn a_burst_is_answered_then_the_refill_rate() {
        let mut limits = RequestLimits::new(0.0);
        let answered = (0..100).filter(|_| limits.allow(PARAMS, 0.0)).count();
        assert_eq!(answered, 3, "the burst");
        // 0.5 per second: one more after 2 s, not after 1.9 s.
        assert!(!limits.allow(PARAMS, 1.9));
        assert!(limits.allow(PARAMS, 2.0));
        assert!(!limits.allow(PARAMS, 2.0));
        assert_eq!(limits.refused(), 97 + 2);
        // A flood over 60 s is answered 30 times (+ what was left), not 6,000.
        let mut limits = RequestLimits::new(0.0);
        let answered = (0..6000).filter(|i| limits.allow(PARAMS, *i as f64 * 0.01)).count();
        assert!((30..=34).contains(&answered), "{answered}");
    }

    #[test]
    fn the_allowance_refills_only_up_to_the_burst_and_each_message_has_its_own() {
        let mut limits = RequestLimits::new(0.0);
        assert_eq!((0..100).filter(|_| limits.allow(PARAMS, 1000.0)).count(), 3);
        let missions = MISSION_REQUEST_LIST_DATA::ID;
        assert_eq!((0..100).filter(|_| limits.allow(missions, 1000.0)).count(), 10);
        assert!((0..1000).all(|_| limits.allow(HEARTBEAT_DATA::ID, 1000.0)), "not limited");
    }

    #[test]
    fn forwarding_is_limited_per_link_apart_from_requests() {
        let mut limits = RequestLimits::new(0.0);
        let forwarded = (0..5000).filter(|i| limits.allow_forward(*i as f64 * 1e-4)).count();
        // 1000 at once, then 1000 a second over the 0.5 s: 1500 of the 5000.
        assert!((1499..=1501).contains(&forwarded), "{forwarded}");
        assert_eq!(limits.not_forwarded(), 5000 - forwarded as u64);
        assert!(limits.allow(PARAMS, 0.5), "requests have their own allowance");
    }

    #[test]
    fn a_clock_going_back_takes_nothing_and_gives_nothing() {
        let mut limits = RequestLimits::new(10.0);
        assert_eq!((0..5).filter(|_| limits.allow(PARAMS, 5.0)).count(), 3);
        assert!(!limits.allow(PARAMS, 6.0));
    }
}
