//! `swarm bench`'s measurements: what runs, how often, and the rows it reports.
//!
//! Every measurement runs in child processes of its own, so each has a clean peak-memory
//! figure: `swarm run` for the runtime (world-server, robot-agents, recorder), and hidden
//! `swarm bench-probe` processes for the in-process engine and the IPC floors ([`floor`]).
//! Each is repeated (at least 3 times) and reported as median, min and max.

pub mod command;
pub mod floor;
mod floor_zenoh;
mod inrun;
pub mod netns;
mod pairs;
pub mod procs;
pub mod python;

use anyhow::{bail, Context};
use serde::Serialize;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The paper's robots, pucks and arena radius.
pub const PAPER: (u32, u32, f64) = (20, 50, 10.01);

/// The scenario at `robots` with the paper's density: 2.5 pucks per robot, radius
/// 10.01 × √(robots / 20).
pub fn scaled(robots: u32) -> (u32, u32, f64) {
    let pucks = (robots as f64 * 2.5).round() as u32;
    (robots, pucks, 10.01 * (robots as f64 / 20.0).sqrt())
}

/// One row of the report.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Row {
    /// `runtime`, `inprocess`, `floor-iceoryx2`, `floor-iceoryx2-batched`, `floor-uds`,
    /// `idle-cpu`.
    pub kind: String,
    /// Robots.
    pub robots: u32,
    /// Pucks (0 for floors).
    pub pucks: u32,
    /// Arena radius, metres.
    pub arena_radius: f64,
    /// Agent processes (0 in-process).
    pub agents: u32,
    /// Whether the run recorded a trace.
    pub record: bool,
    /// Ticks per repetition.
    pub steps: u64,
    /// Repetitions measured.
    pub reps: usize,
    /// Median over the repetitions.
    pub ticks_per_second: Option<f64>,
    /// Slowest repetition.
    pub ticks_per_second_min: Option<f64>,
    /// Fastest repetition.
    pub ticks_per_second_max: Option<f64>,
    /// Median ticks per second × robots.
    pub robot_steps_per_second: Option<f64>,
    /// Peak resident memory of the world and every agent, added up (largest repetition);
    /// for in-process, of its one process; for floors, of the leader and every agent.
    pub peak_rss_bytes: Option<u64>,
    /// Peak resident memory of the world-server (or the floor's leader).
    pub peak_rss_world_bytes: Option<u64>,
    /// Peak resident memory of the largest agent process.
    pub peak_rss_agent_bytes: Option<u64>,
    /// Peak resident memory of the recorder process, when recording.
    pub peak_rss_recorder_bytes: Option<u64>,
    /// iceoryx2 shared memory the world-server maps (its services' preallocated segments and
    /// those it opened), bytes of address space.
    pub world_shm_mapped_bytes: Option<u64>,
    /// Of that, resident (pages touched; part of its peak RSS).
    pub world_shm_resident_bytes: Option<u64>,
    /// Trace file bytes per robot per tick, when recording.
    pub trace_bytes_per_robot_tick: Option<f64>,
    /// `idle-cpu`: cores the world used while waiting on a stopped agent.
    pub world_cores: Option<f64>,
    /// `idle-cpu`: cores the other (running) agents used meanwhile.
    pub agent_cores: Option<f64>,
    /// `python-agent`, `python-package`: the agent command.
    pub agent_cmd: Option<String>,
    /// `python-agent`: the swarmlab package's own time per tick in an agent, microseconds
    /// (not the controller's code), mean over agents and repetitions.
    pub python_package_us_per_tick: Option<f64>,
    /// `python-agent`: of that, the notification that wakes the world after the commands.
    pub python_waking_us_per_tick: Option<f64>,
    /// `recording-cost`: recorded ÷ unrecorded ticks per second of each alternating pair;
    /// `runtime-zenoh-netns`: netns ÷ loopback.
    pub pair_ratios: Vec<f64>,
    /// `recording-cost`: the median of `pair_ratios`.
    pub recording_ratio: Option<f64>,
    /// `runtime-zenoh-netns`: the median over its repetitions of netns ÷ loopback, each
    /// repetition paired with the same run on the loopback just before it (`pair_ratios`).
    pub netns_ratio: Option<f64>,
    /// `recording-cost-in-run`: CPU per tick of the run's processes in the phases without
    /// a recorder (medians over the phases).
    pub cpu_unrecorded: Option<CpuPerTick>,
    /// `recording-cost-in-run`: the same in the phases with the recorder.
    pub cpu_recorded: Option<CpuPerTick>,
    /// Why the row was not measured.
    pub skipped: Option<String>,
}

