//! Fault injection, as ArduPilot SITL's `SIM_*` failure parameters: a covered, frozen, lossy or
//! late depth camera, and lossy or cut MAVLink links. All off (0) by default; set at run time by
//! PARAM_SET (see docs/sitl-mavlink.md, "Fault injection").
//!
//! - `SIM_DEPTH_BLANK`: every frame's pixels are 0.0 (no data, as a covered lens reads).
//! - `SIM_DEPTH_FREEZE`: frames repeat the pixels of the last frame taken before the freeze.
//! - `SIM_DEPTH_LOSS`: this share of frames is lost at random (the counter still advances).
//! - `SIM_DEPTH_DELAY`: frames are delivered this many ms of simulated time late, stamped with
//!   their capture time (a bounded queue of [`DELAY_QUEUE`] frames, oldest dropped when full).
//! - `SIM_LINK_LOSS`: this share of MAVLink frames is lost, both ways, on the links of
//!   `SIM_LINK_MASK`.
//! - `SIM_LINK_CUT`: every byte both ways on the links of `SIM_LINK_MASK` is lost for this many
//!   wall-clock seconds from when it is set; then the parameter returns to 0 by itself.
//! - `SIM_LINK_MASK`: bit i selects the i-th `--mavlink` endpoint (every client connection of that
//!   endpoint).
//!
//! Random draws come from generators seeded from `--seed` (one for the camera, one for the links,
//! so the depth losses of a run do not depend on its MAVLink traffic).
//!
//! This module holds only the decisions; the vehicle loop (`server.rs`) asks them before it sends a
//! depth frame and before it handles or writes a MAVLink frame.

use std::collections::VecDeque;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::params::{Id, Params};

/// Depth frames the SIM_DEPTH_DELAY queue holds; the oldest is dropped when a frame does not fit.
pub const DELAY_QUEUE: usize = 64;
/// Mixed into `--seed` for the links' generator.
const LINK_SEED: u64 = 0x6c69_6e6b_5f6c_6f73;

/// The fault parameters' values, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultSettings {
    /// SIM_DEPTH_BLANK.
    pub depth_blank: bool,
    /// SIM_DEPTH_FREEZE.
    pub depth_freeze: bool,
    /// SIM_DEPTH_LOSS, probability.
    pub depth_loss: f32,
    /// SIM_DEPTH_DELAY, s.
    pub depth_delay_s: f64,
    /// SIM_LINK_LOSS, probability.
    pub link_loss: f32,
    /// SIM_LINK_MASK.
    pub link_mask: u32,
}

impl FaultSettings {
    /// The settings in a parameter table.
    pub fn of(params: &Params) -> Self {
        Self {
            depth_blank: params.get(Id::SIM_DEPTH_BLANK) != 0.0,
            depth_freeze: params.get(Id::SIM_DEPTH_FREEZE) != 0.0,
            depth_loss: params.get(Id::SIM_DEPTH_LOSS),
            depth_delay_s: params.get(Id::SIM_DEPTH_DELAY) as f64 / 1000.0,
            link_loss: params.get(Id::SIM_LINK_LOSS),
            link_mask: params.get(Id::SIM_LINK_MASK) as u32,
        }
    }
}

/// What becomes of a depth frame just taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepthAction {
    /// Sent now.
    Send,
    /// Lost (SIM_DEPTH_LOSS).
    Drop,
    /// Queued, to be sent at this simulated time, s (SIM_DEPTH_DELAY, or frames still queued
    /// ahead of it).
    Delay(f64),
}

/// The fault state of one vehicle.
#[derive(Debug, Clone)]
pub struct Faults {
    settings: FaultSettings,
    depth_rng: ChaCha8Rng,
    link_rng: ChaCha8Rng,
    /// The pixels a freeze repeats, taken at the first frame after it began.
    held: Option<Vec<f32>>,
    /// Delayed frames, oldest first: (simulated time due, s; encoded bytes).
    delayed: VecDeque<(f64, Vec<u8>)>,
    /// Buffers of delivered frames, for reuse.
    spare: Vec<Vec<u8>>,
    /// Wall-clock time (s, the caller's clock) at which a SIM_LINK_CUT ends.
    cut_until: Option<f64>,
}

