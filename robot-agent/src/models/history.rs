//! The paper's response-threshold models: History1 (eq. 2, the share of each colour in the
//! task queue), History2 (eq. 3, the average of the last N History1 estimates) and NoQueue
//! (eq. 2 on the current shot alone), each scored by eq. (1) against the robot's thresholds.

use super::queue::{ColorQueue, CountRing};
use super::{respond, Estimate, ModelSetup, Shot, TaskModel};
use swarmlab_protocol::readings::{QueueFill, ShotPush};
use swarmlab_protocol::seed::SimRng;
use swarmlab_protocol::{Color, ControllerState};

/// Eq. (2): `S_j = count_j / N` over a queue of the last N puck colours seen. The divisor is
/// the capacity N even while the queue is still filling, as the equation is written
/// ([`QueueFill::Zeros`]), or the entries held ([`QueueFill::Held`]).
#[derive(Debug, Clone)]
pub struct History1 {
    pub(crate) queue: ColorQueue,
    pub(crate) estimate: Estimate,
    push: ShotPush,
    fill: QueueFill,
}

impl History1 {
    /// A model with an empty queue of capacity `queue_len` (at least 1), the paper's
    /// default readings.
    pub fn new(queue_len: usize) -> History1 {
        History1::with(queue_len, ShotPush::default(), QueueFill::default())
    }

    /// A model with an empty queue of capacity `queue_len` (at least 1), pushing what `push`
    /// says at each shot and reading the queue as `fill` says.
    pub fn with(queue_len: usize, push: ShotPush, fill: QueueFill) -> History1 {
        History1 {
            queue: ColorQueue::new(queue_len),
            estimate: Estimate::default(),
            push,
            fill,
        }
    }

    /// The task queue.
    pub fn queue(&self) -> &ColorQueue {
        &self.queue
    }
}

impl TaskModel for History1 {
    fn build(setup: &ModelSetup<'_>) -> History1 {
        let r = setup.readings;
        History1::with(setup.queue_len, r.shot_push, r.queue_fill)
    }

    fn export(&self, out: &mut ControllerState) -> bool {
        self.queue.export().map(|q| out.queue = q).is_some()
    }

    fn import(&mut self, s: &ControllerState) {
        self.queue.import(&s.queue);
        self.estimate = Estimate::of_state(s);
    }

    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: &mut [f64; 2],
        _rng: &mut SimRng,
    ) -> Color {
        self.queue.push_pucks(shot.pucks, self.push);
        let shares = match self.fill {
            QueueFill::Zeros => Color::ALL.map(|c| self.queue.share_of_capacity(c)),
            QueueFill::Held => Color::ALL.map(|c| self.queue.share_of_len(c).unwrap_or(0.0)),
        };
        let (scores, choice) = respond(shares, *thresholds, current);
        self.estimate = Estimate { shares, scores };
        choice
    }

    fn estimate(&self) -> Estimate {
        self.estimate
    }
}

/// Eq. (3): `S2_j = (1/N) Σ_{k=0}^{N−1} S_j(t−k)`, the History1 estimate averaged over the
/// last N shots; shots not yet taken count as zero ([`QueueFill::Zeros`]). Each S(t−k) is
/// kept as the queue's counts after shot t−k, so the sum is exact: `S2_j = Σ_k
/// count_j(t−k) / N²`. With [`QueueFill::Held`] each S(t−k) is over what the queue held
/// then, and the average over the shots taken (at most N).
#[derive(Debug, Clone)]
pub struct History2 {
    pub(crate) queue: ColorQueue,
    pub(crate) past: CountRing,
    pub(crate) estimate: Estimate,
    push: ShotPush,
    fill: QueueFill,
}

impl History2 {
    /// A model with an empty queue and an empty estimate ring, both of capacity `queue_len`
    /// (at least 1), the paper's default readings.
    pub fn new(queue_len: usize) -> History2 {
        History2::with(queue_len, ShotPush::default(), QueueFill::default())
    }

    /// As [`History2::new`], pushing what `push` says and reading as `fill` says.
    pub fn with(queue_len: usize, push: ShotPush, fill: QueueFill) -> History2 {
        let queue = ColorQueue::new(queue_len);
        let past = CountRing::new(queue.capacity());
        History2 {
            queue,
            past,
            estimate: Estimate::default(),
            push,
            fill,
        }
    }
}

impl TaskModel for History2 {
    fn build(setup: &ModelSetup<'_>) -> History2 {
        let r = setup.readings;
        History2::with(setup.queue_len, r.shot_push, r.queue_fill)
    }

    fn export(&self, out: &mut ControllerState) -> bool {
        match self.queue.export() {
            Some(q) => {
                out.queue = q;
                self.past.export(&mut out.past, &mut out.past_len)
            }
            None => false,
        }
    }

    fn import(&mut self, s: &ControllerState) {
        self.queue.import(&s.queue);
        let n = (s.past_len as usize).min(s.past.len());
        self.past.import(&s.past[..n]);
        self.estimate = Estimate::of_state(s);
    }

    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: &mut [f64; 2],
        _rng: &mut SimRng,
    ) -> Color {
        self.queue.push_pucks(shot.pucks, self.push);
        self.past.push(self.queue.counts());
        let shares = match self.fill {
            QueueFill::Zeros => {
                let n = self.queue.capacity() as f64;
                let sum = self.past.sum();
                [sum[0] as f64 / (n * n), sum[1] as f64 / (n * n)]
            }
            QueueFill::Held => self.past.mean_share_of_held(),
        };
        let (scores, choice) = respond(shares, *thresholds, current);
        self.estimate = Estimate { shares, scores };
        choice
    }

    fn estimate(&self) -> Estimate {
        self.estimate
    }
}

