//! `swarm`: run swarm foraging experiments on the swarmlab runtime. This file parses the
//! flags, dispatches to the verb in `command`, and maps a verb's [`Failure`] to what is
//! said and the exit code, in one place.

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use swarmlab_cli::command::{self, run::Outcome, Failure};

/// Zero-copy multi-robot foraging experiments: a world-server process and robot-agent
/// processes exchanging frames and commands over iceoryx2 shared memory.
#[derive(Debug, Parser)]
#[command(name = "swarm", version)]
struct Cli {
    #[command(subcommand)]
    command: Verb,
}

#[derive(Debug, Subcommand)]
enum Verb {
    /// Run one experiment (default: the paper's scenario, one agent process per robot).
    Run(Box<command::run::RunArgs>),
    /// Record a running world's trace to an MCAP file (swarm run starts one itself).
    Record(command::record::RecordArgs),
    /// Analyse traces: the paper's tables and figures from MCAP files alone.
    Analyze(command::analyze::AnalyzeArgs),
    /// Serve a recorded trace live to Foxglove (WebSocket protocol), at its simulated pace.
    Replay(command::replay::ReplayArgs),
    /// What a trace holds: ticks, topics with schemas and message counts, scenario, size.
    Info(command::info::InfoArgs),
    /// Export a trace's topics as tables (robots, pucks, events) for pandas.
    Export(command::export::ExportArgs),
    /// Rerun the paper's protocol (every model, many seeds) and compare with the paper.
    Experiment(command::experiment::ExperimentArgs),
    /// Kill one process of a running run (fault injection by hand).
    Kill(command::kill::KillArgs),
    /// A Zenoh router that worlds and remote agents connect to (instead of peer to peer).
    ZenohRouter(command::zenoh_router::RouterArgs),
    /// Measure ticks per second and memory: runtime, in-process engine, IPC floors, scale.
    Bench(swarmlab_bench::command::BenchArgs),
    /// One measurement process of `swarm bench` (started by it).
    #[command(hide = true)]
    BenchProbe(swarmlab_bench::command::ProbeArgs),
}

impl Verb {
    /// The verb as typed, for `swarm VERB:` messages.
    fn name(&self) -> &'static str {
        match self {
            Verb::Run(_) => "run",
            Verb::Record(_) => "record",
            Verb::Analyze(_) => "analyze",
            Verb::Replay(_) => "replay",
            Verb::Info(_) => "info",
            Verb::Export(_) => "export",
            Verb::Experiment(_) => "experiment",
            Verb::Kill(_) => "kill",
            Verb::ZenohRouter(_) => "zenoh-router",
            Verb::Bench(_) => "bench",
            Verb::BenchProbe(_) => "bench-probe",
        }
    }
}

fn main() -> ExitCode {
    let verb = Cli::parse().command;
    let name = verb.name();
    match dispatch(verb, signals()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            for line in f.lines() {
                eprintln!("swarm {name}: {line}");
            }
            ExitCode::from(f.exit_code())
        }
    }
}

/// The flag set by Ctrl-C and SIGTERM.
fn signals() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    swarmlab_ipc::watch_stop(stop.clone());
    stop
}

