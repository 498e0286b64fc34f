//! `swarm bench`: the runtime's speed and memory against the in-process engine and against
//! bare IPC floors measured in the same run, as a table or as JSON rows. The hidden
//! `swarm bench-probe` runs one measurement in a process of its own (the in-process engine,
//! a floor's leader or one of its agents).

use crate::{self as bench, floor, Plan, Row};
use std::fmt::Write as _;
use std::sync::atomic::AtomicBool;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_world_server::flags::ScenarioFlags;

/// Flags of `swarm bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// A reduced set that runs in under a minute.
    #[arg(long)]
    pub quick: bool,
    /// Print `{"rows": [...]}` instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Repetitions per row (at least 3).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(3..=100))]
    pub reps: u32,
    /// The Python interpreter of the Python agent rows (with the swarmlab package installed;
    /// the rows run `PYTHON examples/python/wander.py` from the current folder and `PYTHON -m
    /// swarmlab`).
    #[arg(long, value_name = "PYTHON", default_value = bench::python::DEFAULT_PYTHON)]
    pub python: String,
    /// Leave out the Python agent rows.
    #[arg(long)]
    pub no_python: bool,
    /// Only the rows that compare the transports: the runtime over shared memory and over
    /// Zenoh, the floors, 10,000 robots in 2 agents over both.
    #[arg(long, conflicts_with = "quick")]
    pub transports: bool,
    /// Only what recording costs: the paper scenario in 20 agent processes as one run with a
    /// recorder attached and stopped in turn (`recording-cost-in-run`), then alternating
    /// unrecorded / recorded runs in 20 agent processes and in-process (`recording-cost`),
    /// as many pairs as --reps but at least 5.
    #[arg(long, conflicts_with_all = ["quick", "transports"])]
    pub recording: bool,
    /// Also measure the runtime over Zenoh across a pair of network namespaces joined by a
    /// veth pair (world in one, agents in the other: `runtime-zenoh-netns`); needs root.
    #[arg(long)]
    pub netns: bool,
}

/// Flags of the hidden `swarm bench-probe`.
#[derive(Debug, Clone, clap::Args)]
pub struct ProbeArgs {
    #[command(subcommand)]
    pub probe: Probe,
}

/// One measurement process.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Probe {
    /// The in-process engine on one scenario; prints one JSON line.
    Inprocess(Box<ScenarioFlags>),
    /// A floor's leader: spawns the agents, runs the lockstep; prints one JSON line.
    Floor {
        /// iceoryx2 or uds.
        #[arg(long, value_enum)]
        transport: floor::Transport,
        /// Robots (payload: this many frames and commands per tick, split over the agents).
        #[arg(long)]
        robots: u32,
        /// Agent processes.
        #[arg(long)]
        agents: u32,
        /// Timed ticks.
        #[arg(long)]
        ticks: u64,
    },
    /// One agent of a floor (started by the leader).
    FloorAgent {
        /// iceoryx2 or uds.
        #[arg(long, value_enum)]
        transport: floor::Transport,
        /// The leader's run prefix.
        #[arg(long)]
        run: String,
        /// Robots in all.
        #[arg(long)]
        robots: u32,
        /// Agent processes in all.
        #[arg(long)]
        agents: u32,
        /// This agent's block.
        #[arg(long)]
        agent: u32,
    },
}

/// Runs the benchmark and prints it. Rows measured before a Ctrl-C are still printed.
pub fn run(args: &BenchArgs, stop: &AtomicBool) -> anyhow::Result<Vec<Row>> {
    let mut plan = if args.quick {
        Plan::quick()
    } else if args.transports {
        Plan::transports()
    } else if args.recording {
        Plan::recording((args.reps as usize).max(5))
    } else {
        Plan::full()
    };
    plan.reps = args.reps as usize;
    plan.netns = args.netns;
    if !(args.transports || args.recording) {
        plan.python = (!args.no_python).then(|| args.python.clone());
    }
    if !args.json {
        eprintln!("{}", machine_line());
        eprintln!("{}", payload_line());
    }
    let rows = bench::run(&plan, stop, |r| {
        if !args.json {
            eprintln!("  measured {}", short(r));
        }
    })?;
    if args.json {
        let v = serde_json::json!({
            "machine": machine_line(),
            "payload": payload_line(),
            "rows": rows,
        });
        println!("{}", serde_json::to_string(&v)?);
    } else {
        print!("{}", render(&rows));
    }
    Ok(rows)
}

