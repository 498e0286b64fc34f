//! Task-allocation models: what one camera shot does to a robot's colour — the paper's
//! response-threshold models (eq. 1–3: History1, History2, NoQueue) and the ratio model it
//! compares with — behind one small trait, dispatched through [`AnyModel`].

pub mod history;
pub mod queue;
pub mod ratio;

use swarmlab_services::seed::SimRng;
use swarmlab_services::state::ControllerState;
use swarmlab_services::{Color, Model, PuckSighting, Readings, RobotFrame, RobotSighting};

pub use history::{History1, History2, NoQueue};
pub use ratio::Ratio;

/// What one camera shot saw.
#[derive(Debug, Clone, Copy)]
pub struct Shot<'a> {
    /// Pucks in view, closest first.
    pub pucks: &'a [PuckSighting],
    /// Other robots in view, closest first.
    pub robots: &'a [RobotSighting],
}

impl<'a> Shot<'a> {
    /// The shot a frame's camera readings make.
    pub fn of(frame: &'a RobotFrame) -> Shot<'a> {
        Shot {
            pucks: frame.pucks(),
            robots: frame.robots(),
        }
    }
}

/// A model's internals at its latest shot, per colour `[red, green]`; zeros before the first.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Estimate {
    /// The estimated stimulus S (eq. 2 or 3; the puck share for `ratio`).
    pub shares: [f64; 2],
    /// The score: S/θ (eq. 1); for `ratio`, puck share minus robot share.
    pub scores: [f64; 2],
}

/// A task-allocation model: fed every camera shot, it says which colour to forage next.
pub trait TaskModel {
    /// Takes in one shot and returns the colour the robot forages from now on. `current` is
    /// the colour before the shot, `thresholds` the robot's θ `[red, green]`; any random draw
    /// comes from `rng`, in a fixed order.
    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: [f64; 2],
        rng: &mut SimRng,
    ) -> Color;

    /// The internals at the latest shot.
    fn estimate(&self) -> Estimate;
}

/// Eq. (1) and the choice it drives: the scores `P_j = S_j / θ_j`, and the colour with the
/// larger score; on a tie (or an incomparable NaN score) the robot keeps `current`.
pub fn respond(shares: [f64; 2], thresholds: [f64; 2], current: Color) -> ([f64; 2], Color) {
    let scores = [shares[0] / thresholds[0], shares[1] / thresholds[1]];
    let choice = if scores[0] > scores[1] {
        Color::Red
    } else if scores[1] > scores[0] {
        Color::Green
    } else {
        current
    };
    (scores, choice)
}

/// One of the four models, chosen at start-up; static dispatch, no allocation per shot.
#[derive(Debug, Clone)]
pub enum AnyModel {
    /// Jones and Mataric (2003).
    Ratio(Ratio),
    /// Eq. (2).
    History1(History1),
    /// Eq. (3).
    History2(History2),
    /// Eq. (2) on the current shot alone.
    NoQueue(NoQueue),
}

impl AnyModel {
    /// Model `model` with task queue length `queue_len` under the run's `readings` (queues
    /// are allocated here, once).
    pub fn new(model: Model, queue_len: usize, readings: &Readings) -> AnyModel {
        let r = readings;
        match model {
            Model::Ratio => AnyModel::Ratio(Ratio::with(
                queue_len,
                r.ratio_own,
                r.ratio_rule,
                r.shot_push,
            )),
            Model::History1 => {
                AnyModel::History1(History1::with(queue_len, r.shot_push, r.queue_fill))
            }
            Model::History2 => {
                AnyModel::History2(History2::with(queue_len, r.shot_push, r.queue_fill))
            }
            Model::NoQueue => AnyModel::NoQueue(NoQueue::with(r.shot_push)),
        }
    }

    /// Which model this is.
    pub fn model(&self) -> Model {
        match self {
            AnyModel::Ratio(_) => Model::Ratio,
            AnyModel::History1(_) => Model::History1,
            AnyModel::History2(_) => Model::History2,
            AnyModel::NoQueue(_) => Model::NoQueue,
        }
    }
}

impl AnyModel {
    /// Writes the model's queues and estimate into `out`; `false` when they do not fit a
    /// [`ControllerState`] (queue longer than its limit).
    pub fn export(&self, out: &mut ControllerState) -> bool {
        let e = self.estimate();
        out.estimate = [e.shares[0], e.shares[1], e.scores[0], e.scores[1]];
        match self {
            AnyModel::Ratio(m) => match (m.pucks.export(), m.robots.export()) {
                (Some(p), Some(r)) => {
                    out.queue = p;
                    out.robot_queue = r;
                    true
                }
                _ => false,
            },
            AnyModel::History1(m) => m.queue.export().map(|q| out.queue = q).is_some(),
            AnyModel::History2(m) => match m.queue.export() {
                Some(q) => {
                    out.queue = q;
                    m.past.export(&mut out.past, &mut out.past_len)
                }
                None => false,
            },
            AnyModel::NoQueue(_) => true,
        }
    }

