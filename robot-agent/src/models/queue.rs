//! The task queue: a fixed-capacity ring of observed colours with running counts, and the
//! ring of per-shot count vectors that History2 (eq. 3) averages. Both allocate once.

use swarmlab_protocol::readings::ShotPush;
use swarmlab_protocol::state::{QueueState, RESUME_QUEUE_MAX};
use swarmlab_protocol::{Color, PuckSighting, RobotSighting};

/// A fixed-capacity ring of colours; pushing into a full queue evicts the oldest entry.
#[derive(Debug, Clone)]
pub struct ColorQueue {
    slots: Vec<Color>,
    /// Index of the oldest entry.
    head: usize,
    len: usize,
    counts: [u32; 2],
}

impl ColorQueue {
    /// An empty queue holding at most `capacity` colours (at least 1).
    pub fn new(capacity: usize) -> ColorQueue {
        let capacity = capacity.max(1);
        ColorQueue {
            slots: vec![Color::Red; capacity],
            head: 0,
            len: 0,
            counts: [0; 2],
        }
    }

    /// The capacity N.
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Number of colours held now (at most N).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing was pushed yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends `c` as the newest entry, evicting the oldest when full.
    pub fn push(&mut self, c: Color) {
        let cap = self.slots.len();
        if self.len == cap {
            let old = self.slots[self.head];
            self.counts[old.index()] -= 1;
            self.slots[self.head] = c;
            self.head = (self.head + 1) % cap;
        } else {
            self.slots[(self.head + self.len) % cap] = c;
            self.len += 1;
        }
        self.counts[c.index()] += 1;
    }

    /// The `i`-th entry, oldest first.
    pub fn get(&self, i: usize) -> Option<Color> {
        (i < self.len).then(|| self.slots[(self.head + i) % self.slots.len()])
    }

    /// Entries of each colour `[red, green]`.
    pub fn counts(&self) -> [u32; 2] {
        self.counts
    }

    /// Entries of colour `c`.
    pub fn count(&self, c: Color) -> u32 {
        self.counts[c.index()]
    }

    /// Eq. (2): the share of colour `c` over the capacity N, even while the queue fills.
    pub fn share_of_capacity(&self, c: Color) -> f64 {
        self.count(c) as f64 / self.capacity() as f64
    }

    /// The share of colour `c` over the entries held now; `None` when empty.
    pub fn share_of_len(&self, c: Color) -> Option<f64> {
        (self.len > 0).then(|| self.count(c) as f64 / self.len as f64)
    }

    /// The queue in fixed-size form; `None` when its capacity exceeds what a state holds.
    pub fn export(&self) -> Option<QueueState> {
        if self.capacity() > RESUME_QUEUE_MAX {
            return None;
        }
        let mut bits = 0u64;
        for i in 0..self.len {
            if self.get(i) == Some(Color::Green) {
                bits |= 1 << i;
            }
        }
        Some(QueueState {
            bits,
            len: self.len as u32,
            pad: 0,
        })
    }

    /// Refills the queue from its fixed-size form (entries beyond the capacity are dropped).
    pub fn import(&mut self, q: &QueueState) {
        self.head = 0;
        self.len = 0;
        self.counts = [0; 2];
        let n = (q.len as usize).min(RESUME_QUEUE_MAX);
        for i in 0..n {
            let c = if q.bits >> i & 1 == 1 {
                Color::Green
            } else {
                Color::Red
            };
            self.push(c);
        }
    }

    /// Pushes what a shot saw of the pucks: with [`ShotPush::All`] the colour of every
    /// sighted puck, farthest first, so the closest ends newest; with [`ShotPush::Closest`]
    /// only the closest one's. `pucks` is closest first, as in a frame. Sightings with an
    /// unknown colour byte are skipped.
    pub fn push_pucks(&mut self, pucks: &[PuckSighting], push: ShotPush) {
        let seen = match push {
            ShotPush::All => pucks,
            ShotPush::Closest => &pucks[..pucks.len().min(1)],
        };
        for p in seen.iter().rev() {
            if let Some(c) = Color::from_wire(p.color) {
                self.push(c);
            }
        }
    }