/// Runs one probe.
pub fn probe(args: &ProbeArgs) -> anyhow::Result<()> {
    // A probe is a bare measurement process: Ctrl-C or SIGTERM end it at once (its own
    // probes die with it through their death signal).
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: restores the default disposition; no handler runs concurrently with it.
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
        }
    }
    match &args.probe {
        Probe::Inprocess(flags) => {
            let config = flags.resolve()?;
            println!("{}", bench::probe_inprocess(&config)?);
        }
        Probe::Floor {
            transport,
            robots,
            agents,
            ticks,
        } => {
            let r = floor::lead(
                *transport,
                &floor::Shape {
                    robots: *robots,
                    agents: *agents,
                    ticks: *ticks,
                },
            )?;
            println!(
                "{}",
                serde_json::json!({
                    "ticks_per_second": r.ticks_per_second,
                    "leader_rss_bytes": r.leader_rss,
                    "agent_rss_bytes": r.agent_rss,
                })
            );
        }
        Probe::FloorAgent {
            transport,
            run,
            robots,
            agents,
            agent,
        } => {
            let run = RunPrefix::new(run)?;
            match transport {
                floor::Transport::Iceoryx2 | floor::Transport::Iceoryx2Batched => {
                    floor::agent_iceoryx2(&run, *robots, *agents, *agent)?
                }
                floor::Transport::Uds => floor::agent_uds(&run, *robots, *agents, *agent)?,
                floor::Transport::Zenoh => {
                    crate::floor_zenoh_agent(&run, *robots, *agents, *agent)?
                }
            }
        }
    }
    Ok(())
}

/// Bytes per robot of what crosses process boundaries each tick.
pub fn payload_line() -> String {
    use std::mem::size_of;
    format!(
        "per robot and tick: frame {} B, command {} B, trace robot record {} B (+ {} B per puck)",
        size_of::<swarmlab_protocol::RobotFrame>(),
        size_of::<swarmlab_protocol::RobotCommand>(),
        size_of::<swarmlab_protocol::RobotRecord>(),
        size_of::<swarmlab_protocol::PuckRecord>(),
    )
}

/// nproc, CPU model and load average, for the record.
pub fn machine_line() -> String {
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let load = std::fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default();
    format!("swarm bench: {cpus} CPUs ({model}), load average {load}")
}

fn mb(b: Option<u64>) -> String {
    b.map_or("–".into(), |b| format!("{:.1}", b as f64 / 1e6))
}

fn rate(x: Option<f64>) -> String {
    match x {
        None => "–".into(),
        Some(x) if x >= 1e6 => format!("{:.2} M", x / 1e6),
        Some(x) if x >= 1e4 => format!("{:.1} k", x / 1e3),
        Some(x) => format!("{x:.0}"),
    }
}

fn short(r: &Row) -> String {
    let what = format!(
        "{} {} robots, {} agents{}",
        r.kind,
        r.robots,
        r.agents,
        if r.record { ", recorded" } else { "" }
    );
    match (&r.skipped, r.ticks_per_second, r.world_cores) {
        (Some(why), _, _) => format!("{what}: skipped ({why})"),
        (_, _, Some(c)) => format!("{what}: world {c:.3} cores while waiting"),
        (_, Some(t), _) => format!("{what}: {} ticks/s", rate(Some(t))),
        _ => what,
    }
}

/// The rows as a text table, with each runtime row's ratio to the iceoryx2 floor of the same
/// shape and each scale row's ratio to the in-process engine.
pub fn render(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<22} {:>6} {:>6} {:>3} {:>11} {:>21} {:>12} {:>8} {:>8} {:>8} {:>9}  note",
        "kind",
        "robots",
        "agents",
        "rec",
        "ticks/s",
        "(min – max)",
        "robot-st/s",
        "RSS MB",
        "world",
        "agent",
        "B/rob-tick"
    );
    for r in rows {
        let note = note(r, rows);
        let _ = writeln!(
            s,
            "{:<22} {:>6} {:>6} {:>3} {:>11} {:>21} {:>12} {:>8} {:>8} {:>8} {:>9}  {}",
            r.kind,
            r.robots,
            r.agents,
            if r.record { "yes" } else { "no" },
            rate(r.ticks_per_second),
            match (r.ticks_per_second_min, r.ticks_per_second_max) {
                (Some(a), Some(b)) => format!("({} – {})", rate(Some(a)), rate(Some(b))),
                _ => String::new(),
            },
            rate(r.robot_steps_per_second),
            mb(r.peak_rss_bytes),
            mb(r.peak_rss_world_bytes),
            mb(r.peak_rss_agent_bytes),
            r.trace_bytes_per_robot_tick
                .map_or("–".into(), |b| format!("{b:.1}")),
            note.trim()
        );
    }
    s
}

