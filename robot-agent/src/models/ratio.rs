//! The ratio model of Jones and Mataric (2003), the baseline the paper compares with: a
//! robot switches towards a colour whose share among the pucks it has seen exceeds its share
//! among the robots it has seen, with probability equal to the excess.
//!
//! Our reading of that model (the paper only cites it) is:
//! - two task queues of capacity N: the colours of the pucks seen (pushed farthest first, as
//!   in every model) and the colours of the robots seen; at each shot the robot pushes every
//!   robot in view (farthest first) and then its own current colour, since it is one more
//!   robot foraging that colour;
//! - `p_j` is colour j's share in the puck queue and `r_j` its share in the robot queue, each
//!   over the entries the queue holds now (not over N); while the puck queue is empty the
//!   model does nothing;
//! - a green robot with `p_red > r_red` switches to red with probability `p_red − r_red`, a red
//!   robot with `p_green > r_green` switches to green with probability `p_green − r_green`;
//!   one uniform draw is taken only when that condition holds, so the robot's stream advances
//!   only then.
//!
//! Thresholds play no part. The estimate reports `shares = [p_red, p_green]` and
//! `scores = [p_red − r_red, p_green − r_green]`.

use super::queue::ColorQueue;
use super::{Estimate, Shot, TaskModel};
use rand::Rng;
use swarmlab_services::seed::SimRng;
use swarmlab_services::Color;

/// The ratio model's two queues and its last estimate.
#[derive(Debug, Clone)]
pub struct Ratio {
    pub(crate) pucks: ColorQueue,
    pub(crate) robots: ColorQueue,
    pub(crate) estimate: Estimate,
}

impl Ratio {
    /// A model with two empty queues of capacity `queue_len` (at least 1).
    pub fn new(queue_len: usize) -> Ratio {
        Ratio {
            pucks: ColorQueue::new(queue_len),
            robots: ColorQueue::new(queue_len),
            estimate: Estimate::default(),
        }
    }

    /// The queue of puck colours.
    pub fn puck_queue(&self) -> &ColorQueue {
        &self.pucks
    }

    /// The queue of robot colours (own colour included).
    pub fn robot_queue(&self) -> &ColorQueue {
        &self.robots
    }
}

impl TaskModel for Ratio {
    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        _thresholds: [f64; 2],
        rng: &mut SimRng,
    ) -> Color {
        self.pucks.push_pucks(shot.pucks);
        self.robots.push_robots(shot.robots);
        self.robots.push(current);
        if self.pucks.is_empty() {
            self.estimate = Estimate::default();
            return current;
        }
        // Both queues hold something now (the robot queue at least the robot itself).
        let p = Color::ALL.map(|c| self.pucks.share_of_len(c).unwrap_or(0.0));
        let r = Color::ALL.map(|c| self.robots.share_of_len(c).unwrap_or(0.0));
        let scores = [p[0] - r[0], p[1] - r[1]];
        self.estimate = Estimate { shares: p, scores };
        let other = current.other();
        let excess = scores[other.index()];
        if excess > 0.0 && rng.random::<f64>() < excess {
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
    use swarmlab_services::seed::robot_stream;
    use swarmlab_services::Color::{Green as G, Red as R};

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
        m.on_shot(&shot, current, [0.5, 0.5], rng)
    }

    fn untouched(rng: &mut SimRng, seed: u64) -> bool {
        rng.random::<u64>() == robot_stream(seed, 0).random::<u64>()
    }

    #[test]
    fn no_switch_and_no_draw_when_puck_share_does_not_exceed_robot_share() {
        // p_red = 1/2; robots: R seen + own G → r_red = 1/2: p = r.
        let mut rng = robot_stream(3, 0);
        let mut m = Ratio::new(20);
        assert_eq!(shoot(&mut m, &[R, G], &[R], G, &mut rng), G);
        assert_eq!(m.estimate().scores, [0.0, 0.0]);
        assert!(untouched(&mut rng, 3));
        // p_red = 1/3 < r_red = 3/4 (R R R seen + own G): green stays green.
        let mut rng = robot_stream(3, 0);
        let mut m = Ratio::new(20);
        assert_eq!(shoot(&mut m, &[R, G, G], &[R, R, R], G, &mut rng), G);
        assert!(untouched(&mut rng, 3));
        // A red robot with p_red > r_red has no reason to leave red either.
        let mut rng = robot_stream(3, 0);
        let mut m = Ratio::new(20);
        assert_eq!(shoot(&mut m, &[R, R, R], &[G], R, &mut rng), R);
        assert!(untouched(&mut rng, 3));
    }

    #[test]
    fn own_colour_counts_as_one_robot() {
        let mut rng = robot_stream(1, 0);
        let mut m = Ratio::new(20);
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
            let mut m = Ratio::new(5);
            assert_eq!(shoot(&mut m, &[G], &[], R, &mut rng), G);
        }
    }

    #[test]
    fn empty_puck_queue_does_nothing() {
        let mut rng = robot_stream(5, 0);
        let mut m = Ratio::new(4);
        assert_eq!(shoot(&mut m, &[], &[R, R], G, &mut rng), G);
        assert_eq!(m.estimate(), Estimate::default());
        assert!(untouched(&mut rng, 5));
        // The robots were still recorded.
        assert_eq!(m.robot_queue().counts(), [2, 1]);
    }

    #[test]
    fn shares_are_over_the_current_length() {
        let mut rng = robot_stream(5, 0);
        let mut m = Ratio::new(20);
        // p = [1/4, 3/4] over 4 entries, not over N = 20; r = [0, 1] (own G).
        shoot(&mut m, &[R, G, G, G], &[], G, &mut rng);
        assert_eq!(m.estimate().shares, [0.25, 0.75]);
        assert_eq!(m.estimate().scores, [0.25, -0.25]);
    }

    #[test]
    fn switch_frequency_matches_the_excess() {
        // p_red = 3/4 (R G R R), r_red = 1/4 (R G G seen + own G): switch with probability 1/2.
        let trials = 4000;
        let mut switched = 0;
        for robot in 0..trials {
            let mut rng = robot_stream(11, robot);
            let mut m = Ratio::new(20);
            if shoot(&mut m, &[R, G, R, R], &[R, G, G], G, &mut rng) == R {
                switched += 1;
            }
            assert_eq!(m.estimate().scores, [0.5, -0.5]);
        }
        let f = switched as f64 / trials as f64;
        assert!((0.45..=0.55).contains(&f), "switch frequency {f}");
    }
}
