//! The robot-agent loop: joins a run over iceoryx2, claims one block of robots (its command
//! service admits a single publisher, so a second claimant is refused), and answers every
//! tick's frames with its controllers' commands, written in place into a loaned sample. Over
//! the network (Zenoh, [`crate::remote`]) the same loop runs on another [`WorldLink`]. The
//! controllers are the paper's ([`drive`]) or anyone's [`Brain`] ([`drive_with`]).

use crate::controller::Controller;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;
use iceoryx2::service::port_factory::publish_subscribe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use swarmlab_ipc::spin::{Spin, SpinMode};
use swarmlab_ipc::watch::PeerWatch;
use swarmlab_ipc::{self as ipc, Ipc, IpcError, Side};
use swarmlab_protocol::color::initial_color;
use swarmlab_protocol::command::COMMAND_HELLO;
use swarmlab_protocol::frame::{FRAME_FINAL, FRAME_SPIN};
use swarmlab_protocol::info::PROTOCOL_VERSION;
use swarmlab_protocol::layout;
use swarmlab_protocol::models::AdaptiveParams;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::state::{RESUME_REFUSED, RESUME_VALID};
use swarmlab_protocol::{
    Color, CommandHeader, ControllerState, FrameHeader, Model, Readings, ResumeHeader,
    RobotCommand, RobotFrame, RunInfo,
};

/// Longest single wait for the world's wake-up: a lost wake-up costs at most this.
pub(crate) const WAIT_SLICE: Duration = Duration::from_millis(50);
/// First polling interval while waiting for the world to appear (start-up only); it doubles
/// up to [`JOIN_POLL_MAX`], so hundreds of agents started before their world do not keep
/// the cores busy asking for it.
pub(crate) const JOIN_POLL: Duration = Duration::from_millis(20);
/// Longest polling interval while waiting for the world to appear.
const JOIN_POLL_MAX: Duration = Duration::from_millis(250);

/// Which robots this agent drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockSelect {
    /// Block `k` of the world's layout.
    Agent(u32),
    /// Exactly the robots `first..=last`, which must be one block of the layout.
    Robots(u32, u32),
}

/// How to join a run.
#[derive(Debug, Clone)]
pub struct AgentOptions {
    /// The program's name, which prefixes what it prints.
    pub name: &'static str,
    /// The run prefix the world serves under.
    pub run: RunPrefix,
    /// The robots to drive.
    pub select: BlockSelect,
    /// How long to wait for the world to appear.
    pub connect_timeout: Duration,
    /// Silence from the world after which its liveness is checked.
    pub world_timeout: Duration,
    /// Set from outside (a signal handler) to leave.
    pub stop: Arc<AtomicBool>,
    /// Join over the network (Zenoh) instead of shared memory.
    pub remote: Option<RemoteJoin>,
}

/// How to reach a world over the network.
#[derive(Debug, Clone)]
pub struct RemoteJoin {
    /// The world's Zenoh endpoint, `tcp/HOST:PORT`.
    pub connect: String,
    /// User/password authentication, from a security file.
    pub security: Option<swarmlab_remote::Security>,
}

/// How an agent's run ended, when it ended well.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentExit {
    /// The world finished the run.
    Finished,
    /// Stopped by a signal.
    Stopped,
}

