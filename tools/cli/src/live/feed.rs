//! The feed of `swarm run --live`: a thread that subscribes to the world's lossy `live/*`
//! services, lines the per-tick streams up into ticks ([`swarmlab_recorder::lineup`], as the recorder does), encodes
//! them as a trace file would ([`LiveEncoder`]) and logs them on the live server's
//! channels. It never acknowledges anything, so the world never waits on it; a tick the
//! world overwrote before the feed read it is counted as dropped.

use super::{log, LiveServer, LiveStats};
use foxglove::{RawChannel, Schema};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use swarmlab_ipc::live;
use swarmlab_ipc::{self as ipc, Ipc, IpcError, Side, StreamKind, TickServices};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::Config;
use swarmlab_recorder::lineup::{Round, TickLineUp};
use swarmlab_trace::live::{schemas, LiveEncoder};
use swarmlab_trace::{schema, TOPICS};

/// Longest wait for the world's wake-up: bounds a lost one, and paces the liveness checks.
const IDLE_WAIT: Duration = Duration::from_millis(100);
/// How often the world's liveness is checked while no sample comes.
const LIVENESS_EVERY: Duration = Duration::from_millis(500);

/// The feed thread and the flag that ends it.
pub struct Feed {
    handle: JoinHandle<Result<LiveStats, IpcError>>,
    end: Arc<AtomicBool>,
}

/// The channels of the trace's topics on `server`, in [`TOPICS`] order, with the file's
/// schemas.
pub fn trace_channels(server: &LiveServer) -> Result<Vec<Arc<RawChannel>>, super::LiveError> {
    TOPICS
        .iter()
        .zip(schemas())
        .map(|(topic, (name, encoding, data))| {
            server.channel(
                topic,
                schema::MESSAGE_ENCODING,
                Some(Schema::new(name, encoding, data)),
            )
        })
        .collect()
}

impl Feed {
    /// Starts feeding run `run` (scenario `config`) to `channels` of `server`; the world's
    /// services are waited for up to `connect`.
    pub fn start(
        server: Arc<LiveServer>,
        channels: Vec<Arc<RawChannel>>,
        run: RunPrefix,
        config: Config,
        connect: Duration,
    ) -> Feed {
        let end = Arc::new(AtomicBool::new(false));
        let flag = end.clone();
        let handle = std::thread::Builder::new()
            .name("live-feed".into())
            .spawn(move || pump(&server, &channels, &run, &config, connect, &flag))
            .expect("a thread can be started");
        Feed { handle, end }
    }

    /// Ends the feed (if the world's final sample did not already) and returns what it did.
    pub fn finish(self) -> Result<LiveStats, String> {
        self.end.store(true, Ordering::Relaxed);
        match self.handle.join() {
            Ok(r) => r.map_err(|e| e.to_string()),
            Err(_) => Err("the live feed thread panicked".into()),
        }
    }
}

struct Ports {
    lineup: TickLineUp,
    /// The streams' services: the lead one's publisher is the world.
    services: TickServices,
    wake: iceoryx2::port::listener::Listener<Ipc>,
}

fn open(
    node: &iceoryx2::prelude::Node<Ipc>,
    run: &RunPrefix,
    config: &Config,
    until: Instant,
    end: &AtomicBool,
) -> Result<Ports, IpcError> {
    let ring = live::live_buffer(config.robots);
    let services = ipc::open_waiting(until, end, || {
        TickServices::new(node, run, StreamKind::Live, config.robots, Side::Open)
    })?;
    let lineup = TickLineUp::subscribe(&services, run, StreamKind::Live, Some(ring))?;
    let wake = ipc::open_waiting(until, end, || {
        live::live_wake_service(node, run, Side::Open)
    })?
    .listener_builder()
    .create()
    .map_err(|e| IpcError::new("cannot listen on", &run.live_wake(), e))?;
    Ok(Ports {
        lineup,
        services,
        wake,
    })
}

fn pump(
    server: &LiveServer,
    channels: &[Arc<RawChannel>],
    run: &RunPrefix,
    config: &Config,
    connect: Duration,
    end: &AtomicBool,
) -> Result<LiveStats, IpcError> {
    let node = ipc::node(&run.node("live"))?;
    let ports = open(&node, run, config, Instant::now() + connect, end)?;
    let mut encoder = LiveEncoder::new(config);
    let mut stats = LiveStats::default();
    let mut next_seq: Option<u64> = None;
    let mut world_gone = false;
    let mut last_liveness = Instant::now();
    // The world's process, watched without listing every node of the system.
    let world = swarmlab_ipc::watch::PeerWatch::of_publisher_or_ask(&node, &ports.services.robots);
    let mut lineup = ports.lineup;
    loop {
        if !channels.iter().any(|c| c.has_sinks()) {
            // Nobody watches: the rings are emptied and nothing is encoded or counted; a
            // viewer that subscribes gets a whole scene (`restart`) from the next tick.
            let (final_seen, any) = lineup.discard();
            next_seq = None;
            if final_seen {
                break;
            }
            encoder.restart();
            if any {
                continue;
            }
        }
        let round = lineup.round(world_gone, |sample| {
            if let Some(n) = next_seq {
                stats.ticks_dropped += sample.seq.saturating_sub(n);
            }
            next_seq = Some(sample.seq + 1);
            if server.take_subscribed() {
                encoder.restart();
            }
            let wanted = std::array::from_fn(|k| channels[k].has_sinks());
            encoder.encode_tick(sample, wanted, |slot, t, bytes| {
                log(&channels[slot], t, bytes);
                stats.messages_sent += 1;
            });
            stats.ticks_served += 1;
            Ok::<(), std::convert::Infallible>(())
        });
        let progressed = match round {
            Ok(Round::Final(h)) => {
                if let Some(n) = next_seq {
                    stats.ticks_dropped += h.seq.saturating_sub(n);
                }
                break;
            }
            Ok(Round::Tick(_) | Round::Moved) => true,
            Ok(Round::Waiting | Round::Empty) => false,
            Err(never) => match never {},
        };
        if progressed {
            continue;
        }
        if world_gone || end.load(Ordering::Relaxed) {
            break;
        }
        if last_liveness.elapsed() >= LIVENESS_EVERY {
            last_liveness = Instant::now();
            if !world.alive(&node, &ports.services.robots) {
                // Serve what it sent before it ended, then stop.
                world_gone = true;
                continue;
            }
        }
        let _ = ports.wake.timed_wait(|_| {}, IDLE_WAIT);
    }
    stats.viewers = server.viewers();
    Ok(stats)
}
