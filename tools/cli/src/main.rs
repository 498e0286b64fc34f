//! `swarm`: run swarm foraging experiments on the swarmlab runtime.

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use swarmlab_cli::command::{self, run::Outcome};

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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    swarmlab_ipc::watch_stop(stop.clone());
    match cli.command {
        Verb::Record(args) => record(&args, stop),
        Verb::Replay(args) => match command::replay::run(&args, &stop) {
            Ok(r) => {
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
                if r.interrupted {
                    ExitCode::from(command::EXIT_INTERRUPTED)
                } else {
                    ExitCode::SUCCESS
                }
            }
            Err(e) => {
                eprintln!("swarm replay: {e:#}");
                ExitCode::from(command::exit_code_of(&e))
            }
        },
        Verb::Experiment(args) => match command::experiment::run(&args, &stop) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("swarm experiment: {e:#}");
                if stop.load(Ordering::Relaxed) {
                    ExitCode::from(command::EXIT_INTERRUPTED)
                } else {
                    ExitCode::from(command::exit_code_of(&e))
                }
            }
        },
        Verb::Analyze(args) => match command::analyze::run(&args) {
            Ok(a) if a.failed.is_empty() => ExitCode::SUCCESS,
            Ok(_) => ExitCode::FAILURE,
            Err(e) => {
                eprintln!("swarm analyze: {e:#}");
                ExitCode::FAILURE
            }
        },
        Verb::Info(args) => {
            let failed = command::info::run(&args);
            for f in &failed {
                eprintln!("swarm info: {f}");
            }
            if failed.is_empty() {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Verb::Export(args) => match command::export::run(&args) {
            Ok((paths, n)) => {
                eprintln!(
                    "swarm export: wrote {} ({} rows), {} ({} rows), {} ({} rows)",
                    paths[0].display(),
                    n.robots,
                    paths[1].display(),
                    n.pucks,
                    paths[2].display(),
                    n.events
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("swarm export: {e:#}");
                ExitCode::FAILURE
            }
        },
        Verb::Bench(args) => match swarmlab_bench::command::run(&args, &stop) {
            Ok(_) if stop.load(Ordering::Relaxed) => ExitCode::from(command::EXIT_INTERRUPTED),
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("swarm bench: {e:#}");
                ExitCode::FAILURE
            }
        },
        Verb::BenchProbe(args) => match swarmlab_bench::command::probe(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("swarm bench-probe: {e:#}");
                ExitCode::FAILURE
            }
        },
        Verb::ZenohRouter(args) => match command::zenoh_router::run(&args, &stop) {
            Ok(()) => ExitCode::from(command::EXIT_INTERRUPTED),
            Err(e) => {
                eprintln!("swarm zenoh-router: {e:#}");
                ExitCode::from(command::exit_code_of(&e))
            }
        },
        Verb::Kill(args) => match command::kill::kill(&args) {
            Ok(msg) => {
                println!("{msg}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("swarm kill: {e:#}");
                ExitCode::from(command::exit_code_of(&e))
            }
        },
        Verb::Run(args) => match command::run::run(&args, stop.clone()) {
            Ok(Outcome::Done(summary)) => {
                let shown = args.json || !args.quiet;
                if let Err(e) = shown
                    .then(|| command::run::print(&summary, args.json))
                    .transpose()
                {
                    eprintln!("swarm run: {e:#}");
                    return ExitCode::FAILURE;
                }
                let faults = summary.unresolved_faults();
                if summary.aborted || stop.load(Ordering::Relaxed) {
                    ExitCode::from(command::EXIT_INTERRUPTED)
                } else if !faults.is_empty() {
                    eprintln!("swarm run: completed with faults: {}", faults.join("; "));
                    ExitCode::from(command::EXIT_FAULTS)
                } else {
                    ExitCode::SUCCESS
                }
            }
            Ok(Outcome::Interrupted) => {
                eprintln!("swarm run: stopped before the run started");
                ExitCode::from(command::EXIT_INTERRUPTED)
            }
            Ok(Outcome::BadInput(msg)) => {
                eprintln!("swarm run: {msg}");
                ExitCode::from(command::EXIT_BAD_INPUT)
            }
            Err(e) => {
                eprintln!("swarm run: {e:#}");
                ExitCode::FAILURE
            }
        },
    }
}

fn record(args: &command::record::RecordArgs, stop: Arc<AtomicBool>) -> ExitCode {
    use command::record::Ending;
    match command::record::run(args, &stop) {
        Ok(r) => {
            let ticks = r
                .ticks
                .map(|(a, b)| format!("ticks {a}..={b}"))
                .unwrap_or_else(|| "no tick".into());
            let gaps = if r.gaps > 0 {
                format!(", {} samples lost", r.gaps)
            } else {
                String::new()
            };
            match r.ending {
                Ending::Final => {
                    if !args.quiet {
                        eprintln!("swarm record: {} ({ticks}{gaps})", r.path.display());
                    }
                    ExitCode::SUCCESS
                }
                Ending::Interrupted => {
                    eprintln!(
                        "swarm record: stopped; {} is finished ({ticks}{gaps})",
                        r.path.display()
                    );
                    ExitCode::from(command::EXIT_INTERRUPTED)
                }
                Ending::WorldDied => {
                    eprintln!(
                        "swarm record: the world died before the end of the run; {} is finished ({ticks}{gaps})",
                        r.path.display()
                    );
                    ExitCode::FAILURE
                }
            }
        }
        Err(e) => match command::record::disk_full(&e) {
            Some((path, why)) => {
                eprintln!(
                    "swarm record: the file system of {} is full ({why}): the recording stopped \
                     there; what was written reads as a truncated trace",
                    path.display()
                );
                ExitCode::from(command::EXIT_DISK_FULL)
            }
            None => {
                eprintln!("swarm record: {e:#}");
                ExitCode::from(command::exit_code_of(&e))
            }
        },
    }
}
