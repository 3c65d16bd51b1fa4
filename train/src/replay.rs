//! The replay buffer of transitions, observations stored as bytes: uniform, as in the paper, or
//! prioritised by TD error (Schaul et al. 2016, proportional variant) with `priority_alpha > 0`.
//!
//! Observations are normalised depths in (0, 1]; stored as `round(255·x)` they take a quarter of
//! the memory (100k transitions ≈ 600 MB instead of 2.4 GB) at a resolution of 4 cm over the
//! camera's 10 m range, which the network does not notice. Sampling decodes into buffers owned by
//! the caller, so the training loop allocates nothing per update.

use std::collections::VecDeque;

use rand::RngExt;

use crate::sum_tree::SumTree;

/// One sampled minibatch, decoded to floats, in buffers reused across updates.
#[derive(Debug, Clone)]
pub struct Batch {
    /// Transitions in the batch.
    pub size: usize,
    /// `[size, obs_len]` observations.
    pub obs: Vec<f32>,
    /// `[size, obs_len]` next observations.
    pub next_obs: Vec<f32>,
    /// `[size]` action indices.
    pub actions: Vec<i64>,
    /// `[size]` rewards: the discounted sum over the transition's steps.
    pub rewards: Vec<f32>,
    /// `[size]` discount of the bootstrapped value: `γ^m` after `m` steps, 0 where the episode
    /// terminated (collision). Truncation at the step limit is not termination: it bootstraps.
    pub discounts: Vec<f32>,
    /// The teacher's action for each row, −1 where it gave none: the large-margin term applies
    /// to labelled rows only (demonstrations are labelled with their own action).
    pub labels: Vec<i64>,
    /// `[size]` importance-sampling weight of each row's loss: 1 for uniformly drawn rows,
    /// `(N·P(i))^−β` normalised to at most 1 for prioritised ones.
    pub weights: Vec<f32>,
    /// `[size]` the slot each row came from in its buffer (for the priority update).
    pub slots: Vec<usize>,
    /// The rows drawn by priority; the learner's TD errors on them become their new priorities.
    pub prioritized_rows: std::ops::Range<usize>,
    /// `[size]` the last update's TD error `y − Q(s, a)` per row (filled by the learner when the
    /// run prioritises).
    pub td_errors: Vec<f32>,
}

impl Batch {
    /// Empty buffers for `size` transitions of `obs_len` floats.
    pub fn new(size: usize, obs_len: usize) -> Self {
        Self {
            size,
            obs: vec![0.0; size * obs_len],
            next_obs: vec![0.0; size * obs_len],
            actions: vec![0; size],
            rewards: vec![0.0; size],
            discounts: vec![0.0; size],
            labels: vec![NO_LABEL; size],
            weights: vec![1.0; size],
            slots: vec![0; size],
            prioritized_rows: 0..0,
            td_errors: vec![0.0; size],
        }
    }
}

impl Batch {
    /// Random-shift augmentation (DrQ): each row's observation and next observation, images of
    /// `height × width` stacked, move by one draw of up to `max_px` pixels in x and y, edges
    /// repeated. A shift of a few pixels is a few degrees of heading or pitch, which the action's
    /// value barely depends on: the network learns not to key on exact pixel positions.
    pub fn shift_randomly(
        &mut self,
        rng: &mut impl rand::Rng,
        height: usize,
        width: usize,
        max_px: usize,
    ) {
        if max_px == 0 || self.size == 0 {
            return;
        }
        let row_len = self.obs.len() / self.size;
        let image = height * width;
        assert_eq!(row_len % image, 0, "rows are whole images");
        let mut scratch = vec![0.0; image];
        let m = max_px as i64;
        for k in 0..self.size {
            let (dx, dy) = (rng.random_range(-m..=m), rng.random_range(-m..=m));
            for data in [&mut self.obs, &mut self.next_obs] {
                for img in data[k * row_len..(k + 1) * row_len].chunks_exact_mut(image) {
                    shift_image(img, &mut scratch, height, width, dx, dy);
                }
            }
        }
    }
}

/// `img` moved by `(dx, dy)` pixels (content moves right and down for positive values), the
/// nearest edge pixel filling what comes in.
fn shift_image(
    img: &mut [f32],
    scratch: &mut [f32],
    height: usize,
    width: usize,
    dx: i64,
    dy: i64,
) {
    scratch.copy_from_slice(img);
    let clamp = |v: i64, n: usize| v.clamp(0, n as i64 - 1) as usize;
    for y in 0..height {
        let sy = clamp(y as i64 - dy, height);
        for x in 0..width {
            img[y * width + x] = scratch[sy * width + clamp(x as i64 - dx, width)];
        }
    }
}

