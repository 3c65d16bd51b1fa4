//! The classical baseline: a hand-written reactive rule flown through the same evaluation path as
//! a network (`train eval --policy reactive`), so every result says how much learning adds.
//!
//! From the newest frame of the observation (the contract's normalised depth, so it sees exactly
//! what the network sees): the nearest depth per column over the middle rows (the flight
//! altitude's band), then for each action the clearance in a body-wide band of columns around
//! where its yaw rate heads a little ahead. The widest-open heading wins, clearance counting up
//! to "clear enough" (so the least turn wins among clear ones); it is flown fast only when
//! straight ahead is clear for a set distance ([`ReactiveParams`]). Invalid
//! pixels are skipped unless they are at least half of a column's band, which then reads as
//! blocked. Its "Q-values" are these scores, so `argmax` picks as for a network.
//!
//! The constants were chosen by a grid search (docs/training.md) on the training map and the
//! held-out rooms 2001–2010 only; maps a, b, c and rooms 2011–2020 never took part.

use depthnav_contract::{ACTIONS, INVALID_NORMALISED, NUM_ACTIONS, ObservationSpec, clearance};

/// Camera horizontal field of view, degrees (the simulator's and the companion's default).
const HFOV_DEG: f32 = 90.0;

/// The rule's five constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactiveParams {
    /// How far ahead a yaw rate's heading is taken, s.
    pub look_ahead_s: f32,
    /// Share of the image width a heading's clearance is taken over (0.3: the body, 0.6 m, at 1 m).
    pub body_band: f32,
    /// Clearance straight ahead (m) below which the slow speed is flown.
    pub fast_clearance_m: f32,
    /// Clearance (m) that counts as fully clear.
    pub clear_enough_m: f32,
    /// Score lost per rad/s of yaw rate, m: straight ahead wins among the clear enough, so the
    /// rule flies straight in the open instead of circling (which would also never collide).
    pub turn_cost_m: f32,
}

impl ReactiveParams {
    /// The baseline: a grid search and a coordinate search on the training map and rooms
    /// 2001–2010 (docs/training.md).
    pub const TUNED: Self = Self {
        look_ahead_s: 1.2,
        body_band: 0.3,
        fast_clearance_m: 1.8,
        clear_enough_m: 1.8,
        turn_cost_m: 0.03,
    };

    /// The five as a list, in the order of the fields (a config's `demo_expert`).
    pub fn to_vec(self) -> Vec<f32> {
        vec![
            self.look_ahead_s,
            self.body_band,
            self.fast_clearance_m,
            self.clear_enough_m,
            self.turn_cost_m,
        ]
    }

    /// From a list in the order of the fields; `None` unless there are five.
    pub fn from_slice(v: &[f32]) -> Option<Self> {
        match *v {
            [look_ahead_s, body_band, fast_clearance_m, clear_enough_m, turn_cost_m] => {
                Some(Self {
                    look_ahead_s,
                    body_band,
                    fast_clearance_m,
                    clear_enough_m,
                    turn_cost_m,
                })
            }
            _ => None,
        }
    }
}

/// The reactive rule.
#[derive(Debug, Clone)]
pub struct Reactive {
    spec: ObservationSpec,
    params: ReactiveParams,
}

impl Reactive {
    /// The tuned rule for observations of `spec`.
    pub fn new(spec: ObservationSpec) -> Self {
        Self::with_params(spec, ReactiveParams::TUNED)
    }

    /// The rule with other constants (a DQfD run's expert as it was when the run began).
    pub fn with_params(spec: ObservationSpec, params: ReactiveParams) -> Self {
        Self { spec, params }
    }

    /// The observation spec it reads.
    pub fn spec(&self) -> &ObservationSpec {
        &self.spec
    }

    /// One score per action, in the order of `ACTIONS`, for one observation.
    pub fn scores(&self, obs: &[f32]) -> [f32; NUM_ACTIONS] {
        let p = &self.params;
        let (w, h) = (self.spec.width, self.spec.height);
        let newest = &obs[(self.spec.stack - 1) * w * h..self.spec.stack * w * h];
        let rows = clearance::middle_rows(h);
        let half_fov = (HFOV_DEG / 2.0).to_radians();
        // Range along each column's ray, so a wall square ahead is nearer straight ahead than to
        // the side, as it is; a mostly invalid column is blocked.
        let nearest: Vec<f32> = (0..w)
            .map(|c| {
                let depth = clearance::nearest_in_column(newest, w, c, rows.clone(), |d| {
                    d == INVALID_NORMALISED
                })
                .map_or(0.0, |d| d.min(1.0));
                depth * self.spec.max_depth_m * clearance::ray_stretch(c, w, HFOV_DEG)
            })
            .collect();
        let half_band = ((p.body_band * w as f32) / 2.0).round() as isize;
        let clearance_around = |centre: isize| {
            let band = (centre - half_band).max(0) as usize
                ..((centre + half_band).min(w as isize - 1) + 1) as usize;
            nearest[band].iter().copied().fold(f32::INFINITY, f32::min)
        };
        let fast_fits = clearance_around(w as isize / 2) >= p.fast_clearance_m;
        let mut scores = [0.0; NUM_ACTIONS];
        for (score, action) in scores.iter_mut().zip(ACTIONS.iter()) {
            // A left (positive) yaw heads toward the lower column indices.
            let turn = (action.yaw_rate_rps * p.look_ahead_s / half_fov).clamp(-1.0, 1.0);
            let centre = ((1.0 - turn) * w as f32 / 2.0) as isize;
            let clearance = clearance_around(centre);
            let speed_fits = (action.forward_mps > 0.6) == fast_fits;
            // Clear enough is clear: the least turn that is clear enough wins, and among equals
            // the first in the table (left), so the rule commits to a side instead of dithering.
            *score = clearance.min(p.clear_enough_m) - p.turn_cost_m * action.yaw_rate_rps.abs()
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
