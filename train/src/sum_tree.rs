//! A sum tree: priorities of a fixed number of slots, with the total and "which slot holds the
//! mass at `m`" in O(log n). Prioritised replay (Schaul et al. 2016) samples transitions with it.

/// Non-negative priorities of `len` slots; slot `i` is drawn with chance `priority(i) / total()`.
#[derive(Debug, Clone)]
pub struct SumTree {
    /// Leaves, a power of two ≥ `len`.
    leaves: usize,
    len: usize,
    /// `nodes[1]` is the root, node `k`'s children are `2k` and `2k + 1`, leaf `i` is
    /// `nodes[leaves + i]`. f64: the sums of 200,000 f32-sized priorities keep their precision.
    nodes: Vec<f64>,
}

impl SumTree {
    /// `len` slots, every priority 0.
    pub fn new(len: usize) -> Self {
        assert!(len > 0, "a sum tree needs a slot");
        let leaves = len.next_power_of_two();
        Self { leaves, len, nodes: vec![0.0; 2 * leaves] }
    }

    /// The sum of every priority.
    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    /// Slot `i`'s priority.
    pub fn priority(&self, i: usize) -> f64 {
        self.nodes[self.leaves + i]
    }

    /// Sets slot `i`'s priority (finite, ≥ 0) and the sums above it.
    pub fn set(&mut self, i: usize, priority: f64) {
        assert!(i < self.len, "slot {i} of {}", self.len);
        assert!(priority.is_finite() && priority >= 0.0, "priority {priority}");
        let mut k = self.leaves + i;
        self.nodes[k] = priority;
        while k > 1 {
            k /= 2;
            self.nodes[k] = self.nodes[2 * k] + self.nodes[2 * k + 1];
        }
    }

    /// The slot in which cumulative mass `mass` (in `[0, total())`) falls, walking down from the
    /// root. Only slots of positive priority are returned (rounding at the top end goes to the
    /// last positive one).
    pub fn find(&self, mass: f64) -> usize {
        assert!(self.total() > 0.0, "cannot draw from an empty sum tree");
        let mut mass = mass.clamp(0.0, self.total());
        let mut k = 1;
        while k < self.leaves {
            let left = self.nodes[2 * k];
            // `left > 0`: a mass equal to the left sum belongs to the right, unless the right is
            // empty (rounding): then stay left.
            if mass < left || self.nodes[2 * k + 1] <= 0.0 {
                k *= 2;
            } else {
                mass -= left;
                k = 2 * k + 1;
            }
        }
        k - self.leaves
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn sums_follow_every_set_and_find_walks_the_cumulative_mass() {
        let mut tree = SumTree::new(5);
        for (i, p) in [1.0, 0.0, 2.0, 3.0, 4.0].into_iter().enumerate() {
            tree.set(i, p);
        }
        assert_eq!(tree.total(), 10.0);
        // Cumulative: slot 0 [0, 1), slot 2 [1, 3), slot 3 [3, 6), slot 4 [6, 10).
        let cases = [(0.0, 0), (0.99, 0), (1.0, 2), (2.9, 2), (3.0, 3), (6.0, 4), (9.99, 4)];
        for (mass, slot) in cases {
            assert_eq!(tree.find(mass), slot, "mass {mass}");
        }
        assert_eq!(tree.find(10.0), 4, "the top end rounds to the last positive slot");
        tree.set(4, 0.5);
        assert_eq!((tree.total(), tree.priority(4)), (6.5, 0.5));
        assert_eq!(tree.find(6.4), 4);
    }

    #[test]
    fn draws_come_in_proportion_to_priority() {
        let priorities = [0.5, 3.0, 0.0, 1.5, 5.0, 0.0, 2.0];
        let mut tree = SumTree::new(priorities.len());
        for (i, &p) in priorities.iter().enumerate() {
            tree.set(i, p);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut counts = [0usize; 7];
        let draws = 120_000;
        for _ in 0..draws {
            counts[tree.find(rng.random::<f64>() * tree.total())] += 1;
        }
        for (i, &p) in priorities.iter().enumerate() {
            let want = p / 12.0;
            let got = counts[i] as f64 / draws as f64;
            assert!((got - want).abs() < 0.005, "slot {i}: {got} drawn, {want} expected");
        }
    }
}