/// History1 without memory: `S_j` is the share of colour j among this shot's pucks (with
/// [`ShotPush::Closest`], the closest puck's colour alone). A shot that saw no puck gives no
/// stimulus: the colour stays and the estimate reads zero.
#[derive(Debug, Clone, Default)]
pub struct NoQueue {
    pub(crate) estimate: Estimate,
    push: ShotPush,
}

impl NoQueue {
    /// The model (it has no state but its last estimate), the paper's default readings.
    pub fn new() -> NoQueue {
        NoQueue::default()
    }

    /// The model, taking from each shot what `push` says.
    pub fn with(push: ShotPush) -> NoQueue {
        NoQueue {
            estimate: Estimate::default(),
            push,
        }
    }
}

impl TaskModel for NoQueue {
    fn build(setup: &ModelSetup<'_>) -> NoQueue {
        NoQueue::with(setup.readings.shot_push)
    }

    fn export(&self, _out: &mut ControllerState) -> bool {
        true
    }

    fn import(&mut self, s: &ControllerState) {
        self.estimate = Estimate::of_state(s);
    }

    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: &mut [f64; 2],
        _rng: &mut SimRng,
    ) -> Color {
        let mut counts = [0u32; 2];
        let seen = match self.push {
            ShotPush::All => shot.pucks,
            ShotPush::Closest => &shot.pucks[..shot.pucks.len().min(1)],
        };
        for p in seen {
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
        let (scores, choice) = respond(shares, *thresholds, current);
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
    use swarmlab_protocol::seed::robot_stream;
    use swarmlab_protocol::Color::{Green as G, Red as R};

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
    }

    fn shoot(m: &mut impl TaskModel, seen: &[Color], current: Color, mut theta: [f64; 2]) -> Color {
        let ps = pucks(seen);
        let shot = Shot {
            pucks: &ps,
            robots: &[],
        };
        m.on_shot(&shot, current, &mut theta, &mut robot_stream(0, 0))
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
    fn history1_held_divides_by_what_the_queue_holds() {
        let mut m = History1::with(4, ShotPush::All, QueueFill::Held);
        // One R in a queue of four: S = [1, 0] over the one entry held (zeros: [1/4, 0]).
        assert_eq!(shoot(&mut m, &[R], G, [0.9, 0.1]), R);
        assert!(close(m.estimate().shares, [1.0, 0.0]));
        assert!(close(m.estimate().scores, [1.0 / 0.9, 0.0]));
        // Zeros reads the same queue as [1/4, 0]: a smaller stimulus, the same choice here.
        let mut z = History1::with(4, ShotPush::All, QueueFill::Zeros);
        shoot(&mut z, &[R], G, [0.9, 0.1]);
        assert!(close(z.estimate().shares, [0.25, 0.0]));
        // An empty queue still gives no stimulus.
        let mut e = History1::with(4, ShotPush::All, QueueFill::Held);
        assert_eq!(shoot(&mut e, &[], G, [0.1, 0.9]), G);
        assert_eq!(e.estimate().shares, [0.0, 0.0]);
    }

    #[test]
    fn history2_held_averages_over_the_shots_taken() {
        let theta = [0.3, 0.7];
        let mut m = History2::with(4, ShotPush::All, QueueFill::Held);
        // Shot 1: queue [R R], S1 = [1, 0]; one shot taken: S2 = [1, 0].
        assert_eq!(shoot(&mut m, &[R, R], G, theta), R);
        assert!(close(m.estimate().shares, [1.0, 0.0]));
        // Shot 2: queue [R R G G], S1 = [0.5, 0.5]; S2 = ([1, 0] + [0.5, 0.5]) / 2.
        assert_eq!(shoot(&mut m, &[G, G], R, theta), R);
        assert!(close(m.estimate().shares, [0.75, 0.25]));
        // Shot 3: queue [G G G G] (two R evicted), S1 = [0, 1]; S2 = [1.5, 1.5] / 3 = 0.5 each;
        // P = [0.5/0.3, 0.5/0.7] → red stays.
        assert_eq!(shoot(&mut m, &[G, G], R, theta), R);
        assert!(close(m.estimate().shares, [0.5, 0.5]));
    }

    #[test]
    fn closest_push_stores_one_colour_a_shot() {
        let mut m = History1::with(4, ShotPush::Closest, QueueFill::Zeros);
        // Closest first: G is closest; only it is stored.
        assert_eq!(shoot(&mut m, &[G, R, R, R], R, [0.5, 0.5]), G);
        assert_eq!(m.queue().counts(), [0, 1]);
        let mut h2 = History2::with(4, ShotPush::Closest, QueueFill::Zeros);
        shoot(&mut h2, &[R, G, G], G, [0.5, 0.5]);
        assert!(close(h2.estimate().shares, [1.0 / 16.0, 0.0]));
        let mut nq = NoQueue::with(ShotPush::Closest);
        // All pucks: S = [3/4, 1/4] → red; closest only: S = [0, 1] → green.
        assert_eq!(shoot(&mut nq, &[G, R, R, R], R, [0.5, 0.5]), G);
        assert!(close(nq.estimate().shares, [0.0, 1.0]));
        let mut all = NoQueue::with(ShotPush::All);
        assert_eq!(shoot(&mut all, &[G, R, R, R], G, [0.5, 0.5]), R);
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
