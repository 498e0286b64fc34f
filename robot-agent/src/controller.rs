//! The robot controller: one robot's decision per tick — a camera shot into its
//! task-allocation model every 2 m of travel, then the first behaviour that applies of
//! avoid, grasp, approach and wander — with every random draw from the robot's own stream.

use crate::grasp::Reach;
use crate::models::{AnyModel, ModelSetup, Shot};
use crate::{avoidance, grasp, wander};
use rand::Rng;
use std::f64::consts::{PI, TAU};
use swarmlab_protocol::consts::SHOT_DISTANCE;
use swarmlab_protocol::models::AdaptiveParams;
use swarmlab_protocol::readings::Thresholds;
use swarmlab_protocol::seed::{robot_stream, SimRng};
use swarmlab_protocol::{
    Behaviour, Color, Config, ControllerState, Model, ModelReport, PuckId, Readings, RobotCommand,
    RobotFrame,
};

/// Longest task queue a controller allocates; a longer `queue_len` is cut to this (the
/// scenario refuses more anyway), a zero one raised to 1.
pub const MAX_QUEUE_LEN: u32 = 4096;

/// The largest `f32` not above π: turns are clamped to it on the wire, so a turn of exactly
/// 180° (π rounds up in `f32`) still reads as within [−π, π] in `f64`.
const TURN_LIMIT: f32 = f32::from_bits(std::f32::consts::PI.to_bits() - 1);

/// One robot's brain. Deterministic: the same seed, robot and frames give the same commands.
#[derive(Debug, Clone)]
pub struct Controller {
    robot: u32,
    color: Color,
    /// θ `[red, green]`, fixed for the run.
    thresholds: [f64; 2],
    rng: SimRng,
    model: AnyModel,
    /// Odometry at which the next camera shot is due.
    next_shot_at: f64,
    shots: u32,
    /// The model's part of the exported state (estimate and queues) and whether it is
    /// resumable, refreshed only when the model changes (at a shot), not every tick.
    model_state: ControllerState,
    model_state_valid: bool,
}

/// The motion a behaviour chose for this tick.
#[derive(Debug, Clone, Copy)]
struct Motion {
    behaviour: Behaviour,
    turn: f64,
    speed: f64,
    grasp: u32,
}

/// θ_red uniform in the open interval (0, 1): one `u32` draw, centred in its bin.
fn draw_threshold(rng: &mut SimRng) -> f64 {
    (rng.random::<u32>() as f64 + 0.5) / 4_294_967_296.0
}