/// A row's note: why it was skipped, or how it compares with the other rows.
fn note(r: &Row, rows: &[Row]) -> String {
    let mut note = String::new();
    if let Some(why) = &r.skipped {
        note = format!("skipped: {why}");
    } else if let Some(c) = r.world_cores {
        note = format!(
            "cores while waiting on a stopped agent: world {c:.3}, other agent {:.3}",
            r.agent_cores.unwrap_or(0.0)
        );
    } else if r.kind.starts_with("python-") {
        note = python_note(r, rows);
    } else if let Some(ratio) = r.recording_ratio {
        note = recording_note(r, ratio);
    } else if r.kind == "runtime-zenoh" {
        note = zenoh_note(r, rows);
    } else if let Some(ratio) = r.netns_ratio {
        let pairs: Vec<String> = r.pair_ratios.iter().map(|x| format!("{x:.2}")).collect();
        note = format!(
            "{ratio:.2} × runtime-zenoh on the loopback: median of netns ÷ loopback over {} alternating pairs: {}",
            r.pair_ratios.len(),
            pairs.join(", ")
        );
    } else if r.kind == "runtime" {
        note = runtime_note(r, rows);
    }
    note
}

/// A Python agents' row beside the Rust agents' of the same shape.
fn python_note(r: &Row, rows: &[Row]) -> String {
    let mut note = String::new();
    let rust = rows
        .iter()
        .find(|x| x.kind == "runtime" && !x.record && x.robots == r.robots && x.agents == r.agents)
        .and_then(|x| x.ticks_per_second);
    if let (Some(t), Some(rust)) = (r.ticks_per_second, rust) {
        note = format!("{:.2} × Rust agents", t / rust);
    }
    if let Some(us) = r.python_package_us_per_tick {
        let wake = r.python_waking_us_per_tick.unwrap_or(0.0);
        let _ = write!(
            note,
            "; package {us:.1} µs/tick per agent, of which {wake:.1} waking the world"
        );
    }
    note
}

/// A recording-cost row: the ratio, its pairs, and the CPU per tick.
fn recording_note(r: &Row, ratio: f64) -> String {
    let pairs: Vec<String> = r.pair_ratios.iter().map(|x| format!("{x:.2}")).collect();
    let of = if r.kind == "recording-cost-in-run" {
        "phase pairs of one run"
    } else {
        "pairs of runs"
    };
    let mut note = format!(
        "recorded ÷ unrecorded {ratio:.2} (cost {:.0} %), median of {} alternating {of}: {}",
        // Rounded first, and + 0.0 so a cost that rounds to nothing prints as 0, not -0.
        ((1.0 - ratio) * 100.0).round() + 0.0,
        r.pair_ratios.len(),
        pairs.join(", ")
    );
    if let (Some(off), Some(on)) = (r.cpu_unrecorded, r.cpu_recorded) {
        let _ = write!(
            note,
            "; CPU µs per tick without → with the recorder: world {:.0} → {:.0}, agents {:.0} → {:.0}, recorder {:.1}",
            off.world, on.world, off.agents, on.agents, on.recorder
        );
    }
    note
}

/// A runtime row over Zenoh beside the Zenoh floor and the runtime over shared memory.
fn zenoh_note(r: &Row, rows: &[Row]) -> String {
    let of = |kind: &str| {
        rows.iter()
            .find(|x| x.kind == kind && !x.record && x.robots == r.robots && x.agents == r.agents)
            .and_then(|x| x.ticks_per_second)
    };
    let mut parts = Vec::new();
    if let (Some(t), Some(f)) = (r.ticks_per_second, of("floor-zenoh")) {
        parts.push(format!("{:.2} × floor-zenoh", t / f));
    }
    if let (Some(t), Some(l)) = (r.ticks_per_second, of("runtime")) {
        parts.push(format!(
            "{:.2} × runtime over shared memory, +{:.0} µs per tick",
            t / l,
            (1.0 / t - 1.0 / l) * 1e6
        ));
    }
    parts.join("; ")
}

