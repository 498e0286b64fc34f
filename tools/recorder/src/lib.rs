//! The recorder: attaches to a running world over iceoryx2 and writes its trace to an MCAP
//! file. The world is paced by this recorder's acknowledgements, so nothing is lost; the
//! file is finished on the world's final sample, on a stop (SIGINT/SIGTERM), and when the
//! world dies.
//!
//! The loop waits on the world's `trace/wake` event (with a timeout that bounds a lost
//! wake-up), drains the three trace subscribers, lines their samples up into ticks
//! (`swarmlab_trace::assemble`, through [`lineup`]), writes them and acknowledges how far it has written. The world
//! wakes the recorder every half window and whenever it waits on it.
//!
//! This crate is the process side of the trace: what it encodes and how it writes a file is
//! `swarmlab_trace`'s, which has no transport of its own.

pub mod lineup;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;
use lineup::{Round, TickLineUp};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use swarmlab_ipc::watch::PeerWatch;
use swarmlab_ipc::{self as ipc, Ipc, IpcError, Side, StreamKind, TickServices};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::readings::Readings;
use swarmlab_protocol::trace::ACK_HELLO;
use swarmlab_protocol::{Config, Model, RecorderAck, RunInfo, Scenario, WorldStatus};
use swarmlab_trace::{file, RecordError, RecorderOptions, RunEnd, TraceMeta, TraceWriter};

/// Longest wait for the world's wake-up after a round that found nothing (the world wakes
/// the recorder every few ticks; the timeout bounds a lost wake-up and paces the hello and
/// liveness checks while the world is quiet).
const IDLE_WAIT: Duration = Duration::from_millis(20);
/// Acknowledge at least every this many ticks (the world requires at least every 16).
const ACK_EVERY: u64 = 8;
/// Close a chunk at least this often in wall-clock time, whatever the tick rate.
const FLUSH_WALL: Duration = Duration::from_secs(1);
/// How often the world's liveness is checked while idle.
const LIVENESS_EVERY: Duration = Duration::from_millis(100);

/// What to record and how.
pub struct Recording<'a> {
    /// The run to attach to.
    pub run: RunPrefix,
    /// The trace file [default: `runs/<model>-seed<seed>-<time>.mcap`].
    pub out: Option<PathBuf>,
    /// The run's scenario file; without it (or `scenario_toml`) the scenario comes from the
    /// world.
    pub scenario: Option<PathBuf>,
    /// The run's scenario as TOML text (takes the place of `scenario`).
    pub scenario_toml: Option<String>,
    /// Attach to a run already going and start the file at its current tick.
    pub resume: bool,
    /// How long to wait for the world's services.
    pub connect_timeout: Duration,
    /// Write the Foxglove scene (`/scene`, `/transforms`); see [`RecorderOptions::scene`].
    pub scene: bool,
    /// `out` was created (empty) by the launcher for this recorder: write it as it is.
    pub claimed: bool,
    /// The nonce of the run this recorder is for (from the world's run information, as the
    /// launcher read it): a world with another is another run, and is not recorded.
    pub nonce: Option<u64>,
    /// Called once the file is open, with its path.
    pub started: &'a dyn Fn(&Path),
}

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// An iceoryx2 operation failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The scenario could not be had or does not validate.
    #[error("{0}")]
    Scenario(String),
    /// No world of the run prefix appeared in time.
    #[error("no world with run prefix '{run}' {what} in time{detail}")]
    NoWorld {
        /// The run prefix.
        run: String,
        /// What did not happen.
        what: &'static str,
        /// The last error, if any.
        detail: String,
    },
    /// The world under the run prefix is not the run this recorder was started for, or
    /// does not run the scenario the recorder was given.
    #[error(
        "the world of run prefix '{run}' is not the run to record: {why}; nothing was recorded"
    )]
    OtherRun {
        /// The run prefix.
        run: String,
        /// What differs.
        why: String,
    },
    /// A stop (signal) came before the recording started.
    #[error("stopped {0}")]
    Stopped(&'static str),
    /// The trace file could not be opened, created or closed.
    #[error("{what} {path}: {source}")]
    Io {
        /// What was attempted.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Encoding or writing the trace failed.
    #[error("writing the trace {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        source: RecordError,
    },
}

