//! `robot-agent`: drives one block of a run's robots from its own process.

use clap::Parser;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use swarmlab_robot_agent::agent::{drive, AgentExit, AgentOptions, BlockSelect};
use swarmlab_services::names::RunPrefix;

/// Drives a block of a swarmlab run's robots: reads their sensor frames each tick, decides
/// colour and motion, publishes their commands.
#[derive(Debug, Parser)]
#[command(name = "robot-agent", version)]
struct Args {
    /// Run prefix of the world-server to join.
    #[arg(long, default_value = "swarmlab")]
    run: String,
    /// The robots to drive, e.g. 0-9; must be one block of the world's --agents layout.
    #[arg(long, conflicts_with = "agent", required_unless_present = "agent")]
    robots: Option<String>,
    /// The block of the layout to drive, 0-based (instead of --robots).
    #[arg(long)]
    agent: Option<u32>,
    /// Seconds to wait for the world-server to appear.
    #[arg(long, default_value_t = 60.0)]
    connect_timeout: f64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let run = match RunPrefix::new(&args.run) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("robot-agent: {e}");
            return ExitCode::from(2);
        }
    };
    let select = match (&args.robots, args.agent) {
        (_, Some(k)) => BlockSelect::Agent(k),
        (Some(r), None) => match swarmlab_services::layout::parse_range(r) {
            Ok((a, b)) => BlockSelect::Robots(a, b),
            Err(e) => {
                eprintln!("robot-agent: --robots: {e}");
                return ExitCode::from(2);
            }
        },
        (None, None) => unreachable!("clap requires --robots or --agent"),
    };
    if !(args.connect_timeout.is_finite() && args.connect_timeout > 0.0) {
        eprintln!("robot-agent: --connect-timeout must be a positive number of seconds");
        return ExitCode::from(2);
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    swarmlab_services::ipc::watch_stop(stop.clone());
    let opts = AgentOptions {
        run,
        select,
        connect_timeout: Duration::from_secs_f64(args.connect_timeout),
        world_timeout: Duration::from_millis(500),
        stop,
    };
    match drive(&opts) {
        Ok(AgentExit::Finished) => ExitCode::SUCCESS,
        Ok(AgentExit::Stopped) => ExitCode::from(130),
        // A signal during set-up: node creation and service opens give up on it.
        Err(_) if opts.stop.load(Ordering::Relaxed) => ExitCode::from(130),
        Err(e) => {
            eprintln!("robot-agent: {e}");
            ExitCode::from(match e {
                swarmlab_robot_agent::agent::AgentError::AlreadyOwned { .. }
                | swarmlab_robot_agent::agent::AgentError::NoSuchBlock { .. } => 2,
                swarmlab_robot_agent::agent::AgentError::WorldGone { .. } => 3,
                _ => 1,
            })
        }
    }
}
