//! Picks the depth frames the policy decides on, by the frames' own timestamps.
//!
//! Training steps the simulator [`depthnav_contract::POLICY_PERIOD_S`] per action and stacks one frame
//! per step, so in flight the stack must also hold frames one policy period apart *in the camera's
//! time*, whatever rate the camera delivers and however fast the simulator runs. Decisions are kept on
//! a grid of one period from the first decision frame; a frame counts as "on time" if it is within half
//! a camera interval of its grid point, so a 15 Hz camera (66.7 ms) still lands every third frame.

/// Decision pacing over frame timestamps (µs).
#[derive(Debug, Clone)]
pub struct Pacer {
    period_us: u64,
    next_us: Option<u64>,
    last_frame_us: Option<u64>,
}

impl Pacer {
    /// A pacer deciding every `period_s` seconds of frame time.
    pub fn new(period_s: f64) -> Self {
        Self {
            period_us: (period_s * 1e6).round().max(1.0) as u64,
            next_us: None,
            last_frame_us: None,
        }
    }

    /// Forgets the grid: the next frame is a decision frame (after a hold or a gap).
    pub fn reset(&mut self) {
        self.next_us = None;
        self.last_frame_us = None;
    }

    /// Whether the frame stamped `timestamp_us` is a decision frame. Call once per valid frame, in
    /// arrival order.
    pub fn is_decision(&mut self, timestamp_us: u64) -> bool {
        let interval = self.last_frame_us.map(|last| timestamp_us.saturating_sub(last));
        self.last_frame_us = Some(timestamp_us);
        let Some(next) = self.next_us else {
            self.next_us = Some(timestamp_us + self.period_us);
            return true;
        };
        let slack = interval.map_or(0, |i| (i / 2).min(self.period_us / 2));
        if timestamp_us + slack < next {
            return false;
        }
        // Keep the grid unless frames went missing for a whole period; then restart it here.
        self.next_us = Some(if timestamp_us >= next + self.period_us {
            timestamp_us + self.period_us
        } else {
            next + self.period_us
        });
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Decision timestamps for a camera of `rate_hz` over `seconds`.
    fn decisions(rate_hz: f64, seconds: f64) -> Vec<u64> {
        let mut p = Pacer::new(0.2);
        let n = (rate_hz * seconds) as u64;
        (0..n)
            .map(|i| (i as f64 * 1e6 / rate_hz) as u64 + 5_000_000)
            .filter(|&t| p.is_decision(t))
            .collect()
    }

    fn assert_every_period(ts: &[u64], tolerance_us: u64) {
        for w in ts.windows(2) {
            let dt = w[1] - w[0];
            assert!(dt.abs_diff(200_000) <= tolerance_us, "decision interval {dt} µs in {ts:?}");
        }
    }

    #[test]
    fn five_decisions_a_second_at_any_camera_rate() {
        for rate in [5.0, 10.0, 15.0, 20.0, 30.0, 60.0] {
            let ts = decisions(rate, 10.0);
            assert_eq!(ts.len(), 50, "camera at {rate} Hz gave {} decisions", ts.len());
            assert_every_period(&ts, (1e6 / rate / 2.0) as u64 + 1);
        }
    }

    #[test]
    fn a_slow_camera_decides_on_every_frame() {
        let ts = decisions(4.0, 5.0);
        assert_eq!(ts.len(), 20);
    }

    #[test]
    fn a_gap_restarts_the_grid() {
        let mut p = Pacer::new(0.2);
        assert!(p.is_decision(0));
        assert!(p.is_decision(200_000));
        // Two seconds of nothing, then frames again at 10 Hz.
        assert!(p.is_decision(2_250_000));
        assert!(!p.is_decision(2_350_000));
        assert!(p.is_decision(2_450_000));
    }

    #[test]
    fn reset_makes_the_next_frame_a_decision() {
        let mut p = Pacer::new(0.2);
        assert!(p.is_decision(0));
        assert!(!p.is_decision(50_000));
        p.reset();
        assert!(p.is_decision(60_000));
    }
}
