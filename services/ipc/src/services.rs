//! One builder per iceoryx2 service of a run, with its limits: the world creates each one,
//! agents and observers open it, and both sides agree on nodes, publishers, buffers and event
//! ids because both come through here.

use crate::{Ipc, IpcError, Side, EVENT_NOTIFIER_DEAD, OBSERVERS};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::fmt::Debug;
use swarmlab_protocol::command::{CommandHeader, RobotCommand};
use swarmlab_protocol::frame::{FrameHeader, RobotFrame};
use swarmlab_protocol::info::{RunInfo, WorldStatus};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::state::{ControllerState, ResumeHeader};
use swarmlab_protocol::trace::{
    trace_buffer, RecorderAck, ScenarioText, StreamRecord, TraceHeader,
};

pub(crate) fn service_name(name: &str) -> Result<ServiceName, IpcError> {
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
pub fn world_wake_service<S: iceoryx2::service::Service>(
    node: &Node<S>,
    run: &RunPrefix,
    agents: usize,
    side: Side,
) -> Result<event::PortFactory<S>, IpcError> {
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

/// How one of the world's record streams (robots, pucks or events after each step) is
/// served: `trace/*` for the recorder, `live/*` for a live viewer.
#[derive(Debug, Clone, Copy)]
pub struct StreamLimits {
    /// Subscribers the service admits.
    pub subscribers: usize,
    /// Nodes the service admits.
    pub nodes: usize,
    /// Samples a subscriber holds.
    pub buffer: usize,
    /// A full subscriber loses its oldest sample (`live/*`) rather than holding the
    /// publisher back (`trace/*`).
    pub safe_overflow: bool,
}

/// The service of a record stream named `name`: one publisher (the world), slices of `R`
/// behind a [`TraceHeader`], no history.
pub fn stream_service<R: Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: String,
    limits: StreamLimits,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [R], TraceHeader>, IpcError> {
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[R]>()
        .user_header::<TraceHeader>()
        .max_publishers(1)
        .max_subscribers(limits.subscribers)
        .max_nodes(limits.nodes)
        .subscriber_max_buffer_size(limits.buffer)
        .history_size(0)
        .enable_safe_overflow(limits.safe_overflow);
    finish!(b, side, name)
}

/// The limits of the `trace/*` streams: lossless, paced by the recorder's acknowledgements.
fn trace_limits(robots: u32) -> StreamLimits {
    StreamLimits {
        subscribers: TRACE_SUBSCRIBERS,
        nodes: TRACE_SUBSCRIBERS + 2,
        buffer: trace_buffer(robots),
        safe_overflow: false,
    }
}

/// Which services of the per-tick streams: the recorder's (`trace/*`, lossless, paced by its
/// acknowledgements) or a live viewer's (`live/*`, lossy rings).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamKind {
    /// `trace/<stream>`.
    Trace,
    /// `live/<stream>`.
    Live,
}

impl StreamKind {
    /// The name of the service of `stream` of this kind in `run`.
    pub fn service_name(self, run: &RunPrefix, stream: &str) -> String {
        match self {
            StreamKind::Trace => run.trace_stream(stream),
            StreamKind::Live => run.live_stream(stream),
        }
    }

    /// The limits of this kind's services in a run of `robots` robots.
    pub fn limits(self, robots: u32) -> StreamLimits {
        match self {
            StreamKind::Trace => trace_limits(robots),
            StreamKind::Live => crate::live::live_limits(robots),
        }
    }
}

/// The service of the per-tick stream of `R`s of this kind: one publisher (the world),
/// slices of `R` behind a [`TraceHeader`], no history.
pub fn tick_stream_service<R: StreamRecord>(
    node: &Node<Ipc>,
    run: &RunPrefix,
    kind: StreamKind,
    robots: u32,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [R], TraceHeader>, IpcError> {
    stream_service(
        node,
        kind.service_name(run, R::NAME),
        kind.limits(robots),
        side,
    )
}

/// The service of one per-tick stream of records `R`.
pub type TickService<R> = publish_subscribe::PortFactory<Ipc, [R], TraceHeader>;

macro_rules! tick_services {
    (lead: $lf:ident: $lr:ty; companions: $($f:ident: $r:ty),*) => {
        /// The services of every per-tick stream of one kind, one field per stream of
        /// `for_each_tick_stream!`.
        pub struct TickServices {
            /// The lead stream's.
            pub $lf: TickService<$lr>,
            $(
                #[doc = concat!("The `", stringify!($f), "` stream's.")]
                pub $f: TickService<$r>,
            )*
        }

        impl TickServices {
            /// Creates (the world) or opens every stream's service of `kind`, the lead
            /// stream's first.
            pub fn new(
                node: &Node<Ipc>,
                run: &RunPrefix,
                kind: StreamKind,
                robots: u32,
                side: Side,
            ) -> Result<TickServices, IpcError> {
                Ok(TickServices {
                    $lf: tick_stream_service(node, run, kind, robots, side)?,
                    $($f: tick_stream_service(node, run, kind, robots, side)?,)*
                })
            }
        }
    };
}
swarmlab_protocol::for_each_tick_stream!(tick_services);

/// The event the world notifies when trace samples wait for the recorder (every few ticks,
/// before it waits on the recorder, and after the final sample); the recorder listens, and
/// its listener also wakes when the world's process dies.
pub fn trace_wake_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    // Only the limits' subscriber and node counts apply to an event.
    stream_wake_service(node, run.trace_wake(), trace_limits(0), side)
}

/// The wake-up event of a record stream's readers, named `name`: one notifier (the world),
/// as many listeners as the streams have subscribers; a listener also wakes when the world's
/// process dies.
pub fn stream_wake_service(
    node: &Node<Ipc>,
    name: String,
    limits: StreamLimits,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    let b = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(1)
        .max_listeners(limits.subscribers)
        .max_nodes(limits.nodes)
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
