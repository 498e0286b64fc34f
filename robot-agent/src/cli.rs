//! The command line every agent binary shares: `robot-agent`'s flags, signals and exit codes
//! around [`drive_with`], so a binary of one's own is its controller and one call.

use crate::agent::{
    drive_with, AgentError, AgentExit, AgentOptions, BlockSelect, Brain, RemoteJoin, RobotStart,
};
use clap::{CommandFactory, FromArgMatches, Parser};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use swarmlab_protocol::names::RunPrefix;

/// Drives a block of a swarmlab run's robots: reads their sensor frames each tick, decides
/// colour and motion, publishes their commands.
#[derive(Debug, Parser)]
#[command(version)]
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
    /// Join a world on another machine over the network (Zenoh) at this endpoint, e.g.
    /// tcp/192.0.2.10:7447 (the world's --zenoh-listen, or the Zenoh router its
    /// --zenoh-connect names), instead of shared memory.
    #[arg(long, value_name = "ENDPOINT")]
    zenoh_connect: Option<String>,
    /// Security file (TOML) of the network link: user/password authentication (README).
    #[arg(long, value_name = "FILE", requires = "zenoh_connect")]
    zenoh_security: Option<std::path::PathBuf>,
}

/// The whole `main` of an agent binary named `name` whose robots `start` makes brains for:
/// parses `--run`, `--agent K` or `--robots A-B` and `--connect-timeout` (as `robot-agent`
/// does), stops on SIGINT and SIGTERM, joins the run with [`drive_with`] and maps the end to
/// `robot-agent`'s exit codes (0 finished, 130 stopped, 2 a bad flag or a block that is not
/// free, 3 the world gone, 1 anything else), printing errors prefixed with `name`.
pub fn main_with<B: Brain>(
    name: &'static str,
    start: impl FnMut(&RobotStart<'_>) -> B,
) -> ExitCode {
    let matches = Args::command().name(name).bin_name(name).get_matches();
    let args = match Args::from_arg_matches(&matches) {
        Ok(a) => a,
        Err(e) => e.exit(),
    };
    let run = match RunPrefix::new(&args.run) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{name}: {e}");
            return ExitCode::from(2);
        }
    };
    let select = match (&args.robots, args.agent) {
        (_, Some(k)) => BlockSelect::Agent(k),
        (Some(r), None) => match swarmlab_protocol::layout::parse_range(r) {
            Ok((a, b)) => BlockSelect::Robots(a, b),
            Err(e) => {
                eprintln!("{name}: --robots: {e}");
                return ExitCode::from(2);
            }
        },
        (None, None) => unreachable!("clap requires --robots or --agent"),
    };
    if !(args.connect_timeout.is_finite() && args.connect_timeout > 0.0) {
        eprintln!("{name}: --connect-timeout must be a positive number of seconds");
        return ExitCode::from(2);
    }
    let remote = match &args.zenoh_connect {
        None => None,
        Some(connect) => {
            if let Err(e) = swarmlab_remote::endpoint_host(connect) {
                eprintln!("{name}: --zenoh-connect: {e}");
                return ExitCode::from(2);
            }
            let security = match &args.zenoh_security {
                None => None,
                Some(path) => match swarmlab_remote::Security::from_file(path) {
                    Ok(s) => Some(s),
                    Err(e) => {
                        eprintln!("{name}: --zenoh-security: {e}");
                        return ExitCode::from(2);
                    }
                },
            };
            Some(RemoteJoin {
                connect: connect.clone(),
                security,
            })
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    swarmlab_ipc::watch_stop(stop.clone());
    let opts = AgentOptions {
        name,
        run,
        select,
        connect_timeout: Duration::from_secs_f64(args.connect_timeout),
        world_timeout: Duration::from_millis(500),
        stop,
        remote,
    };
    match drive_with(&opts, start) {
        Ok(AgentExit::Finished) => ExitCode::SUCCESS,
        Ok(AgentExit::Stopped) => ExitCode::from(130),
        // A signal during set-up: node creation and service opens give up on it.
        Err(_) if opts.stop.load(Ordering::Relaxed) => ExitCode::from(130),
        Err(e) => {
            eprintln!("{name}: {e}");
            ExitCode::from(match e {
                AgentError::AlreadyOwned { .. }
                | AgentError::NoSuchBlock { .. }
                | AgentError::WrongRun { .. } => 2,
                AgentError::WorldGone { .. } => 3,
                _ => 1,
            })
        }
    }
}
