//! The ratio model of Jones and Mataric (2003), the baseline the paper compares with: a
//! robot switches towards a colour whose share among the pucks it has seen exceeds its share
//! among the robots it has seen.
//!
//! The paper only cites that model ("simple step and probabilistic transition function using
//! ratio of pucks and foraging robots"); what it leaves open is a scenario reading:
//! - two task queues of capacity N: the colours of the pucks seen and of the robots seen,
//!   each filled at every shot as [`ShotPush`] says (every one in view, farthest first, or
//!   the closest);
//! - the robot's own colour ([`RatioOwn`]): pushed into the robot queue after the robots in
//!   view at every shot (`queue`), counted as one more robot without being stored (`once`:
//!   `r_j = (count_j + [own = j]) / (len + 1)`), or not counted (`none`: the robots seen
//!   only; with none seen yet the model does nothing);
//! - `p_j` is colour j's share in the puck queue and `r_j` its share of robots, each over the
//!   entries held now (not over N); while the puck queue is empty the model does nothing;
//! - the switch ([`RatioRule`]): a robot of colour c whose other colour o has `p_o > r_o`
//!   switches to o with probability `p_o − r_o` (`probabilistic`: one uniform draw, taken
//!   only when the condition holds, so the robot's stream advances only then), or always
//!   (`step`: no draw).
//!
//! Thresholds play no part. The estimate reports `shares = [p_red, p_green]` and
//! `scores = [p_red − r_red, p_green − r_green]`.

use super::queue::ColorQueue;
use super::{Estimate, ModelSetup, Shot, TaskModel};
use rand::Rng;
use swarmlab_protocol::readings::{RatioOwn, RatioRule, ShotPush};
use swarmlab_protocol::seed::SimRng;
use swarmlab_protocol::{Color, ControllerState};

/// The ratio model's two queues, its readings and its last estimate.
#[derive(Debug, Clone)]
pub struct Ratio {
    pub(crate) pucks: ColorQueue,
    pub(crate) robots: ColorQueue,
    pub(crate) estimate: Estimate,
    own: RatioOwn,
    rule: RatioRule,
    push: ShotPush,
}

impl Ratio {
    /// A model with two empty queues of capacity `queue_len` (at least 1), the default
    /// readings.
    pub fn new(queue_len: usize) -> Ratio {
        Ratio::with(
            queue_len,
            RatioOwn::default(),
            RatioRule::default(),
            ShotPush::default(),
        )
    }

    /// A model with two empty queues of capacity `queue_len` (at least 1) and these readings.
    pub fn with(queue_len: usize, own: RatioOwn, rule: RatioRule, push: ShotPush) -> Ratio {
        Ratio {
            pucks: ColorQueue::new(queue_len),
            robots: ColorQueue::new(queue_len),
            estimate: Estimate::default(),
            own,
            rule,
            push,
        }
    }

    /// The queue of puck colours.
    pub fn puck_queue(&self) -> &ColorQueue {
        &self.pucks
    }

    /// The queue of robot colours (own colour included with [`RatioOwn::Queue`]).
    pub fn robot_queue(&self) -> &ColorQueue {
        &self.robots
    }

    /// The robot share `r` of each colour, as [`RatioOwn`] reads the robot queue; `None`
    /// when there is no robot to count.
    fn robot_shares(&self, current: Color) -> Option<[f64; 2]> {
        let counts = self.robots.counts();
        let len = self.robots.len() as f64;
        match self.own {
            RatioOwn::Queue | RatioOwn::None => (len > 0.0).then(|| counts.map(|k| k as f64 / len)),
            RatioOwn::Once => {
                let mut with_self = counts.map(|k| k as f64);
                with_self[current.index()] += 1.0;
                Some(with_self.map(|k| k / (len + 1.0)))
            }
        }
    }
}

impl TaskModel for Ratio {
    fn build(setup: &ModelSetup<'_>) -> Ratio {
        let r = setup.readings;
        Ratio::with(setup.queue_len, r.ratio_own, r.ratio_rule, r.shot_push)
    }

    fn export(&self, out: &mut ControllerState) -> bool {
        match (self.pucks.export(), self.robots.export()) {
            (Some(p), Some(r)) => {
                out.queue = p;
                out.robot_queue = r;
                true
            }
            _ => false,
        }
    }

