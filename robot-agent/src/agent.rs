//! The robot-agent loop: joins a run over a [`WorldLink`](crate::link::WorldLink) (shared
//! memory, [`crate::local`], or the network, [`crate::remote`]), claims one block of
//! robots, and answers every tick's frames with its controllers' commands. The controllers
//! are the paper's ([`drive`]) or anyone's [`Brain`] ([`drive_with`]).

use crate::controller::Controller;
use crate::link::{check_info, Answer, Joined, WorldLink, JOIN_POLL};
use crate::local::LocalLink;
use std::sync::atomic::Ordering;
use std::time::Instant;
use swarmlab_ipc::spin::{Spin, SpinMode};
use swarmlab_protocol::color::initial_color;
use swarmlab_protocol::frame::{FRAME_FINAL, FRAME_SPIN};
use swarmlab_protocol::layout;
use swarmlab_protocol::models::AdaptiveParams;
use swarmlab_protocol::state::{RESUME_REFUSED, RESUME_VALID};
use swarmlab_protocol::{
    Color, ControllerState, FrameHeader, Model, Readings, RobotCommand, RobotFrame, RunInfo,
};

pub use crate::link::{AgentError, AgentExit, AgentOptions, BlockSelect, RemoteJoin};

/// One robot's decision-maker, driven by the agent loop: one frame in, one command out, every
/// tick. The command's `state` is what the world keeps for the robot and hands back when the
/// agent is restarted ([`RobotStart::resume`]); set its `valid` to 1 to be resumed.
pub trait Brain {
    /// This tick's command from this tick's frame (its `tick` and `robot` are the frame's).
    fn decide(&mut self, frame: &RobotFrame) -> RobotCommand;
}

impl Brain for Controller {
    fn decide(&mut self, frame: &RobotFrame) -> RobotCommand {
        Controller::decide(self, frame)
    }
}

/// What a robot's [`Brain`] is started from.
#[derive(Debug, Clone, Copy)]
pub struct RobotStart<'a> {
    /// The robot's id.
    pub robot: u32,
    /// The run, as the world announced it (seed, robots, steps, queue length, ...).
    pub info: &'a RunInfo,
    /// The run's task-allocation model.
    pub model: Model,
    /// The run's readings.
    pub readings: &'a Readings,
    /// The robot's colour at the start of the run.
    pub initial: Color,
    /// The state of the robot's last well-formed command, when this agent takes over a
    /// block from one that died (a valid state only: its `valid` is 1).
    pub resume: Option<&'a ControllerState>,
}

impl Controller {
    /// The paper's controller for `start`: resumed from the world's copy of its state when
    /// there is one, else fresh.
    pub fn start(s: &RobotStart<'_>) -> Controller {
        let (seed, queue_len, r) = (s.info.seed, s.info.queue_len, s.readings);
        let adaptive = AdaptiveParams::from_wire(s.info.adaptive);
        s.resume
            .and_then(|state| {
                Controller::resume_with(s.robot, seed, s.model, queue_len, r, adaptive, state)
            })
            .unwrap_or_else(|| {
                Controller::with_params(s.robot, seed, s.model, queue_len, r, adaptive, s.initial)
            })
    }
}

/// Joins the run and drives the block's robots with the paper's controllers until the world
/// finishes.
pub fn drive(opts: &AgentOptions) -> Result<AgentExit, AgentError> {
    drive_with(opts, Controller::start)
}

