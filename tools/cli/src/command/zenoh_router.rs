//! `swarm zenoh-router`: a Zenoh router of our own (Zenoh's router mode in this process), so
//! that a world and its remote agents can meet through one without anything else installed.
//! It listens on one endpoint (the loopback unless `--zenoh-allow-remote`), scouts nothing,
//! gossips nothing, checks user/password credentials from the same security file the world
//! and the agents read, and routes between the clients that connect: a world-server started
//! with `--zenoh-connect` and its `robot-agent --zenoh-connect`s. It carries any number of
//! runs (every key holds its run prefix) and runs until SIGINT or SIGTERM.

use crate::command::usage;
use anyhow::Context;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use swarmlab_ipc as ipc;
use swarmlab_remote::{self as remote, Role, Security};

/// `swarm zenoh-router` flags.
#[derive(Debug, clap::Args)]
pub struct RouterArgs {
    /// Endpoint to listen on, tcp/HOST:PORT, e.g. tcp/127.0.0.1:7447 (tcp/0.0.0.0:7447 for
    /// every interface, with --zenoh-allow-remote).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: String,
    /// Allow a --listen address off the loopback (other machines may connect).
    #[arg(long)]
    pub zenoh_allow_remote: bool,
    /// Security file (TOML) of the network link: every client must present its user and
    /// password (README, "Security of the network link").
    #[arg(long, value_name = "FILE")]
    pub zenoh_security: Option<PathBuf>,
    /// Print nothing but errors and refused connections.
    #[arg(short, long)]
    pub quiet: bool,
}

/// How often the router looks at its stop flag.
const POLL: Duration = Duration::from_millis(50);

/// Runs the router until `stop` is set (a signal). Usage errors (a bad endpoint, a listen
/// address off the loopback without permission, a bad security file) are
/// [`crate::command::Usage`]; a port that cannot be listened on is an error of its own.
pub fn run(args: &RouterArgs, stop: &AtomicBool) -> anyhow::Result<()> {
    if let Err(e) = remote::check_listen(&args.listen, args.zenoh_allow_remote, "--listen") {
        usage!("{e}");
    }
    let security = match &args.zenoh_security {
        Some(path) => match Security::from_file(path) {
            Ok(s) => Some(s),
            Err(e) => usage!("{e}"),
        },
        None => None,
    };
    check_free(&args.listen)?;
    swarmlab_world_server::server::remote::log_refused_connections("swarm zenoh-router");
    let dictionary = ipc::private_root().join(format!("zenoh-router-{}", std::process::id()));
    let cfg = remote::session_config(&Role::Router(&args.listen), security.as_ref(), &dictionary)
        .context("configuring the router")?;
    let session = remote::open(cfg);
    // Zenoh has read the dictionary: it need not stay on disk.
    let _ = std::fs::remove_file(&dictionary);
    let session = session.with_context(|| format!("listening on {}", args.listen))?;
    if !args.quiet {
        eprintln!(
            "swarm zenoh-router: routing on {} ({}); connect the world with `world-server \
             --zenoh-connect {}` and each agent with `robot-agent --zenoh-connect {}`; Ctrl-C \
             stops it",
            args.listen,
            if security.is_some() {
                "user/password required"
            } else {
                "no authentication"
            },
            args.listen,
            args.listen
        );
    }
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(POLL);
    }
    use zenoh::Wait;
    let closed = session.close().wait();
    if !args.quiet {
        eprintln!("swarm zenoh-router: stopped; every link closed");
    }
    closed.map_err(|e| anyhow::anyhow!("closing the router's session: {e}"))
}

/// Refuses a port another program holds with a message that says so, before Zenoh (whose
/// own error names neither the port nor the cause plainly) tries it.
fn check_free(endpoint: &str) -> anyhow::Result<()> {
    let host = remote::endpoint_host(endpoint)?;
    let port = endpoint
        .rsplit_once(':')
        .map(|(_, p)| p)
        .unwrap_or_default();
    let addr = if host.contains(':') {
        format!("[{host}]:{port}")
    } else {
        format!("{host}:{port}")
    };
    match std::net::TcpListener::bind(&addr) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => Err(anyhow::anyhow!(
            "cannot listen on {endpoint}: the port is in use by another program; choose \
             another port"
        )),
        Err(e) => Err(anyhow::anyhow!("cannot listen on {endpoint}: {e}")),
    }
}
