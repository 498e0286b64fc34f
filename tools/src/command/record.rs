//! `swarm record`: attaches to a running world over iceoryx2 and writes its trace to an MCAP
//! file. The world is paced by this recorder's acknowledgements, so nothing is lost; the
//! file is finished on the world's final sample, on SIGINT/SIGTERM, and when the world dies.
//!
//! There is no wake-up event for trace samples, so the loop polls the three trace
//! subscribers and sleeps 2 ms (`Node::wait`) after a round that found nothing. The world
//! never runs more than half a trace buffer (256 ticks) ahead, so a 2 ms sleep never stalls
//! it, and an idle recorder costs about 500 wake-ups a second.

use crate::recorder::{file, RecorderOptions, RunEnd, TickSample, TraceMeta, TraceWriter};
use anyhow::{bail, Context};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;
use iceoryx2::sample::Sample;
use services::ipc::{self, Ipc, Side};
use services::names::RunPrefix;
use services::trace::{ACK_HELLO, TRACE_FINAL};
use services::{
    Config, Model, PuckRecord, RecorderAck, RobotRecord, RunInfo, Scenario, TraceEvent,
    TraceHeader, WorldStatus,
};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

/// Flags of `swarm record`.
#[derive(Debug, Clone, clap::Args)]
pub struct RecordArgs {
    /// Run prefix of the world to record (as given to `world-server --run`).
    #[arg(long)]
    pub run: String,
    /// Trace file [default: runs/<model>-seed<seed>-<YYYYmmdd-HHMMSS>.mcap].
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
    /// The run's scenario file (TOML); without it the scenario comes from the world.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Attach to a run already going and write a continuation file from its current tick.
    #[arg(long)]
    pub resume: bool,
    /// Seconds to wait for the world's services to appear.
    #[arg(long, default_value_t = 60.0)]
    pub connect_timeout: f64,
    /// Leave out the `/scene` (Foxglove) topic.
    #[arg(long)]
    pub no_scene: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// `--out` was created (empty) by the launcher for this recorder: write it as it is.
    #[arg(long, hide = true)]
    pub claimed: bool,
    /// CPU priority: `normal` competes like any process; `idle` runs the recorder only on
    /// cores nothing else wants (Linux SCHED_IDLE), so it never preempts the world or an
    /// agent, but on a machine busy with other work it starves and the world waits for it
    /// (a process cannot leave SCHED_IDLE again without privileges). For a dedicated machine.
    #[arg(long, value_enum, default_value_t = Priority::Normal)]
    pub priority: Priority,
}

/// The recorder's CPU priority.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Priority {
    /// Only cores nothing else wants (SCHED_IDLE).
    Idle,
    /// Like any process.
    Normal,
}

/// Moves this process to the SCHED_IDLE policy. On a quiet machine, a recorder of normal
/// priority woken by the world preempts the world (or an agent) in the middle of its
/// lockstep: recording cost 12 % of a 20-agent run's ticks per second against 6 % at idle
/// priority (medians of six 6000-tick runs). But with two CPU-bound processes beside it, a
/// 4-agent recorded run fell from 5,989 to 160 ticks/s at idle priority: the recorder
/// starves and the world waits for it. Hence not the default. Where the policy is refused,
/// the recorder stays at normal priority.
fn set_idle_priority() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: sched_setscheduler(2) on this process (pid 0) with a valid parameter.
    let refused = unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) } != 0;
    if refused {
        eprintln!(
            "swarm record: cannot take the idle CPU priority ({}); recording at normal priority",
            std::io::Error::last_os_error()
        );
    }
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
    fn reason(self) -> &'static str {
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

type TraceSub<T> = Subscriber<Ipc, [T], TraceHeader>;
type TraceSample<T> = Sample<Ipc, [T], TraceHeader>;