/// Joins the run and drives the block's robots with the brains `start` makes, one per robot
/// in id order, until the world finishes: the lockstep, the hello, the resume and the
/// shutdown are this loop's, over shared memory or, with [`AgentOptions::remote`], over the
/// network; the transport is a [`WorldLink`].
pub fn drive_with<B: Brain>(
    opts: &AgentOptions,
    start: impl FnMut(&RobotStart<'_>) -> B,
) -> Result<AgentExit, AgentError> {
    match &opts.remote {
        None => match LocalLink::join(opts)? {
            Some(joined) => run_block(opts, joined, start),
            None => Ok(AgentExit::Stopped),
        },
        Some(r) => match crate::remote::RemoteLink::join(opts, r)? {
            Some(joined) => run_block(opts, joined, start),
            None => Ok(AgentExit::Stopped),
        },
    }
}

/// The lockstep of one block over `link`: hello, resume, then one answer per frame until the
/// world's final frame.
fn run_block<B: Brain, L: WorldLink>(
    opts: &AgentOptions,
    joined: Joined<L>,
    start: impl FnMut(&RobotStart<'_>) -> B,
) -> Result<AgentExit, AgentError> {
    let Joined { info, k, mut link } = joined;
    let announced = check_info(&info)?;
    // Hello: the world starts ticking once every block has said it.
    link.hello()?;
    match resume_block(opts, &mut link, (&info, announced), k, start)? {
        Some(controllers) => lockstep(opts, &mut link, &info, controllers),
        None => Ok(AgentExit::Stopped),
    }
}

/// The world's answer to the hello: the block's controller states, its copies of the last
/// states a previous agent sent (a restart), or nothing valid (a fresh start); the brains
/// started from them, or `None` when stopped by a signal meanwhile.
fn resume_block<B: Brain, L: WorldLink>(
    opts: &AgentOptions,
    link: &mut L,
    (info, (model, readings)): (&RunInfo, (Model, Readings)),
    k: u32,
    mut start: impl FnMut(&RobotStart<'_>) -> B,
) -> Result<Option<Vec<B>>, AgentError> {
    let run = &opts.run;
    let block = layout::block(info.robots, info.agents, k);
    let until = Instant::now() + opts.connect_timeout;
    loop {
        if let Some((header, states)) = link.resume(JOIN_POLL)? {
            if header.flags & RESUME_REFUSED != 0 {
                return Err(AgentError::AlreadyOwned {
                    first: block.start,
                    last: block.end - 1,
                    run: run.to_string(),
                });
            }
            let valid = header.flags & RESUME_VALID != 0;
            if states.len() != block.len() {
                return Err(AgentError::BadFrame {
                    got: states.len(),
                    expected: block.len(),
                });
            }
            let mut resumed = 0;
            let ctls: Vec<B> = block
                .clone()
                .zip(&states)
                .map(|(id, state)| {
                    let resume = (valid && state.valid == 1).then_some(state);
                    resumed += resume.is_some() as u32;
                    start(&RobotStart {
                        robot: id,
                        info,
                        model,
                        readings: &readings,
                        initial: initial_color(id, info.robots),
                        resume,
                    })
                })
                .collect();
            if valid {
                eprintln!(
                    "{}: robots {}-{}: resumed {resumed} controllers at tick {}",
                    opts.name,
                    block.start,
                    block.end - 1,
                    header.tick
                );
            }
            return Ok(Some(ctls));
        }
        if opts.stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let late = Instant::now() >= until;
        if late || !link.world_alive() {
            let how = if late {
                format!("no answer to the hello within {:?}", opts.connect_timeout)
            } else {
                link.world_gone_how()
            };
            return Err(AgentError::WorldGone {
                run: run.to_string(),
                last_tick: None,
                how,
            });
        }
    }
}

/// One answer per frame, by `controllers`, until the world's final frame; the world is
/// checked on after `opts.world_timeout` of silence.
fn lockstep<B: Brain, L: WorldLink>(
    opts: &AgentOptions,
    link: &mut L,
    info: &RunInfo,
    mut controllers: Vec<B>,
) -> Result<AgentExit, AgentError> {
    let run = &opts.run;
    let mut last_tick: Option<u64> = None;
    let mut last_frame = Instant::now();
    // The world and every agent wait on each other in turn; the world says in each frame
    // whether the whole lockstep (a recorder included, which an agent does not see) fits the
    // cores, and the agent spins only then.
    let mut spin = Spin::new(info.agents as usize + 1, SpinMode::from_env());
    let mut world_spins = false;
    let n = controllers.len();
    loop {
        if opts.stop.load(Ordering::Relaxed) {
            return Ok(AgentExit::Stopped);
        }
        link.wait(&mut spin, world_spins);
        loop {
            let mut tick = 0;
            let judge = |header: &FrameHeader, got: usize| {
                if header.flags & FRAME_FINAL != 0 {
                    return Ok(Answer::Final);
                }
                world_spins = header.flags & FRAME_SPIN != 0;
                if last_tick.is_some_and(|t| header.tick <= t) {
                    return Ok(Answer::Skip); // a frame already answered (history after a reconnect)
                }
                if got != n {
                    return Err(AgentError::BadFrame { got, expected: n });
                }
                tick = header.tick;
                Ok(Answer::Commands)
            };
            match link.take_frame(judge, |i, frame| controllers[i].decide(frame))? {
                None => break,
                Some(Answer::Final) => return Ok(AgentExit::Finished),
                Some(Answer::Skip) => last_frame = Instant::now(),
                Some(Answer::Commands) => {
                    last_frame = Instant::now();
                    last_tick = Some(tick);
                }
            }
        }
        if last_frame.elapsed() >= opts.world_timeout {
            if !link.world_alive() {
                return Err(AgentError::WorldGone {
                    run: run.to_string(),
                    last_tick,
                    how: link.world_gone_how(),
                });
            }
            last_frame = Instant::now();
        }
    }
}