/// A ring buffer of the last `capacity` transitions.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    obs_len: usize,
    capacity: usize,
    len: usize,
    next: usize,
    obs: Vec<u8>,
    next_obs: Vec<u8>,
    actions: Vec<u8>,
    labels: Vec<u8>,
    rewards: Vec<f32>,
    discounts: Vec<f32>,
    /// With prioritised replay: each slot's priority `p^α`.
    priorities: Option<Priorities>,
}

/// Prioritised replay's state (Schaul et al. 2016): slot `i` is drawn with chance
/// `p_i^α / Σ p^α`, `p_i = |TD error| + ε`; a new transition gets the largest `p` seen so far,
/// so it is replayed at least once soon.
#[derive(Debug, Clone)]
struct Priorities {
    tree: SumTree,
    alpha: f32,
    epsilon: f32,
    max: f32,
}

/// A row without a teacher's action.
pub const NO_LABEL: i64 = -1;

/// How an absent label is stored (actions are below 10).
const NO_LABEL_BYTE: u8 = u8::MAX;

fn encode(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn decode(b: u8) -> f32 {
    b as f32 * (1.0 / 255.0)
}

impl ReplayBuffer {
    /// A buffer for `capacity` transitions of `obs_len`-float observations.
    pub fn new(capacity: usize, obs_len: usize) -> Self {
        assert!(
            capacity > 0 && obs_len > 0,
            "replay buffer needs a capacity and an observation size"
        );
        Self {
            obs_len,
            capacity,
            len: 0,
            next: 0,
            obs: vec![0; capacity * obs_len],
            next_obs: vec![0; capacity * obs_len],
            actions: vec![0; capacity],
            labels: vec![NO_LABEL_BYTE; capacity],
            rewards: vec![0.0; capacity],
            discounts: vec![0.0; capacity],
            priorities: None,
        }
    }

    /// A buffer as [`ReplayBuffer::new`] that samples by priority `(|TD error| + epsilon)^alpha`
    /// ([`ReplayBuffer::sample_prioritized_into`]); `alpha` 0 would be uniform.
    pub fn prioritized(capacity: usize, obs_len: usize, alpha: f32, epsilon: f32) -> Self {
        assert!(alpha > 0.0 && epsilon > 0.0, "priorities need alpha and epsilon above 0");
        let tree = SumTree::new(capacity);
        Self {
            priorities: Some(Priorities { tree, alpha, epsilon, max: 1.0 }),
            ..Self::new(capacity, obs_len)
        }
    }

    /// Whether the buffer samples by priority.
    pub fn is_prioritized(&self) -> bool {
        self.priorities.is_some()
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no transition has been stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores one transition, overwriting the oldest when full. `discount` is what the value of
    /// `next_obs` is worth in the target (`γ^steps`, 0 after a collision).
    pub fn push(
        &mut self,
        obs: &[f32],
        action: usize,
        reward: f32,
        next_obs: &[f32],
        discount: f32,
    ) {
        self.push_labelled(obs, action, None, reward, next_obs, discount);
    }

    /// As [`ReplayBuffer::push`], with the teacher's action for `obs` (DQfD's demonstrations,
    /// DAgger's labels of the learner's own states).
    pub fn push_labelled(
        &mut self,
        obs: &[f32],
        action: usize,
        label: Option<usize>,
        reward: f32,
        next_obs: &[f32],
        discount: f32,
    ) {
        let n = self.obs_len;
        assert!(
            obs.len() == n && next_obs.len() == n,
            "observation size does not match the buffer"
        );
        let i = self.next;
        for (dst, &x) in self.obs[i * n..(i + 1) * n].iter_mut().zip(obs) {
            *dst = encode(x);
        }
        for (dst, &x) in self.next_obs[i * n..(i + 1) * n].iter_mut().zip(next_obs) {
            *dst = encode(x);
        }
        self.actions[i] = action as u8;
        self.labels[i] = label.map_or(NO_LABEL_BYTE, |a| a as u8);
        self.rewards[i] = reward;
        self.discounts[i] = discount;
        if let Some(p) = &mut self.priorities {
            p.tree.set(i, (p.max as f64).powf(p.alpha as f64));
        }
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Fills `batch` with `batch.size` transitions drawn uniformly with replacement.
    pub fn sample(&self, rng: &mut impl rand::Rng, batch: &mut Batch) {
        self.sample_into(rng, batch, 0..batch.size);
        batch.prioritized_rows = 0..0;
    }

    /// Fills rows `rows` of `batch` with transitions drawn uniformly with replacement (a batch
    /// can mix buffers: demonstrations and the agent's own flights); their weights are 1.
    pub fn sample_into(
        &self,
        rng: &mut impl rand::Rng,
        batch: &mut Batch,
        rows: std::ops::Range<usize>,
    ) {
        assert!(!self.is_empty(), "cannot sample an empty replay buffer");
        for k in rows {
            self.copy_row(rng.random_range(0..self.len), batch, k);
            batch.weights[k] = 1.0;
        }
    }

    /// Fills rows `rows` of `batch` by priority, stratified as Schaul et al. do (one draw from
    /// each of `rows.len()` equal slices of the total priority), with importance-sampling weights
    /// `(N·P(i))^−beta` divided by the largest among these rows, so weights only ever shrink a
    /// row's step. The rows become `batch.prioritized_rows`.
    pub fn sample_prioritized_into(
        &self,
        rng: &mut impl rand::Rng,
        batch: &mut Batch,
        rows: std::ops::Range<usize>,
        beta: f32,
    ) {
        let p = self.priorities.as_ref().expect("a prioritised buffer");
        assert!(!self.is_empty(), "cannot sample an empty replay buffer");
        let (total, m) = (p.tree.total(), rows.len().max(1) as f64);
        let mut largest = 0.0f32;
        for (j, k) in rows.clone().enumerate() {
            let mass = (j as f64 + rng.random::<f64>()) * total / m;
            let i = p.tree.find(mass);
            self.copy_row(i, batch, k);
            let probability = p.tree.priority(i) / total;
            let weight = ((self.len as f64 * probability).powf(-beta as f64)) as f32;
            batch.weights[k] = weight;
            largest = largest.max(weight);
        }
        for w in &mut batch.weights[rows.clone()] {
            *w /= largest;
        }
        batch.prioritized_rows = rows;
    }

    /// After an update: the TD errors of `batch`'s prioritised rows become their slots'
    /// priorities (a slot drawn twice keeps the later row's).
    pub fn update_priorities(&mut self, batch: &Batch) {
        let Some(p) = &mut self.priorities else { return };
        for k in batch.prioritized_rows.clone() {
            let error = batch.td_errors[k].abs();
            // A non-finite error (a diverged network) must not poison the tree: the largest seen.
            let priority = if error.is_finite() { error + p.epsilon } else { p.max };
            p.max = p.max.max(priority);
            p.tree.set(batch.slots[k], (priority as f64).powf(p.alpha as f64));
        }
    }

    /// Decodes slot `i` into row `k` of `batch`.
    fn copy_row(&self, i: usize, batch: &mut Batch, k: usize) {
        let n = self.obs_len;
        for (dst, &b) in batch.obs[k * n..(k + 1) * n].iter_mut().zip(&self.obs[i * n..(i + 1) * n])
        {
            *dst = decode(b);
        }
        let src = &self.next_obs[i * n..(i + 1) * n];
        for (dst, &b) in batch.next_obs[k * n..(k + 1) * n].iter_mut().zip(src) {
            *dst = decode(b);
        }
        batch.actions[k] = self.actions[i] as i64;
        batch.labels[k] = match self.labels[i] {
            NO_LABEL_BYTE => NO_LABEL,
            a => a as i64,
        };
        batch.rewards[k] = self.rewards[i];
        batch.discounts[k] = self.discounts[i];
        batch.slots[k] = i;
    }
}

/// One world's last `n` steps, turned into n-step transitions for the replay buffer:
/// `(s_t, a_t, r_t + γ r_{t+1} + … + γ^(m−1) r_{t+m−1}, s_{t+m}, γ^m)` with `m = n`, or fewer
/// where the episode ended first (discount 0 after a collision). `n = 1` is the plain DQN
/// transition. Longer returns carry the collision penalty back to the decisions that led to it
/// in fewer updates.
#[derive(Debug, Clone)]
pub struct NStepQueue {
    n: usize,
    gamma: f32,
    pending: VecDeque<(Vec<f32>, usize, Option<usize>, f32)>,
    spare: Vec<Vec<f32>>,
}

impl NStepQueue {
    /// A queue of `n ≥ 1` steps discounted by `gamma`.
    pub fn new(n: usize, gamma: f32) -> Self {
        assert!(n >= 1, "n-step returns need n ≥ 1");
        Self { n, gamma, pending: VecDeque::with_capacity(n), spare: Vec::with_capacity(n) }
    }

    /// Records the step `obs --action/reward--> next_obs` and moves every transition that is now
    /// complete into `replay`. After the episode's last step (`terminated` or `truncated`) the
    /// queue is empty.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        replay: &mut ReplayBuffer,
        obs: &[f32],
        action: usize,
        reward: f32,
        next_obs: &[f32],
        terminated: bool,
        truncated: bool,
    ) {
        self.push_labelled(replay, obs, action, None, reward, next_obs, terminated, truncated);
    }

    /// As [`NStepQueue::push`], with the teacher's action for `obs` (see
    /// [`ReplayBuffer::push_labelled`]); the label stays with its own observation.
    #[allow(clippy::too_many_arguments)]
    pub fn push_labelled(
        &mut self,
        replay: &mut ReplayBuffer,
        obs: &[f32],
        action: usize,
        label: Option<usize>,
        reward: f32,
        next_obs: &[f32],
        terminated: bool,
        truncated: bool,
    ) {
        let mut copy = self.spare.pop().unwrap_or_default();
        copy.clear();
        copy.extend_from_slice(obs);
        self.pending.push_back((copy, action, label, reward));
        let ended = terminated || truncated;
        while self.pending.len() == self.n || (ended && !self.pending.is_empty()) {
            let (mut ret, mut discount) = (0.0, 1.0);
            for (_, _, _, r) in &self.pending {
                ret += discount * r;
                discount *= self.gamma;
            }
            let (first_obs, first_action, label, _) = self.pending.pop_front().expect("not empty");
            let discount = if terminated { 0.0 } else { discount };
            replay.push_labelled(&first_obs, first_action, label, ret, next_obs, discount);
            self.spare.push(first_obs);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn ring_keeps_the_newest_and_round_trips_within_a_byte() {
        let mut buf = ReplayBuffer::new(3, 2);
        for t in 0..5 {
            let x = t as f32 / 10.0;
            buf.push(&[x, 1.0], t % 10, t as f32, &[x + 0.05, 0.5], if t == 4 { 0.0 } else { 0.9 });
        }
        assert_eq!(buf.len(), 3);
        let mut batch = Batch::new(64, 2);
        buf.sample(&mut ChaCha8Rng::seed_from_u64(1), &mut batch);
        for k in 0..64 {
            let t = batch.rewards[k];
            assert!((2.0..=4.0).contains(&t), "old transition {t} survived");
            assert_eq!(batch.actions[k], t as i64);
            assert!((batch.obs[2 * k] - t / 10.0).abs() <= 0.5 / 255.0 + 1e-6);
            assert!((batch.next_obs[2 * k] - (t / 10.0 + 0.05)).abs() <= 0.5 / 255.0 + 1e-6);
            assert_eq!(batch.discounts[k], if t == 4.0 { 0.0 } else { 0.9 });
        }
    }

    #[test]
    fn a_shift_moves_every_image_of_a_row_alike_and_repeats_the_edge() {
        let (h, w) = (3, 4);
        // Two rows of two stacked images; pixel value = 100·row + 10·image + y·w + x.
        let mut batch = Batch::new(2, 2 * h * w);
        for (i, v) in batch.obs.iter_mut().enumerate() {
            *v = (100 * (i / (2 * h * w)) + 10 * (i / (h * w) % 2) + i % (h * w)) as f32;
        }
        batch.next_obs = batch.obs.iter().map(|v| v + 1000.0).collect();
        let before = batch.clone();
        batch.shift_randomly(&mut ChaCha8Rng::seed_from_u64(3), h, w, 1);
        let mut moved = 0;
        for k in 0..2 {
            // Find the row's shift from its first image, then check every image against it.
            let at = |b: &Batch, img: usize, y: usize, x: usize| {
                b.obs[(k * 2 + img) * h * w + y * w + x]
            };
            let shifts: Vec<(i64, i64)> = (-1..=1)
                .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
                .filter(|&(dx, dy)| {
                    (0..h).all(|y| {
                        (0..w).all(|x| {
                            let sy = (y as i64 - dy).clamp(0, h as i64 - 1) as usize;
                            let sx = (x as i64 - dx).clamp(0, w as i64 - 1) as usize;
                            (0..2).all(|img| at(&batch, img, y, x) == at(&before, img, sy, sx))
                        })
                    })
                })
                .collect();
            assert_eq!(shifts.len(), 1, "row {k}: one shift explains both images: {shifts:?}");
            moved += (shifts[0] != (0, 0)) as usize;
            let n = 2 * h * w;
            for (o, next) in
                batch.obs[k * n..(k + 1) * n].iter().zip(&batch.next_obs[k * n..(k + 1) * n])
            {
                assert_eq!(next - o, 1000.0, "next observation shifted alike");
            }
        }
        assert!(moved > 0, "seed 3 moves at least one row");
        let mut off = before.clone();
        off.shift_randomly(&mut ChaCha8Rng::seed_from_u64(3), h, w, 0);
        assert_eq!(off.obs, before.obs);
    }

    /// Every stored transition of a 3-step queue, in push order: (obs, action, return, next, discount).
    fn drain(buf: &ReplayBuffer) -> Vec<(f32, u8, f32, f32, f32)> {
        (0..buf.len())
            .map(|i| {
                (
                    decode(buf.obs[i]),
                    buf.actions[i],
                    buf.rewards[i],
                    decode(buf.next_obs[i]),
                    buf.discounts[i],
                )
            })
            .collect()
    }

    #[test]
    fn n_step_returns_sum_discounted_rewards_and_stop_at_the_episode_end() {
        let gamma = 0.5;
        let mut buf = ReplayBuffer::new(16, 1);
        let mut q = NStepQueue::new(3, gamma);
        let obs = |t: usize| t as f32 / 100.0;
        // Episode 1: 4 steps ending in a collision; rewards 1, 2, 4, 8.
        for t in 0..4 {
            q.push(&mut buf, &[obs(t)], t, (1 << t) as f32, &[obs(t + 1)], t == 3, false);
        }
        // Episode 2: 2 steps, truncated; rewards 1, 1.
        for t in 10..12 {
            q.push(&mut buf, &[obs(t)], t, 1.0, &[obs(t + 1)], false, t == 11);
        }
        let got = drain(&buf);
        let near = |a: f32, b: f32| (a - b).abs() <= 1.0 / 255.0;
        let want = [
            (obs(0), 0, 1.0 + 0.5 * 2.0 + 0.25 * 4.0, obs(3), 0.125), // full 3 steps
            (obs(1), 1, 2.0 + 0.5 * 4.0 + 0.25 * 8.0, obs(4), 0.0),   // reaches the collision
            (obs(2), 2, 4.0 + 0.5 * 8.0, obs(4), 0.0),
            (obs(3), 3, 8.0, obs(4), 0.0),
            (obs(10), 10, 1.0 + 0.5, obs(12), 0.25), // truncated: still bootstraps
            (obs(11), 11, 1.0, obs(12), 0.5),
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!(near(g.0, w.0) && g.1 == w.1 && near(g.3, w.3), "{g:?} vs {w:?}");
            assert!((g.2 - w.2).abs() < 1e-6 && (g.4 - w.4).abs() < 1e-6, "{g:?} vs {w:?}");
        }
    }

    #[test]
    fn one_step_queue_is_the_plain_transition() {
        let mut buf = ReplayBuffer::new(4, 1);
        let mut q = NStepQueue::new(1, 0.9);
        q.push(&mut buf, &[0.1], 2, 3.0, &[0.2], false, false);
        q.push(&mut buf, &[0.2], 4, -10.0, &[0.3], true, false);
        let got = drain(&buf);
        assert_eq!(got.len(), 2);
        assert_eq!((got[0].1, got[0].2, got[0].4), (2, 3.0, 0.9));
        assert_eq!((got[1].1, got[1].2, got[1].4), (4, -10.0, 0.0));
    }

    #[test]
    fn labels_stay_with_their_observation_through_n_step_and_sampling() {
        let mut buf = ReplayBuffer::new(8, 1);
        let mut q = NStepQueue::new(2, 0.9);
        for t in 0..4usize {
            let label = (t % 2 == 0).then_some(9 - t);
            let obs = [t as f32 / 10.0];
            q.push_labelled(&mut buf, &obs, t, label, 1.0, &[0.5], false, t == 3);
        }
        let mut batch = Batch::new(64, 1);
        buf.sample(&mut ChaCha8Rng::seed_from_u64(2), &mut batch);
        for k in 0..64 {
            let t = (batch.obs[k] * 10.0).round() as i64;
            assert_eq!(batch.actions[k], t);
            assert_eq!(batch.labels[k], if t % 2 == 0 { 9 - t } else { NO_LABEL }, "row {t}");
        }
    }

    #[test]
    fn prioritised_draws_follow_td_errors_and_weights_undo_the_bias() {
        // Four transitions told apart by their reward; after one update their TD errors are
        // 0, 1, 3 and 6, so with alpha 1 and epsilon 1 the priorities are 1, 2, 4 and 7.
        let mut buf = ReplayBuffer::prioritized(4, 1, 1.0, 1.0);
        for t in 0..4 {
            buf.push(&[0.5], t, t as f32, &[0.5], 0.9);
        }
        let mut batch = Batch::new(4, 1);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        // New transitions share the largest priority so far: every slot is equally likely.
        buf.sample_prioritized_into(&mut rng, &mut batch, 0..4, 1.0);
        assert_eq!(batch.prioritized_rows, 0..4);
        assert!(batch.weights.iter().all(|&w| (w - 1.0).abs() < 1e-6), "{:?}", batch.weights);
        let errors = [0.0, 1.0, -3.0, 6.0];
        batch.slots = vec![0, 1, 2, 3];
        batch.td_errors = errors.to_vec();
        buf.update_priorities(&batch);

        let mut counts = [0usize; 4];
        let mut weight_of = [0.0f32; 4];
        let mut big = Batch::new(64, 1);
        for _ in 0..1000 {
            buf.sample_prioritized_into(&mut rng, &mut big, 8..64, 0.5);
            assert_eq!(big.prioritized_rows, 8..64);
            for k in 8..64 {
                let t = big.rewards[k] as usize;
                assert_eq!(big.slots[k], t, "the row's slot is where it came from");
                counts[t] += 1;
                weight_of[t] = big.weights[k];
            }
        }
        let n = counts.iter().sum::<usize>() as f32;
        for (t, want) in [1.0f32, 2.0, 4.0, 7.0].iter().map(|p| p / 14.0).enumerate() {
            let got = counts[t] as f32 / n;
            assert!((got - want).abs() < 0.01, "slot {t}: drawn {got}, P = {want}");
        }
        // w ∝ (N·P)^−β, the largest (slot 0's, the least likely) being 1.
        for (t, p) in [1.0f32, 2.0, 4.0, 7.0].into_iter().enumerate() {
            let want = (p / 1.0f32).powf(-0.5);
            assert!((weight_of[t] - want).abs() < 1e-5, "slot {t}: {} vs {want}", weight_of[t]);
        }
        // A new transition goes in at the largest priority seen (6 + 1), overwriting slot 0.
        buf.push(&[0.5], 9, 9.0, &[0.5], 0.9);
        let p = buf.priorities.as_ref().unwrap();
        assert_eq!(p.tree.priority(0), 7.0);
        // Uniform sampling leaves no prioritised rows behind and weighs every row 1.
        buf.sample(&mut rng, &mut big);
        assert!(big.prioritized_rows.is_empty() && big.weights.iter().all(|&w| w == 1.0));
    }

    #[test]
    fn a_non_finite_td_error_keeps_the_tree_usable() {
        let mut buf = ReplayBuffer::prioritized(2, 1, 0.6, 0.01);
        buf.push(&[0.1], 0, 0.0, &[0.1], 0.9);
        buf.push(&[0.2], 1, 1.0, &[0.2], 0.9);
        let mut batch = Batch::new(2, 1);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        buf.sample_prioritized_into(&mut rng, &mut batch, 0..2, 0.4);
        batch.td_errors = vec![f32::NAN, f32::INFINITY];
        buf.update_priorities(&batch);
        let tree = &buf.priorities.as_ref().unwrap().tree;
        assert!(tree.total().is_finite() && tree.total() > 0.0);
        buf.sample_prioritized_into(&mut rng, &mut batch, 0..2, 0.4);
        assert!(batch.weights.iter().all(|w| w.is_finite() && *w > 0.0));
    }
}