    /// Pushes what a shot saw of the robots, as [`ColorQueue::push_pucks`] does for pucks.
    pub fn push_robots(&mut self, robots: &[RobotSighting], push: ShotPush) {
        let seen = match push {
            ShotPush::All => robots,
            ShotPush::Closest => &robots[..robots.len().min(1)],
        };
        for r in seen.iter().rev() {
            if let Some(c) = Color::from_wire(r.color) {
                self.push(c);
            }
        }
    }
}

/// A fixed-capacity ring of per-colour count vectors with their exact running sum: the last
/// N History1 estimates S(t−k), each kept as its counts (S = counts / N).
#[derive(Debug, Clone)]
pub struct CountRing {
    slots: Vec<[u32; 2]>,
    next: usize,
    len: usize,
    sum: [u64; 2],
}

impl CountRing {
    /// An empty ring of `capacity` vectors (at least 1).
    pub fn new(capacity: usize) -> CountRing {
        let capacity = capacity.max(1);
        CountRing {
            slots: vec![[0; 2]; capacity],
            next: 0,
            len: 0,
            sum: [0; 2],
        }
    }

    /// Number of vectors held now.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing was pushed yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends `v` as the newest vector, evicting the oldest when full.
    pub fn push(&mut self, v: [u32; 2]) {
        let cap = self.slots.len();
        if self.len == cap {
            let old = self.slots[self.next];
            for (sum, k) in self.sum.iter_mut().zip(old) {
                *sum -= k as u64;
            }
        } else {
            self.len += 1;
        }
        self.slots[self.next] = v;
        self.next = (self.next + 1) % cap;
        for (sum, k) in self.sum.iter_mut().zip(v) {
            *sum += k as u64;
        }
    }

    /// Sum of the held vectors, per colour; missing (never pushed) vectors count as zero.
    pub fn sum(&self) -> [u64; 2] {
        self.sum
    }

    /// The mean, over the held vectors, of each one's shares over its own total (a vector of
    /// an empty queue counts as no share of either colour); zeros when none is held.
    pub fn mean_share_of_held(&self) -> [f64; 2] {
        if self.len == 0 {
            return [0.0; 2];
        }
        let cap = self.slots.len();
        let oldest = (self.next + cap - self.len) % cap;
        let mut sum = [0.0; 2];
        for i in 0..self.len {
            let v = self.slots[(oldest + i) % cap];
            let total = v[0] + v[1];
            if total > 0 {
                sum[0] += v[0] as f64 / total as f64;
                sum[1] += v[1] as f64 / total as f64;
            }
        }
        sum.map(|x| x / self.len as f64)
    }

    /// Writes the held vectors, oldest first, into `out`; `false` when they do not fit
    /// (capacity above the state's limit, or a count above 255).
    pub fn export(&self, out: &mut [[u8; 2]; RESUME_QUEUE_MAX], len: &mut u32) -> bool {
        let cap = self.slots.len();
        if cap > RESUME_QUEUE_MAX {
            return false;
        }
        let oldest = (self.next + cap - self.len) % cap;
        for (i, slot) in out.iter_mut().take(self.len).enumerate() {
            let v = self.slots[(oldest + i) % cap];
            if v[0] > 255 || v[1] > 255 {
                return false;
            }
            *slot = [v[0] as u8, v[1] as u8];
        }
        *len = self.len as u32;
        true
    }

