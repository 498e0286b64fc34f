//! `ipc`: the iceoryx2 set-up both sides of every service share. The world creates each
//! service, agents and observers open it; both go through these functions so the limits
//! (nodes, publishers, buffers, event ids) always agree. The defaults that bite are set
//! explicitly: a service admits 20 nodes by default, and every listener wait walks all
//! event ids up to `event_id_max_value`.

use crate::command::{CommandHeader, RobotCommand};
use crate::frame::{FrameHeader, RobotFrame};
use crate::info::{RunInfo, WorldStatus};
use crate::names::RunPrefix;
use crate::state::{ControllerState, ResumeHeader};
use crate::trace::{
    trace_buffer, PuckRecord, RecorderAck, RobotRecord, ScenarioText, TraceEvent, TraceHeader,
};
use iceoryx2::port::event_id::EventId;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::fmt::Debug;

/// The iceoryx2 service flavour every process uses: shared memory between processes.
pub type Ipc = ipc::Service;

/// Event id an agent notifies after publishing commands.
pub const EVENT_COMMANDS: EventId = EventId::new(0);
/// Event id the world notifies after publishing frames.
pub const EVENT_FRAMES: EventId = EventId::new(0);
/// Event id the world notifies when trace samples wait for the recorder.
pub const EVENT_TRACE: EventId = EventId::new(0);
/// Event id iceoryx2 sends when a dead notifier's resources are cleaned up.
pub const EVENT_NOTIFIER_DEAD: EventId = EventId::new(1);

/// Observers (recorder, progress bars, tests) a service admits beyond the run's own processes.
pub const OBSERVERS: usize = 8;

/// An iceoryx2 operation failed; names the operation and the service.
#[derive(Debug, thiserror::Error)]
#[error("{what} '{service}': {detail}")]
pub struct IpcError {
    /// What was attempted.
    pub what: &'static str,
    /// The service or node name.
    pub service: String,
    /// The iceoryx2 error.
    pub detail: String,
}

impl IpcError {
    /// Builds the error from any iceoryx2 error.
    pub fn new(what: &'static str, service: &str, e: impl Debug) -> IpcError {
        IpcError {
            what,
            service: service.to_string(),
            detail: format!("{e:?}"),
        }
    }
}

/// Whether this side creates a service (the world) or opens one that exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Create it; fails if it exists.
    Create,
    /// Open it; fails if it does not exist (yet).
    Open,
}

/// Creates this process's node, with iceoryx2's own signal handling off (processes install
/// their own), and clears what dead nodes of earlier runs left behind.
pub fn node(name: &str) -> Result<Node<Ipc>, IpcError> {
    // iceoryx2 warns on stderr that no config file exists; errors still show.
    set_log_level_from_env_or(LogLevel::Error);
    let node_name: NodeName = name
        .try_into()
        .map_err(|e| IpcError::new("invalid node name", name, e))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| IpcError::new("cannot create node", name, e))?;
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