/// A runtime row beside the iceoryx2 floor (or the in-process engine), with the recorder's
/// and the world's memory.
fn runtime_note(r: &Row, rows: &[Row]) -> String {
    let floor_of = |robots: u32, agents: u32| {
        rows.iter()
            .find(|r| r.kind == "floor-iceoryx2" && r.robots == robots && r.agents == agents)
            .and_then(|r| r.ticks_per_second)
    };
    let inproc_of = |robots: u32| {
        rows.iter()
            .find(|r| r.kind == "inprocess" && r.robots == robots)
            .and_then(|r| r.ticks_per_second)
    };
    let mut note = String::new();
    if let (Some(t), Some(f)) = (r.ticks_per_second, floor_of(r.robots, r.agents)) {
        note = format!("{:.2} × floor-iceoryx2", t / f);
    } else if let (Some(t), Some(i)) = (r.ticks_per_second, inproc_of(r.robots)) {
        note = format!("{:.2} × in-process", t / i);
    }
    if let Some(rec) = r.peak_rss_recorder_bytes {
        let _ = write!(note, "; recorder {} MB", mb(Some(rec)));
    }
    if let (Some(m), Some(res)) = (r.world_shm_mapped_bytes, r.world_shm_resident_bytes) {
        let _ = write!(
            note,
            "; world shm {} MB mapped, {} resident",
            mb(Some(m)),
            mb(Some(res))
        );
    }
    note
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_relates_runtime_rows_to_their_floor_and_engine() {
        let mut rt = Row {
            kind: "runtime".into(),
            robots: 20,
            agents: 20,
            ticks_per_second: Some(4000.0),
            ..Row::default()
        };
        let fl = Row {
            kind: "floor-iceoryx2".into(),
            robots: 20,
            agents: 20,
            ticks_per_second: Some(5000.0),
            ..Row::default()
        };
        let text = render(&[rt.clone(), fl]);
        assert!(text.contains("0.80 × floor-iceoryx2"), "{text}");
        rt.robots = 10_000;
        rt.agents = 2;
        let ip = Row {
            kind: "inprocess".into(),
            robots: 10_000,
            ticks_per_second: Some(100.0),
            ..Row::default()
        };
        let text = render(&[rt, ip]);
        assert!(text.contains("40.00 × in-process"), "{text}");
    }

    #[test]
    fn the_recording_rows_say_how_they_were_paired_and_what_the_cpu_did() {
        let cpu = |world, agents, recorder| bench::CpuPerTick {
            world,
            agents,
            recorder,
        };
        let in_run = Row {
            kind: "recording-cost-in-run".into(),
            pair_ratios: vec![0.9, 0.95, 0.92],
            recording_ratio: Some(0.92),
            cpu_unrecorded: Some(cpu(150.0, 310.0, 0.0)),
            cpu_recorded: Some(cpu(162.4, 325.0, 9.84)),
            ..Row::default()
        };
        let runs = Row {
            kind: "recording-cost".into(),
            pair_ratios: vec![1.0, 0.9],
            recording_ratio: Some(0.95),
            ..Row::default()
        };
        let text = render(&[in_run, runs]);
        assert!(
            text.contains("0.92 (cost 8 %), median of 3 alternating phase pairs of one run: 0.90, 0.95, 0.92; CPU µs per tick without → with the recorder: world 150 → 162, agents 310 → 325, recorder 9.8"),
            "{text}"
        );
        assert!(
            text.contains("0.95 (cost 5 %), median of 2 alternating pairs of runs: 1.00, 0.90\n"),
            "{text}"
        );
    }

    #[test]
    fn scaled_scenarios_keep_the_paper_density() {
        let (r, p, radius) = bench::scaled(10_000);
        assert_eq!((r, p), (10_000, 25_000));
        let density = |r: u32, radius: f64| r as f64 / (radius * radius);
        assert!((density(r, radius) - density(20, 10.01)).abs() < 1e-9);
    }
}