/// CPU time per tick of a run's processes, microseconds (the scheduler's account of every
/// thread).
#[derive(Debug, Clone, Copy, Serialize, Default, PartialEq)]
pub struct CpuPerTick {
    /// The world-server.
    pub world: f64,
    /// Every agent process together.
    pub agents: f64,
    /// The recorder (0 without one).
    pub recorder: f64,
}

impl Row {
    fn new(kind: &str, scenario: (u32, u32, f64), agents: u32, record: bool, steps: u64) -> Row {
        Row {
            kind: kind.into(),
            robots: scenario.0,
            pucks: scenario.1,
            arena_radius: scenario.2,
            agents,
            record,
            steps,
            ..Row::default()
        }
    }

    fn set_rates(&mut self, mut tps: Vec<f64>) {
        tps.sort_by(f64::total_cmp);
        self.reps = tps.len();
        let Some(median) = median(&tps) else {
            return;
        };
        self.ticks_per_second = Some(median);
        self.ticks_per_second_min = tps.first().copied();
        self.ticks_per_second_max = tps.last().copied();
        self.robot_steps_per_second = Some(median * self.robots as f64);
    }
}

/// What to measure.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Repetitions per row (at least 3).
    pub reps: usize,
    /// Agent counts of the paper scenario through the runtime and the floors.
    pub paper_agents: Vec<u32>,
    /// Ticks of the paper scenario per repetition through the runtime.
    pub paper_steps: u64,
    /// Ticks of the paper scenario per in-process repetition (it runs about 20 times
    /// faster; a longer run keeps scheduling noise out of its figure).
    pub inprocess_steps: u64,
    /// Timed ticks of each floor repetition.
    pub floor_ticks: u64,
    /// Scale rows: robots and ticks.
    pub scale: Vec<(u32, u64)>,
    /// Agent counts of the scale rows.
    pub scale_agents: Vec<u32>,
    /// Whether to measure recording (the paper scenario, recorded and not).
    pub record: bool,
    /// Whether to measure idle CPU.
    pub idle: bool,
    /// Whether to measure the in-process engine on the paper scenario (`inprocess`).
    pub inprocess: bool,
    /// Alternating unrecorded / recorded pairs of the recording-cost rows (paper scenario in
    /// 20 agent processes and in-process, and the phases of one run in 20 agent processes);
    /// 0: none.
    pub recording_pairs: usize,
    /// How long each phase of the in-run recording-cost row lasts.
    pub recording_phase: Duration,
    /// Whether to measure the runtime over Zenoh (`runtime-zenoh`) and its floor.
    pub zenoh: bool,
    /// Whether to measure the runtime over Zenoh across a pair of network namespaces
    /// (`runtime-zenoh-netns`, [`netns`]; needs root).
    pub netns: bool,
    /// The Python interpreter of the Python rows (`python::DEFAULT_PYTHON`), or `None`: no
    /// Python rows.
    pub python: Option<String>,
}

impl Plan {
    /// The full set (about 3 minutes on 2 cores).
    pub fn full() -> Plan {
        Plan {
            reps: 3,
            paper_agents: vec![1, 2, 4, 20],
            paper_steps: 10_000,
            inprocess_steps: 50_000,
            floor_ticks: 10_000,
            scale: vec![(200, 3000), (2_000, 600), (10_000, 200)],
            scale_agents: vec![2, 8],
            record: true,
            idle: true,
            inprocess: true,
            recording_pairs: 5,
            recording_phase: Duration::from_secs(3),
            zenoh: true,
            netns: false,
            python: Some(python::DEFAULT_PYTHON.into()),
        }
    }

    /// The rows that compare the transports: the paper scenario through the runtime over
    /// shared memory and over Zenoh, the floors, and 10,000 robots in 2 agents over both.
    pub fn transports() -> Plan {
        Plan {
            record: false,
            idle: false,
            recording_pairs: 0,
            python: None,
            scale: vec![(10_000, 200)],
            scale_agents: vec![2],
            ..Plan::full()
        }
    }

