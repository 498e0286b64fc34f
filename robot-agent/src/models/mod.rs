//! Task-allocation models: what one camera shot does to a robot's colour — the paper's
//! response-threshold models (eq. 1–3: History1, History2, NoQueue) and the ratio model it
//! compares with. This is the extension point: each model is a [`TaskModel`] in a file of its
//! own, and one line in the model registry (`swarmlab_protocol::for_each_model!`) gives it a
//! name, a wire byte and a variant of [`AnyModel`], the static dispatch generated here (see
//! `docs/extending.md`).

pub mod adaptive;
pub mod history;
pub mod queue;
pub mod ratio;

use swarmlab_protocol::models::AdaptiveParams;
use swarmlab_protocol::seed::SimRng;
use swarmlab_protocol::state::ControllerState;
use swarmlab_protocol::{Color, Model, PuckSighting, Readings, RobotFrame, RobotSighting};

pub use adaptive::Adaptive;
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

/// What a model is built from: the run's settings, as every agent learns them from the world.
#[derive(Debug, Clone, Copy)]
pub struct ModelSetup<'a> {
    /// Task queue length N (already clamped to 1..=[`crate::controller::MAX_QUEUE_LEN`]).
    pub queue_len: usize,
    /// The run's readings of what the paper leaves open.
    pub readings: &'a Readings,
    /// The adaptive model's parameters.
    pub adaptive: AdaptiveParams,
}

/// A task-allocation model: fed every camera shot, it says which colour to forage next.
///
/// A model is deterministic: whatever it draws comes from `rng`, in a fixed order, so the
/// same frames give the same choices in any process layout. It allocates only in
/// [`TaskModel::build`]. Its state travels in every command ([`ControllerState`]): the
/// controller calls [`TaskModel::export`] after every shot, the world keeps the latest copy,
/// and an agent started again calls [`TaskModel::import`] on a freshly built model, which
/// must then behave exactly as the one that exported it.
pub trait TaskModel {
    /// The model at the start of a run (queues allocated here, once).
    fn build(setup: &ModelSetup<'_>) -> Self
    where
        Self: Sized;

    /// Takes in one shot and returns the colour the robot forages from now on. `current` is
    /// the colour before the shot, `thresholds` the robot's θ `[red, green]` (a model that
    /// learns may change them: they are part of the robot's state, exported and resumed with
    /// it); any random draw comes from `rng`, in a fixed order.
    fn on_shot(
        &mut self,
        shot: &Shot<'_>,
        current: Color,
        thresholds: &mut [f64; 2],
        rng: &mut SimRng,
    ) -> Color;

    /// The internals at the latest shot.
    fn estimate(&self) -> Estimate;

    /// Writes the model's own state (queues, counts) into `out`; `false` when it does not
    /// fit (a queue longer than [`swarmlab_protocol::state::RESUME_QUEUE_MAX`]): such a
    /// robot starts fresh when its agent is restarted. The estimate, the thresholds, the
    /// colour and the random stream are written by the controller, not here.
    fn export(&self, out: &mut ControllerState) -> bool;

    /// Restores what [`TaskModel::export`] wrote, and the estimate (see
    /// [`Estimate::of_state`]), into a model just built by [`TaskModel::build`].
    fn import(&mut self, state: &ControllerState);
}

impl Estimate {
    /// The estimate a [`ControllerState`] carries.
    pub fn of_state(s: &ControllerState) -> Estimate {
        Estimate {
            shares: [s.estimate[0], s.estimate[1]],
            scores: [s.estimate[2], s.estimate[3]],
        }
    }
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

/// Defines [`AnyModel`], one variant per registered model, from the model registry.
macro_rules! define_any_model {
    ($( $(#[$doc:meta])* $variant:ident, $name:literal, $path:path; )*) => {
        /// One of the registered models, chosen at start-up; static dispatch, no allocation
        /// per shot.
        #[derive(Debug, Clone)]
        pub enum AnyModel {
            $( $(#[$doc])* $variant($path), )*
        }

        impl AnyModel {
            /// Model `model` under `setup` (queues are allocated here, once).
            pub fn build(model: Model, setup: &ModelSetup<'_>) -> AnyModel {
                match model {
                    $(Model::$variant => AnyModel::$variant(<$path as TaskModel>::build(setup)),)*
                }
            }

            /// Which model this is.
            pub fn model(&self) -> Model {
                match self {
                    $(AnyModel::$variant(_) => Model::$variant,)*
                }
            }

            /// Writes the model's estimate and own state into `out` (see
            /// [`TaskModel::export`]); `false` when they do not fit.
            pub fn export(&self, out: &mut ControllerState) -> bool {
                let e = self.estimate();
                out.estimate = [e.shares[0], e.shares[1], e.scores[0], e.scores[1]];
                match self {
                    $(AnyModel::$variant(m) => m.export(out),)*
                }
            }

            /// Restores what [`AnyModel::export`] wrote.
            pub fn import(&mut self, s: &ControllerState) {
                match self {
                    $(AnyModel::$variant(m) => m.import(s),)*
                }
            }

            /// See [`TaskModel::on_shot`].
            pub fn on_shot(
                &mut self,
                shot: &Shot<'_>,
                current: Color,
                thresholds: &mut [f64; 2],
                rng: &mut SimRng,
            ) -> Color {
                match self {
                    $(AnyModel::$variant(m) => m.on_shot(shot, current, thresholds, rng),)*
                }
            }

            /// See [`TaskModel::estimate`].
            pub fn estimate(&self) -> Estimate {
                match self {
                    $(AnyModel::$variant(m) => m.estimate(),)*
                }
            }
        }
    };
}

swarmlab_protocol::for_each_model!(define_any_model);

impl AnyModel {
    /// Model `model` with task queue length `queue_len` under the run's `readings` and the
    /// adaptive model's default parameters.
    pub fn new(model: Model, queue_len: usize, readings: &Readings) -> AnyModel {
        AnyModel::build(
            model,
            &ModelSetup {
                queue_len,
                readings,
                adaptive: AdaptiveParams::default(),
            },
        )
    }
}

/// Sightings for model tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use swarmlab_protocol::{Color, PuckSighting, RobotSighting};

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
        for &m in Model::ALL {
            assert_eq!(AnyModel::new(m, 4, &Readings::default()).model(), m);
        }
    }
}
