//! `adaptive`: response thresholds that learn and forget (Theraulaz, Bonabeau and Deneubourg
//! 1998, the paper's future work) on top of History1's estimate (eq. 2). At every camera
//! shot, the threshold of the colour the robot foraged since its last shot falls by ξ
//! (learning: the task gets easier to take up) and the other colour's rises by φ
//! (forgetting), each clamped to [θ_min, θ_max]; then eq. (1) chooses with the new
//! thresholds. A step is one shot (every 2 m of travel), the model's decision step, as the
//! task queue counts shots too. The thresholds are part of the robot's exported state, so a
//! restarted agent resumes them.

use super::{Estimate, History1, ModelSetup, Shot, TaskModel};
use swarmlab_protocol::models::AdaptiveParams;
use swarmlab_protocol::seed::SimRng;
use swarmlab_protocol::{Color, ControllerState};

/// History1's queue and estimate, and the learning parameters.
#[derive(Debug, Clone)]
pub struct Adaptive {
    history: History1,
    params: AdaptiveParams,
}

/// One learning step: `foraged`'s threshold falls by ξ, the other's rises by φ, each
/// clamped to [θ_min, θ_max].
pub fn learn(theta: [f64; 2], foraged: Color, p: &AdaptiveParams) -> [f64; 2] {
    let (j, o) = (foraged.index(), foraged.other().index());
    let mut t = theta;
    t[j] = (t[j] - p.xi).clamp(p.theta_min, p.theta_max);
    t[o] = (t[o] + p.phi).clamp(p.theta_min, p.theta_max);
    t
}

