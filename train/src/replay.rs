//! A uniform replay buffer of transitions, observations stored as bytes.
//!
//! Observations are normalised depths in (0, 1]; stored as `round(255·x)` they take a quarter of
//! the memory (100k transitions ≈ 600 MB instead of 2.4 GB) at a resolution of 4 cm over the
//! camera's 10 m range, which the network does not notice. Sampling decodes into buffers owned by
//! the caller, so the training loop allocates nothing per update.

use rand::RngExt;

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
    /// `[size]` rewards.
    pub rewards: Vec<f32>,
    /// `[size]` 1.0 where the episode terminated (collision) at this transition, else 0.0.
    /// Truncation at the step limit is not termination: the target still bootstraps.
    pub terminated: Vec<f32>,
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
            terminated: vec![0.0; size],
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
    rewards: Vec<f32>,
    terminated: Vec<bool>,
}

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
            rewards: vec![0.0; capacity],
            terminated: vec![false; capacity],
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no transition has been stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores one transition, overwriting the oldest when full.
    pub fn push(
        &mut self,
        obs: &[f32],
        action: usize,
        reward: f32,
        next_obs: &[f32],
        terminated: bool,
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
        self.rewards[i] = reward;
        self.terminated[i] = terminated;
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Fills `batch` with `batch.size` transitions drawn uniformly with replacement.
    pub fn sample(&self, rng: &mut impl rand::Rng, batch: &mut Batch) {
        assert!(!self.is_empty(), "cannot sample an empty replay buffer");
        let n = self.obs_len;
        for k in 0..batch.size {
            let i = rng.random_range(0..self.len);
            for (dst, &b) in
                batch.obs[k * n..(k + 1) * n].iter_mut().zip(&self.obs[i * n..(i + 1) * n])
            {
                *dst = decode(b);
            }
            let src = &self.next_obs[i * n..(i + 1) * n];
            for (dst, &b) in batch.next_obs[k * n..(k + 1) * n].iter_mut().zip(src) {
                *dst = decode(b);
            }
            batch.actions[k] = self.actions[i] as i64;
            batch.rewards[k] = self.rewards[i];
            batch.terminated[k] = if self.terminated[i] { 1.0 } else { 0.0 };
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
            buf.push(&[x, 1.0], t % 10, t as f32, &[x + 0.05, 0.5], t == 4);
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
            assert_eq!(batch.terminated[k], if t == 4.0 { 1.0 } else { 0.0 });
        }
    }
}