/// Runs the verb.
fn dispatch(verb: Verb, stop: Arc<AtomicBool>) -> Result<(), Failure> {
    let stopped = || stop.load(Ordering::Relaxed);
    match verb {
        Verb::Run(args) => run(&args, stop.clone()),
        Verb::Record(args) => record(&args, stop.clone()),
        Verb::Replay(args) => replay(&args, &stop),
        Verb::Experiment(args) => match command::experiment::run(&args, &stop) {
            Err(e) if stopped() => Err(Failure::Interrupted(Some(format!("{e:#}")))),
            other => Ok(other?),
        },
        Verb::Analyze(args) => match command::analyze::run(&args)? {
            a if a.failed.is_empty() => Ok(()),
            _ => Err(Failure::Failed(Vec::new())),
        },
        Verb::Info(args) => match command::info::run(&args) {
            failed if failed.is_empty() => Ok(()),
            failed => Err(Failure::Failed(failed)),
        },
        Verb::Export(args) => {
            let (paths, n) = command::export::run(&args)?;
            eprintln!(
                "swarm export: wrote {} ({} rows), {} ({} rows), {} ({} rows)",
                paths[0].display(),
                n.robots,
                paths[1].display(),
                n.pucks,
                paths[2].display(),
                n.events
            );
            Ok(())
        }
        Verb::Bench(args) => {
            swarmlab_bench::command::run(&args, &stop)?;
            match stopped() {
                true => Err(Failure::Interrupted(None)),
                false => Ok(()),
            }
        }
        Verb::BenchProbe(args) => Ok(swarmlab_bench::command::probe(&args)?),
        Verb::ZenohRouter(args) => {
            command::zenoh_router::run(&args, &stop)?;
            Err(Failure::Interrupted(None))
        }
        Verb::Kill(args) => {
            println!("{}", command::kill::kill(&args)?);
            Ok(())
        }
    }
}

/// `swarm run`: the summary, then how the run ended.
fn run(args: &command::run::RunArgs, stop: Arc<AtomicBool>) -> Result<(), Failure> {
    let summary = match command::run::run(args, stop.clone())? {
        Outcome::Done(summary) => summary,
        Outcome::Interrupted => {
            let why = "stopped before the run started";
            return Err(Failure::Interrupted(Some(why.into())));
        }
    };
    if args.json || !args.quiet {
        command::run::print(&summary, args.json)?;
    }
    let faults = summary.unresolved_faults();
    if summary.aborted || stop.load(Ordering::Relaxed) {
        Err(Failure::Interrupted(None))
    } else if !faults.is_empty() {
        Err(Failure::Faults(faults))
    } else {
        Ok(())
    }
}

/// `swarm replay`: what was served.
fn replay(args: &command::replay::ReplayArgs, stop: &AtomicBool) -> Result<(), Failure> {
    let r = command::replay::run(args, stop)?;
    if !args.quiet {
        let ticks = r
            .ticks
            .map(|(a, b)| format!("ticks {a}..={b}"))
            .unwrap_or_else(|| "no tick".into());
        eprintln!(
            "swarm replay: {} messages served ({ticks}) to {} viewer{}{}",
            r.messages,
            r.viewers,
            if r.viewers == 1 { "" } else { "s" },
            if r.interrupted { "; stopped" } else { "" }
        );
    }
    match r.interrupted {
        true => Err(Failure::Interrupted(None)),
        false => Ok(()),
    }
}

/// `swarm record`: the file written, and how the recording ended.
fn record(args: &command::record::RecordArgs, stop: Arc<AtomicBool>) -> Result<(), Failure> {
    use command::record::Ending;
    let r = match command::record::run(args, &stop) {
        Ok(r) => r,
        Err(e) => {
            return Err(match command::record::disk_full(&e) {
                Some((path, why)) => Failure::DiskFull { path, why },
                None => e.into(),
            })
        }
    };
    let ticks = r
        .ticks
        .map(|(a, b)| format!("ticks {a}..={b}"))
        .unwrap_or_else(|| "no tick".into());
    let gaps = if r.gaps > 0 {
        format!(", {} samples lost", r.gaps)
    } else {
        String::new()
    };
    let path = r.path.display();
    match r.ending {
        Ending::Final => {
            if !args.quiet {
                eprintln!("swarm record: {path} ({ticks}{gaps})");
            }
            Ok(())
        }
        Ending::Interrupted => Err(Failure::Interrupted(Some(format!(
            "stopped; {path} is finished ({ticks}{gaps})"
        )))),
        Ending::WorldDied => Err(Failure::failed(format!(
            "the world died before the end of the run; {path} is finished ({ticks}{gaps})"
        ))),
    }
}