impl Faults {
    /// No faults yet, generators seeded from `seed`, settings from `params`.
    pub fn new(seed: u64, params: &Params) -> Self {
        Self {
            settings: FaultSettings::of(params),
            depth_rng: ChaCha8Rng::seed_from_u64(seed),
            link_rng: ChaCha8Rng::seed_from_u64(seed ^ LINK_SEED),
            held: None,
            delayed: VecDeque::new(),
            spare: Vec::new(),
            cut_until: None,
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &FaultSettings {
        &self.settings
    }

    /// A PARAM_SET of parameter `index` was stored in `params` at wall time `now_wall` (s): reads
    /// the settings again; a SIM_LINK_CUT set starts a cut of that many seconds now (0 ends one).
    pub fn param_set(&mut self, params: &Params, index: usize, now_wall: f64) {
        self.settings = FaultSettings::of(params);
        if index == Id::SIM_LINK_CUT as usize {
            let seconds = params.get(Id::SIM_LINK_CUT) as f64;
            self.cut_until = (seconds > 0.0).then_some(now_wall + seconds);
        }
    }

    /// The vehicle rebooted (simulated time restarts from zero): frames still queued are lost.
    pub fn reboot(&mut self) {
        while let Some((_, bytes)) = self.delayed.pop_front() {
            self.spare.push(bytes);
        }
    }

    // ---- depth ------------------------------------------------------------------------------

    /// Writes the pixels of the frame to send into `out`, which holds those of the frame sent
    /// before: the camera's `fresh` pixels, zeros (SIM_DEPTH_BLANK) or the pixels held since the
    /// freeze began (SIM_DEPTH_FREEZE). `fresh` and `out` have the same length.
    pub fn depth_pixels(&mut self, fresh: &[f32], out: &mut [f32]) {
        if !self.settings.depth_freeze {
            self.held = None;
        } else if self.held.is_none() {
            self.held = Some(out.to_vec());
        }
        if self.settings.depth_blank {
            out.fill(0.0);
        } else if let Some(held) = &self.held {
            out.copy_from_slice(held);
        } else {
            out.copy_from_slice(fresh);
        }
    }

    /// Whether a depth frame taken at `now_s` (simulated, s) is sent, lost or delayed.
    pub fn depth_action(&mut self, now_s: f64) -> DepthAction {
        let loss = self.settings.depth_loss;
        if loss > 0.0 && self.depth_rng.random::<f32>() < loss {
            DepthAction::Drop
        } else if self.settings.depth_delay_s > 0.0 || !self.delayed.is_empty() {
            // Behind frames still queued even when the delay is back to 0: never out of order.
            DepthAction::Delay(now_s + self.settings.depth_delay_s)
        } else {
            DepthAction::Send
        }
    }

    /// The depth output at simulated time `now_s`: `frame` is the encoded frame taken this step,
    /// if one was; `send` is called with each datagram due now, in order (delayed ones first).
    pub fn depth_out(&mut self, now_s: f64, frame: Option<&[u8]>, mut send: impl FnMut(&[u8])) {
        if let Some(bytes) = frame {
            match self.depth_action(now_s) {
                DepthAction::Drop => {}
                DepthAction::Send => send(bytes),
                DepthAction::Delay(due_s) => {
                    if self.delayed.len() >= DELAY_QUEUE
                        && let Some((_, old)) = self.delayed.pop_front()
                    {
                        self.spare.push(old);
                    }
                    let mut buf = self.spare.pop().unwrap_or_default();
                    buf.clear();
                    buf.extend_from_slice(bytes);
                    self.delayed.push_back((due_s, buf));
                }
            }
        }
        while self.delayed.front().is_some_and(|(due_s, _)| *due_s <= now_s + 1e-9) {
            let Some((_, bytes)) = self.delayed.pop_front() else { break };
            send(&bytes);
            self.spare.push(bytes);
        }
    }

    /// Frames waiting in the SIM_DEPTH_DELAY queue.
    pub fn depth_queued(&self) -> usize {
        self.delayed.len()
    }

    // ---- links ------------------------------------------------------------------------------

    /// Whether SIM_LINK_MASK selects the `endpoint`-th `--mavlink` endpoint.
    pub fn selects(&self, endpoint: usize) -> bool {
        endpoint < 32 && (self.settings.link_mask >> endpoint) & 1 == 1
    }

    /// Whether a SIM_LINK_CUT is on at wall time `now_wall` (s).
    pub fn cut_active(&self, now_wall: f64) -> bool {
        self.cut_until.is_some_and(|until| now_wall < until)
    }

    /// Whether a MAVLink frame on a link of the `endpoint`-th endpoint, in or out, is lost at wall
    /// time `now_wall` (s): the link is cut, or SIM_LINK_LOSS drew it.
    pub fn drop_link_frame(&mut self, endpoint: usize, now_wall: f64) -> bool {
        if !self.selects(endpoint) {
            return false;
        }
        if self.cut_active(now_wall) {
            return true;
        }
        let loss = self.settings.link_loss;
        loss > 0.0 && self.link_rng.random::<f32>() < loss
    }

    /// True once, when a SIM_LINK_CUT runs out at wall time `now_wall` (s): the caller sets the
    /// parameter back to 0 and tells the links.
    pub fn cut_ended(&mut self, now_wall: f64) -> bool {
        match self.cut_until {
            Some(until) if now_wall >= until => {
                self.cut_until = None;
                true
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::params::default_params as params;

    /// Sets `name` in `p` and tells `f`, as the vehicle loop does.
    fn set(f: &mut Faults, p: &mut Params, name: &str, value: f32, now_wall: f64) {
        let (index, _) = p.set(name, value).unwrap();
        f.param_set(p, index, now_wall);
    }

    #[test]
    fn defaults_are_off_and_the_mask_is_the_companion_port() {
        let p = params();
        let mut f = Faults::new(0, &p);
        let s = *f.settings();
        assert!(!s.depth_blank && !s.depth_freeze);
        assert_eq!((s.depth_loss, s.depth_delay_s, s.link_loss), (0.0, 0.0, 0.0));
        assert_eq!(s.link_mask, 2);
        assert!(!f.selects(0) && f.selects(1) && !f.selects(2) && !f.selects(40));
        for i in 0..100 {
            assert_eq!(f.depth_action(i as f64), DepthAction::Send);
            assert!(!f.drop_link_frame(1, i as f64));
        }
        let mut out = [9.0; 3];
        f.depth_pixels(&[1.0, 2.0, 3.0], &mut out);
        assert_eq!(out, [1.0, 2.0, 3.0]);
    }

    #[test]
    fn ranges_are_clamped() {
        let mut p = params();
        assert_eq!(p.set("SIM_DEPTH_LOSS", 1.5).unwrap().1, 1.0);
        assert_eq!(p.set("SIM_DEPTH_DELAY", 5000.0).unwrap().1, 2000.0);
        assert_eq!(p.set("SIM_DEPTH_DELAY", 12.4).unwrap().1, 12.0);
        assert_eq!(p.set("SIM_DEPTH_BLANK", 3.0).unwrap().1, 1.0);
        assert_eq!(p.set("SIM_LINK_CUT", -1.0).unwrap().1, 0.0);
        assert_eq!(p.set("SIM_LINK_CUT", 1e6).unwrap().1, 600.0);
        assert_eq!(p.set("SIM_LINK_MASK", -3.0).unwrap().1, 0.0);
    }

    #[test]
    fn blank_zeroes_and_freeze_holds_the_frame_before_it() {
        let mut p = params();
        let mut f = Faults::new(0, &p);
        let mut out = vec![0.0; 2];
        f.depth_pixels(&[1.0, 1.0], &mut out);
        set(&mut f, &mut p, "SIM_DEPTH_BLANK", 1.0, 0.0);
        f.depth_pixels(&[2.0, 2.0], &mut out);
        assert_eq!(out, [0.0, 0.0]);
        set(&mut f, &mut p, "SIM_DEPTH_BLANK", 0.0, 0.0);
        f.depth_pixels(&[3.0, 3.0], &mut out);
        assert_eq!(out, [3.0, 3.0]);
        set(&mut f, &mut p, "SIM_DEPTH_FREEZE", 1.0, 0.0);
        for fresh in [4.0, 5.0, 6.0] {
            f.depth_pixels(&[fresh, fresh], &mut out);
            assert_eq!(out, [3.0, 3.0]);
        }
        // A blank during a freeze wins, and the freeze still holds the frame from before it.
        set(&mut f, &mut p, "SIM_DEPTH_BLANK", 1.0, 0.0);
        f.depth_pixels(&[7.0, 7.0], &mut out);
        assert_eq!(out, [0.0, 0.0]);
        set(&mut f, &mut p, "SIM_DEPTH_BLANK", 0.0, 0.0);
        f.depth_pixels(&[8.0, 8.0], &mut out);
        assert_eq!(out, [3.0, 3.0]);
        set(&mut f, &mut p, "SIM_DEPTH_FREEZE", 0.0, 0.0);
        f.depth_pixels(&[9.0, 9.0], &mut out);
        assert_eq!(out, [9.0, 9.0]);
        // A new freeze holds the newest frame.
        set(&mut f, &mut p, "SIM_DEPTH_FREEZE", 1.0, 0.0);
        f.depth_pixels(&[10.0, 10.0], &mut out);
        assert_eq!(out, [9.0, 9.0]);
    }

    fn losses(seed: u64, loss: f32, n: usize) -> Vec<bool> {
        let mut p = params();
        let mut f = Faults::new(seed, &p);
        set(&mut f, &mut p, "SIM_DEPTH_LOSS", loss, 0.0);
        (0..n).map(|i| f.depth_action(i as f64) == DepthAction::Drop).collect()
    }

    #[test]
    fn depth_loss_is_about_its_share_and_reproducible() {
        let lost = losses(7, 0.3, 10_000).iter().filter(|l| **l).count();
        assert!((2700..3300).contains(&lost), "{lost}");
        assert_eq!(losses(7, 0.3, 500), losses(7, 0.3, 500));
        assert_ne!(losses(7, 0.3, 500), losses(8, 0.3, 500));
        assert!(losses(7, 1.0, 100).iter().all(|l| *l));
    }

    #[test]
    fn delayed_frames_come_out_late_in_order_and_bounded() {
        let mut p = params();
        let mut f = Faults::new(0, &p);
        set(&mut f, &mut p, "SIM_DEPTH_DELAY", 300.0, 0.0);
        let mut got: Vec<(f64, u8)> = Vec::new();
        // A frame every 0.1 s, the loop stepping every 0.01 s.
        for step in 0..100 {
            let now = step as f64 * 0.01;
            let frame = [step as u8];
            let taken = (step % 10 == 0).then_some(&frame[..]);
            f.depth_out(now, taken, |b| got.push((now, b[0])));
        }
        // Taken at 0.0, 0.1, ... 0.9; out 0.3 s later: 0.3 ... 0.9 seen by 0.99.
        let expected: Vec<(f64, u8)> = (0..7).map(|i| (i as f64 * 0.1 + 0.3, i * 10)).collect();
        assert_eq!(got.len(), expected.len());
        for ((t, b), (et, eb)) in got.iter().zip(&expected) {
            assert!((t - et).abs() < 1e-6 && b == eb, "{got:?}");
        }
        assert_eq!(f.depth_queued(), 3);
        // Back to 0: the frames queued still go first, then new ones at once.
        set(&mut f, &mut p, "SIM_DEPTH_DELAY", 0.0, 0.0);
        got.clear();
        f.depth_out(1.0, Some(&[100]), |b| got.push((1.0, b[0])));
        assert_eq!(got.iter().map(|g| g.1).collect::<Vec<_>>(), [70]);
        f.depth_out(1.3, None, |b| got.push((1.3, b[0])));
        assert_eq!(got.iter().map(|g| g.1).collect::<Vec<_>>(), [70, 80, 90, 100]);
        assert_eq!(f.depth_action(1.4), DepthAction::Send);
        // Bounded: a 2 s delay at 100 frames/s keeps the newest DELAY_QUEUE frames.
        set(&mut f, &mut p, "SIM_DEPTH_DELAY", 2000.0, 0.0);
        got.clear();
        for i in 0..100u8 {
            f.depth_out(2.0 + i as f64 * 0.01, Some(&[i]), |b| got.push((0.0, b[0])));
        }
        assert!(got.is_empty());
        assert_eq!(f.depth_queued(), DELAY_QUEUE);
        f.depth_out(10.0, None, |b| got.push((0.0, b[0])));
        let first = 100 - DELAY_QUEUE as u8;
        assert_eq!(got.iter().map(|g| g.1).collect::<Vec<_>>(), (first..100).collect::<Vec<_>>());
        // A reboot empties the queue.
        f.depth_out(20.0, Some(&[1]), |_| {});
        f.reboot();
        assert_eq!(f.depth_queued(), 0);
    }

    #[test]
    fn link_loss_applies_to_the_masked_endpoints_only() {
        let mut p = params();
        let mut f = Faults::new(3, &p);
        set(&mut f, &mut p, "SIM_LINK_LOSS", 0.25, 0.0);
        let lost = (0..10_000).filter(|_| f.drop_link_frame(1, 0.0)).count();
        assert!((2200..2800).contains(&lost), "{lost}");
        assert!((0..1000).all(|_| !f.drop_link_frame(0, 0.0) && !f.drop_link_frame(2, 0.0)));
        set(&mut f, &mut p, "SIM_LINK_MASK", 5.0, 0.0);
        assert!(f.selects(0) && !f.selects(1) && f.selects(2));
        assert!((0..1000).all(|_| !f.drop_link_frame(1, 0.0)));
        assert!((0..1000).any(|_| f.drop_link_frame(0, 0.0)));
    }

    #[test]
    fn a_cut_lasts_its_wall_seconds_then_ends_once() {
        let mut p = params();
        let mut f = Faults::new(0, &p);
        set(&mut f, &mut p, "SIM_LINK_MASK", 1.0, 0.0);
        set(&mut f, &mut p, "SIM_LINK_CUT", 2.5, 10.0);
        assert!(f.drop_link_frame(0, 10.0) && f.drop_link_frame(0, 12.4));
        assert!(!f.drop_link_frame(1, 11.0), "not masked");
        assert!(!f.cut_ended(12.4));
        // Setting another parameter does not restart it.
        set(&mut f, &mut p, "SIM_LINK_LOSS", 0.0, 12.0);
        assert!(f.cut_ended(12.5));
        assert!(!f.cut_ended(12.6));
        assert!(!f.drop_link_frame(0, 12.6));
        // Setting it again restarts it; 0 ends it early.
        set(&mut f, &mut p, "SIM_LINK_CUT", 5.0, 20.0);
        assert!(f.cut_active(21.0));
        set(&mut f, &mut p, "SIM_LINK_CUT", 0.0, 21.0);
        assert!(!f.cut_active(21.0) && !f.drop_link_frame(0, 21.0) && !f.cut_ended(30.0));
    }
}