/// Opens a service that may not be there yet, or not openable for a moment: its creator is
/// still setting up (the world creates its services one after another), or a dead node's
/// clean-up is under way. `open` is tried again every 10 ms until it succeeds, `until`
/// passes or `stop` is set; then its last error is returned.
pub fn open_waiting<T>(
    until: std::time::Instant,
    stop: &std::sync::atomic::AtomicBool,
    mut open: impl FnMut() -> Result<T, IpcError>,
) -> Result<T, IpcError> {
    loop {
        match open() {
            Ok(v) => return Ok(v),
            Err(e)
                if std::time::Instant::now() >= until
                    || stop.load(std::sync::atomic::Ordering::Relaxed) =>
            {
                return Err(e)
            }
            Err(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
        }
    }
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    name.try_into()
        .map_err(|e| IpcError::new("invalid service name", name, e))
}

macro_rules! finish {
    ($builder:expr, $side:expr, $name:expr) => {
        match $side {
            Side::Create => $builder
                .create()
                .map_err(|e| IpcError::new("cannot create service", &$name, e)),
            Side::Open => $builder
                .open()
                .map_err(|e| IpcError::new("cannot open service", &$name, e)),
        }
    };
}

/// Run information: one publisher (the world), history of one for late joiners.
pub fn info_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    agents: usize,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, RunInfo, ()>, IpcError> {
    let name = run.info();
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<RunInfo>()
        .max_publishers(1)
        .max_subscribers(agents + OBSERVERS)
        .max_nodes(agents + OBSERVERS + 1)
        .history_size(1)
        .subscriber_max_buffer_size(1);
    finish!(b, side, name)
}

/// Run progress: one publisher (the world), history of one.
pub fn status_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, WorldStatus, ()>, IpcError> {
    let name = run.status();
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<WorldStatus>()
        .max_publishers(1)
        .max_subscribers(OBSERVERS)
        .max_nodes(OBSERVERS + 1)
        .history_size(1)
        .subscriber_max_buffer_size(1);
    finish!(b, side, name)
}

/// The event every agent notifies once its commands are out; the world listens.
pub fn world_wake_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    agents: usize,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    let name = run.world_wake();
    let b = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(agents + OBSERVERS)
        .max_listeners(2)
        .max_nodes(agents + OBSERVERS + 1)
        .event_id_max_value(EVENT_NOTIFIER_DEAD.as_value())
        .notifier_dead_event(EVENT_NOTIFIER_DEAD)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event();
    finish!(b, side, name)
}