/// How a recording ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// The world sent its final sample.
    Final,
    /// A signal stopped the recorder.
    Interrupted,
    /// The world's process is gone without a final sample.
    WorldDied,
}

impl Ending {
    /// As the `run_end` record spells it.
    pub fn reason(self) -> &'static str {
        match self {
            Ending::Final => "final",
            Ending::Interrupted => "interrupted",
            Ending::WorldDied => "world_died",
        }
    }
}

/// A finished recording.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The trace file.
    pub path: PathBuf,
    /// How it ended.
    pub ending: Ending,
    /// First and last tick written.
    pub ticks: Option<(u64, u64)>,
    /// Sequence gaps seen on the inputs.
    pub gaps: u64,
}

struct Ports {
    lineup: TickLineUp,
    /// The streams' services: the lead one's publisher is the world.
    services: TickServices,
    acks: Publisher<Ipc, RecorderAck, ()>,
    wake: Notifier<Ipc>,
    /// The world's wake-ups: trace samples are waiting.
    samples: Listener<Ipc>,
    /// How far the world runs ahead of the last acknowledgement before it waits.
    window: u64,
}

impl Ports {
    /// Acknowledges `next_tick`. `wake`: also notify the world, which may be waiting for
    /// it (an acknowledgement it is not waiting for is read at its next tick, without a
    /// wake-up in the middle of its lockstep).
    fn ack(&self, next_tick: u64, flags: u32, wake: bool) {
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

/// Records the run `opts.run` until it ends, `stop` is set (a signal), or the world dies.
pub fn record(opts: &Recording, stop: &AtomicBool) -> Result<Recorded, RecorderError> {
    let run = &opts.run;
    let until = Instant::now() + opts.connect_timeout;
    let node = ipc::node(&run.node("recorder"))?;
    let mut info = InfoWatch::open(&node, run, until, stop)?;
    let (config, source) = match &opts.scenario {
        None if opts.scenario_toml.is_some() => {
            let text = opts.scenario_toml.as_deref().unwrap_or_default();
            let config = Scenario::from_toml(text)
                .and_then(|s| s.validate().map_err(|e| e.to_string()))
                .map_err(|e| RecorderError::Scenario(format!("the scenario given: {e}")))?;
            (config, "launcher".to_string())
        }
        Some(path) => (
            Scenario::from_file(path)
                .and_then(|s| s.validate())
                .map_err(|e| {
                    RecorderError::Scenario(format!("the scenario file {}: {e}", path.display()))
                })?,
            "file".to_string(),
        ),
        None => scenario_from_world(&node, run, &mut info, until, stop)?,
    };
    let mut ports = open_ports(&node, run, &config, until, stop)?;
    // The services just opened are the world's whose run information is checked here: one
    // world per prefix holds them, and it publishes that information before them.
    check_run(&node, run, &config, opts.nonce, &mut info, until, stop)?;
    drop(info);
    let first_tick = if opts.resume {
        current_tick(&node, run, stop).unwrap_or(0)
    } else {
        0
    };
    let target = match &opts.out {
        Some(p) => p.clone(),
        None => file::default_path(Path::new("runs"), &config),
    };
    let io = |what: &'static str, path: &Path| {
        let path = path.to_path_buf();
        move |source| RecorderError::Io { what, path, source }
    };
    let (path, out) = if opts.claimed {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(&target)
            .map_err(io("opening", &target))?;
        (target, BufWriter::with_capacity(256 * 1024, f))
    } else {
        file::create_unique(&target).map_err(io("creating", &target))?
    };
    let meta = TraceMeta {
        config,
        scenario_source: source,
        engine: "multi-process".into(),
        resumed: opts.resume,
        started_utc: file::now_utc(),
    };
    let options = RecorderOptions {
        scene: opts.scene,
        ..RecorderOptions::default()
    };
    let mut writer =
        TraceWriter::new(out, &meta, options).map_err(|source| RecorderError::Write {
            path: path.clone(),
            source,
        })?;
    (opts.started)(&path);
    ports.ack(first_tick, ACK_HELLO, true);
    let mut digest = None;
    let (ending, gaps, tps) = pump(
        &node,
        &mut ports,
        &mut writer,
        first_tick,
        stop,
        &mut digest,
    )
    .map_err(|source| RecorderError::Write {
        path: path.clone(),
        source,
    })?;
    let stats = writer.stats();
    let end = RunEnd {
        reason: ending.reason().into(),
        state_digest: digest,
        ticks_per_second: tps,
        input_gaps: gaps,
    };
    let (_, out) = writer.finish(&end).map_err(|source| RecorderError::Write {
        path: path.clone(),
        source,
    })?;
    finish_file(out).map_err(io("closing", &path))?;
    // The world waits (bounded) for this before it exits.
    ports.ack(u64::MAX, 0, true);
    Ok(Recorded {
        path,
        ending,
        ticks: stats
            .first_tick
            .zip(stats.last_tick)
            .map(|(a, b)| (a.0, b.0)),
        gaps,
    })
}

fn finish_file(out: BufWriter<File>) -> std::io::Result<()> {
    let f = out.into_inner().map_err(|e| e.into_error())?;
    f.sync_all()
}

/// The scenario as the world publishes it: the TOML of the `scenario` service if its history
/// reaches us, else the run information (its other fields then take their defaults).
fn scenario_from_world(
    node: &Node<Ipc>,
    run: &RunPrefix,
    info_watch: &mut InfoWatch,
    until: Instant,
    stop: &AtomicBool,
) -> Result<(Config, String), RecorderError> {
    let mut scenario_sub = None;
    let mut info_seen: Option<(RunInfo, Instant)> = None;
    loop {
        if stop.load(Ordering::Relaxed) {
            return Err(RecorderError::Stopped(
                "before the world's scenario arrived",
            ));
        }
        if scenario_sub.is_none() {
            scenario_sub = ipc::scenario_service(node, run, Side::Open)
                .ok()
                .and_then(|s| s.subscriber_builder().history_request(1).create().ok());
        }
        if let Some(sub) = &scenario_sub {
            if let Ok(Some(sample)) = sub.receive() {
                let text = sample.payload().as_str().to_string();
                let config = Scenario::from_toml(&text)
                    .and_then(|s| s.validate().map_err(|e| e.to_string()))
                    .map_err(|e| RecorderError::Scenario(format!("the world's scenario: {e}")))?;
                return Ok((config, "scenario service".into()));
            }
        }
        if let Some(info) = info_watch.poll() {
            info_seen.get_or_insert((info, Instant::now()));
        }
        // The scenario's history reaches a late subscriber only if the world updates its
        // connections; give it a moment after the run information came, then make do.
        if let Some((info, at)) = info_seen {
            if at.elapsed() > Duration::from_millis(250) {
                let model = Model::from_wire(info.model).unwrap_or(Model::History2);
                let readings = Readings::from_wire(info.readings).map_err(|key| {
                    RecorderError::Scenario(format!(
                        "the world's run information has an unknown `{key}` byte"
                    ))
                })?;
                let config = Scenario {
                    robots: Some(info.robots as i64),
                    agents: Some(info.agents as i64),
                    steps: Some(info.steps as i64),
                    queue_len: Some(info.queue_len as i64),
                    seed: Some(info.seed.into()),
                    model: Some(model.name().into()),
                    ..Scenario::default()
                }
                .with_unset_readings(&readings)
                .validate()
                .map_err(|e| {
                    RecorderError::Scenario(format!("the world's run information: {e}"))
                })?;
                return Ok((
                    config,
                    "run info (pucks, schedule, deadline and arena radius are defaults; pass --scenario)".into(),
                ));
            }
        }
        if Instant::now() >= until {
            return Err(RecorderError::NoWorld {
                run: run.to_string(),
                what: "published its scenario",
                detail: String::new(),
            });
        }
        let _ = node.wait(Duration::from_millis(10));
    }
}

/// The world's run information, through one subscriber kept for the whole set-up. (A
/// subscriber made anew just after another was dropped can take its slot before the world
/// has seen the change, and then never gets the history: seen in half of the tries.)
struct InfoWatch {
    sub: Subscriber<Ipc, RunInfo, ()>,
    seen: Option<RunInfo>,
}

impl InfoWatch {
    /// Subscribes to the run information, waiting for the world to create its service.
    fn open(
        node: &Node<Ipc>,
        run: &RunPrefix,
        until: Instant,
        stop: &AtomicBool,
    ) -> Result<Self, RecorderError> {
        let service =
            ipc::open_waiting(until, stop, || ipc::info_service(node, run, 1, Side::Open))
                .map_err(|e| {
                    if stop.load(Ordering::Relaxed) {
                        RecorderError::Stopped("before the world came up")
                    } else {
                        RecorderError::NoWorld {
                            run: run.to_string(),
                            what: "came up",
                            detail: format!(": {e}"),
                        }
                    }
                })?;
        let sub = service
            .subscriber_builder()
            .history_request(1)
            .create()
            .map_err(|e| ipc::IpcError::new("cannot subscribe to", &run.info(), e))?;
        Ok(Self { sub, seen: None })
    }

