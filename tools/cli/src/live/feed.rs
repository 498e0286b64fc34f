//! The feed of `swarm run --live`: a thread that subscribes to the world's lossy `live/*`
//! services, lines the three streams up into ticks ([`swarmlab_trace::assemble`]), encodes
//! them as a trace file would ([`LiveEncoder`]) and logs them on the live server's
//! channels. It never acknowledges anything, so the world never waits on it; a tick the
//! world overwrote before the feed read it is counted as dropped.

use super::{log, LiveServer, LiveStats};
use foxglove::{RawChannel, Schema};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::sample::Sample;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use swarmlab_services::ipc::{self, Ipc, IpcError, Side};
use swarmlab_services::live;
use swarmlab_services::names::RunPrefix;
use swarmlab_services::trace::TRACE_FINAL;
use swarmlab_services::{Config, PuckRecord, RobotRecord, TraceEvent, TraceHeader};
use swarmlab_trace::assemble::{Action, Assembler, Head};
use swarmlab_trace::live::{schemas, LiveEncoder};
use swarmlab_trace::{schema, TickSample, TOPICS};

/// Longest wait for the world's wake-up: bounds a lost one, and paces the liveness checks.
const IDLE_WAIT: Duration = Duration::from_millis(100);
/// How often the world's liveness is checked while no sample comes.
const LIVENESS_EVERY: Duration = Duration::from_millis(500);

type LiveSub<T> = Subscriber<Ipc, [T], TraceHeader>;
type LiveSample<T> = Sample<Ipc, [T], TraceHeader>;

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
    robots: LiveSub<RobotRecord>,
    pucks: LiveSub<PuckRecord>,
    events: LiveSub<TraceEvent>,
    robots_service: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        Ipc,
        [RobotRecord],
        TraceHeader,
    >,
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
    let sub_err = |name: String| move |e| IpcError::new("cannot subscribe to", &name, e);
    let robots_service = ipc::open_waiting(until, end, || {
        live::live_robots_service(node, run, config.robots, Side::Open)
    })?;
    let robots = robots_service
        .subscriber_builder()
        .buffer_size(ring)
        .create()
        .map_err(sub_err(run.live_robots()))?;
    let pucks = ipc::open_waiting(until, end, || {
        live::live_pucks_service(node, run, config.robots, Side::Open)
    })?
    .subscriber_builder()
    .buffer_size(ring)
    .create()
    .map_err(sub_err(run.live_pucks()))?;
    let events = ipc::open_waiting(until, end, || {
        live::live_events_service(node, run, config.robots, Side::Open)
    })?
    .subscriber_builder()
    .buffer_size(ring)
    .create()
    .map_err(sub_err(run.live_events()))?;
    let wake = ipc::open_waiting(until, end, || {
        live::live_wake_service(node, run, Side::Open)
    })?
    .listener_builder()
    .create()
    .map_err(|e| IpcError::new("cannot listen on", &run.live_wake(), e))?;
    Ok(Ports {
        robots,
        pucks,
        events,
        robots_service,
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
    let mut robots: Option<LiveSample<RobotRecord>> = None;
    let mut pucks: Option<LiveSample<PuckRecord>> = None;
    let mut events: Option<LiveSample<TraceEvent>> = None;
    let mut assembly = Assembler::new();
    let mut next_seq: Option<u64> = None;
    let mut world_gone = false;
    let mut last_liveness = Instant::now();
    loop {
        let mut progressed = false;
        if !channels.iter().any(|c| c.has_sinks()) {
            // Nobody watches: the rings are emptied and nothing is encoded or counted; a
            // viewer that subscribes gets a whole scene (`restart`) from the next tick.
            let (final_seen, any) = idle_drain(&ports, &mut robots, &mut pucks, &mut events);
            next_seq = None;
            if final_seen {
                break;
            }
            encoder.restart();
            if any {
                continue;
            }
        } else {
            if robots.is_none() {
                robots = ports.robots.receive().ok().flatten();
            }
            if pucks.is_none() {
                pucks = ports.pucks.receive().ok().flatten();
            }
            if events.is_none() {
                events = ports.events.receive().ok().flatten();
            }
        }
        if let Some(r) = &robots {
            let h = *r.user_header();
            let head = |h: &TraceHeader| Head {
                seq: h.seq,
                tick: h.tick,
            };
            let plan = assembly.plan(
                head(&h),
                h.flags & TRACE_FINAL != 0,
                pucks.as_ref().map(|p| head(p.user_header())),
                events.as_ref().map(|e| head(e.user_header())),
                world_gone,
            );
            if plan.drop_pucks {
                pucks = None;
                progressed = true;
            }
            if plan.drop_events {
                events = None;
                progressed = true;
            }
            match plan.action {
                Action::Final => {
                    if let Some(n) = next_seq {
                        stats.ticks_dropped += h.seq.saturating_sub(n);
                    }
                    break;
                }
                Action::Wait => {}
                Action::SkipRobots => {
                    robots = None;
                    continue;
                }
                Action::Write {
                    pucks: with_pucks,
                    events: with_events,
                } => {
                    if let Some(n) = next_seq {
                        stats.ticks_dropped += h.seq.saturating_sub(n);
                    }
                    next_seq = Some(h.seq + 1);
                    if server.take_subscribed() {
                        encoder.restart();
                    }
                    let wanted = std::array::from_fn(|k| channels[k].has_sinks());
                    let sample = TickSample {
                        seq: h.seq,
                        tick: h.tick,
                        robots: r.payload(),
                        pucks: pucks.as_ref().filter(|_| with_pucks).map(|p| p.payload()),
                        events: events.as_ref().filter(|_| with_events).map(|e| e.payload()),
                    };
                    encoder.encode_tick(&sample, wanted, |slot, t, bytes| {
                        log(&channels[slot], t, bytes);
                        stats.messages_sent += 1;
                    });
                    stats.ticks_served += 1;
                    if with_pucks {
                        pucks = None;
                    }
                    if with_events {
                        events = None;
                    }
                    robots = None;
                    progressed = true;
                }
            }
        }
        if progressed {
            continue;
        }
        if world_gone || end.load(Ordering::Relaxed) {
            break;
        }
        if last_liveness.elapsed() >= LIVENESS_EVERY {
            last_liveness = Instant::now();
            if !ipc::publisher_alive(&node, &ports.robots_service) {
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

/// Empties the rings while nobody watches (the held samples too); whether the world's final
/// sample was among them, and whether there was any sample.
fn idle_drain(
    ports: &Ports,
    robots: &mut Option<LiveSample<RobotRecord>>,
    pucks: &mut Option<LiveSample<PuckRecord>>,
    events: &mut Option<LiveSample<TraceEvent>>,
) -> (bool, bool) {
    let mut any = robots.take().is_some() | pucks.take().is_some() | events.take().is_some();
    let mut final_seen = false;
    while let Ok(Some(s)) = ports.robots.receive() {
        any = true;
        final_seen |= s.user_header().flags & TRACE_FINAL != 0;
    }
    while let Ok(Some(_)) = ports.pucks.receive() {
        any = true;
    }
    while let Ok(Some(_)) = ports.events.receive() {
        any = true;
    }
    (final_seen, any)
}
