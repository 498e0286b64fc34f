//! `swarm`: run swarm foraging experiments on the swarmlab runtime.

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use swarm::command::{self, run::Outcome};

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
    Run(command::run::RunArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    match cli.command {
        Verb::Run(args) => match command::run::run(&args, stop.clone()) {
            Ok(Outcome::Done(summary)) => {
                if let Err(e) = command::run::print(&summary, args.json) {
                    eprintln!("swarm: {e:#}");
                    return ExitCode::FAILURE;
                }
                if summary.aborted || stop.load(Ordering::Relaxed) {
                    ExitCode::from(command::EXIT_INTERRUPTED)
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