    /// The latest run information received so far.
    fn poll(&mut self) -> Option<RunInfo> {
        while let Ok(Some(sample)) = self.sub.receive() {
            self.seen = Some(*sample.payload());
        }
        self.seen
    }
}

/// Checks that the world serving `run` runs `config` (the fields its run information
/// carries) and, when given, has the run's `nonce`, before any file is written: a trace never
/// claims another run's scenario.
fn check_run(
    node: &Node<Ipc>,
    run: &RunPrefix,
    config: &Config,
    nonce: Option<u64>,
    info_watch: &mut InfoWatch,
    until: Instant,
    stop: &AtomicBool,
) -> Result<(), RecorderError> {
    let info = loop {
        if let Some(info) = info_watch.poll() {
            break info;
        }
        if stop.load(Ordering::Relaxed) {
            return Err(RecorderError::Stopped(
                "before the world's run information came",
            ));
        }
        if Instant::now() >= until {
            return Err(RecorderError::NoWorld {
                run: run.to_string(),
                what: "published its run information",
                detail: String::new(),
            });
        }
        let _ = node.wait(Duration::from_millis(5));
    };
    let other = |why: String| {
        Err(RecorderError::OtherRun {
            run: run.to_string(),
            why,
        })
    };
    if let Some(n) = nonce {
        if info.nonce != n {
            return other(format!(
                "its nonce is {:016x}, the run's {n:016x} (another world took the prefix)",
                info.nonce
            ));
        }
    }
    let fields = [
        ("robots", u64::from(config.robots), u64::from(info.robots)),
        ("agents", config.agents.into(), info.agents.into()),
        ("steps", config.steps, info.steps),
        ("seed", config.seed, info.seed),
        ("queue_len", config.queue_len.into(), info.queue_len.into()),
        ("model", config.model.to_wire().into(), info.model.into()),
    ];
    for (key, ours, world) in fields {
        if ours != world {
            return other(format!(
                "the scenario given has {key} {}, the world {}",
                shown(key, ours),
                shown(key, world)
            ));
        }
    }
    if config.readings.to_wire() != info.readings {
        return other("the scenario given has other readings than the world's".into());
    }
    if config.adaptive.to_wire() != info.adaptive {
        return other(
            "the scenario given has other adaptive-model parameters than the world's".into(),
        );
    }
    Ok(())
}

/// A run-information field as a person reads it: models by name.
fn shown(key: &str, v: u64) -> String {
    match key {
        "model" => u8::try_from(v)
            .ok()
            .and_then(Model::from_wire)
            .map_or_else(|| v.to_string(), |m| m.name().to_string()),
        _ => v.to_string(),
    }
}

/// Opens the trace services (waiting for the world to create them), subscribes, and opens
/// the acknowledgement publisher and the world's wake-up notifier.
fn open_ports(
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

/// The world's current tick from its status (published every 16 ticks), for `--resume`.
fn current_tick(node: &Node<Ipc>, run: &RunPrefix, stop: &AtomicBool) -> Option<u64> {
    let sub = ipc::status_service(node, run, Side::Open)
        .ok()?
        .subscriber_builder()
        .history_request(1)
        .create()
        .ok()?;
    let until = Instant::now() + Duration::from_secs(2);
    while Instant::now() < until && !stop.load(Ordering::Relaxed) {
        let mut last: Option<WorldStatus> = None;
        while let Ok(Some(s)) = sub.receive() {
            last = Some(*s.payload());
        }
        if let Some(s) = last {
            return Some(s.tick);
        }
        let _ = node.wait(Duration::from_millis(5));
    }
    None
}

/// The receive-write-acknowledge loop. Returns how it ended, the input gaps and the tick rate
/// seen.
fn pump(
    node: &Node<Ipc>,
    ports: &mut Ports,
    writer: &mut TraceWriter<BufWriter<File>>,
    first_tick: u64,
    stop: &AtomicBool,
    digest: &mut Option<String>,
) -> Result<(Ending, u64, Option<f64>), RecordError> {
    let mut acked = first_tick;
    // The world notified `trace/wake` since the last acknowledgement that woke it: it does
    // so every half window and whenever it waits on the recorder.
    let mut world_called = false;
    let mut got_any = false;
    let mut last_hello = Instant::now();
    let mut last_flush = Instant::now();
    let mut last_liveness = Instant::now();
    let mut first_at: Option<(Instant, u64)> = None;
    let mut last_at: Option<(Instant, u64)> = None;
    let mut world_gone = false;
    // The world's process, watched without listing every node of the system (a listing
    // every 100 ms was most of the recorder's CPU time beside 20 agent processes).
    let world = PeerWatch::of_publisher_or_ask(node, &ports.services.robots);
    let ending = loop {
        let round = ports.lineup.round(world_gone, |s| writer.write_tick(s))?;
        got_any |= !matches!(round, Round::Empty);
        let progressed = match round {
            Round::Final(h) => {
                *digest = h.digest().map(str::to_string);
                break Ending::Final;
            }
            Round::Tick(head) => {
                let now = Instant::now();
                first_at.get_or_insert((now, head.tick));
                last_at = Some((now, head.tick));
                true
            }
            Round::Moved => true,
            Round::Waiting | Round::Empty => false,
        };
        if let Some(t) = ports.lineup.written_to() {
            if t + 1 >= acked + ACK_EVERY || (!progressed && t + 1 > acked) {
                // Wake the world only when it may be waiting: it called (it calls when it
                // blocks on the recorder, and every half window), or this acknowledgement
                // moves half a window at once.
                let _ = ports.samples.try_wait(|_| world_called = true);
                let wake = world_called || t + 1 >= acked + ports.window / 2;
                acked = t + 1;
                ports.ack(acked, 0, wake);
                if wake {
                    world_called = false;
                }
            }
        }
        if last_flush.elapsed() >= FLUSH_WALL {
            writer.flush()?;
            last_flush = Instant::now();
        }
        // Checked every round: a recorder that keeps up is never idle.
        if stop.load(Ordering::Relaxed) {
            break Ending::Interrupted;
        }
        if progressed {
            continue;
        }
        if world_gone {
            break Ending::WorldDied;
        }
        if !got_any && last_hello.elapsed() >= Duration::from_millis(100) {
            // The world's acknowledgement subscriber may not have been connected yet.
            ports.ack(first_tick, ACK_HELLO, true);
            last_hello = Instant::now();
        }
        if last_liveness.elapsed() >= LIVENESS_EVERY {
            last_liveness = Instant::now();
            if !world.alive(node, &ports.services.robots) {
                // Drain what it sent before it died, then stop.
                world_gone = true;
                continue;
            }
        }
        let _ = ports.samples.timed_wait(|_| world_called = true, IDLE_WAIT);
    };
    let gaps = ports.lineup.gaps();
    let tps = match (first_at, last_at) {
        (Some((t0, k0)), Some((t1, k1))) if k1 > k0 => {
            let dt = (t1 - t0).as_secs_f64();
            (dt > 0.0).then(|| (k1 - k0) as f64 / dt)
        }
        _ => None,
    };
    Ok((ending, gaps, tps))
}
