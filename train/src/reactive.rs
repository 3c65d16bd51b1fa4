//! The classical baseline: a hand-written reactive rule flown through the same evaluation path as
//! a network (`train eval --policy reactive`), so every result says how much learning adds.
//!
//! From the newest frame of the observation (the contract's normalised depth, so it sees exactly
//! what the network sees): the nearest depth per column over the middle rows (the flight
//! altitude's band), then for each action the clearance in a body-wide band of columns around
//! where its yaw rate heads [`LOOK_AHEAD_S`] ahead. The widest-open heading wins, clearance
//! counting up to [`CLEAR_ENOUGH_M`] (clear enough is clear, so the least turn wins among clear
//! ones); it is flown fast only when straight ahead is clear for [`FAST_CLEARANCE_M`]. Invalid
//! pixels are skipped unless they are at least half of a column's band, which then reads as
//! blocked. Its "Q-values" are these scores, so `argmax` picks as for a network.
//!
//! The constants were chosen by a grid search (docs/training.md) on the training map and the
//! held-out rooms 2001–2010 only; maps a, b, c and rooms 2011–2020 never took part.

use depthnav_contract::{ACTIONS, INVALID_NORMALISED, NUM_ACTIONS, ObservationSpec};

/// How far ahead a yaw rate's heading is taken, s.
pub const LOOK_AHEAD_S: f32 = 1.0;
/// Camera horizontal field of view, degrees (the simulator's and the companion's default).
const HFOV_DEG: f32 = 90.0;
/// Share of the image width a heading's clearance is taken over (0.6 m, the body, at 1 m).
pub const BODY_BAND: f32 = 0.3;
/// Clearance straight ahead (m) below which the slow speed is flown.
pub const FAST_CLEARANCE_M: f32 = 1.5;
/// Clearance (m) that counts as fully clear.
pub const CLEAR_ENOUGH_M: f32 = 2.0;
/// Score lost per rad/s of yaw rate, m: straight ahead wins among the clear enough, so the rule
/// flies straight in the open instead of circling (which would also never collide).
pub const TURN_COST_M: f32 = 0.1;

/// The reactive rule.
#[derive(Debug, Clone)]
pub struct Reactive {
    spec: ObservationSpec,
}

impl Reactive {
    /// The rule for observations of `spec`.
    pub fn new(spec: ObservationSpec) -> Self {
        Self { spec }
    }

    /// The observation spec it reads.
    pub fn spec(&self) -> &ObservationSpec {
        &self.spec
    }

    /// One score per action, in the order of `ACTIONS`, for one observation.
    pub fn scores(&self, obs: &[f32]) -> [f32; NUM_ACTIONS] {
        let (w, h) = (self.spec.width, self.spec.height);
        let newest = &obs[(self.spec.stack - 1) * w * h..self.spec.stack * w * h];
        let rows = h / 3..h - h / 3;
        let half_fov = (HFOV_DEG / 2.0).to_radians();
        // Planar depth → range along the column's ray, so a wall square ahead is nearer straight
        // ahead than to the side, as it is.
        let nearest: Vec<f32> = (0..w)
            .map(|c| {
                let u = (c as f32 + 0.5 - w as f32 / 2.0) / (w as f32 / 2.0) * half_fov.tan();
                let band = rows.clone().map(|r| newest[r * w + c]);
                let invalid = band.clone().filter(|&d| d == INVALID_NORMALISED).count();
                let depth = if 2 * invalid >= rows.len() {
                    0.0
                } else {
                    band.filter(|&d| d != INVALID_NORMALISED).fold(1.0f32, f32::min)
                };
                depth * self.spec.max_depth_m * (1.0 + u * u).sqrt()
            })
            .collect();
        let half_band = ((BODY_BAND * w as f32) / 2.0).round() as isize;
        let clearance_around = |centre: isize| {
            let band = (centre - half_band).max(0) as usize
                ..((centre + half_band).min(w as isize - 1) + 1) as usize;
            nearest[band].iter().copied().fold(f32::INFINITY, f32::min)
        };
        let fast_fits = clearance_around(w as isize / 2) >= FAST_CLEARANCE_M;
        let mut scores = [0.0; NUM_ACTIONS];
        for (score, action) in scores.iter_mut().zip(ACTIONS.iter()) {
            // A left (positive) yaw heads toward the lower column indices.
            let turn = (action.yaw_rate_rps * LOOK_AHEAD_S / half_fov).clamp(-1.0, 1.0);
            let centre = ((1.0 - turn) * w as f32 / 2.0) as isize;
            let clearance = clearance_around(centre);
            let speed_fits = (action.forward_mps > 0.6) == fast_fits;
            // Clear enough is clear: the least turn that is clear enough wins, and among equals
            // the first in the table (left), so the rule commits to a side instead of dithering.
            *score = clearance.min(CLEAR_ENOUGH_M) - TURN_COST_M * action.yaw_rate_rps.abs()
                + if speed_fits { 1.0 } else { 0.0 };
        }
        scores
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs_with(f: impl Fn(usize) -> f32) -> Vec<f32> {
        let spec = ObservationSpec::DEFAULT;
        let n = spec.frame_len();
        (0..spec.observation_len()).map(|i| f(i % n % spec.width) / spec.max_depth_m).collect()
    }

    fn choice(obs: &[f32]) -> usize {
        depthnav_contract::action::argmax(&Reactive::new(ObservationSpec::DEFAULT).scores(obs))
            .unwrap()
    }

    #[test]
    fn open_space_flies_fast_and_straight() {
        assert_eq!(ACTIONS[choice(&obs_with(|_| 10.0))].yaw_rate_rps, 0.0);
        assert!(ACTIONS[choice(&obs_with(|_| 10.0))].forward_mps > 0.6);
    }

    #[test]
    fn a_wall_on_the_right_turns_left_and_a_near_one_slows() {
        let a = ACTIONS[choice(&obs_with(|c| if c > 12 { 1.0 } else { 8.0 }))];
        assert!(a.yaw_rate_rps > 0.0, "{a:?}");
        let a = ACTIONS[choice(&obs_with(|_| 1.2))];
        assert!(a.forward_mps < 0.6, "{a:?}");
    }
}
