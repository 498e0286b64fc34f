//! The cost of recording measured inside one run: one long unrecorded run of the paper
//! scenario in 20 agent processes, with a recorder (`swarm record --resume`) attached and
//! stopped in turn, and the world's tick rate read off its status over every phase.
//!
//! Separate runs of the same scenario differ by about ±10 % in ticks per second on 2 cores
//! (where the processes land, what the machine does meanwhile), more than the cost being
//! measured; the two phases of a pair here share the run's processes, their placement and
//! the machine's moment. What a phase with the recorder costs is all of recording: the
//! world publishes its trace samples only while a recorder is attached.

use super::{median, scenario_args, CpuPerTick, Row, TempFile, PAPER};
use anyhow::{bail, Context};
use iceoryx2::port::subscriber::Subscriber;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use swarmlab_ipc::{self as ipc, Ipc, Side};
use swarmlab_proc::{procfs, Options, Proc};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::WorldStatus;

/// Agent processes of the run.
const AGENTS: u32 = 20;
/// Ticks the run is given: far more than the phases take (it is stopped after the last).
const RUN_STEPS: u64 = 100_000_000;
/// Ticks before the first phase (the start and the first schedule changes are behind).
const WARM_UP_TICKS: u64 = 3000;
/// Time after a recorder starts writing, or after it has finished, before a phase is timed.
const SETTLE: Duration = Duration::from_millis(500);
/// Longest wait for the world's next status (it publishes one every 16 ticks).
const STATUS_TIMEOUT: Duration = Duration::from_secs(10);

/// `pairs` pairs of phases of `phase` each, without and with a recorder, alternating which
/// comes first; the row's rates are the recorded phases', its `recording_ratio` the median
/// of recorded ÷ unrecorded over the pairs.
pub(super) fn recording_cost_in_run_row(
    exe: &Path,
    pairs: usize,
    phase: Duration,
    stop: &AtomicBool,
) -> Row {
    let mut row = Row::new("recording-cost-in-run", PAPER, AGENTS, true, 0);
    if let Err(e) = measure(exe, pairs, phase, stop, &mut row) {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

fn measure(
    exe: &Path,
    pairs: usize,
    phase: Duration,
    stop: &AtomicBool,
    row: &mut Row,
) -> anyhow::Result<()> {
    let run = RunPrefix::unique("bench-rec");
    let log = TempFile(std::env::temp_dir().join(format!("{run}.log")));
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--quiet", "--no-record"])
        .args(["--agents", &AGENTS.to_string()])
        .args(["--run-prefix", run.as_str()]);
    scenario_args(&mut cmd, PAPER, RUN_STEPS);
    cmd.stdout(Stdio::null()).stderr(
        std::fs::File::create(&log.0).with_context(|| format!("creating {}", log.0.display()))?,
    );
    let mut world = Running {
        proc: Proc::spawn("swarm run", cmd, Options::default())?,
        log: &log.0,
    };
    let node = ipc::node(&run.node("bench"))?;
    let until = Instant::now() + Duration::from_secs(60);
    let status = ipc::open_waiting(until, stop, || ipc::status_service(&node, &run, Side::Open))
        .map_err(|e| world.failed(&format!("its status did not appear: {e}")))?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("cannot subscribe to {}: {e:?}", run.status()))?;
    let mut clock = Clock { status, last: None };
    while clock.next(&mut world)?.1 < WARM_UP_TICKS {
        if stop.load(Ordering::Relaxed) {
            return Ok(());
        }
    }
    let (mut offs, mut ons) = (Vec::new(), Vec::new());
    for i in 0..pairs {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let mut time = |recorded| timed_phase(exe, &run, recorded, phase, &mut clock, &mut world);
        // Every other pair times the recorded phase first.
        let (off, on) = if i % 2 == 0 {
            let off = time(false)?;
            (off, time(true)?)
        } else {
            let on = time(true)?;
            (time(false)?, on)
        };
        row.pair_ratios.push(on.rate / off.rate);
        offs.push(off);
        ons.push(on);
    }
    drop(world);
    row.recording_ratio = median(&row.pair_ratios);
    let ticks: Vec<f64> = ons.iter().chain(&offs).map(|p| p.ticks).collect();
    row.steps = median(&ticks).unwrap_or(0.0).round() as u64;
    row.cpu_unrecorded = CpuPerTick::median(&offs);
    row.cpu_recorded = CpuPerTick::median(&ons);
    row.set_rates(ons.iter().map(|p| p.rate).collect());
    Ok(())
}

impl CpuPerTick {
    /// The median of every part over `phases`.
    fn median(phases: &[Phase]) -> Option<CpuPerTick> {
        let of = |part: fn(&CpuPerTick) -> f64| {
            median(&phases.iter().map(|p| part(&p.cpu)).collect::<Vec<_>>())
        };
        Some(CpuPerTick {
            world: of(|c| c.world)?,
            agents: of(|c| c.agents)?,
            recorder: of(|c| c.recorder)?,
        })
    }
}

/// The run under measurement, and where its messages go. Dropping it stops the run as a
/// Ctrl-C would (its launcher stops the world and the agents), killing it if it has not
/// ended in 30 s.
struct Running<'a> {
    proc: Proc,
    log: &'a Path,
}

impl Drop for Running<'_> {
    fn drop(&mut self) {
        if self.proc.running() {
            self.proc.signal(libc::SIGINT);
            if self.proc.wait_timeout(Duration::from_secs(30)).is_none() {
                self.proc.kill();
            }
        }
    }
}

