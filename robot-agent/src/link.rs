//! What every link from an agent to its world shares, over shared memory
//! ([`crate::local`]) or the network ([`crate::remote`]): how to join ([`AgentOptions`]),
//! how it ends ([`AgentExit`], [`AgentError`]), the [`WorldLink`] trait the agent loop
//! ([`crate::agent`]) drives, and the checks of what the world announced.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;
use swarmlab_ipc::spin::Spin;
use swarmlab_ipc::IpcError;
use swarmlab_protocol::info::PROTOCOL_VERSION;
use swarmlab_protocol::layout;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{
    ControllerState, FrameHeader, Model, Readings, ResumeHeader, RobotCommand, RobotFrame, RunInfo,
};

/// Longest single wait for the world's wake-up: a lost wake-up costs at most this.
pub(crate) const WAIT_SLICE: Duration = Duration::from_millis(50);
/// First polling interval while waiting for the world to appear (start-up only); it doubles
/// up to [`JOIN_POLL_MAX`], so hundreds of agents started before their world do not keep
/// the cores busy asking for it.
pub(crate) const JOIN_POLL: Duration = Duration::from_millis(20);
/// Longest polling interval while waiting for the world to appear.
pub(crate) const JOIN_POLL_MAX: Duration = Duration::from_millis(250);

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
