//! Clocks for frame age: the autopilot's clock as seen from here (MAVLink TIMESYNC), and the
//! onboard computer's CLOCK_MONOTONIC for camera drivers that stamp frames with it.
//!
//! A depth frame's timestamp is its capture time on the clock its header names. To know how old a
//! frame is when a decision is taken, the companion needs "now" on that clock. For the autopilot's
//! clock it runs the TIMESYNC exchange as MAVROS does: it sends `TIMESYNC{tc1: 0, ts1: local}`, the
//! autopilot answers `tc1 = its time`, `ts1` echoed; the answer's remote time belongs to the
//! midpoint of the round trip. Unlike MAVROS it also fits the *rate* of the remote clock, because
//! the SITL's clock is simulated time and runs `--speedup` times faster than the wall; on a real
//! autopilot the rate comes out as 1.

use std::collections::VecDeque;

/// Round trips longer than this (local seconds) say little about the offset: dropped.
const MAX_ROUND_TRIP_S: f64 = 0.1;
/// Samples kept for the fit.
const WINDOW: usize = 16;
/// Local time the kept samples must span before the rate is trusted, s.
const MIN_SPAN_S: f64 = 1.0;

/// The autopilot's clock, estimated from TIMESYNC round trips.
#[derive(Debug, Clone, Default)]
pub struct VehicleClock {
    /// (local midpoint, remote time), seconds, oldest first.
    samples: VecDeque<(f64, f64)>,
    /// Round trips refused as too slow.
    pub slow_round_trips: u64,
}

impl VehicleClock {
    /// An unsynchronised clock.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes one TIMESYNC answer: the request left at `sent_s`, the answer came at `received_s`
    /// (both local seconds), carrying the remote time `remote_s`.
    pub fn on_round_trip(&mut self, sent_s: f64, received_s: f64, remote_s: f64) {
        let round_trip = received_s - sent_s;
        if !(0.0..=MAX_ROUND_TRIP_S).contains(&round_trip) || !remote_s.is_finite() {
            self.slow_round_trips += 1;
            return;
        }
        if self.samples.back().is_some_and(|&(_, r)| remote_s < r) {
            // The remote clock went back: the autopilot rebooted. Start again.
            self.samples.clear();
        }
        if self.samples.len() == WINDOW {
            self.samples.pop_front();
        }
        self.samples.push_back((sent_s + round_trip / 2.0, remote_s));
    }

    /// Remote seconds per local second, once enough round trips span enough time.
    pub fn rate(&self) -> Option<f64> {
        let (first, last) = (self.samples.front()?, self.samples.back()?);
        if self.samples.len() < 3 || last.0 - first.0 < MIN_SPAN_S {
            return None;
        }
        // Least squares slope of remote on local time.
        let n = self.samples.len() as f64;
        let (ml, mr) =
            self.samples.iter().fold((0.0, 0.0), |(l, r), &(sl, sr)| (l + sl / n, r + sr / n));
        let (mut cov, mut var) = (0.0, 0.0);
        for &(l, r) in &self.samples {
            cov += (l - ml) * (r - mr);
            var += (l - ml) * (l - ml);
        }
        let rate = cov / var;
        (rate.is_finite() && rate > 0.0).then_some(rate)
    }

    /// The remote clock's time at local time `now_s`, or `None` while not synchronised.
    pub fn remote_now(&self, now_s: f64) -> Option<f64> {
        let rate = self.rate()?;
        // Anchored at the fit's centre, where its error is smallest.
        let n = self.samples.len() as f64;
        let (ml, mr) =
            self.samples.iter().fold((0.0, 0.0), |(l, r), &(sl, sr)| (l + sl / n, r + sr / n));
        Some(mr + rate * (now_s - ml))
    }
}

/// CLOCK_MONOTONIC of this computer, µs: the clock of frames flagged `FrameClock::HostMonotonic`.
pub fn host_monotonic_us() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer; CLOCK_MONOTONIC exists on
    // every Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    ts.tv_sec as u64 * 1_000_000 + ts.tv_nsec as u64 / 1_000
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Round trips against a remote clock `remote(t) = offset + rate·t`, `rtt` long, every `dt`.
    fn synced(rate: f64, offset: f64, rtt: f64, dt: f64, count: usize) -> VehicleClock {
        let mut clock = VehicleClock::new();
        for i in 0..count {
            let sent = i as f64 * dt;
            let mid = sent + rtt / 2.0;
            clock.on_round_trip(sent, sent + rtt, offset + rate * mid);
        }
        clock
    }

    #[test]
    fn unsynchronised_until_enough_round_trips_span_a_second() {
        assert_eq!(VehicleClock::new().remote_now(1.0), None);
        assert_eq!(synced(1.0, 5.0, 0.002, 0.25, 3).remote_now(1.0), None, "0.5 s span");
        assert!(synced(1.0, 5.0, 0.002, 0.25, 6).remote_now(1.0).is_some());
    }

    #[test]
    fn follows_a_real_time_and_a_sped_up_clock() {
        for rate in [1.0, 4.0, 0.5] {
            let clock = synced(rate, 100.0, 0.004, 0.25, 12);
            let now = 5.0;
            let est = clock.remote_now(now).unwrap();
            assert!((est - (100.0 + rate * now)).abs() < 1e-6, "rate {rate}: {est}");
            assert!((clock.rate().unwrap() - rate).abs() < 1e-9);
        }
    }

    #[test]
    fn slow_round_trips_are_refused_and_a_reboot_restarts_the_fit() {
        let mut clock = synced(1.0, 50.0, 0.002, 0.25, 8);
        clock.on_round_trip(10.0, 10.5, 1.0e6);
        assert_eq!(clock.slow_round_trips, 1);
        assert!((clock.remote_now(2.0).unwrap() - 52.0).abs() < 1e-6);
        clock.on_round_trip(3.0, 3.001, 0.5);
        assert_eq!(clock.remote_now(3.0), None, "remote clock went back: not synchronised");
    }

    #[test]
    fn host_clock_moves_forward() {
        let a = host_monotonic_us();
        std::thread::sleep(std::time::Duration::from_millis(2));
        assert!(host_monotonic_us() >= a + 1_000);
    }
}
