//! The paper's response-threshold models: History1 (eq. 2, the share of each colour in the
//! task queue), History2 (eq. 3, the average of the last N History1 estimates) and NoQueue
//! (eq. 2 on the current shot alone), each scored by eq. (1) against the robot's thresholds.

use super::queue::{ColorQueue, CountRing};
use super::{respond, Estimate, Shot, TaskModel};
use swarmlab_services::seed::SimRng;
use swarmlab_services::Color;

/// Eq. (2): `S_j = count_j / N` over a queue of the last N puck colours seen. The divisor is
/// the capacity N even while the queue is still filling, as the equation is written.
#[derive(Debug, Clone)]
pub struct History1 {
    pub(crate) queue: ColorQueue,
    pub(crate) estimate: Estimate,
}

impl History1 {
    /// A model with an empty queue of capacity `queue_len` (at least 1).
    pub fn new(queue_len: usize) -> History1 {
        History1 {
            queue: ColorQueue::new(queue_len),
            estimate: Estimate::default(),
        }
    }

    /// The task queue.
    pub fn queue(&self) -> &ColorQueue {
        &self.queue
    }
}

impl TaskModel for History1 {
    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: [f64; 2],
        _rng: &mut SimRng,
    ) -> Color {
        self.queue.push_pucks(shot.pucks);
        let shares = Color::ALL.map(|c| self.queue.share_of_capacity(c));
        let (scores, choice) = respond(shares, thresholds, current);
        self.estimate = Estimate { shares, scores };
        choice
    }

    fn estimate(&self) -> Estimate {
        self.estimate
    }
}

/// Eq. (3): `S2_j = (1/N) Σ_{k=0}^{N−1} S_j(t−k)`, the History1 estimate averaged over the
/// last N shots; shots not yet taken count as zero. Each S(t−k) is kept as the queue's counts
/// after shot t−k, so the sum is exact: `S2_j = Σ_k count_j(t−k) / N²`.
#[derive(Debug, Clone)]
pub struct History2 {
    pub(crate) queue: ColorQueue,
    pub(crate) past: CountRing,
    pub(crate) estimate: Estimate,
}

impl History2 {
    /// A model with an empty queue and an empty estimate ring, both of capacity `queue_len`
    /// (at least 1).
    pub fn new(queue_len: usize) -> History2 {
        let queue = ColorQueue::new(queue_len);
        let past = CountRing::new(queue.capacity());
        History2 {
            queue,
            past,
            estimate: Estimate::default(),
        }
    }
}

impl TaskModel for History2 {
    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: [f64; 2],
        _rng: &mut SimRng,
    ) -> Color {
        self.queue.push_pucks(shot.pucks);
        self.past.push(self.queue.counts());
        let n = self.queue.capacity() as f64;
        let sum = self.past.sum();
        let shares = [sum[0] as f64 / (n * n), sum[1] as f64 / (n * n)];
        let (scores, choice) = respond(shares, thresholds, current);
        self.estimate = Estimate { shares, scores };
        choice
    }

    fn estimate(&self) -> Estimate {
        self.estimate
    }
}

/// History1 without memory: `S_j` is the share of colour j among this shot's pucks. A shot
/// that saw no puck gives no stimulus: the colour stays and the estimate reads zero.
#[derive(Debug, Clone, Default)]
pub struct NoQueue {
    pub(crate) estimate: Estimate,
}

impl NoQueue {
    /// The model (it has no state but its last estimate).
    pub fn new() -> NoQueue {
        NoQueue::default()
    }
}

