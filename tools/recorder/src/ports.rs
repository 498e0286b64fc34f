//! The recorder's ports on the world's trace services: the streams' subscribers (lined up
//! into ticks), the acknowledgement publisher, the world's wake-up notifier and the
//! listener of its `trace/wake` event.

use crate::lineup::TickLineUp;
use crate::RecorderError;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::Node;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use swarmlab_ipc::{self as ipc, Ipc, Side, StreamKind, TickServices};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{Config, RecorderAck};

/// The ports of one recording, opened by [`open_ports`].
pub(crate) struct Ports {
    pub(crate) lineup: TickLineUp,
    /// The streams' services: the lead one's publisher is the world.
    pub(crate) services: TickServices,
    pub(crate) acks: Publisher<Ipc, RecorderAck, ()>,
    pub(crate) wake: Notifier<Ipc>,
    /// The world's wake-ups: trace samples are waiting.
    pub(crate) samples: Listener<Ipc>,
    /// How far the world runs ahead of the last acknowledgement before it waits.
    pub(crate) window: u64,
}

impl Ports {
    /// Acknowledges `next_tick`. `wake`: also notify the world, which may be waiting for
    /// it (an acknowledgement it is not waiting for is read at its next tick, without a
    /// wake-up in the middle of its lockstep).
    pub(crate) fn ack(&self, next_tick: u64, flags: u32, wake: bool) {
        let _ = self.acks.send_copy(RecorderAck {
            next_tick,
            flags,
            pad: 0,
        });
        if wake {
            let _ = self.wake.notify();
        }
    }
}

/// Opens the trace services (waiting for the world to create them), subscribes, and opens
/// the acknowledgement publisher and the world's wake-up notifier.
pub(crate) fn open_ports(
    node: &Node<Ipc>,
    run: &RunPrefix,
    config: &Config,
    until: Instant,
    stop: &AtomicBool,
) -> Result<Ports, RecorderError> {
    // The world creates its services one after another (`trace/wake` after the streams'):
    // every one is waited for, within the same time.
    let services = loop {
        match TickServices::new(node, run, StreamKind::Trace, config.robots, Side::Open) {
            Ok(s) => match ipc::recorder_ack_service(node, run, Side::Open) {
                Ok(_) => break s,
                Err(e) if Instant::now() >= until => return Err(e.into()),
                Err(_) => {}
            },
            Err(e) if Instant::now() >= until => {
                return Err(RecorderError::NoWorld {
                    run: run.to_string(),
                    what: "came up",
                    detail: format!(": {e}"),
                })
            }
            Err(_) => {}
        }
        if stop.load(Ordering::Relaxed) {
            return Err(RecorderError::Stopped("before the world came up"));
        }
        let _ = node.wait(Duration::from_millis(10));
    };
    let lineup = TickLineUp::subscribe(&services, run, StreamKind::Trace, None)?;
    let acks = ipc::open_waiting(until, stop, || {
        ipc::recorder_ack_service(node, run, Side::Open)
    })?
    .publisher_builder()
    .create()
    .map_err(|e| ipc::IpcError::new("cannot create publisher on", &run.recorder_ack(), e))?;
    let wake = ipc::open_waiting(until, stop, || {
        ipc::world_wake_service(node, run, 1, Side::Open)
    })?
    .notifier_builder()
    .default_event_id(ipc::EVENT_COMMANDS)
    .create()
    .map_err(|e| ipc::IpcError::new("cannot create notifier on", &run.world_wake(), e))?;
    let samples = ipc::open_waiting(until, stop, || {
        ipc::trace_wake_service(node, run, Side::Open)
    })?
    .listener_builder()
    .create()
    .map_err(|e| ipc::IpcError::new("cannot listen on", &run.trace_wake(), e))?;
    Ok(Ports {
        lineup,
        services,
        acks,
        wake,
        samples,
        window: swarmlab_protocol::trace::trace_window(config.robots),
    })
}