    /// Only what recording costs: `pairs` alternating phases without and with a recorder in
    /// one run of the paper scenario in 20 agent processes (`recording-cost-in-run`), and
    /// `pairs` alternating unrecorded / recorded runs in 20 agent processes and in-process
    /// (`recording-cost`).
    pub fn recording(pairs: usize) -> Plan {
        Plan {
            paper_agents: Vec::new(),
            scale: Vec::new(),
            idle: false,
            inprocess: false,
            recording_pairs: pairs,
            zenoh: false,
            python: None,
            ..Plan::full()
        }
    }

    /// A reduced set that runs in under a minute.
    pub fn quick() -> Plan {
        Plan {
            reps: 3,
            paper_agents: vec![1, 20],
            paper_steps: 1000,
            inprocess_steps: 10_000,
            floor_ticks: 1500,
            scale: vec![(2_000, 40)],
            scale_agents: vec![2],
            record: true,
            idle: true,
            inprocess: true,
            recording_pairs: 5,
            recording_phase: Duration::from_secs(1),
            zenoh: false,
            netns: false,
            python: Some(python::DEFAULT_PYTHON.into()),
        }
    }
}

/// Runs the plan, calling `row` as each row is done. Stops early (with the rows so far)
/// when `stop` is set.
pub fn run(plan: &Plan, stop: &AtomicBool, mut row: impl FnMut(&Row)) -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    let exe = std::env::current_exe().context("locating the swarm executable")?;
    let record_flags = record_support(&exe);
    let mut push = |r: Row, rows: &mut Vec<Row>| {
        row(&r);
        rows.push(r);
    };
    macro_rules! check_stop {
        () => {
            if stop.load(Ordering::Relaxed) {
                return Ok(rows);
            }
        };
    }

    // 1, 5: the paper scenario through the runtime, recording off and on.
    for &k in &plan.paper_agents {
        for record in [false, true] {
            if record && !plan.record {
                continue;
            }
            check_stop!();
            let r = runtime_row(
                &exe,
                PAPER,
                k,
                record,
                plan.paper_steps,
                plan.reps,
                &record_flags,
            );
            push(r, &mut rows);
        }
    }
    // 1z: the paper scenario with every agent over Zenoh on the loopback (unrecorded).
    if plan.zenoh {
        for &k in &plan.paper_agents {
            check_stop!();
            let r = runtime_row_over(
                &exe,
                "runtime-zenoh",
                &["--transport", "zenoh"],
                PAPER,
                k,
                false,
                plan.paper_steps,
                plan.reps,
                &record_flags,
            );
            push(r, &mut rows);
        }
    }
    // 1n: the same across a pair of network namespaces (world in one, agents in the other).
    if plan.netns {
        check_stop!();
        netns::rows(
            &exe,
            &plan.paper_agents,
            plan.paper_steps,
            plan.reps,
            stop,
            |r| push(r, &mut rows),
        );
    }
    // 1a: what recording costs, as alternating pairs: phases of one run in 20 agent
    // processes; separate runs in 20 agent processes, then in-process.
    if plan.record && plan.recording_pairs > 0 {
        check_stop!();
        let r = inrun::recording_cost_in_run_row(
            &exe,
            plan.recording_pairs,
            plan.recording_phase,
            stop,
        );
        push(r, &mut rows);
    }
    if plan.record {
        for (k, steps) in [(20, plan.paper_steps), (0, plan.inprocess_steps)] {
            if plan.recording_pairs == 0 {
                break;
            }
            check_stop!();
            let r = pairs::recording_cost_row(&exe, k, steps, plan.recording_pairs, &record_flags);
            push(r, &mut rows);
        }
    }
    // 1b: the paper scenario on Python agents, beside the Rust agents' rows.
    if let Some(interpreter) = &plan.python {
        for (kind, agent) in python::ROWS {
            for &k in &python::AGENTS {
                check_stop!();
                let cmd = format!("{interpreter} {agent}");
                let r = python::row(&exe, kind, &cmd, k, plan.paper_steps, plan.reps);
                push(r, &mut rows);
            }
        }
    }
    // 2: in-process.
    if plan.inprocess {
        check_stop!();
        push(
            inprocess_row(&exe, PAPER, plan.inprocess_steps, plan.reps),
            &mut rows,
        );
    }
    // 3: floors.
    for transport in [
        floor::Transport::Iceoryx2,
        floor::Transport::Iceoryx2Batched,
        floor::Transport::Uds,
        floor::Transport::Zenoh,
    ] {
        for &k in &plan.paper_agents {
            if transport == floor::Transport::Iceoryx2Batched && k < 2 {
                continue;
            }
            if transport == floor::Transport::Zenoh && !plan.zenoh {
                continue;
            }
            check_stop!();
            push(
                floor_row(&exe, transport, PAPER.0, k, plan.floor_ticks, plan.reps),
                &mut rows,
            );
        }
    }
    // 4: scale.
    for &(robots, steps) in &plan.scale {
        let s = scaled(robots);
        check_stop!();
        push(inprocess_row(&exe, s, steps, plan.reps), &mut rows);
        for &k in &plan.scale_agents {
            check_stop!();
            push(
                runtime_row(&exe, s, k, false, steps, plan.reps, &record_flags),
                &mut rows,
            );
            if plan.zenoh && k == 2 {
                check_stop!();
                let r = runtime_row_over(
                    &exe,
                    "runtime-zenoh",
                    &["--transport", "zenoh"],
                    s,
                    k,
                    false,
                    steps,
                    plan.reps,
                    &record_flags,
                );
                push(r, &mut rows);
            }
        }
    }
    // 6: idle CPU.
    if plan.idle {
        check_stop!();
        push(idle_row(&exe, &record_flags), &mut rows);
    }
    Ok(rows)
}