/// Why an agent could not drive its robots.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// iceoryx2 set-up or transport failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// No world-server serves this run prefix.
    #[error(
        "no world-server is serving run '{run}' (waited {waited:?}; {last}); start it first or check --run"
    )]
    NoWorld {
        /// The run prefix.
        run: String,
        /// The wait.
        waited: Duration,
        /// What the last attempt saw.
        last: String,
    },
    /// The world speaks another protocol version.
    #[error("the world speaks protocol {world}, this agent {ours}: rebuild both from one tree")]
    Protocol {
        /// The world's version.
        world: u32,
        /// Ours.
        ours: u32,
    },
    /// The world sent an unknown model byte.
    #[error("the world asks for model byte {0}, which this agent does not know")]
    UnknownModel(u8),
    /// The world sent a reading byte this agent does not know.
    #[error("the world asks for a `{0}` reading this agent does not know")]
    UnknownReading(&'static str),
    /// The requested robots are not one block of the world's layout.
    #[error("{requested} is not a block of this run's layout ({robots} robots over {agents} agents: {layout})")]
    NoSuchBlock {
        /// What was asked for.
        requested: String,
        /// Robots in the run.
        robots: u32,
        /// Blocks in the run.
        agents: u32,
        /// The blocks, as ranges.
        layout: String,
    },
    /// Another live process already drives these robots.
    #[error(
        "robots {first}-{last} are already driven by another live agent process of run '{run}'"
    )]
    AlreadyOwned {
        /// First robot.
        first: u32,
        /// Last robot.
        last: u32,
        /// The run prefix.
        run: String,
    },
    /// A frame sample did not match the block.
    #[error("the world sent {got} frames for a block of {expected} robots")]
    BadFrame {
        /// Frames received.
        got: usize,
        /// Robots in the block.
        expected: usize,
    },
    /// The network link failed or the world refused this agent.
    #[error(transparent)]
    Remote(#[from] swarmlab_remote::RemoteError),
    /// The world refused this agent's run (it serves another).
    #[error("the world at {endpoint} refused run '{run}': {why}")]
    WrongRun {
        /// The endpoint.
        endpoint: String,
        /// The run asked for.
        run: String,
        /// The world's answer.
        why: String,
    },
    /// A message from the world over the network was malformed or of another run.
    #[error("refused a message from the world on {key}: {why}")]
    BadMessage {
        /// The key expression.
        key: String,
        /// What is wrong.
        why: swarmlab_remote::wire::WireError,
    },
    /// The world-server process died, or (over the network) its link did.
    #[error("the world-server of run '{run}' is gone: {how} (last frame answered: {})", last_frame(.last_tick))]
    WorldGone {
        /// The run prefix.
        run: String,
        /// The last tick answered.
        last_tick: Option<u64>,
        /// How the agent saw it ([`WorldLink::world_gone_how`]).
        how: String,
    },
}

/// `tick N`, or `none` before the first frame.
fn last_frame(tick: &Option<u64>) -> String {
    match tick {
        Some(t) => format!("tick {t}"),
        None => "none".into(),
    }
}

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

/// A link that found the world and claimed a block: the run, the block and the ports.
pub(crate) struct Joined<L> {
    pub(crate) info: RunInfo,
    pub(crate) k: u32,
    pub(crate) link: L,
}

/// What a frame sample asks of the agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Answer {
    /// Answer it: a command per robot.
    Commands,
    /// Nothing: a frame already answered.
    Skip,
    /// The run is over.
    Final,
}

/// The world as an agent sees it, over one transport: the hello, the resume answer, the
/// frames each tick and the commands back, and whether the world still runs.
pub(crate) trait WorldLink {
    /// Says hello: the world answers with the block's controller states.
    fn hello(&mut self) -> Result<(), AgentError>;
    /// The world's answer to the hello, waiting at most `wait`: its header and states.
    fn resume(
        &mut self,
        wait: Duration,
    ) -> Result<Option<(ResumeHeader, Vec<ControllerState>)>, AgentError>;
    /// Waits for frames: spins first when the world does (`world_spins`), then blocks for
    /// at most the link's slice.
    fn wait(&mut self, spin: &mut Spin, world_spins: bool);
    /// Takes the next frame sample, if one waits: `judge` sees its header and its number of
    /// frames, and when it says [`Answer::Commands`] every frame is answered with
    /// `decide(index, frame)`, written into the outgoing sample, which is sent.
    fn take_frame(
        &mut self,
        judge: impl FnMut(&FrameHeader, usize) -> Result<Answer, AgentError>,
        decide: impl FnMut(usize, &RobotFrame) -> RobotCommand,
    ) -> Result<Option<Answer>, AgentError>;
    /// Whether the world still runs.
    fn world_alive(&mut self) -> bool;
    /// How the link saw the world go, once [`WorldLink::world_alive`] said so.
    fn world_gone_how(&mut self) -> String;
}

