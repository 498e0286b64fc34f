//! `swarm bench`'s measurements: what runs, how often, and the rows it reports.
//!
//! Every measurement runs in child processes of its own, so each has a clean peak-memory
//! figure: `swarm run` for the runtime (world-server, robot-agents, recorder), and hidden
//! `swarm bench-probe` processes for the in-process engine and the IPC floors ([`floor`]).
//! Each is repeated (at least 3 times) and reported as median, min and max.

pub mod command;
pub mod floor;
mod floor_base;
mod floor_zenoh;
mod inrun;
pub mod netns;
mod pairs;
pub mod procs;
pub mod python;
mod rows;

pub use rows::RecordFlags;
use rows::{
    floor_row, idle_row, inprocess_row, median, parse_json, record_support, runtime_row,
    runtime_row_over, scenario_args, tps_of, TempFile,
};

use anyhow::Context;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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

/// Where the rows go as they are done: the list, the caller's callback, and the flag that
/// stops the bench.
struct Sink<'a, F: FnMut(&Row)> {
    rows: Vec<Row>,
    row: F,
    stop: &'a AtomicBool,
}

impl<F: FnMut(&Row)> Sink<'_, F> {
    /// `None` once the bench is stopped: the next rows are not measured.
    fn go(&self) -> Option<()> {
        (!self.stop.load(Ordering::Relaxed)).then_some(())
    }

    /// A row done.
    fn push(&mut self, r: Row) {
        (self.row)(&r);
        self.rows.push(r);
    }
}

/// What every row is measured with: the `swarm` executable and its recording flags.
struct Exe {
    path: std::path::PathBuf,
    record_flags: RecordFlags,
}

/// Runs the plan, calling `row` as each row is done. Stops early (with the rows so far)
/// when `stop` is set.
pub fn run(plan: &Plan, stop: &AtomicBool, row: impl FnMut(&Row)) -> anyhow::Result<Vec<Row>> {
    let path = std::env::current_exe().context("locating the swarm executable")?;
    let exe = Exe {
        record_flags: record_support(&path),
        path,
    };
    let mut sink = Sink {
        rows: Vec::new(),
        row,
        stop,
    };
    let _stopped = all_rows(plan, &exe, &mut sink);
    Ok(sink.rows)
}

/// Every row of the plan, in order; `None` when stopped.
fn all_rows(plan: &Plan, exe: &Exe, sink: &mut Sink<impl FnMut(&Row)>) -> Option<()> {
    paper_rows(plan, exe, sink)?;
    recording_rows(plan, exe, sink)?;
    python_rows(plan, exe, sink)?;
    floor_rows(plan, exe, sink)?;
    scale_rows(plan, exe, sink)?;
    // 6: idle CPU.
    if plan.idle {
        sink.go()?;
        sink.push(idle_row(&exe.path, &exe.record_flags));
    }
    Some(())
}

/// 1, 5, 1z, 1n: the paper scenario through the runtime.
fn paper_rows(plan: &Plan, exe: &Exe, sink: &mut Sink<impl FnMut(&Row)>) -> Option<()> {
    let (exe, record_flags) = (&exe.path, &exe.record_flags);
    // 1, 5: the paper scenario through the runtime, recording off and on.
    for &k in &plan.paper_agents {
        for record in [false, true] {
            if record && !plan.record {
                continue;
            }
            sink.go()?;
            let r = runtime_row(
                exe,
                PAPER,
                k,
                record,
                plan.paper_steps,
                plan.reps,
                record_flags,
            );
            sink.push(r);
        }
    }
    // 1z: the paper scenario with every agent over Zenoh on the loopback (unrecorded).
    if plan.zenoh {
        for &k in &plan.paper_agents {
            sink.go()?;
            let r = runtime_row_over(
                exe,
                "runtime-zenoh",
                &["--transport", "zenoh"],
                PAPER,
                k,
                false,
                plan.paper_steps,
                plan.reps,
                record_flags,
            );
            sink.push(r);
        }
    }
    // 1n: the same across a pair of network namespaces (world in one, agents in the other).
    if plan.netns {
        sink.go()?;
        let stop = sink.stop;
        netns::rows(
            exe,
            &plan.paper_agents,
            plan.paper_steps,
            plan.reps,
            stop,
            |r| sink.push(r),
        );
    }
    Some(())
}

/// 1a: what recording costs, as alternating pairs: phases of one run in 20 agent
/// processes; separate runs in 20 agent processes, then in-process.
fn recording_rows(plan: &Plan, exe: &Exe, sink: &mut Sink<impl FnMut(&Row)>) -> Option<()> {
    if plan.record && plan.recording_pairs > 0 {
        sink.go()?;
        let r = inrun::recording_cost_in_run_row(
            &exe.path,
            plan.recording_pairs,
            plan.recording_phase,
            sink.stop,
        );
        sink.push(r);
    }
    if plan.record {
        for (k, steps) in [(20, plan.paper_steps), (0, plan.inprocess_steps)] {
            if plan.recording_pairs == 0 {
                break;
            }
            sink.go()?;
            let pairs = plan.recording_pairs;
            let r = pairs::recording_cost_row(&exe.path, k, steps, pairs, &exe.record_flags);
            sink.push(r);
        }
    }
    Some(())
}

/// 1b: the paper scenario on Python agents, beside the Rust agents' rows.
fn python_rows(plan: &Plan, exe: &Exe, sink: &mut Sink<impl FnMut(&Row)>) -> Option<()> {
    if let Some(interpreter) = &plan.python {
        for (kind, agent) in python::ROWS {
            for &k in &python::AGENTS {
                sink.go()?;
                let cmd = format!("{interpreter} {agent}");
                let r = python::row(&exe.path, kind, &cmd, k, plan.paper_steps, plan.reps);
                sink.push(r);
            }
        }
    }
    Some(())
}

/// 2, 3: the in-process engine, then the IPC floors.
fn floor_rows(plan: &Plan, exe: &Exe, sink: &mut Sink<impl FnMut(&Row)>) -> Option<()> {
    let exe = &exe.path;
    // 2: in-process.
    if plan.inprocess {
        sink.go()?;
        sink.push(inprocess_row(exe, PAPER, plan.inprocess_steps, plan.reps));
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
            sink.go()?;
            sink.push(floor_row(
                exe,
                transport,
                PAPER.0,
                k,
                plan.floor_ticks,
                plan.reps,
            ));
        }
    }
    Some(())
}

/// 4: scale: the in-process engine and the runtime on larger scenarios.
fn scale_rows(plan: &Plan, exe: &Exe, sink: &mut Sink<impl FnMut(&Row)>) -> Option<()> {
    let (exe, record_flags) = (&exe.path, &exe.record_flags);
    for &(robots, steps) in &plan.scale {
        let s = scaled(robots);
        sink.go()?;
        sink.push(inprocess_row(exe, s, steps, plan.reps));
        for &k in &plan.scale_agents {
            sink.go()?;
            sink.push(runtime_row(
                exe,
                s,
                k,
                false,
                steps,
                plan.reps,
                record_flags,
            ));
            if plan.zenoh && k == 2 {
                sink.go()?;
                let r = runtime_row_over(
                    exe,
                    "runtime-zenoh",
                    &["--transport", "zenoh"],
                    s,
                    k,
                    false,
                    steps,
                    plan.reps,
                    record_flags,
                );
                sink.push(r);
            }
        }
    }
    Some(())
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