    /// Restores the queues and estimate written by [`AnyModel::export`].
    pub fn import(&mut self, s: &ControllerState) {
        let estimate = Estimate {
            shares: [s.estimate[0], s.estimate[1]],
            scores: [s.estimate[2], s.estimate[3]],
        };
        match self {
            AnyModel::Ratio(m) => {
                m.pucks.import(&s.queue);
                m.robots.import(&s.robot_queue);
                m.estimate = estimate;
            }
            AnyModel::History1(m) => {
                m.queue.import(&s.queue);
                m.estimate = estimate;
            }
            AnyModel::History2(m) => {
                m.queue.import(&s.queue);
                let n = (s.past_len as usize).min(s.past.len());
                m.past.import(&s.past[..n]);
                m.estimate = estimate;
            }
            AnyModel::NoQueue(m) => m.estimate = estimate,
        }
    }
}

impl TaskModel for AnyModel {
    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: [f64; 2],
        rng: &mut SimRng,
    ) -> Color {
        match self {
            AnyModel::Ratio(m) => m.on_shot(shot, current, thresholds, rng),
            AnyModel::History1(m) => m.on_shot(shot, current, thresholds, rng),
            AnyModel::History2(m) => m.on_shot(shot, current, thresholds, rng),
            AnyModel::NoQueue(m) => m.on_shot(shot, current, thresholds, rng),
        }
    }

    fn estimate(&self) -> Estimate {
        match self {
            AnyModel::Ratio(m) => m.estimate(),
            AnyModel::History1(m) => m.estimate(),
            AnyModel::History2(m) => m.estimate(),
            AnyModel::NoQueue(m) => m.estimate(),
        }
    }
}

/// Sightings for model tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use swarmlab_services::{Color, PuckSighting, RobotSighting};

    /// Puck sightings of these colours, closest first (distances 1, 2, 3, ... m).
    pub fn pucks(colors: &[Color]) -> Vec<PuckSighting> {
        colors
            .iter()
            .enumerate()
            .map(|(i, c)| PuckSighting {
                id: i as u32,
                distance: (i + 1) as f32,
                bearing: 0.0,
                color: c.to_wire(),
                pad: [0; 3],
            })
            .collect()
    }

    /// Robot sightings of these colours, closest first.
    pub fn robots(colors: &[Color]) -> Vec<RobotSighting> {
        colors
            .iter()
            .enumerate()
            .map(|(i, c)| RobotSighting {
                id: 100 + i as u32,
                distance: (i + 1) as f32,
                bearing: 0.0,
                color: c.to_wire(),
                pad: [0; 3],
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq1_scores_and_argmax() {
        // S = [0.25, 0.75], θ = [0.2, 0.8]: P = [1.25, 0.9375] → red.
        let (p, c) = respond([0.25, 0.75], [0.2, 0.8], Color::Green);
        assert!((p[0] - 1.25).abs() < 1e-12 && (p[1] - 0.9375).abs() < 1e-12);
        assert_eq!(c, Color::Red);
        // Same shares, θ = [0.5, 0.5]: P = [0.5, 1.5] → green.
        assert_eq!(
            respond([0.25, 0.75], [0.5, 0.5], Color::Red).1,
            Color::Green
        );
    }

    #[test]
    fn ties_keep_the_current_colour() {
        assert_eq!(
            respond([0.0, 0.0], [0.3, 0.7], Color::Green).1,
            Color::Green
        );
        assert_eq!(respond([0.0, 0.0], [0.3, 0.7], Color::Red).1, Color::Red);
        assert_eq!(respond([0.5, 0.5], [0.5, 0.5], Color::Red).1, Color::Red);
        assert_eq!(
            respond([0.5, 0.5], [0.5, 0.5], Color::Green).1,
            Color::Green
        );
        assert_eq!(
            respond([f64::NAN, 0.5], [0.5, 0.5], Color::Red).1,
            Color::Red
        );
    }

    #[test]
    fn dispatch_names_the_model() {
        for m in Model::ALL {
            assert_eq!(AnyModel::new(m, 4, &Readings::default()).model(), m);
        }
    }
}