    /// Refills the ring from vectors oldest first.
    pub fn import(&mut self, vectors: &[[u8; 2]]) {
        self.next = 0;
        self.len = 0;
        self.sum = [0; 2];
        for v in vectors {
            self.push([v[0] as u32, v[1] as u32]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmlab_protocol::Color::{Green as G, Red as R};

    fn sighting(color: Color, distance: f32) -> PuckSighting {
        PuckSighting {
            id: 1,
            distance,
            bearing: 0.0,
            color: color.to_wire(),
            pad: [0; 3],
        }
    }

    fn contents(q: &ColorQueue) -> Vec<Color> {
        (0..q.len()).filter_map(|i| q.get(i)).collect()
    }

    #[test]
    fn evicts_the_oldest_at_capacity_and_keeps_counts() {
        let mut q = ColorQueue::new(3);
        assert!(q.is_empty());
        q.push(R);
        q.push(G);
        assert_eq!(contents(&q), [R, G]);
        assert_eq!(q.counts(), [1, 1]);
        q.push(G);
        q.push(G); // evicts the first R
        assert_eq!(contents(&q), [G, G, G]);
        assert_eq!(q.counts(), [0, 3]);
        q.push(R); // evicts a G
        assert_eq!(contents(&q), [G, G, R]);
        assert_eq!(q.counts(), [1, 2]);
        assert_eq!(q.len(), 3);
        assert_eq!(q.get(3), None);
    }

    #[test]
    fn pucks_are_pushed_farthest_first() {
        let mut q = ColorQueue::new(4);
        // Closest first, as in a frame: R at 0.5 m, G at 1 m, G at 2 m.
        q.push_pucks(
            &[sighting(R, 0.5), sighting(G, 1.0), sighting(G, 2.0)],
            ShotPush::All,
        );
        // Oldest first: the farthest G, the middle G, then the closest R as the newest.
        assert_eq!(contents(&q), [G, G, R]);
        // A second shot of two pucks evicts the oldest entry only.
        q.push_pucks(&[sighting(G, 0.7), sighting(R, 3.0)], ShotPush::All);
        assert_eq!(contents(&q), [G, R, R, G]);
        assert_eq!(q.counts(), [2, 2]);
    }

    #[test]
    fn closest_pushes_the_closest_puck_only() {
        let mut q = ColorQueue::new(4);
        q.push_pucks(
            &[sighting(R, 0.5), sighting(G, 1.0), sighting(G, 2.0)],
            ShotPush::Closest,
        );
        assert_eq!(contents(&q), [R]);
        q.push_pucks(&[], ShotPush::Closest);
        assert_eq!(contents(&q), [R]);
        q.push_pucks(&[sighting(G, 4.0), sighting(R, 4.5)], ShotPush::Closest);
        assert_eq!(contents(&q), [R, G]);
    }

    #[test]
    fn mean_share_of_held_averages_each_estimate_over_its_own_length() {
        let mut r = CountRing::new(3);
        assert_eq!(r.mean_share_of_held(), [0.0, 0.0]);
        r.push([1, 0]); // S = [1, 0]
        r.push([1, 3]); // S = [1/4, 3/4]
        assert_eq!(r.mean_share_of_held(), [0.625, 0.375]);
        r.push([0, 0]); // an empty queue: S = [0, 0]
        assert_eq!(r.mean_share_of_held(), [1.25 / 3.0, 0.75 / 3.0]);
        r.push([2, 2]); // drops [1, 0]
        assert_eq!(r.mean_share_of_held(), [0.75 / 3.0, 1.25 / 3.0]);
    }

    #[test]
    fn unknown_colour_bytes_are_skipped() {
        let mut q = ColorQueue::new(4);
        let mut bad = sighting(R, 1.0);
        bad.color = 7;
        q.push_pucks(&[bad, sighting(G, 2.0)], ShotPush::All);
        assert_eq!(contents(&q), [G]);
    }

    #[test]
    fn shares_over_capacity_and_over_length() {
        let mut q = ColorQueue::new(4);
        assert_eq!(q.share_of_len(R), None);
        assert_eq!(q.share_of_capacity(R), 0.0);
        q.push(R);
        q.push(G);
        assert_eq!(q.share_of_capacity(R), 0.25);
        assert_eq!(q.share_of_len(R), Some(0.5));
    }

    #[test]
    fn capacity_zero_is_one() {
        let mut q = ColorQueue::new(0);
        q.push(R);
        q.push(G);
        assert_eq!(q.capacity(), 1);
        assert_eq!(contents(&q), [G]);
        assert_eq!(CountRing::new(0).slots.len(), 1);
    }

    #[test]
    fn count_ring_sums_the_last_n() {
        let mut r = CountRing::new(3);
        assert!(r.is_empty());
        r.push([1, 0]);
        r.push([1, 2]);
        assert_eq!(r.sum(), [2, 2]);
        r.push([1, 3]);
        assert_eq!(r.sum(), [3, 5]);
        r.push([0, 4]); // drops [1, 0]
        assert_eq!(r.sum(), [2, 9]);
        assert_eq!(r.len(), 3);
    }
}