    fn import(&mut self, s: &ControllerState) {
        self.pucks.import(&s.queue);
        self.robots.import(&s.robot_queue);
        self.estimate = Estimate::of_state(s);
    }

    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        _thresholds: &mut [f64; 2],
        rng: &mut SimRng,
    ) -> Color {
        self.pucks.push_pucks(shot.pucks, self.push);
        self.robots.push_robots(shot.robots, self.push);
        if self.own == RatioOwn::Queue {
            self.robots.push(current);
        }
        let r = match self.robot_shares(current) {
            Some(r) if !self.pucks.is_empty() => r,
            _ => {
                self.estimate = Estimate::default();
                return current;
            }
        };
        let p = Color::ALL.map(|c| self.pucks.share_of_len(c).unwrap_or(0.0));
        let scores = [p[0] - r[0], p[1] - r[1]];
        self.estimate = Estimate { shares: p, scores };
        let other = current.other();
        let excess = scores[other.index()];
        let switch = excess > 0.0
            && match self.rule {
                RatioRule::Probabilistic => rng.random::<f64>() < excess,
                RatioRule::Step => true,
            };
        if switch {
            other
        } else {
            current
        }
    }

    fn estimate(&self) -> Estimate {
        self.estimate
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{pucks, robots};
    use super::*;
    use swarmlab_protocol::seed::robot_stream;
    use swarmlab_protocol::Color::{Green as G, Red as R};

    fn shoot(
        m: &mut Ratio,
        seen_pucks: &[Color],
        seen_robots: &[Color],
        current: Color,
        rng: &mut SimRng,
    ) -> Color {
        let ps = pucks(seen_pucks);
        let rs = robots(seen_robots);
        let shot = Shot {
            pucks: &ps,
            robots: &rs,
        };
        m.on_shot(&shot, current, &mut [0.5, 0.5], rng)
    }

    /// The reading the first tests work by hand: own colour pushed, probabilistic switch.
    fn queue_probabilistic(queue_len: usize) -> Ratio {
        Ratio::with(
            queue_len,
            RatioOwn::Queue,
            RatioRule::Probabilistic,
            ShotPush::All,
        )
    }

    fn untouched(rng: &mut SimRng, seed: u64) -> bool {
        rng.random::<u64>() == robot_stream(seed, 0).random::<u64>()
    }

    #[test]
    fn no_switch_and_no_draw_when_puck_share_does_not_exceed_robot_share() {
        // p_red = 1/2; robots: R seen + own G → r_red = 1/2: p = r.
        let mut rng = robot_stream(3, 0);
        let mut m = queue_probabilistic(20);
        assert_eq!(shoot(&mut m, &[R, G], &[R], G, &mut rng), G);
        assert_eq!(m.estimate().scores, [0.0, 0.0]);
        assert!(untouched(&mut rng, 3));
        // p_red = 1/3 < r_red = 3/4 (R R R seen + own G): green stays green.
        let mut rng = robot_stream(3, 0);
        let mut m = queue_probabilistic(20);
        assert_eq!(shoot(&mut m, &[R, G, G], &[R, R, R], G, &mut rng), G);
        assert!(untouched(&mut rng, 3));
        // A red robot with p_red > r_red has no reason to leave red either.
        let mut rng = robot_stream(3, 0);
        let mut m = queue_probabilistic(20);
        assert_eq!(shoot(&mut m, &[R, R, R], &[G], R, &mut rng), R);
        assert!(untouched(&mut rng, 3));
    }

    #[test]
    fn own_colour_counts_as_one_robot() {
        let mut rng = robot_stream(1, 0);
        let mut m = queue_probabilistic(20);
        // Pucks R R: p_red = 1. Robots: R seen, then own G: r_red = 1/2 (it would be 1 if the
        // robot did not count itself, and the score 0).
        shoot(&mut m, &[R, R], &[R], G, &mut rng);
        assert_eq!(m.robot_queue().len(), 2);
        assert_eq!(m.robot_queue().get(1), Some(G));
        assert_eq!(m.robot_queue().counts(), [1, 1]);
        assert_eq!(m.estimate().shares, [1.0, 0.0]);
        assert_eq!(m.estimate().scores, [0.5, -0.5]);
    }

    #[test]
    fn certain_switch_when_excess_is_one() {
        // A red robot alone sees only green pucks: p_green = 1, r_green = 0 → always green.
        for seed in 0..50 {
            let mut rng = robot_stream(seed, 0);
            let mut m = queue_probabilistic(5);
            assert_eq!(shoot(&mut m, &[G], &[], R, &mut rng), G);
        }
    }

    #[test]
    fn empty_puck_queue_does_nothing() {
        let mut rng = robot_stream(5, 0);
        let mut m = queue_probabilistic(4);
        assert_eq!(shoot(&mut m, &[], &[R, R], G, &mut rng), G);
        assert_eq!(m.estimate(), Estimate::default());
        assert!(untouched(&mut rng, 5));
        // The robots were still recorded.
        assert_eq!(m.robot_queue().counts(), [2, 1]);
    }

    #[test]
    fn shares_are_over_the_current_length() {
        let mut rng = robot_stream(5, 0);
        let mut m = queue_probabilistic(20);
        // p = [1/4, 3/4] over 4 entries, not over N = 20; r = [0, 1] (own G).
        shoot(&mut m, &[R, G, G, G], &[], G, &mut rng);
        assert_eq!(m.estimate().shares, [0.25, 0.75]);
        assert_eq!(m.estimate().scores, [0.25, -0.25]);
    }

    fn with(own: RatioOwn, rule: RatioRule) -> Ratio {
        Ratio::with(20, own, rule, ShotPush::All)
    }

    #[test]
    fn once_counts_the_robot_without_storing_it() {
        let mut rng = robot_stream(1, 0);
        let mut m = with(RatioOwn::Once, RatioRule::Probabilistic);
        // Pucks R R: p_red = 1. Robots seen: R; itself G, counted once: r = [1/2, 1/2].
        shoot(&mut m, &[R, R], &[R], G, &mut rng);
        assert_eq!(m.robot_queue().counts(), [1, 0], "own colour not stored");
        assert_eq!(m.estimate().scores, [0.5, -0.5]);
        // A second shot with no robot in view: r = [1/2, 1/2] again (the queue R, plus
        // itself), where `queue` would now hold R G G: r_red = 1/3.
        shoot(&mut m, &[R], &[], G, &mut rng);
        assert_eq!(m.estimate().scores, [0.5, -0.5]);
        // Alone and seeing nothing yet, it still counts itself: r = its own colour.
        let mut alone = with(RatioOwn::Once, RatioRule::Probabilistic);
        let mut rng = robot_stream(2, 0);
        shoot(&mut alone, &[G, R], &[], G, &mut rng);
        assert_eq!(alone.estimate().scores, [0.5, -0.5]);
    }

    #[test]
    fn none_counts_only_the_robots_seen_and_waits_for_one() {
        let mut rng = robot_stream(4, 0);
        let mut m = with(RatioOwn::None, RatioRule::Probabilistic);
        // No robot seen yet: nothing to compare with, no draw.
        assert_eq!(shoot(&mut m, &[R, R], &[], G, &mut rng), G);
        assert_eq!(m.estimate(), Estimate::default());
        assert!(untouched(&mut rng, 4));
        // Robots seen: G G. p_red = 1 (R R R), r_red = 0: excess 1, a certain switch.
        let mut rng = robot_stream(4, 0);
        assert_eq!(shoot(&mut m, &[R], &[G, G], G, &mut rng), R);
        assert_eq!(m.robot_queue().counts(), [0, 2]);
        assert_eq!(m.estimate().scores, [1.0, -1.0]);
    }

    #[test]
    fn step_switches_on_any_excess_without_a_draw() {
        // p_red = 3/4, r_red = 1/2 (R seen + own G, queue): excess 1/4 → a certain switch.
        for seed in 0..20 {
            let mut rng = robot_stream(seed, 0);
            let mut m = with(RatioOwn::Queue, RatioRule::Step);
            assert_eq!(shoot(&mut m, &[R, R, R, G], &[R], G, &mut rng), R);
            assert!(untouched(&mut rng, seed), "step takes no draw");
        }
        // No excess: no switch.
        let mut rng = robot_stream(1, 0);
        let mut m = with(RatioOwn::Queue, RatioRule::Step);
        assert_eq!(shoot(&mut m, &[R, G], &[R], G, &mut rng), G);
    }

    #[test]
    fn closest_pushes_one_puck_and_one_robot() {
        let mut rng = robot_stream(6, 0);
        let mut m = Ratio::with(20, RatioOwn::None, RatioRule::Step, ShotPush::Closest);
        // Closest puck R, closest robot G: p = [1, 0], r = [0, 1].
        assert_eq!(shoot(&mut m, &[R, G, G], &[G, R, R], G, &mut rng), R);
        assert_eq!(m.puck_queue().counts(), [1, 0]);
        assert_eq!(m.robot_queue().counts(), [0, 1]);
    }

    #[test]
    fn switch_frequency_matches_the_excess() {
        // p_red = 3/4 (R G R R), r_red = 1/4 (R G G seen + own G): switch with probability 1/2.
        let trials = 4000;
        let mut switched = 0;
        for robot in 0..trials {
            let mut rng = robot_stream(11, robot);
            let mut m = queue_probabilistic(20);
            if shoot(&mut m, &[R, G, R, R], &[R, G, G], G, &mut rng) == R {
                switched += 1;
            }
            assert_eq!(m.estimate().scores, [0.5, -0.5]);
        }
        let f = switched as f64 / trials as f64;
        assert!((0.45..=0.55).contains(&f), "switch frequency {f}");
    }
}