/// `a` wrapped into [−π, π] (an angle of π stays π); a non-finite angle reads as 0.
pub fn wrap_angle(a: f64) -> f64 {
    if !a.is_finite() {
        return 0.0;
    }
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

impl Controller {
    /// The controller of robot `robot` in a run seeded `seed`, using `model` with task queues
    /// of `queue_len` (clamped to 1..=[`MAX_QUEUE_LEN`]) under the default readings. `initial`
    /// is `swarmlab_protocol::color::initial_color(robot, robots)`.
    pub fn new(robot: u32, seed: u64, model: Model, queue_len: u32, initial: Color) -> Controller {
        Controller::with_readings(robot, seed, model, queue_len, &Readings::default(), initial)
    }

    /// The controller of robot `robot` in the run `config` describes (its seed, model, queue
    /// length, readings and the robot's initial colour).
    pub fn of_config(config: &Config, robot: u32) -> Controller {
        Controller::with_params(
            robot,
            config.seed,
            config.model,
            config.queue_len,
            &config.readings,
            config.adaptive,
            swarmlab_protocol::color::initial_color(robot, config.robots),
        )
    }

    /// As [`Controller::new`], under the run's `readings`. Draws the thresholds first,
    /// whatever the model and readings, so every model sees the same thresholds (and every
    /// later draw) for the same robot and seed.
    pub fn with_readings(
        robot: u32,
        seed: u64,
        model: Model,
        queue_len: u32,
        readings: &Readings,
        initial: Color,
    ) -> Controller {
        let adaptive = AdaptiveParams::default();
        Controller::with_params(robot, seed, model, queue_len, readings, adaptive, initial)
    }

    /// As [`Controller::with_readings`], with the adaptive model's parameters `adaptive`.
    pub fn with_params(
        robot: u32,
        seed: u64,
        model: Model,
        queue_len: u32,
        readings: &Readings,
        adaptive: AdaptiveParams,
        initial: Color,
    ) -> Controller {
        let mut rng = robot_stream(seed, robot);
        let drawn = draw_threshold(&mut rng);
        let red = match readings.thresholds {
            Thresholds::Uniform => drawn,
            Thresholds::Equal => 0.5,
        };
        let queue_len = queue_len.clamp(1, MAX_QUEUE_LEN) as usize;
        let mut c = Controller {
            robot,
            color: initial,
            thresholds: [red, 1.0 - red],
            rng,
            model: AnyModel::build(
                model,
                &ModelSetup {
                    queue_len,
                    readings,
                    adaptive,
                },
            ),
            next_shot_at: 0.0,
            shots: 0,
            model_state: ControllerState::default(),
            model_state_valid: false,
        };
        c.refresh_model_state();
        c
    }

    /// Exports the model's part of the state again (after the model changed).
    fn refresh_model_state(&mut self) {
        self.model_state = ControllerState::default();
        self.model_state_valid = self.model.export(&mut self.model_state);
    }

    /// Decides this tick's command from this tick's frame.
    pub fn decide(&mut self, frame: &RobotFrame) -> RobotCommand {
        // The world's record of the colour is authoritative when it is a colour at all.
        if let Some(c) = Color::from_wire(frame.color) {
            self.color = c;
        }
        let shot = frame.odometry >= self.next_shot_at;
        if shot {
            self.next_shot_at = frame.odometry + SHOT_DISTANCE;
            self.shots = self.shots.saturating_add(1);
            self.color = self.model.on_shot(
                &Shot::of(frame),
                self.color,
                &mut self.thresholds,
                &mut self.rng,
            );
            self.refresh_model_state();
        }
        let m = self.behave(frame);
        let turn = (wrap_angle(m.turn) as f32).clamp(-TURN_LIMIT, TURN_LIMIT);
        RobotCommand {
            tick: frame.tick,
            robot: frame.robot,
            grasp: m.grasp,
            turn,
            speed: m.speed as f32,
            color: self.color.to_wire(),
            behaviour: m.behaviour as u8,
            shot: shot as u8,
            pad: 0,
            report: self.report(),
            state: self.state(),
        }
    }

    /// [`Controller::decide`] into `out`, every field written.
    pub fn decide_into(&mut self, frame: &RobotFrame, out: &mut RobotCommand) {
        *out = self.decide(frame);
    }

    /// The whole controller state (`valid = 0` when the queues are too long to fit; such a
    /// controller restarts fresh).
    pub fn state(&self) -> ControllerState {
        let pos = self.rng.get_word_pos();
        ControllerState {
            rng_word_pos: [pos as u64, (pos >> 64) as u64],
            thresholds: self.thresholds,
            next_shot_at: self.next_shot_at,
            shots: self.shots,
            color: self.color.to_wire(),
            valid: self.model_state_valid as u8,
            ..self.model_state
        }
    }

    /// The controller of `robot` resumed from a state written by [`Controller::state`]
    /// (by this or an earlier process); `None` when the state is not valid.
    pub fn resume(
        robot: u32,
        seed: u64,
        model: Model,
        queue_len: u32,
        readings: &Readings,
        state: &ControllerState,
    ) -> Option<Controller> {
        let adaptive = AdaptiveParams::default();
        Controller::resume_with(robot, seed, model, queue_len, readings, adaptive, state)
    }

    /// As [`Controller::resume`], with the adaptive model's parameters `adaptive`.
    pub fn resume_with(
        robot: u32,
        seed: u64,
        model: Model,
        queue_len: u32,
        readings: &Readings,
        adaptive: AdaptiveParams,
        state: &ControllerState,
    ) -> Option<Controller> {
        if state.valid != 1 {
            return None;
        }
        let color = Color::from_wire(state.color)?;
        let mut c =
            Controller::with_params(robot, seed, model, queue_len, readings, adaptive, color);
        c.rng
            .set_word_pos(state.rng_word_pos[0] as u128 | (state.rng_word_pos[1] as u128) << 64);
        c.thresholds = state.thresholds;
        c.next_shot_at = state.next_shot_at;
        c.shots = state.shots;
        c.model.import(state);
        c.refresh_model_state();
        Some(c)
    }

    /// The first behaviour that applies: avoid, grasp, approach, wander.
    fn behave(&mut self, frame: &RobotFrame) -> Motion {
        if let Some(obstacle) = avoidance::sense(frame) {
            return Motion {
                behaviour: Behaviour::Avoid,
                turn: avoidance::turn(obstacle, &mut self.rng),
                speed: 0.0,
                grasp: PuckId::NONE,
            };
        }
        match grasp::plan(frame.pucks(), self.color) {
            Some(Reach::Grasp { puck }) => Motion {
                behaviour: Behaviour::Grasp,
                turn: 0.0,
                speed: 0.0,
                grasp: puck,
            },
            Some(Reach::Approach { turn, speed }) => Motion {
                behaviour: Behaviour::Approach,
                turn,
                speed,
                grasp: PuckId::NONE,
            },
            None => Motion {
                behaviour: Behaviour::Wander,
                turn: wander::turn(&mut self.rng),
                speed: wander::WANDER_SPEED,
                grasp: PuckId::NONE,
            },
        }
    }

    /// The robot this controller drives.
    pub fn robot(&self) -> u32 {
        self.robot
    }

    /// The colour the robot forages now.
    pub fn color(&self) -> Color {
        self.color
    }

    /// The task-allocation model in use.
    pub fn model(&self) -> Model {
        self.model.model()
    }

    /// The response thresholds `[θ_red, θ_green]`, in (0, 1), summing to 1.
    pub fn thresholds(&self) -> [f64; 2] {
        self.thresholds
    }

    /// The model's internals at the latest shot (shares and scores zero before the first).
    pub fn report(&self) -> ModelReport {
        let e = self.model.estimate();
        ModelReport {
            shares: e.shares.map(|x| x as f32),
            scores: e.scores.map(|x| x as f32),
            thresholds: self.thresholds.map(|x| x as f32),
            shots: self.shots,
        }
    }
}

#[cfg(test)]
#[path = "controller_tests.rs"]
mod controller_tests;