impl Running<'_> {
    /// An error saying what went wrong, with the end of the run's messages.
    fn failed(&mut self, what: &str) -> anyhow::Error {
        let status = match self.proc.poll() {
            Some(s) => format!("it exited with {s}"),
            None => "it is still running".into(),
        };
        anyhow::anyhow!("the run: {what} ({status}): {}", last_lines(self.log, 5))
    }
}

/// The last `n` lines of a log file, joined on one line.
fn last_lines(path: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join(" / ")
}

/// The world's tick as its status tells it, and when it changed.
struct Clock {
    status: Subscriber<Ipc, WorldStatus, ()>,
    last: Option<u64>,
}

impl Clock {
    /// The moment the world's status next shows a new tick, and that tick.
    fn next(&mut self, world: &mut Running) -> anyhow::Result<(Instant, u64)> {
        let until = Instant::now() + STATUS_TIMEOUT;
        loop {
            let mut newest = None;
            while let Ok(Some(s)) = self.status.receive() {
                newest = Some(s.payload().tick);
            }
            if let Some(t) = newest.filter(|&t| Some(t) != self.last) {
                let first = self.last.is_none();
                self.last = Some(t);
                // The first tick seen may be an old one held for a late subscriber.
                if !first {
                    return Ok((Instant::now(), t));
                }
            }
            if !world.proc.running() {
                return Err(world.failed("it ended before the measurement did"));
            }
            if Instant::now() >= until {
                return Err(world.failed("its status did not move"));
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

/// What one phase measured.
struct Phase {
    /// The world's ticks per second.
    rate: f64,
    /// Ticks done.
    ticks: f64,
    /// CPU per tick of the run's processes.
    cpu: CpuPerTick,
}

/// One phase: with a recorder attached for all of it (`recorded`), or none, timed over
/// `phase`.
fn timed_phase(
    exe: &Path,
    run: &RunPrefix,
    recorded: bool,
    phase: Duration,
    clock: &mut Clock,
    world: &mut Running,
) -> anyhow::Result<Phase> {
    let trace = TempFile(std::env::temp_dir().join(format!("{run}-phase.mcap")));
    let log = TempFile(std::env::temp_dir().join(format!("{run}-recorder.log")));
    let said = || last_lines(&log.0, 1);
    let mut recorder = None;
    if recorded {
        let mut cmd = Command::new(exe);
        cmd.args(["record", "--resume", "--quiet", "--connect-timeout", "10"])
            .args(["--run", run.as_str()])
            .arg("--out")
            .arg(&trace.0)
            .stdout(Stdio::null())
            .stderr(
                std::fs::File::create(&log.0)
                    .with_context(|| format!("creating {}", log.0.display()))?,
            );
        let mut r = Proc::spawn("swarm record", cmd, Options::default())?;
        // The file grows once the recorder writes ticks (its first chunk, or its first
        // second): it is attached.
        let until = Instant::now() + Duration::from_secs(15);
        while std::fs::metadata(&trace.0).map_or(0, |m| m.len()) == 0 {
            if let Some(s) = r.poll() {
                bail!("the recorder exited with {s} before it wrote: {}", said());
            }
            if Instant::now() >= until {
                bail!("the recorder wrote nothing in 15 s");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        recorder = Some(r);
    }
    std::thread::sleep(SETTLE);
    let recorder_pid = recorder.as_ref().map(Proc::pid);
    let cpu0 = cpu_now(world.proc.pid(), recorder_pid);
    let (t0, k0) = clock.next(world)?;
    std::thread::sleep(phase);
    let (t1, k1) = clock.next(world)?;
    let cpu1 = cpu_now(world.proc.pid(), recorder_pid);
    if let Some(mut r) = recorder {
        r.signal(libc::SIGINT);
        match r.wait_timeout(Duration::from_secs(30)) {
            // 130: stopped by the signal, its file finished.
            Some(s) if s.success() || s.code() == Some(130) => {}
            Some(s) => bail!("the recorder exited with {s}: {}", said()),
            None => bail!("the recorder did not finish its file in 30 s"),
        }
        // The world goes on without it from its last acknowledgement.
        std::thread::sleep(SETTLE);
    }
    let ticks = (k1 - k0) as f64;
    let per_tick = |i: usize| (cpu1[i] - cpu0[i]) * 1e6 / ticks;
    Ok(Phase {
        rate: ticks / (t1 - t0).as_secs_f64(),
        ticks,
        cpu: CpuPerTick {
            world: per_tick(0),
            agents: per_tick(1),
            recorder: per_tick(2),
        },
    })
}

/// CPU seconds so far of the run's world-server, of its agents together, and of the
/// recorder. (The counts are read a few milliseconds apart from the world's tick; over a
/// phase of seconds that is a fraction of a percent.)
fn cpu_now(run: u32, recorder: Option<u32>) -> [f64; 3] {
    let mut cpu = [0.0; 3];
    for pid in procfs::descendants(run) {
        let slot = match procfs::comm(pid).as_deref() {
            Some("world-server") => 0,
            Some("robot-agent") => 1,
            _ => continue,
        };
        cpu[slot] += procfs::run_seconds(pid).unwrap_or(0.0);
    }
    if let Some(r) = recorder {
        cpu[2] = procfs::run_seconds(r).unwrap_or(0.0);
    }
    cpu
}