/// Whether this build's `swarm run` knows `--record PATH` and `--no-record`.
#[derive(Debug, Clone, Copy)]
pub struct RecordFlags {
    record: bool,
    no_record: bool,
}

fn record_support(exe: &std::path::Path) -> RecordFlags {
    let help = Command::new(exe)
        .args(["run", "--help"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    RecordFlags {
        record: help.contains("--record"),
        no_record: help.contains("--no-record"),
    }
}

fn scenario_args(cmd: &mut Command, s: (u32, u32, f64), steps: u64) {
    cmd.args(["--robots", &s.0.to_string()])
        .args(["--pucks", &s.1.to_string()])
        .args(["--arena-radius", &format!("{:.4}", s.2)])
        .args(["--steps", &steps.to_string()]);
}

fn parse_json(out: &std::process::Output, what: &str) -> anyhow::Result<serde_json::Value> {
    if !out.status.success() {
        bail!(
            "{what} exited with {}: {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .with_context(|| format!("{what} printed no JSON"))?;
    serde_json::from_str(line).with_context(|| format!("parsing {what}'s JSON"))
}

fn tps_of(v: &serde_json::Value) -> anyhow::Result<f64> {
    v["ticks_per_second"]
        .as_f64()
        .context("the summary has no ticks_per_second")
}

/// The median of `xs`, `None` when it is empty.
fn median(xs: &[f64]) -> Option<f64> {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => None,
        n if n % 2 == 1 => Some(v[n / 2]),
        n => Some((v[n / 2 - 1] + v[n / 2]) / 2.0),
    }
}

/// A temporary trace path, removed on drop.
struct TempFile(std::path::PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn runtime_row(
    exe: &std::path::Path,
    s: (u32, u32, f64),
    agents: u32,
    record: bool,
    steps: u64,
    reps: usize,
    flags: &RecordFlags,
) -> Row {
    runtime_row_over(exe, "runtime", &[], s, agents, record, steps, reps, flags)
}

/// A runtime row whose `swarm run` gets `extra` flags (`--transport zenoh`), as `kind`.
#[allow(clippy::too_many_arguments)] // runtime_row's, and the row's kind and flags
fn runtime_row_over(
    exe: &std::path::Path,
    kind: &str,
    extra: &[&str],
    s: (u32, u32, f64),
    agents: u32,
    record: bool,
    steps: u64,
    reps: usize,
    flags: &RecordFlags,
) -> Row {
    let mut row = Row::new(kind, s, agents, record, steps);
    if record && !flags.record {
        row.skipped = Some("this build's swarm run has no --record PATH".into());
        return row;
    }
    let result = (|| -> anyhow::Result<()> {
        let mut tps = Vec::new();
        for rep in 0..reps {
            let mut cmd = Command::new(exe);
            cmd.args(["run", "--json", "--agents", &agents.to_string()]);
            cmd.args(extra);
            scenario_args(&mut cmd, s, steps);
            let trace = TempFile(
                std::env::temp_dir()
                    .join(format!("swarmlab-bench-{}-{rep}.mcap", std::process::id())),
            );
            if record {
                cmd.arg("--record").arg(&trace.0);
            } else if flags.no_record {
                cmd.arg("--no-record");
            }
            let expect = 1 + agents as usize + record as usize;
            let timeout = Duration::from_secs(120 + steps / 10);
            let (out, peaks) = procs::run_sampled(
                cmd,
                "swarm run",
                expect,
                Duration::from_millis(100),
                timeout,
            )?;
            let v = parse_json(&out, "swarm run")?;
            tps.push(tps_of(&v)?);
            let world = peaks.max("world-server");
            let agent = peaks.max("robot-agent");
            let total = world.unwrap_or(0) + peaks.sum("robot-agent");
            row.peak_rss_bytes = row.peak_rss_bytes.max(Some(total));
            row.peak_rss_world_bytes = row.peak_rss_world_bytes.max(world);
            row.peak_rss_agent_bytes = row.peak_rss_agent_bytes.max(agent);
            row.world_shm_mapped_bytes = row.world_shm_mapped_bytes.max(Some(peaks.world_shm.0));
            row.world_shm_resident_bytes =
                row.world_shm_resident_bytes.max(Some(peaks.world_shm.1));
            if record {
                row.peak_rss_recorder_bytes = row.peak_rss_recorder_bytes.max(peaks.max("swarm"));
                let bytes = std::fs::metadata(&trace.0)
                    .with_context(|| format!("the trace {}", trace.0.display()))?
                    .len();
                let ticks = v["ticks"].as_f64().unwrap_or(steps as f64).max(1.0);
                row.trace_bytes_per_robot_tick = Some(bytes as f64 / (ticks * s.0 as f64));
            }
        }
        row.set_rates(tps);
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

fn inprocess_row(exe: &std::path::Path, s: (u32, u32, f64), steps: u64, reps: usize) -> Row {
    let mut row = Row::new("inprocess", s, 0, false, steps);
    let result = (|| -> anyhow::Result<()> {
        let mut tps = Vec::new();
        for _ in 0..reps {
            let mut cmd = Command::new(exe);
            cmd.args(["bench-probe", "inprocess"]);
            scenario_args(&mut cmd, s, steps);
            let (out, _) = procs::run_sampled(
                cmd,
                "bench-probe inprocess",
                0,
                Duration::from_secs(3600),
                Duration::from_secs(600),
            )?;
            let v = parse_json(&out, "bench-probe inprocess")?;
            tps.push(tps_of(&v)?);
            let rss = v["peak_rss_bytes"].as_u64();
            row.peak_rss_bytes = row.peak_rss_bytes.max(rss);
            row.peak_rss_world_bytes = row.peak_rss_world_bytes.max(rss);
        }
        row.set_rates(tps);
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

fn floor_row(
    exe: &std::path::Path,
    transport: floor::Transport,
    robots: u32,
    agents: u32,
    ticks: u64,
    reps: usize,
) -> Row {
    let kind = match transport {
        floor::Transport::Iceoryx2 => "floor-iceoryx2",
        floor::Transport::Iceoryx2Batched => "floor-iceoryx2-batched",
        floor::Transport::Uds => "floor-uds",
        floor::Transport::Zenoh => "floor-zenoh",
    };
    let mut row = Row::new(kind, (robots, 0, 0.0), agents, false, ticks);
    let result = (|| -> anyhow::Result<()> {
        let mut tps = Vec::new();
        for _ in 0..reps {
            let mut cmd = Command::new(exe);
            cmd.args(["bench-probe", "floor", "--transport"])
                .arg(match transport {
                    floor::Transport::Iceoryx2 => "iceoryx2",
                    floor::Transport::Iceoryx2Batched => "iceoryx2-batched",
                    floor::Transport::Uds => "uds",
                    floor::Transport::Zenoh => "zenoh",
                })
                .args(["--robots", &robots.to_string()])
                .args(["--agents", &agents.to_string()])
                .args(["--ticks", &ticks.to_string()]);
            let (out, _) = procs::run_sampled(
                cmd,
                "bench-probe floor",
                0,
                Duration::from_secs(3600),
                Duration::from_secs(120),
            )?;
            let v = parse_json(&out, "bench-probe floor")?;
            tps.push(tps_of(&v)?);
            let leader = v["leader_rss_bytes"].as_u64().unwrap_or(0);
            let agent = v["agent_rss_bytes"].as_u64().unwrap_or(0);
            row.peak_rss_bytes = row.peak_rss_bytes.max(Some(leader + agent * agents as u64));
            row.peak_rss_world_bytes = row.peak_rss_world_bytes.max(Some(leader));
            row.peak_rss_agent_bytes = row.peak_rss_agent_bytes.max(Some(agent));
        }
        row.set_rates(tps);
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

/// Cores the world uses while one agent of a two-agent run is stopped (SIGSTOP) and the
/// world waits for it under a long deadline; the agent is continued and the run stopped.
fn idle_row(exe: &std::path::Path, flags: &RecordFlags) -> Row {
    let mut row = Row::new("idle-cpu", PAPER, 2, false, 0);
    let result = (|| -> anyhow::Result<()> {
        let mut cmd = Command::new(exe);
        cmd.args(["run", "--json", "--agents", "2", "--deadline-ms", "60000"]);
        scenario_args(&mut cmd, PAPER, 10_000_000);
        if flags.no_record {
            cmd.arg("--no-record");
        }
        cmd.stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        let mut kids = swarmlab_proc::Children::default();
        let i = kids.spawn("swarm run", cmd)?;
        let root = kids.get(i).pid();
        // Wait until the world and both agents are up and ticking.
        let until = Instant::now() + Duration::from_secs(20);
        let (world, agents) = loop {
            let pids = swarmlab_proc::procfs::descendants(root);
            let named = |n: &str| {
                pids.iter()
                    .copied()
                    .filter(|&p| swarmlab_proc::procfs::comm(p).as_deref() == Some(n))
                    .collect::<Vec<_>>()
            };
            let (w, a) = (named("world-server"), named("robot-agent"));
            if w.len() == 1
                && a.len() == 2
                && swarmlab_proc::procfs::cpu_seconds(w[0]).unwrap_or(0.0) > 0.05
            {
                break (w[0], a);
            }
            if Instant::now() >= until {
                bail!("the run did not start ticking within 20 s");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        // SAFETY: kill(2) on a process of our own run.
        unsafe { libc::kill(agents[0] as i32, libc::SIGSTOP) };
        let settle = Duration::from_millis(300);
        std::thread::sleep(settle);
        let window = Duration::from_secs(1);
        let w0 = swarmlab_proc::procfs::cpu_seconds(world).unwrap_or(0.0);
        let a0 = swarmlab_proc::procfs::cpu_seconds(agents[1]).unwrap_or(0.0);
        let t0 = Instant::now();
        std::thread::sleep(window);
        let w1 = swarmlab_proc::procfs::cpu_seconds(world).unwrap_or(0.0);
        let a1 = swarmlab_proc::procfs::cpu_seconds(agents[1]).unwrap_or(0.0);
        let dt = t0.elapsed().as_secs_f64();
        // SAFETY: as above.
        unsafe { libc::kill(agents[0] as i32, libc::SIGCONT) };
        row.world_cores = Some((w1 - w0) / dt);
        row.agent_cores = Some((a1 - a0) / dt);
        kids.get(i).signal(libc::SIGINT);
        kids.wait_all(Duration::from_secs(10));
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

/// The in-process engine on one scenario in this process: ticks per second of the loop and
/// this process's peak memory, as one JSON line.
pub fn probe_inprocess(config: &swarmlab_protocol::Config) -> anyhow::Result<serde_json::Value> {
    let mut engine = swarmlab_engine::Engine::new(config)?;
    let summary = engine.run(&mut swarmlab_world_server::NoEvents, None, |_| {});
    Ok(serde_json::json!({
        "ticks_per_second": summary.ticks_per_second,
        "ticks": summary.ticks,
        "state_digest": summary.state_digest,
        "peak_rss_bytes": swarmlab_proc::procfs::peak_rss(std::process::id()),
    }))
}

/// One agent of a Zenoh floor (`swarm bench-probe floor-agent --transport zenoh`).
pub fn floor_zenoh_agent(
    run: &swarmlab_protocol::names::RunPrefix,
    robots: u32,
    agents: u32,
    k: u32,
) -> anyhow::Result<()> {
    floor_zenoh::agent(run, robots, agents, k)
}