/// Resolves the block `select` names in the world's layout.
pub(crate) fn resolve_block(select: BlockSelect, info: &RunInfo) -> Result<u32, AgentError> {
    match select {
        BlockSelect::Agent(k) if k < info.agents => Some(k),
        BlockSelect::Agent(_) => None,
        BlockSelect::Robots(a, b) => layout::block_of_range(info.robots, info.agents, a, b),
    }
    .ok_or_else(|| AgentError::NoSuchBlock {
        requested: match select {
            BlockSelect::Agent(k) => format!("agent {k}"),
            BlockSelect::Robots(a, b) => format!("robots {a}-{b}"),
        },
        robots: info.robots,
        agents: info.agents,
        layout: layout::describe(info.robots, info.agents),
    })
}

/// Checks what the world announced: its protocol, model and readings.
pub(crate) fn check_info(info: &RunInfo) -> Result<(Model, Readings), AgentError> {
    if info.protocol != PROTOCOL_VERSION {
        return Err(AgentError::Protocol {
            world: info.protocol,
            ours: PROTOCOL_VERSION,
        });
    }
    let model = Model::from_wire(info.model).ok_or(AgentError::UnknownModel(info.model))?;
    let readings = Readings::from_wire(info.readings).map_err(AgentError::UnknownReading)?;
    Ok((model, readings))
}

