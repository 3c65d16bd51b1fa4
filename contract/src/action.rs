//! The discrete action space of the paper: forward speed {0.8, 0.4} m/s × yaw rate {±0.5, ±0.25, 0} rad/s.

/// Seconds one action is held: the policy runs at 5 Hz, as in the D3QN work the paper follows.
pub const POLICY_PERIOD_S: f32 = 0.2;

/// Number of discrete actions, the network's output width.
pub const NUM_ACTIONS: usize = 10;

/// One velocity command in the vehicle's body frame, altitude held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Action {
    /// Forward speed along the body x axis, m/s (0.4 or 0.8).
    pub forward_mps: f32,
    /// Yaw rate, rad/s, positive = counter-clockwise seen from above (turn left; FLU body frame).
    /// MAVLink's BODY_NED yaw rate has the opposite sign: see [`crate::frames`].
    pub yaw_rate_rps: f32,
}

const fn action(forward_mps: f32, yaw_rate_rps: f32) -> Action {
    Action { forward_mps, yaw_rate_rps }
}

/// The action table, indexed by the network's output: fast actions first, each speed with yaw rates
/// +0.5, +0.25, 0, −0.25, −0.5 rad/s.
pub const ACTIONS: [Action; NUM_ACTIONS] = [
    action(0.8, 0.5),
    action(0.8, 0.25),
    action(0.8, 0.0),
    action(0.8, -0.25),
    action(0.8, -0.5),
    action(0.4, 0.5),
    action(0.4, 0.25),
    action(0.4, 0.0),
    action(0.4, -0.25),
    action(0.4, -0.5),
];

/// The greedy action: index of the largest Q-value. NaNs never win; ties go to the lower index.
///
/// Returns `None` for an empty slice or one that holds only NaNs, so that a broken network output
/// cannot pick an action.
pub fn argmax(q_values: &[f32]) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, &q) in q_values.iter().enumerate() {
        if q.is_nan() {
            continue;
        }
        if best.is_none_or(|(_, b)| q > b) {
            best = Some((i, q));
        }
    }
    best.map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_the_papers_cross_product() {
        let mut speeds: Vec<f32> = ACTIONS.iter().map(|a| a.forward_mps).collect();
        speeds.dedup();
        assert_eq!(speeds, vec![0.8, 0.4]);
        for speed in [0.8, 0.4] {
            let mut rates: Vec<f32> =
                ACTIONS.iter().filter(|a| a.forward_mps == speed).map(|a| a.yaw_rate_rps).collect();
            rates.sort_by(f32::total_cmp);
            assert_eq!(rates, vec![-0.5, -0.25, 0.0, 0.25, 0.5]);
        }
    }

    #[test]
    fn argmax_skips_nan_and_prefers_first_of_ties() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0, 2.0]), Some(1));
        assert_eq!(argmax(&[f32::NAN, -1.0, f32::NAN]), Some(1));
        assert_eq!(argmax(&[f32::NAN]), None);
        assert_eq!(argmax(&[]), None);
    }
}