struct Ports {
    robots: TraceSub<RobotRecord>,
    pucks: TraceSub<PuckRecord>,
    events: TraceSub<TraceEvent>,
    robots_service: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        Ipc,
        [RobotRecord],
        TraceHeader,
    >,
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

fn say(quiet: bool, msg: impl FnOnce() -> String) {
    if !quiet {
        eprintln!("swarm record: {}", msg());
    }
}

/// Records the run `args.run` until it ends, a signal sets `stop`, or the world dies.
pub fn run(args: &RecordArgs, stop: Arc<AtomicBool>) -> anyhow::Result<Recorded> {
    let run = RunPrefix::new(&args.run)?;
    if !(args.connect_timeout.is_finite() && args.connect_timeout > 0.0) {
        bail!("--connect-timeout must be a positive number of seconds");
    }
    let until = Instant::now() + Duration::from_secs_f64(args.connect_timeout);
    if args.priority == Priority::Idle {
        set_idle_priority();
    }
    let node = ipc::node(&run.node("recorder"))?;
    let (config, source) = match &args.scenario {
        Some(path) => (
            Scenario::from_file(path)?
                .validate()
                .with_context(|| format!("the scenario file {}", path.display()))?,
            "file".to_string(),
        ),
        None => scenario_from_world(&node, &run, until, &stop)?,
    };
    let ports = open_ports(&node, &run, &config, until, &stop)?;
    let first_tick = if args.resume {
        current_tick(&node, &run, &stop).unwrap_or(0)
    } else {
        0
    };
    let target = match &args.out {
        Some(p) => p.clone(),
        None => file::default_path(Path::new("runs"), &config),
    };
    let (path, out) = if args.claimed {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(&target)
            .with_context(|| format!("opening {}", target.display()))?;
        (target, BufWriter::with_capacity(256 * 1024, f))
    } else {
        file::create_unique(&target).with_context(|| format!("creating {}", target.display()))?
    };
    let meta = TraceMeta {
        config,
        scenario_source: source,
        engine: "multi-process".into(),
        resumed: args.resume,
    };
    let options = RecorderOptions {
        scene: !args.no_scene,
        ..RecorderOptions::default()
    };
    let mut writer = TraceWriter::new(out, &meta, options)
        .with_context(|| format!("starting the trace {}", path.display()))?;
    say(args.quiet, || {
        format!("recording run '{run}' to {}", path.display())
    });
    ports.ack(first_tick, ACK_HELLO, true);
    let mut digest = None;
    let (ending, gaps, tps) = pump(&node, &ports, &mut writer, first_tick, &stop, &mut digest)?;
    let stats = writer.stats();
    let end = RunEnd {
        reason: ending.reason().into(),
        state_digest: digest,
        ticks_per_second: tps,
        input_gaps: gaps,
    };
    let (_, out) = writer
        .finish(&end)
        .with_context(|| format!("finishing the trace {}", path.display()))?;
    finish_file(out).with_context(|| format!("closing {}", path.display()))?;
    // The world waits (bounded) for this before it exits.
    ports.ack(u64::MAX, 0, true);
    Ok(Recorded {
        path,
        ending,
        ticks: stats.first_tick.zip(stats.last_tick),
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
    until: Instant,
    stop: &AtomicBool,
) -> anyhow::Result<(Config, String)> {
    let mut scenario_sub = None;
    let mut info_sub = None;
    let mut info_seen: Option<(RunInfo, Instant)> = None;
    loop {
        if stop.load(Ordering::Relaxed) {
            bail!("stopped before the world's scenario arrived");
        }
        if scenario_sub.is_none() {
            scenario_sub = ipc::scenario_service(node, run, Side::Open)
                .ok()
                .and_then(|s| s.subscriber_builder().history_request(1).create().ok());
        }
        if info_sub.is_none() {
            info_sub = ipc::info_service(node, run, 1, Side::Open)
                .ok()
                .and_then(|s| s.subscriber_builder().history_request(1).create().ok());
        }
        if let Some(sub) = &scenario_sub {
            if let Ok(Some(sample)) = sub.receive() {
                let text = sample.payload().as_str().to_string();
                let config = Scenario::from_toml(&text)
                    .map_err(anyhow::Error::msg)
                    .and_then(|s| s.validate().map_err(anyhow::Error::from))
                    .context("the world's scenario")?;
                return Ok((config, "scenario service".into()));
            }
        }
        if let Some(sub) = &info_sub {
            if let Ok(Some(sample)) = sub.receive() {
                info_seen.get_or_insert((*sample.payload(), Instant::now()));
            }
        }
        // The scenario's history reaches a late subscriber only if the world updates its
        // connections; give it a moment after the run information came, then make do.
        if let Some((info, at)) = info_seen {
            if at.elapsed() > Duration::from_millis(250) {
                let model = Model::from_wire(info.model).unwrap_or(Model::History2);
                let config = Scenario {
                    robots: Some(info.robots as i64),
                    agents: Some(info.agents as i64),
                    steps: Some(info.steps as i64),
                    queue_len: Some(info.queue_len as i64),
                    seed: Some(info.seed),
                    model: Some(model.name().into()),
                    ..Scenario::default()
                }
                .validate()
                .context("the world's run information")?;
                return Ok((
                    config,
                    "run info (pucks, schedule, deadline and arena radius are defaults; pass --scenario)".into(),
                ));
            }
        }
        if Instant::now() >= until {
            bail!("no world with run prefix '{run}' published its scenario in time");
        }
        let _ = node.wait(Duration::from_millis(10));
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
) -> anyhow::Result<Ports> {
    let robots_service = loop {
        match ipc::trace_robots_service(node, run, config.robots, Side::Open) {
            Ok(s) => match ipc::recorder_ack_service(node, run, Side::Open) {
                Ok(_) => break s,
                Err(e) if Instant::now() >= until => return Err(e.into()),
                Err(_) => {}
            },
            Err(e) if Instant::now() >= until => {
                return Err(e).context(format!("no world with run prefix '{run}' came up in time"))
            }
            Err(_) => {}
        }
        if stop.load(Ordering::Relaxed) {
            bail!("stopped before the world came up");
        }
        let _ = node.wait(Duration::from_millis(10));
    };
    let sub_err = |name: String| move |e| ipc::IpcError::new("cannot subscribe to", &name, e);
    let robots = robots_service
        .subscriber_builder()
        .create()
        .map_err(sub_err(run.trace_robots()))?;
    let pucks = ipc::trace_pucks_service(node, run, config.robots, Side::Open)?
        .subscriber_builder()
        .create()
        .map_err(sub_err(run.trace_pucks()))?;
    let events = ipc::trace_events_service(node, run, config.robots, Side::Open)?
        .subscriber_builder()
        .create()
        .map_err(sub_err(run.trace_events()))?;
    let acks = ipc::recorder_ack_service(node, run, Side::Open)?
        .publisher_builder()
        .create()
        .map_err(|e| ipc::IpcError::new("cannot create publisher on", &run.recorder_ack(), e))?;
    let wake = ipc::world_wake_service(node, run, 1, Side::Open)?
        .notifier_builder()
        .default_event_id(ipc::EVENT_COMMANDS)
        .create()
        .map_err(|e| ipc::IpcError::new("cannot create notifier on", &run.world_wake(), e))?;
    let samples = ipc::trace_wake_service(node, run, Side::Open)?
        .listener_builder()
        .create()
        .map_err(|e| ipc::IpcError::new("cannot listen on", &run.trace_wake(), e))?;
    Ok(Ports {
        robots,
        pucks,
        events,
        robots_service,
        acks,
        wake,
        samples,
        window: services::trace::trace_window(config.robots),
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

/// Sequence tracking of one input service.
#[derive(Default)]
struct SeqCheck {
    next: Option<u64>,
    gaps: u64,
}

impl SeqCheck {
    fn see(&mut self, seq: u64) {
        if let Some(n) = self.next {
            if seq > n {
                self.gaps += seq - n;
            }
        }
        self.next = Some(seq + 1);
    }
}

/// The receive-write-acknowledge loop. Returns how it ended, the input gaps and the tick rate
/// seen.
fn pump(
    node: &Node<Ipc>,
    ports: &Ports,
    writer: &mut TraceWriter<BufWriter<File>>,
    first_tick: u64,
    stop: &AtomicBool,
    digest: &mut Option<String>,
) -> anyhow::Result<(Ending, u64, Option<f64>)> {
    let mut robots: Option<TraceSample<RobotRecord>> = None;
    let mut pucks: Option<TraceSample<PuckRecord>> = None;
    let mut events: Option<TraceSample<TraceEvent>> = None;
    let mut seqs = [
        SeqCheck::default(),
        SeqCheck::default(),
        SeqCheck::default(),
    ];
    let mut acked = first_tick;
    // The world notified `trace/wake` since the last acknowledgement that woke it: it does
    // so every half window and whenever it waits on the recorder.
    let mut world_called = false;
    let mut written_to: Option<u64> = None;
    let mut got_any = false;
    let mut last_hello = Instant::now();
    let mut last_flush = Instant::now();
    let mut last_liveness = Instant::now();
    let mut first_at: Option<(Instant, u64)> = None;
    let mut last_at: Option<(Instant, u64)> = None;
    let mut world_gone = false;
    let ending = loop {
        let mut progressed = false;
        if robots.is_none() {
            robots = ports.robots.receive().ok().flatten();
        }
        if pucks.is_none() {
            pucks = ports.pucks.receive().ok().flatten();
        }
        if events.is_none() {
            events = ports.events.receive().ok().flatten();
        }
        if let Some(r) = &robots {
            got_any = true;
            let h = *r.user_header();
            if h.flags & TRACE_FINAL != 0 {
                *digest = h.digest().map(str::to_string);
                break Ending::Final;
            }
            // A puck or event sample of an older tick lost its robot sample: drop it.
            if pucks
                .as_ref()
                .is_some_and(|p| p.user_header().tick < h.tick)
            {
                seqs[1].see(pucks.take().map(|p| p.user_header().seq).unwrap_or(0));
                progressed = true;
            }
            if events
                .as_ref()
                .is_some_and(|e| e.user_header().tick < h.tick)
            {
                seqs[2].see(events.take().map(|e| e.user_header().seq).unwrap_or(0));
                progressed = true;
            }
            // Write once both companions are here, or are known lost (a newer one arrived),
            // or the world is gone.
            let ready = |tick: Option<u64>| tick.is_some_and(|t| t >= h.tick) || world_gone;
            let p_tick = pucks.as_ref().map(|p| p.user_header().tick);
            let e_tick = events.as_ref().map(|e| e.user_header().tick);
            if ready(p_tick) && ready(e_tick) {
                let p = pucks.as_ref().filter(|p| p.user_header().tick == h.tick);
                let e = events.as_ref().filter(|e| e.user_header().tick == h.tick);
                if written_to.is_none() && (p.is_none() || e.is_none()) {
                    // A subscriber that joined a running world can get its first samples of
                    // one service a few ticks before another's: start the file at the first
                    // whole tick.
                    robots = None;
                    continue;
                }
                seqs[0].see(h.seq);
                if let Some(p) = p {
                    seqs[1].see(p.user_header().seq);
                }
                if let Some(e) = e {
                    seqs[2].see(e.user_header().seq);
                }
                writer.write_tick(&TickSample {
                    seq: h.seq,
                    tick: h.tick,
                    robots: r.payload(),
                    pucks: p.map(|p| p.payload()),
                    events: e.map(|e| e.payload()),
                })?;
                let now = Instant::now();
                first_at.get_or_insert((now, h.tick));
                last_at = Some((now, h.tick));
                written_to = Some(h.tick);
                if p_tick == Some(h.tick) {
                    pucks = None;
                }
                if e_tick == Some(h.tick) {
                    events = None;
                }
                robots = None;
                progressed = true;
            }
        }
        if let Some(t) = written_to {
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
            if !ipc::publisher_alive(node, &ports.robots_service) {
                // Drain what it sent before it died, then stop.
                world_gone = true;
                continue;
            }
        }
        let _ = ports.samples.timed_wait(|_| world_called = true, IDLE_WAIT);
    };
    let gaps = seqs.iter().map(|s| s.gaps).sum();
    let tps = match (first_at, last_at) {
        (Some((t0, k0)), Some((t1, k1))) if k1 > k0 => {
            let dt = (t1 - t0).as_secs_f64();
            (dt > 0.0).then(|| (k1 - k0) as f64 / dt)
        }
        _ => None,
    };
    Ok((ending, gaps, tps))
}
