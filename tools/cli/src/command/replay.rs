//! `swarm replay TRACE --live`: serves a recorded trace to Foxglove viewers over the
//! WebSocket protocol, as `swarm run --live` serves a run ([`crate::live::replay`]).

use crate::command::usage;
use crate::live::{self, replay, LiveServer};
use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// Flags of `swarm replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// The trace file (MCAP) to serve.
    #[arg(value_name = "TRACE")]
    pub trace: PathBuf,
    /// Serve the trace on the Foxglove WebSocket protocol at ADDR (HOST:PORT or a port)
    /// [default: 127.0.0.1:8765, this machine only]. Another interface (0.0.0.0:8765, every
    /// one) is served only when given here: anyone who reaches it can watch.
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = live::DEFAULT_ADDR,
        value_parser = live::parse_addr,
        required = true
    )]
    pub live: Option<SocketAddr>,
    /// Play at FACTOR times simulated time (1 = 100 ticks per second, as recorded).
    #[arg(long, value_name = "FACTOR", default_value_t = 1.0,
          value_parser = swarmlab_world_server::server::parse_realtime)]
    pub realtime: f64,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Serves the trace until it has been played once (or `stop`).
pub fn run(args: &ReplayArgs, stop: &AtomicBool) -> anyhow::Result<replay::Replayed> {
    let Some(addr) = args.live else {
        usage!("swarm replay serves a trace to a live viewer: give --live [ADDR]");
    };
    let trace = replay::load(&args.trace)?;
    let mut info = HashMap::new();
    info.insert("trace".to_string(), args.trace.display().to_string());
    let server = LiveServer::start(addr, info)?;
    let channels = replay::advertise(&server, &trace.bytes)?;
    if !args.quiet {
        if let Some(w) = live::exposure_warning(&server.addr) {
            eprintln!("swarm replay: {w}");
        }
        eprintln!(
            "swarm replay: live view at {} (Foxglove: Open connection, Foxglove WebSocket); \
             {} plays when a viewer subscribes (Ctrl-C to stop)",
            server.url(),
            args.trace.display()
        );
    }
    if !server.wait_for_subscriber(stop, None) {
        server.stop();
        return Ok(replay::Replayed {
            interrupted: true,
            ..replay::Replayed::default()
        });
    }
    let done = replay::play(&server, &trace, &channels, args.realtime, stop);
    server.stop();
    done
}