impl TaskModel for Adaptive {
    fn build(setup: &ModelSetup<'_>) -> Adaptive {
        Adaptive {
            history: History1::build(setup),
            params: setup.adaptive,
        }
    }

    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: &mut [f64; 2],
        rng: &mut SimRng,
    ) -> Color {
        *thresholds = learn(*thresholds, current, &self.params);
        self.history.on_shot(shot, current, thresholds, rng)
    }

    fn estimate(&self) -> Estimate {
        self.history.estimate()
    }

    fn export(&self, out: &mut ControllerState) -> bool {
        self.history.export(out)
    }

    fn import(&mut self, state: &ControllerState) {
        self.history.import(state)
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::pucks;
    use super::*;
    use swarmlab_protocol::seed::robot_stream;
    use swarmlab_protocol::Color::{Green as G, Red as R};
    use swarmlab_protocol::Readings;

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
    }

    const P: AdaptiveParams = AdaptiveParams {
        xi: 0.1,
        phi: 0.05,
        theta_min: 0.1,
        theta_max: 0.9,
    };

    #[test]
    fn thresholds_learn_forget_and_clamp_by_hand() {
        // θ = [0.30, 0.70], foraging red: red falls by ξ = 0.1, green rises by φ = 0.05.
        let t1 = learn([0.30, 0.70], R, &P);
        assert!(close(t1, [0.20, 0.75]), "{t1:?}");
        let t2 = learn(t1, R, &P);
        assert!(close(t2, [0.10, 0.80]), "{t2:?}");
        // 0.10 − 0.1 = 0 is clamped to θ_min = 0.1; green goes on rising.
        let t3 = learn(t2, R, &P);
        assert!(close(t3, [0.10, 0.85]), "{t3:?}");
        let t4 = learn(t3, R, &P);
        assert!(close(t4, [0.10, 0.90]), "{t4:?}");
        // 0.90 + 0.05 is clamped to θ_max = 0.9.
        assert!(close(learn(t4, R, &P), [0.10, 0.90]));
        // Foraging green now: green falls by ξ, red rises by φ.
        assert!(close(learn(t4, G, &P), [0.15, 0.80]));
    }

    #[test]
    fn a_shot_learns_first_then_chooses_with_the_new_thresholds() {
        // N = 4, default readings (S = count / N), ξ = 0.3, φ = 0.05, θ in [0.1, 0.9].
        let q = AdaptiveParams { xi: 0.3, ..P };
        let r = Readings::default();
        let setup = ModelSetup {
            queue_len: 4,
            readings: &r,
            adaptive: q,
        };
        let mut m = Adaptive::build(&setup);
        let mut theta = [0.5, 0.5];
        let shoot = |m: &mut Adaptive, seen: &[Color], current, theta: &mut [f64; 2]| {
            let ps = pucks(seen);
            let shot = Shot {
                pucks: &ps,
                robots: &[],
            };
            m.on_shot(&shot, current, theta, &mut robot_stream(0, 0))
        };
        // Shot 1, foraging red, sees R (closest), G, G: the queue holds G, G, R, S = [1/4,
        // 2/4]. θ = [0.5 − 0.3, 0.5 + 0.05] = [0.2, 0.55]: P = [1.25, 0.909] → red.
        assert_eq!(shoot(&mut m, &[R, G, G], R, &mut theta), R);
        assert!(close(theta, [0.2, 0.55]), "{theta:?}");
        assert!(close(m.estimate().shares, [0.25, 0.5]));
        assert!(close(m.estimate().scores, [1.25, 0.5 / 0.55]));
        // History1 on the same shot, thresholds fixed at [0.5, 0.5]: P = [0.5, 1] → green.
        let mut h = History1::build(&setup);
        let ps = pucks(&[R, G, G]);
        let shot = Shot {
            pucks: &ps,
            robots: &[],
        };
        let fixed = &mut [0.5, 0.5];
        assert_eq!(h.on_shot(&shot, R, fixed, &mut robot_stream(0, 0)), G);
        // Shot 2, sees G, G, G: the queue holds R, G, G, G, S = [1/4, 3/4]. θ_red = 0.2 − 0.3
        // is clamped to 0.1, θ_green = 0.6: P = [2.5, 1.25] → red still.
        assert_eq!(shoot(&mut m, &[G, G, G], R, &mut theta), R);
        assert!(close(theta, [0.1, 0.6]), "{theta:?}");
        // Shot 3, G, G, G again: the queue holds G, G, G, G, S = [0, 1]; θ = [0.1, 0.65]:
        // P = [0, 1.538] → green.
        assert_eq!(shoot(&mut m, &[G, G, G], R, &mut theta), G);
        assert!(close(theta, [0.1, 0.65]), "{theta:?}");
        // Shot 4, foraging green, sees nothing: θ = [0.1 + 0.05, 0.65 − 0.3] = [0.15, 0.35];
        // S stays [0, 1]: P = [0, 2.857] → green.
        assert_eq!(shoot(&mut m, &[], G, &mut theta), G);
        assert!(close(theta, [0.15, 0.35]), "{theta:?}");
        assert!(close(m.estimate().scores, [0.0, 1.0 / 0.35]));
    }

    #[test]
    fn without_learning_it_is_history1() {
        let zero = AdaptiveParams {
            xi: 0.0,
            phi: 0.0,
            theta_min: 0.0,
            theta_max: 1.0,
        };
        let r = Readings::default();
        let setup = ModelSetup {
            queue_len: 3,
            readings: &r,
            adaptive: zero,
        };
        let (mut a, mut h) = (Adaptive::build(&setup), History1::build(&setup));
        let (mut ta, mut th) = ([0.4, 0.6], [0.4, 0.6]);
        let (mut ca, mut ch) = (R, R);
        for seen in [&[G, G][..], &[R], &[], &[G, R, G], &[R, R, R]] {
            let ps = pucks(seen);
            let shot = Shot {
                pucks: &ps,
                robots: &[],
            };
            ca = a.on_shot(&shot, ca, &mut ta, &mut robot_stream(0, 0));
            ch = h.on_shot(&shot, ch, &mut th, &mut robot_stream(0, 0));
            assert_eq!((ca, ta), (ch, th));
            assert_eq!(a.estimate(), h.estimate());
        }
    }
}
