//! `world-server`: serves one run's arena to robot-agent processes over iceoryx2.

use anyhow::Context;
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_remote as remote;
use swarmlab_world_server::flags::WorldScenario;
use swarmlab_world_server::server::remote::{RemoteOptions, Topology};
use swarmlab_world_server::server::{serve, ServerError, ServerOptions, Watch};

/// Serves a swarmlab arena: publishes sensor frames, collects robot commands, steps the
/// world, tick by tick.
#[derive(Debug, Parser)]
#[command(name = "world-server", version)]
struct Args {
    /// Run prefix carried by every service name; agents join with the same prefix.
    #[arg(long, default_value = "swarmlab")]
    run: String,
    #[command(flatten)]
    scenario: WorldScenario,
    /// Seconds to wait for every agent to connect before tick 0.
    #[arg(long, default_value_t = 60.0)]
    connect_timeout: f64,
    /// Write the run summary as JSON to this file.
    #[arg(long, value_name = "PATH")]
    summary_out: Option<PathBuf>,
    /// Print the run summary as JSON on standard output.
    #[arg(long)]
    json: bool,
    /// Wait for a recorder (`swarm record`) to attach before tick 0.
    #[arg(long)]
    expect_recorder: bool,
    /// Publish every tick for a live viewer too (`swarm run --live` serves it); the world
    /// never waits on a viewer.
    #[arg(long)]
    live: bool,
    /// Pace the run to simulated time times FACTOR (100 × FACTOR ticks per second)
    /// [default: as fast as it goes].
    #[arg(long, value_name = "FACTOR", value_parser = swarmlab_world_server::server::parse_realtime)]
    realtime: Option<f64>,
    #[command(flatten)]
    zenoh: ZenohFlags,
}

/// Remote agents over Zenoh: peer to peer (the world listens) or through a router (the
/// world connects to it, as its agents do).
#[derive(Debug, clap::Args)]
struct ZenohFlags {
    /// Also accept agents over the network (Zenoh) on this endpoint, e.g. tcp/127.0.0.1:7447;
    /// local agents keep shared memory.
    #[arg(long, value_name = "ENDPOINT")]
    zenoh_listen: Option<String>,
    /// Also accept agents over the network through the Zenoh router at this endpoint (`swarm
    /// zenoh-router`, or zenohd), e.g. tcp/192.0.2.1:7447; the agents connect to it too.
    #[arg(long, value_name = "ENDPOINT", conflicts_with = "zenoh_listen")]
    zenoh_connect: Option<String>,
    /// Allow a --zenoh-listen address off the loopback (agents of other machines may connect).
    #[arg(long, requires = "zenoh_listen")]
    zenoh_allow_remote: bool,
    /// Security file (TOML) of the network link: user/password authentication (README);
    /// required of every agent with --zenoh-listen, presented to the router with
    /// --zenoh-connect.
    #[arg(long, value_name = "FILE")]
    zenoh_security: Option<PathBuf>,
}

impl ZenohFlags {
    fn resolve(&self) -> Result<Option<RemoteOptions>, String> {
        let topology = match (&self.zenoh_listen, &self.zenoh_connect) {
            (Some(listen), _) => {
                remote::check_listen(listen, self.zenoh_allow_remote, "--zenoh-listen")
                    .map_err(|e| e.to_string())?;
                Topology::Listen(listen.clone())
            }
            (None, Some(router)) => {
                remote::endpoint_host(router).map_err(|e| format!("--zenoh-connect: {e}"))?;
                Topology::Router(router.clone())
            }
            (None, None) if self.zenoh_security.is_some() => {
                return Err("--zenoh-security needs --zenoh-listen or --zenoh-connect".into())
            }
            (None, None) => return Ok(None),
        };
        let security = match &self.zenoh_security {
            Some(path) => Some(remote::Security::from_file(path).map_err(|e| e.to_string())?),
            None => None,
        };
        Ok(Some(RemoteOptions { topology, security }))
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let config = match args.scenario.resolve() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("world-server: {e}");
            return ExitCode::from(2);
        }
    };
    let run = match RunPrefix::new(&args.run) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("world-server: {e}");
            return ExitCode::from(2);
        }
    };
    if !(args.connect_timeout.is_finite() && args.connect_timeout > 0.0) {
        eprintln!("world-server: --connect-timeout must be a positive number of seconds");
        return ExitCode::from(2);
    }
    let remote = match args.zenoh.resolve() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("world-server: {e}");
            return ExitCode::from(2);
        }
    };
    if remote.is_some() {
        swarmlab_world_server::server::remote::log_refused_connections("world-server");
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    swarmlab_ipc::watch_stop(stop.clone());
    let opts = ServerOptions {
        run,
        config,
        connect_timeout: Duration::from_secs_f64(args.connect_timeout),
        stop: stop.clone(),
        expect_recorder: args.expect_recorder,
        watch: Watch {
            live: args.live,
            realtime: args.realtime,
        },
        remote,
    };
    match run_server(&opts, &args) {
        Ok(aborted) if aborted || stop.load(Ordering::Relaxed) => ExitCode::from(130),
        Ok(_) => ExitCode::SUCCESS,
        // A signal during set-up: node creation gives up on it.
        Err(_) if stop.load(Ordering::Relaxed) => ExitCode::from(130),
        Err(e) => {
            eprintln!("world-server: {e:#}");
            let in_use = e.chain().any(|c| {
                matches!(
                    c.downcast_ref::<ServerError>(),
                    Some(ServerError::RunInUse { .. })
                )
            });
            ExitCode::from(if in_use { 2 } else { 1 })
        }
    }
}

fn run_server(opts: &ServerOptions, args: &Args) -> anyhow::Result<bool> {
    let summary = serve(opts).context("serving the run")?;
    let json = serde_json::to_string(&summary)?;
    if let Some(path) = &args.summary_out {
        std::fs::write(path, &json)
            .with_context(|| format!("writing the summary to {}", path.display()))?;
    }
    // A reader that is gone (a killed launcher) is no reason to fail: ignore the error.
    use std::io::Write;
    if args.json {
        let _ = writeln!(std::io::stdout(), "{json}");
    } else {
        let _ = writeln!(std::io::stdout(), "{}", text_summary(&summary));
    }
    Ok(summary.aborted)
}

/// The few lines a world started by hand prints at its end (`--json` for the whole summary,
/// `swarm analyze` on its trace for the tables).
fn text_summary(s: &swarmlab_protocol::RunSummary) -> String {
    format!(
        "world-server: {} after {} of {} ticks, model {}, seed {}: pucks foraged {} red, {} green; \
         colour changes {}; {:.0} ticks per second; state digest {}",
        if s.aborted { "stopped" } else { "finished" },
        s.ticks,
        s.config.steps,
        s.config.model,
        s.config.seed,
        s.foraged.red,
        s.foraged.green,
        s.total_changes(),
        s.ticks_per_second.unwrap_or(0.0),
        s.state_digest.as_deref().unwrap_or("none (the run did not end normally)"),
    )
}
