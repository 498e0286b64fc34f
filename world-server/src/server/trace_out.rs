//! Trace output and recorder pacing: [`TracePorts`] publishes each tick's trace sample (every
//! robot, every puck, the step's events) for a recorder, reads the recorder's
//! acknowledgements, holds the world back while the recorder is more than a window behind,
//! and at the end waits (bounded) for the recorder to finish its file.

use super::streams::TickStreams;
use super::WAIT_SLICE;
use crate::events::WorldEvent;
use crate::trace::TickInput;
use crate::world::World;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;
use iceoryx2::service::port_factory::publish_subscribe;
use std::time::{Duration, Instant};
use swarmlab_ipc::{self as ipc, Ipc, IpcError, Side, StreamKind, TickServices};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::trace::ACK_HELLO;
use swarmlab_protocol::{Config, RecorderAck, TraceEvent};

/// How long the world waits at the end for the recorder to finish its file.
const RECORDER_FINISH_TIMEOUT: Duration = Duration::from_secs(30);

/// The trace publishers and the recorder's acknowledgements.
pub(super) struct TracePorts {
    streams: TickStreams,
    acks: Subscriber<Ipc, RecorderAck, ()>,
    ack_service: publish_subscribe::PortFactory<Ipc, RecorderAck, ()>,
    /// Wakes the recorder: every `wake_every` samples, before waiting on it, at the end.
    wake: Notifier<Ipc>,
    wake_every: u64,
    /// Samples published since the recorder was last woken.
    unannounced: u64,
    /// The next trace tick the recorder waits for; `None` while no recorder is attached.
    pub(super) recorder_next: Option<u64>,
    window: u64,
    /// Events the server adds to the next sample (agents joining, leaving, missing).
    pub(super) pending: Vec<TraceEvent>,
    /// The final sample is out: the recorder's last acknowledgement ends the run's trace.
    finishing: bool,
}

impl TracePorts {
    pub(super) fn open(
        node: &Node<Ipc>,
        run: &RunPrefix,
        cfg: &Config,
    ) -> Result<TracePorts, IpcError> {
        let streams = TickStreams::create(
            TickServices::new(node, run, StreamKind::Trace, cfg.robots, Side::Create)?,
            cfg,
        )?;
        let ack_service = ipc::recorder_ack_service(node, run, Side::Create)?;
        let acks = ack_service
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::new("cannot subscribe to", &run.recorder_ack(), e))?;
        let wake = ipc::trace_wake_service(node, run, Side::Create)?
            .notifier_builder()
            .default_event_id(ipc::EVENT_TRACE)
            .create()
            .map_err(|e| IpcError::new("cannot create notifier on", &run.trace_wake(), e))?;
        let window = swarmlab_protocol::trace::trace_window(cfg.robots);
        Ok(TracePorts {
            streams,
            acks,
            ack_service,
            wake,
            // Half the window: the recorder is woken well before the world would wait on it.
            wake_every: (window / 2).max(1),
            unannounced: 0,
            recorder_next: None,
            window,
            pending: Vec::with_capacity(cfg.agents as usize * 2),
            finishing: false,
        })
    }

    /// Reads the recorder's acknowledgements; a hello attaches it.
    pub(super) fn drain_acks(&mut self) {
        while let Ok(Some(ack)) = self.acks.receive() {
            let ack = *ack.payload();
            if ack.flags & ACK_HELLO != 0 {
                if self.recorder_next.is_none() {
                    eprintln!("world-server: recorder attached at tick {}", ack.next_tick);
                }
                self.recorder_next = Some(ack.next_tick);
            } else if ack.next_tick == u64::MAX && !self.finishing {
                // A recorder stopped before the run's end has finished its file: the world
                // goes on without it, publishing nothing, until another attaches.
                if self.recorder_next.take().is_some() {
                    eprintln!("world-server: the recorder finished its file; going on without it");
                }
            } else if let Some(next) = self.recorder_next.as_mut() {
                *next = (*next).max(ack.next_tick);
            }
        }
    }

    /// Waits while the recorder is more than a window behind `tick`; detaches a recorder
    /// whose process is gone.
    fn pace(&mut self, node: &Node<Ipc>, listener: &Listener<Ipc>, tick: u64) {
        self.drain_acks();
        while let Some(next) = self.recorder_next {
            if tick < next.saturating_add(self.window) {
                return;
            }
            self.wake_recorder();
            if !ipc::publisher_alive(node, &self.ack_service) {
                eprintln!("world-server: the recorder is gone at tick {tick}; going on without it");
                self.recorder_next = None;
                let _ = node.try_cleanup_dead_nodes();
                return;
            }
            let _ = listener.timed_wait(|_| {}, WAIT_SLICE);
            self.drain_acks();
        }
    }

    /// Publishes trace sample `tick`: every robot, every puck, the step's events.
    pub(super) fn publish(
        &mut self,
        node: &Node<Ipc>,
        listener: &Listener<Ipc>,
        world: &World,
        events: &[WorldEvent],
    ) -> Result<(), IpcError> {
        let tick = world.tick();
        self.pace(node, listener, tick);
        if self.recorder_next.is_none() {
            self.pending.clear();
            return Ok(());
        }
        let input = TickInput {
            world,
            events,
            pending: &self.pending,
        };
        self.streams.send_tick(&input).map_err(|(stream, e)| {
            IpcError::new("cannot loan on", &format!("trace/{stream}"), e)
        })?;
        self.pending.clear();
        self.streams.seq += 1;
        self.unannounced += 1;
        if self.unannounced >= self.wake_every {
            self.wake_recorder();
        }
        Ok(())
    }

    /// Tells the recorder that samples are waiting (one wake-up for a batch of ticks: the
    /// recorder is not in the lockstep, and a notification per tick would cost the world a
    /// system call per tick).
    fn wake_recorder(&mut self) {
        let _ = self.wake.notify();
        self.unannounced = 0;
    }

    /// Tells the recorder the run is over and waits (bounded) until it has finished its file.
    pub(super) fn finish(&mut self, node: &Node<Ipc>, listener: &Listener<Ipc>, world: &World) {
        if self.recorder_next.is_none() {
            return;
        }
        self.finishing = true;
        self.streams.send_final(world);
        self.wake_recorder();
        let until = Instant::now() + RECORDER_FINISH_TIMEOUT;
        while Instant::now() < until {
            self.drain_acks();
            match self.recorder_next {
                Some(u64::MAX) | None => return,
                Some(_) if !ipc::publisher_alive(node, &self.ack_service) => return,
                Some(_) => {
                    let _ = listener.timed_wait(|_| {}, WAIT_SLICE);
                }
            }
        }
        eprintln!("world-server: the recorder did not finish its file in time");
    }
}