/// Frames of agent block `k`: the world publishes one slice of `RobotFrame` per tick.
pub fn frame_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    k: u32,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [RobotFrame], FrameHeader>, IpcError> {
    let name = run.agent_frame(k);
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[RobotFrame]>()
        .user_header::<FrameHeader>()
        .max_publishers(1)
        .max_subscribers(2 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(4)
        .history_size(1)
        .enable_safe_overflow(true);
    finish!(b, side, name)
}

/// Commands of agent block `k`: exactly one publisher may exist, so exactly one live
/// process owns the block's robots.
pub fn command_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    k: u32,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [RobotCommand], CommandHeader>, IpcError> {
    let name = run.agent_command(k);
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[RobotCommand]>()
        .user_header::<CommandHeader>()
        .max_publishers(1)
        .max_subscribers(1 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(4)
        .history_size(0)
        .enable_safe_overflow(true);
    finish!(b, side, name)
}

/// The world's answer to block `k`'s hello: one slice of controller states. No history: an
/// agent subscribes before its hello, so it receives exactly the answer to it.
pub fn resume_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    k: u32,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [ControllerState], ResumeHeader>, IpcError> {
    let name = run.agent_resume(k);
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[ControllerState]>()
        .user_header::<ResumeHeader>()
        .max_publishers(1)
        .max_subscribers(2 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(2)
        .history_size(0)
        .enable_safe_overflow(true);
    finish!(b, side, name)
}

/// The event the world notifies once block `k`'s frames are out; the agent listens.
pub fn agent_wake_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    k: u32,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    let name = run.agent_wake(k);
    let b = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(1 + OBSERVERS)
        .max_listeners(2)
        .max_nodes(2 + OBSERVERS)
        .event_id_max_value(EVENT_NOTIFIER_DEAD.as_value())
        .notifier_dead_event(EVENT_NOTIFIER_DEAD)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event();
    finish!(b, side, name)
}

/// Subscribers a trace service admits: the recorder, and a resumed recorder beside a dying one.
pub const TRACE_SUBSCRIBERS: usize = 2;

macro_rules! trace_service {
    ($(#[$doc:meta])* $fn:ident, $name:ident, $record:ty) => {
        $(#[$doc])*
        pub fn $fn(
            node: &Node<Ipc>,
            run: &RunPrefix,
            robots: u32,
            side: Side,
        ) -> Result<publish_subscribe::PortFactory<Ipc, [$record], TraceHeader>, IpcError> {
            let name = run.$name();
            let b = node
                .service_builder(&service_name(&name)?)
                .publish_subscribe::<[$record]>()
                .user_header::<TraceHeader>()
                .max_publishers(1)
                .max_subscribers(TRACE_SUBSCRIBERS)
                .max_nodes(TRACE_SUBSCRIBERS + 2)
                .subscriber_max_buffer_size(trace_buffer(robots))
                .history_size(0)
                .enable_safe_overflow(false);
            finish!(b, side, name)
        }
    };
}

trace_service!(
    /// Robot records after each step; lossless (no overflow), paced by the recorder's acks.
    trace_robots_service,
    trace_robots,
    RobotRecord
);
trace_service!(
    /// Puck records after each step.
    trace_pucks_service,
    trace_pucks,
    PuckRecord
);
trace_service!(
    /// The events of each step (a slice that may be empty).
    trace_events_service,
    trace_events,
    TraceEvent
);

/// The event the world notifies when trace samples wait for the recorder (every few ticks,
/// before it waits on the recorder, and after the final sample); the recorder listens, and
/// its listener also wakes when the world's process dies.
pub fn trace_wake_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    let name = run.trace_wake();
    let b = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(1)
        .max_listeners(TRACE_SUBSCRIBERS)
        .max_nodes(TRACE_SUBSCRIBERS + 2)
        .event_id_max_value(EVENT_NOTIFIER_DEAD.as_value())
        .notifier_dead_event(EVENT_NOTIFIER_DEAD)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event();
    finish!(b, side, name)
}

/// The recorder's acknowledgements: it publishes how far it has written, then notifies
/// `world/wake`.
pub fn recorder_ack_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, RecorderAck, ()>, IpcError> {
    let name = run.recorder_ack();
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<RecorderAck>()
        .max_publishers(TRACE_SUBSCRIBERS)
        .max_subscribers(1)
        .max_nodes(TRACE_SUBSCRIBERS + 2)
        .subscriber_max_buffer_size(16)
        .history_size(0)
        .enable_safe_overflow(true);
    finish!(b, side, name)
}

/// The validated scenario as TOML, one publisher (the world), history of one.
pub fn scenario_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, ScenarioText, ()>, IpcError> {
    let name = run.scenario();
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<ScenarioText>()
        .max_publishers(1)
        .max_subscribers(OBSERVERS)
        .max_nodes(OBSERVERS + 1)
        .history_size(1)
        .subscriber_max_buffer_size(1);
    finish!(b, side, name)
}

/// Whether some publisher of `service` belongs to a node whose process is alive. A process
/// killed without clean-up leaves its publisher registered; its node reads as dead.
pub fn publisher_alive<P, H>(
    node: &Node<Ipc>,
    service: &publish_subscribe::PortFactory<Ipc, P, H>,
) -> bool
where
    P: IceoryxSend + Debug + ?Sized,
    H: Debug + ZeroCopySend,
{
    let mut alive = false;
    service.dynamic_config().list_publishers(|details| {
        if let Ok(Some(NodeState::Alive(_))) = Node::<Ipc>::state_of(node.config(), details.node_id)
        {
            alive = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    });
    alive
}

/// The pid of a live process with a node named `name` (a world of the same run prefix,
/// say), if there is one. Dead nodes do not count.
pub fn live_node_pid(name: &str) -> Option<i32> {
    use iceoryx2::node::NodeView;
    // As in `node`: iceoryx2's warning that no config file exists is noise here.
    set_log_level_from_env_or(LogLevel::Error);
    let mut pid = None;
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = view.details() {
                if d.name().as_str() == name {
                    pid = Some(d.process_id().value());
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    });
    pid
}

/// Process ids of the live processes that publish on `service` (the owner of a block, the
/// world, the recorder).
pub fn publisher_pids<P, H>(
    node: &Node<Ipc>,
    service: &publish_subscribe::PortFactory<Ipc, P, H>,
) -> Vec<i32>
where
    P: IceoryxSend + Debug + ?Sized,
    H: Debug + ZeroCopySend,
{
    use iceoryx2::node::NodeView;
    let mut pids = Vec::new();
    service.dynamic_config().list_publishers(|details| {
        if let Ok(Some(NodeState::Alive(view))) =
            Node::<Ipc>::state_of(node.config(), details.node_id)
        {
            if let Some(d) = view.details() {
                pids.push(d.process_id().value());
            }
        }
        CallbackProgression::Continue
    });
    pids.sort_unstable();
    pids.dedup();
    pids
}
