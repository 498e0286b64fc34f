//! `swarm run`'s flags for a person watching — `--live [ADDR]` (a Foxglove WebSocket server
//! fed by the world's live services, [`crate::live`]) and `--realtime FACTOR` (the world
//! paced to simulated time) — and what becomes of them during a run.

use crate::live::{self, feed::Feed, LiveServer, LiveStats};
use foxglove::RawChannel;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::Config;

/// The flags.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct WatchFlags {
    /// Serve the run live to Foxglove (WebSocket protocol) at ADDR, HOST:PORT or a port
    /// [default: 127.0.0.1:8765, this machine only]; open Foxglove, Open connection, Foxglove
    /// WebSocket, ws://127.0.0.1:8765. Another interface (0.0.0.0:8765, every one) is served
    /// only when given here: anyone who reaches it can watch. A viewer never slows the run:
    /// what it cannot take is dropped and counted.
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = live::DEFAULT_ADDR,
        value_parser = live::parse_addr
    )]
    pub live: Option<SocketAddr>,
    /// Pace the world to simulated time times FACTOR (1 = 100 ticks per second, 0.5 half as
    /// fast), so a person can watch [default: as fast as it goes].
    #[arg(long, value_name = "FACTOR", value_parser = swarmlab_world_server::server::parse_realtime)]
    pub realtime: Option<f64>,
}

impl WatchFlags {
    /// Refuses what the in-process engine cannot do.
    pub fn check(&self, in_process: bool) -> Result<(), WatchError> {
        if in_process && self.live.is_some() {
            return Err(WatchError::LiveInProcess);
        }
        if in_process && self.realtime.is_some() {
            return Err(WatchError::RealtimeInProcess);
        }
        Ok(())
    }

    /// The world-server's flags for these.
    pub fn world_args(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.live.is_some() {
            out.push("--live".into());
        }
        if let Some(f) = self.realtime {
            out.push("--realtime".into());
            out.push(f.to_string());
        }
        out
    }
}

/// Why the watching flags were refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum WatchError {
    /// `--live` with `--in-process`.
    #[error("--live serves the world-server's live samples; it has no meaning with --in-process")]
    LiveInProcess,
    /// `--realtime` with `--in-process`.
    #[error("--realtime paces the world-server; it has no meaning with --in-process")]
    RealtimeInProcess,
}

/// The live view of a run: the server (started before anything of the run, so a taken
/// port fails the run at once), then the feed once the world is up.
pub struct LiveRun {
    server: Arc<LiveServer>,
    channels: Vec<Arc<RawChannel>>,
    feed: Option<Feed>,
}

/// What the live view did, for the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveReport {
    /// Where it was served.
    pub url: String,
    /// What it served and dropped (none when the feed failed).
    pub stats: Option<LiveStats>,
    /// Why the feed failed, when it did.
    pub error: Option<String>,
}

impl LiveReport {
    /// As `swarm run --json` has it, under `"live"`.
    pub fn json(&self) -> serde_json::Value {
        let mut v = serde_json::json!({ "url": self.url });
        if let (Some(obj), Some(s)) = (v.as_object_mut(), &self.stats) {
            obj.insert("ticks_served".into(), s.ticks_served.into());
            obj.insert("ticks_dropped".into(), s.ticks_dropped.into());
            obj.insert("messages_sent".into(), s.messages_sent.into());
            obj.insert("viewers".into(), s.viewers.into());
        }
        if let (Some(obj), Some(e)) = (v.as_object_mut(), &self.error) {
            obj.insert("error".into(), e.clone().into());
        }
        v
    }

    /// The line `swarm run` ends with on standard error.
    pub fn line(&self) -> String {
        match (&self.stats, &self.error) {
            (Some(s), _) => format!(
                "live view {}: {} ticks served to {} viewer{}, {} ticks dropped (the live \
                 server fell behind the world)",
                self.url,
                s.ticks_served,
                s.viewers,
                if s.viewers == 1 { "" } else { "s" },
                s.ticks_dropped
            ),
            (None, Some(e)) => format!("live view {}: failed: {e}", self.url),
            (None, None) => format!("live view {}: served nothing", self.url),
        }
    }
}

impl LiveRun {
    /// Starts the server for run `run` when `flags` ask for one.
    pub fn start(
        flags: &WatchFlags,
        config: &Config,
        run: &RunPrefix,
        quiet: bool,
    ) -> anyhow::Result<Option<LiveRun>> {
        let Some(addr) = flags.live else {
            return Ok(None);
        };
        let mut info = HashMap::new();
        info.insert("run_prefix".to_string(), run.to_string());
        info.insert("scenario_toml".to_string(), config.to_toml());
        let server = Arc::new(LiveServer::start(addr, info)?);
        let channels = live::feed::trace_channels(&server)?;
        if !quiet {
            if let Some(w) = live::exposure_warning(&server.addr) {
                eprintln!("swarm run: {w}");
            }
            eprintln!(
                "swarm run: live view at {} (Foxglove: Open connection, Foxglove WebSocket)",
                server.url()
            );
        }
        Ok(Some(LiveRun {
            server,
            channels,
            feed: None,
        }))
    }

    /// Starts feeding the server from the world of `run`, which now owns its services.
    pub fn start_feed(&mut self, run: &RunPrefix, config: &Config, connect: Duration) {
        if self.feed.is_none() {
            self.feed = Some(Feed::start(
                self.server.clone(),
                self.channels.clone(),
                run.clone(),
                config.clone(),
                connect,
            ));
        }
    }

    /// Ends the feed and the server; what they did.
    pub fn finish(self) -> LiveReport {
        let url = self.server.url();
        let (stats, error) = match self.feed.map(Feed::finish) {
            Some(Ok(s)) => (Some(s), None),
            Some(Err(e)) => (None, Some(e)),
            None => (None, None),
        };
        drop(self.channels);
        if let Ok(server) = Arc::try_unwrap(self.server) {
            server.stop();
        }
        LiveReport { url, stats, error }
    }
}