impl TaskModel for NoQueue {
    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: [f64; 2],
        _rng: &mut SimRng,
    ) -> Color {
        let mut counts = [0u32; 2];
        for p in shot.pucks {
            if let Some(c) = Color::from_wire(p.color) {
                counts[c.index()] += 1;
            }
        }
        let total = counts[0] + counts[1];
        if total == 0 {
            self.estimate = Estimate::default();
            return current;
        }
        let shares = counts.map(|k| k as f64 / total as f64);
        let (scores, choice) = respond(shares, thresholds, current);
        self.estimate = Estimate { shares, scores };
        choice
    }

    fn estimate(&self) -> Estimate {
        self.estimate
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::pucks;
    use super::*;
    use swarmlab_services::seed::robot_stream;
    use swarmlab_services::Color::{Green as G, Red as R};

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
    }

    fn shoot(m: &mut impl TaskModel, seen: &[Color], current: Color, theta: [f64; 2]) -> Color {
        let ps = pucks(seen);
        let shot = Shot {
            pucks: &ps,
            robots: &[],
        };
        m.on_shot(&shot, current, theta, &mut robot_stream(0, 0))
    }

    #[test]
    fn history1_queue_rggg_with_low_red_threshold_picks_red() {
        let mut m = History1::new(4);
        // One shot of four pucks fills the queue: one red, three green.
        let c = shoot(&mut m, &[G, G, R, G], G, [0.2, 0.8]);
        let e = m.estimate();
        // S = [1/4, 3/4]; P = [0.25/0.2, 0.75/0.8] = [1.25, 0.9375].
        assert!(close(e.shares, [0.25, 0.75]));
        assert!(close(e.scores, [1.25, 0.9375]));
        assert_eq!(c, R);
        // The same queue with even thresholds: P = [0.5, 1.5] → green.
        let mut m = History1::new(4);
        assert_eq!(shoot(&mut m, &[G, G, R, G], R, [0.5, 0.5]), G);
    }

    #[test]
    fn history1_divides_by_n_while_filling() {
        let mut m = History1::new(4);
        let c = shoot(&mut m, &[R], G, [0.5, 0.5]);
        // S = [1/4, 0] (not [1, 0]); P = [0.5, 0].
        assert!(close(m.estimate().shares, [0.25, 0.0]));
        assert!(close(m.estimate().scores, [0.5, 0.0]));
        assert_eq!(c, R);
        assert_eq!(m.queue().len(), 1);
    }

    #[test]
    fn history1_empty_queue_keeps_the_colour() {
        let mut m = History1::new(4);
        assert_eq!(shoot(&mut m, &[], G, [0.1, 0.9]), G);
        assert_eq!(shoot(&mut m, &[], R, [0.9, 0.1]), R);
        assert_eq!(m.estimate(), Estimate::default());
    }

    #[test]
    fn history1_forgets_beyond_n() {
        let mut m = History1::new(4);
        shoot(&mut m, &[R, R, R, R], R, [0.5, 0.5]);
        // Two greens evict two reds: queue [R, R, G, G] → S = [0.5, 0.5], a tie: keep.
        assert_eq!(shoot(&mut m, &[G, G], R, [0.5, 0.5]), R);
        assert!(close(m.estimate().shares, [0.5, 0.5]));
        // One more green: [R, G, G, G] → green.
        assert_eq!(shoot(&mut m, &[G], R, [0.5, 0.5]), G);
    }

    #[test]
    fn history2_averages_the_last_n_estimates_missing_ones_zero() {
        let theta = [0.3, 0.7];
        let mut m = History2::new(4);
        // Shot 1 sees R R: queue [R R], S(1) = [2/4, 0].
        // S2 = (1/4)·[0.5, 0] = [0.125, 0]; P = [0.41666.., 0] → red.
        assert_eq!(shoot(&mut m, &[R, R], G, theta), R);
        assert!(close(m.estimate().shares, [0.125, 0.0]));
        assert!(close(m.estimate().scores, [0.125 / 0.3, 0.0]));
        // Shot 2 sees R: queue [R R R], S(2) = [0.75, 0].
        // S2 = (1/4)·([0.5, 0] + [0.75, 0]) = [0.3125, 0].
        assert_eq!(shoot(&mut m, &[R], R, theta), R);
        assert!(close(m.estimate().shares, [0.3125, 0.0]));
        // Shot 3 sees G G G G: queue [G G G G], S(3) = [0, 1]; History1 alone would say green.
        // S2 = (1/4)·([0.5, 0] + [0.75, 0] + [0, 1] + 0) = [0.3125, 0.25];
        // P = [1.041666.., 0.357142..] → still red.
        assert_eq!(shoot(&mut m, &[G, G, G, G], R, theta), R);
        assert!(close(m.estimate().shares, [0.3125, 0.25]));
        assert!(close(
            m.estimate().scores,
            [1.041_666_666_666_666_7, 0.357_142_857_142_857_1]
        ));
        let mut h1 = History1::new(4);
        shoot(&mut h1, &[R, R], G, theta);
        shoot(&mut h1, &[R], R, theta);
        assert_eq!(shoot(&mut h1, &[G, G, G, G], R, theta), G);
        // Shot 4 sees G: S(4) = [0, 1]; S2 = (1/4)·[1.25, 2] = [0.3125, 0.5]; P = [1.0417, 0.7143].
        assert_eq!(shoot(&mut m, &[G], R, theta), R);
        assert!(close(m.estimate().shares, [0.3125, 0.5]));
        // Shot 5 sees G: S(1) leaves the window; S2 = (1/4)·([0.75, 0] + 3·[0, 1]) =
        // [0.1875, 0.75]; P = [0.625, 1.0714..] → green.
        assert_eq!(shoot(&mut m, &[G], R, theta), G);
        assert!(close(m.estimate().shares, [0.1875, 0.75]));
        assert!(close(m.estimate().scores, [0.625, 0.75 / 0.7]));
    }

    #[test]
    fn history2_empty_start_keeps_the_colour() {
        let mut m = History2::new(3);
        assert_eq!(shoot(&mut m, &[], G, [0.01, 0.99]), G);
        assert_eq!(m.estimate(), Estimate::default());
    }

    #[test]
    fn noqueue_counts_only_the_current_shot() {
        let theta = [0.5, 0.5];
        let mut m = NoQueue::new();
        // S = [1/3, 2/3] → green.
        assert_eq!(shoot(&mut m, &[R, G, G], R, theta), G);
        assert!(close(m.estimate().shares, [1.0 / 3.0, 2.0 / 3.0]));
        // Only this shot: S = [1, 0] → red (a queue would hold R G G R: a tie).
        assert_eq!(shoot(&mut m, &[R], G, theta), R);
        assert!(close(m.estimate().shares, [1.0, 0.0]));
        assert!(close(m.estimate().scores, [2.0, 0.0]));
        // Thresholds still weigh: S = [0.25, 0.75], θ = [0.2, 0.8] → P = [1.25, 0.9375] → red.
        assert_eq!(shoot(&mut m, &[G, R, G, G], G, [0.2, 0.8]), R);
    }

    #[test]
    fn noqueue_empty_shot_keeps_the_colour() {
        let mut m = NoQueue::new();
        shoot(&mut m, &[R, R], G, [0.5, 0.5]);
        assert_eq!(shoot(&mut m, &[], G, [0.9, 0.1]), G);
        assert_eq!(shoot(&mut m, &[], R, [0.1, 0.9]), R);
        assert_eq!(m.estimate(), Estimate::default());
    }
}