/// The lockstep of one block over `link`: hello, resume, then one answer per frame until the
/// world's final frame.
fn run_block<B: Brain, L: WorldLink>(
    opts: &AgentOptions,
    joined: Joined<L>,
    mut start: impl FnMut(&RobotStart<'_>) -> B,
) -> Result<AgentExit, AgentError> {
    let Joined { info, k, mut link } = joined;
    let run = &opts.run;
    let (model, readings) = check_info(&info)?;
    let block = layout::block(info.robots, info.agents, k);

    // Hello: the world starts ticking once every block has said it.
    link.hello()?;

    // The world answers with the block's controller states: its copies of the last states
    // a previous agent sent (a restart), or nothing valid (a fresh start).
    let until = Instant::now() + opts.connect_timeout;
    let mut controllers: Vec<B> = loop {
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
                        info: &info,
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
            break ctls;
        }
        if opts.stop.load(Ordering::Relaxed) {
            return Ok(AgentExit::Stopped);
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
    };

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

/// The world over shared memory: iceoryx2 ports, every sample loaned and written in place.
struct LocalLink {
    k: u32,
    run: RunPrefix,
    node: Node<Ipc>,
    info_service: publish_subscribe::PortFactory<Ipc, RunInfo, ()>,
    world: Option<PeerWatch>,
    commands: Publisher<Ipc, [RobotCommand], CommandHeader>,
    frames: Subscriber<Ipc, [RobotFrame], FrameHeader>,
    wake: Listener<Ipc>,
    resume: Subscriber<Ipc, [ControllerState], ResumeHeader>,
    world_wake: Notifier<Ipc>,
}

impl LocalLink {
    /// Finds the world, learns the run and claims the block (its command service admits
    /// one publisher); `None` when stopped by a signal meanwhile.
    fn join(opts: &AgentOptions) -> Result<Option<Joined<LocalLink>>, AgentError> {
        let run = &opts.run;
        let spec = match opts.select {
            BlockSelect::Agent(k) => format!("agent-{k}"),
            BlockSelect::Robots(a, b) => format!("robots-{a}-{b}"),
        };
        // Many agents start at once: node creation may take long on a busy machine, and no
        // agent clears dead nodes unless one holds its block (below).
        let node = ipc::node_with(&run.node(&spec), opts.connect_timeout, false)?;

        // Find the world and learn the run.
        let started = Instant::now();
        let mut poll = JOIN_POLL;
        let info_service = loop {
            match ipc::info_service(&node, run, 0, Side::Open) {
                Ok(s) => break s,
                Err(_) if started.elapsed() < opts.connect_timeout => {
                    if opts.stop.load(Ordering::Relaxed) {
                        return Ok(None);
                    }
                    std::thread::sleep(poll);
                    poll = (poll * 2).min(JOIN_POLL_MAX);
                }
                Err(e) => {
                    return Err(AgentError::NoWorld {
                        run: run.to_string(),
                        waited: opts.connect_timeout,
                        last: e.to_string(),
                    })
                }
            }
        };
        let info_sub = info_service
            .subscriber_builder()
            .history_request(1)
            .create()
            .map_err(|e| IpcError::new("cannot subscribe to", &run.info(), e))?;
        let info: RunInfo = loop {
            if let Ok(Some(sample)) = info_sub.receive() {
                break *sample.payload();
            }
            if started.elapsed() >= opts.connect_timeout {
                return Err(AgentError::NoWorld {
                    run: run.to_string(),
                    waited: opts.connect_timeout,
                    last: "the world published no run information".into(),
                });
            }
            if opts.stop.load(Ordering::Relaxed) {
                return Ok(None);
            }
            std::thread::sleep(JOIN_POLL);
        };
        check_info(&info)?;
        let k = resolve_block(opts.select, &info)?;
        let block = layout::block(info.robots, info.agents, k);
        // The world's process, watched without listing every node at each check.
        let world = PeerWatch::of_publisher(&node, &info_service);

        // Every service is waited for within the connect time: a restarted agent can find
        // one not openable for a moment while the dead agent's resources are cleaned up.
        let until = started + opts.connect_timeout;
        let stop = &*opts.stop;
        // Claim the block: the command service admits one publisher.
        let command_service = ipc::open_waiting(until, stop, || {
            ipc::command_service(&node, run, k, Side::Open)
        })?;
        let owned = || AgentError::AlreadyOwned {
            first: block.start,
            last: block.end - 1,
            run: run.to_string(),
        };
        let commands = loop {
            match command_service
                .publisher_builder()
                .initial_max_slice_len(block.len())
                .max_loaned_samples(1)
                .create()
            {
                Ok(p) => break p,
                // Held by a live agent: refused. Held by a dead one (killed, and this is its
                // restart): its node is cleared, by this agent or the world, and the block is
                // claimed again.
                Err(PublisherCreateError::ExceedsMaxSupportedPublishers) => {
                    if ipc::publisher_alive(&node, &command_service) || Instant::now() >= until {
                        return Err(owned());
                    }
                    if !ipc::clear_dead_publisher(&node, &command_service) {
                        std::thread::sleep(Duration::from_millis(10));
                    }
                    if stop.load(Ordering::Relaxed) {
                        return Ok(None);
                    }
                }
                Err(e) => {
                    return Err(IpcError::new("cannot publish on", &run.agent_command(k), e).into())
                }
            }
        };
        let frames = ipc::open_waiting(until, stop, || {
            ipc::frame_service(&node, run, k, Side::Open)
        })?
        .subscriber_builder()
        .create()
        .map_err(|e| IpcError::new("cannot subscribe to", &run.agent_frame(k), e))?;
        let wake = ipc::open_waiting(until, stop, || {
            ipc::agent_wake_service(&node, run, k, Side::Open)
        })?
        .listener_builder()
        .create()
        .map_err(|e| IpcError::new("cannot listen on", &run.agent_wake(k), e))?;
        let resume = ipc::open_waiting(until, stop, || {
            ipc::resume_service(&node, run, k, Side::Open)
        })?
        .subscriber_builder()
        .create()
        .map_err(|e| IpcError::new("cannot subscribe to", &run.agent_resume(k), e))?;
        let world_wake = ipc::open_waiting(until, stop, || {
            ipc::world_wake_service(&node, run, info.agents as usize, Side::Open)
        })?
        .notifier_builder()
        .default_event_id(ipc::EVENT_COMMANDS)
        .create()
        .map_err(|e| IpcError::new("cannot notify on", &run.world_wake(), e))?;
        Ok(Some(Joined {
            info,
            k,
            link: LocalLink {
                k,
                run: run.clone(),
                node,
                info_service,
                world,
                commands,
                frames,
                wake,
                resume,
                world_wake,
            },
        }))
    }
}

impl WorldLink for LocalLink {
    fn hello(&mut self) -> Result<(), AgentError> {
        let run = &self.run;
        let mut hello = self
            .commands
            .loan_slice_uninit(0)
            .map_err(|e| IpcError::new("cannot loan on", &run.agent_command(self.k), e))?;
        *hello.user_header_mut() = CommandHeader {
            tick: 0,
            agent: self.k,
            flags: COMMAND_HELLO,
        };
        // SAFETY: a slice of length zero has nothing to initialise.
        unsafe { hello.assume_init() }
            .send()
            .map_err(|e| IpcError::new("cannot send on", &run.agent_command(self.k), e))?;
        let _ = self.world_wake.notify();
        Ok(())
    }

    fn resume(
        &mut self,
        wait: Duration,
    ) -> Result<Option<(ResumeHeader, Vec<ControllerState>)>, AgentError> {
        if let Ok(Some(sample)) = self.resume.receive() {
            return Ok(Some((*sample.user_header(), sample.payload().to_vec())));
        }
        let _ = self.wake.timed_wait(|_| {}, wait);
        Ok(None)
    }

    fn wait(&mut self, spin: &mut Spin, world_spins: bool) {
        let frames = &self.frames;
        if world_spins && spin.until(|| frames.has_samples().unwrap_or(false)) {
            // The frames are here; take the wake-up that came with them, without blocking.
            let _ = self.wake.try_wait(|_| {});
        } else {
            let _ = self.wake.timed_wait(|_| {}, WAIT_SLICE);
        }
    }

    fn take_frame(
        &mut self,
        mut judge: impl FnMut(&FrameHeader, usize) -> Result<Answer, AgentError>,
        mut decide: impl FnMut(usize, &RobotFrame) -> RobotCommand,
    ) -> Result<Option<Answer>, AgentError> {
        let Ok(Some(sample)) = self.frames.receive() else {
            return Ok(None);
        };
        let header = *sample.user_header();
        let got = sample.payload();
        let answer = judge(&header, got.len())?;
        if answer != Answer::Commands {
            return Ok(Some(answer));
        }
        let run = &self.run;
        let mut out = self
            .commands
            .loan_slice_uninit(got.len())
            .map_err(|e| IpcError::new("cannot loan on", &run.agent_command(self.k), e))?;
        *out.user_header_mut() = CommandHeader {
            tick: header.tick,
            agent: self.k,
            flags: 0,
        };
        for (i, (slot, frame)) in out.payload_mut().iter_mut().zip(got).enumerate() {
            slot.write(decide(i, frame));
        }
        // SAFETY: every element was written in the loop above.
        unsafe { out.assume_init() }
            .send()
            .map_err(|e| IpcError::new("cannot send on", &run.agent_command(self.k), e))?;
        let _ = self.world_wake.notify();
        Ok(Some(Answer::Commands))
    }

    fn world_alive(&mut self) -> bool {
        match &self.world {
            Some(w) => w.alive(&self.node, &self.info_service),
            None => ipc::publisher_alive(&self.node, &self.info_service),
        }
    }

    fn world_gone_how(&mut self) -> String {
        "its process ended".into()
    }
}
