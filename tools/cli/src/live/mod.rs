//! The live view: a Foxglove WebSocket server (the `foxglove` SDK's) that serves a run's
//! trace topics as they happen (`swarm run --live`, fed by [`feed`] from the world's lossy
//! `live/*` services) or a recorded trace (`swarm replay --live`, [`replay`]), with the
//! same topics, schemas and message bytes as a trace file.
//!
//! Nothing here can slow the world: the world publishes into rings that overwrite a slow
//! reader's oldest sample, the feed counts the ticks it lost that way, and the SDK keeps a
//! bounded outbox per viewer (`OUTBOX` messages) from which it drops the oldest message
//! when a viewer does not read.
//!
//! Viewers connect through [`front`], which lets Foxglove Studio 1.x and Lichtblick (the
//! subprotocol `foxglove.websocket.v1`) in beside the SDK's own clients.

pub mod feed;
pub mod front;
pub mod replay;

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use std::collections::HashMap;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

/// The address `--live` serves on when none is given: this machine only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Messages the SDK queues per viewer before it drops the oldest: about ten simulated
/// seconds of a run's messages at the file's rates.
pub const OUTBOX: usize = 2048;

/// Parses a `--live` address: `HOST:PORT` (an IPv4 or IPv6 address, `[::1]:PORT`, or
/// `localhost:PORT`), or a bare `PORT` on 127.0.0.1. Port 0 picks a free port.
pub fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    let s = s.trim();
    let bad = || {
        format!(
            "'{s}' is not an address to serve on: give HOST:PORT (e.g. {DEFAULT_ADDR}, \
             0.0.0.0:8765 for every interface) or a port"
        )
    };
    if s.is_empty() {
        return Err(bad());
    }
    if s.ends_with(".mcap") {
        return Err(format!(
            "'{s}' is not an address to serve on: give the trace before --live \
             (swarm replay TRACE --live [ADDR]), or the address as --live=ADDR"
        ));
    }
    if let Ok(port) = s.parse::<u16>() {
        return Ok(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), port));
    }
    if let Ok(a) = s.parse::<SocketAddr>() {
        return Ok(a);
    }
    match s.rsplit_once(':') {
        Some(("localhost", port)) => port
            .parse::<u16>()
            .map(|p| SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), p))
            .map_err(|_| bad()),
        Some((host, port)) if port.parse::<u16>().is_ok() && host.parse::<IpAddr>().is_err() => {
            Err(format!(
                "'{s}': '{host}' is not an IP address (give one such as 127.0.0.1, or 0.0.0.0 \
                 for every interface)"
            ))
        }
        _ => Err(bad()),
    }
}

/// Why the live server could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address is taken, or not this machine's.
    #[error("cannot serve the live view on {addr}: {source}{hint}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The system's answer.
        source: std::io::Error,
        /// What to do about it.
        hint: &'static str,
    },
    /// The SDK refused something else.
    #[error("the live view server failed: {0}")]
    Sdk(String),
}

/// What the live server did, for the run's summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct LiveStats {
    /// Ticks encoded for viewers (while at least one was subscribed to some topic).
    pub ticks_served: u64,
    /// Ticks the world published that the server never got while a viewer was subscribed:
    /// its ring overflowed while it was behind (counted from the sequence numbers). While
    /// nobody watches nothing is counted.
    pub ticks_dropped: u64,
    /// Messages handed to the SDK for at least one subscribed viewer.
    pub messages_sent: u64,
    /// Viewers that connected.
    pub viewers: u64,
}

/// What viewers did, as the SDK tells it (from its own threads).
#[derive(Default)]
struct Viewers {
    /// A viewer subscribed since the feed last looked: it needs a whole scene.
    subscribed: AtomicBool,
    connected: AtomicU64,
    /// Subscriptions so far, with a condition to wait on the first.
    subscriptions: Mutex<u64>,
    changed: Condvar,
}

impl ServerListener for Viewers {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.subscribed.store(true, Ordering::Relaxed);
        if let Ok(mut n) = self.subscriptions.lock() {
            *n += 1;
        }
        self.changed.notify_all();
    }

    fn on_client_connect(&self) {
        self.connected.fetch_add(1, Ordering::Relaxed);
    }
}

/// A running live server: the SDK's WebSocket server on its own context, and the channels
/// of the trace's topics.
pub struct LiveServer {
    ctx: Arc<Context>,
    handle: Option<foxglove::WebSocketServerHandle>,
    front: Option<front::Front>,
    viewers: Arc<Viewers>,
    /// Where it listens (the port the system chose, for port 0).
    pub addr: SocketAddr,
}

impl LiveServer {
    /// Starts serving on `addr`, with `info` in the server information every viewer gets:
    /// `addr` is this process's own listener ([`front`]), the SDK's server listens on a
    /// loopback port behind it.
    pub fn start(addr: SocketAddr, info: HashMap<String, String>) -> Result<LiveServer, LiveError> {
        let listener = std::net::TcpListener::bind(addr).map_err(|source| LiveError::Bind {
            addr,
            hint: match source.kind() {
                std::io::ErrorKind::AddrInUse => {
                    " (another program serves on that port: choose another with --live HOST:PORT)"
                }
                std::io::ErrorKind::AddrNotAvailable => " (not an address of this machine)",
                _ => "",
            },
            source,
        })?;
        let addr = listener
            .local_addr()
            .map_err(|e| LiveError::Sdk(format!("the live view's address: {e}")))?;
        let ctx = Context::new();
        let viewers = Arc::new(Viewers::default());
        let handle = WebSocketServer::new()
            .name("swarmlab")
            .context(&ctx)
            .bind(Ipv4Addr::LOCALHOST.to_string(), 0)
            .server_info(info)
            .message_backlog_size(OUTBOX)
            .listener(viewers.clone())
            .start_blocking()
            .map_err(|e| LiveError::Sdk(e.to_string()))?;
        let backend = SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), handle.port());
        let front = front::Front::start(listener, backend)
            .map_err(|e| LiveError::Sdk(format!("the live view's listener: {e}")))?;
        Ok(LiveServer {
            ctx,
            handle: Some(handle),
            front: Some(front),
            viewers,
            addr,
        })
    }

    /// The address to open in Foxglove (Open connection → Foxglove WebSocket).
    pub fn url(&self) -> String {
        let host = match self.addr.ip() {
            ip if ip.is_unspecified() => "127.0.0.1".to_string(),
            IpAddr::V4(ip) => ip.to_string(),
            IpAddr::V6(ip) => format!("[{ip}]"),
        };
        format!("ws://{host}:{}", self.addr.port())
    }

    /// A channel of `topic` with its schema, advertised to every viewer.
    pub fn channel(
        &self,
        topic: &str,
        message_encoding: &str,
        schema: Option<Schema>,
    ) -> Result<Arc<RawChannel>, LiveError> {
        self.ctx
            .channel_builder(topic)
            .message_encoding(message_encoding)
            .schema(schema)
            .build_raw()
            .map_err(|e| LiveError::Sdk(format!("channel {topic}: {e}")))
    }

    /// Whether a viewer subscribed since the last call.
    pub fn take_subscribed(&self) -> bool {
        self.viewers.subscribed.swap(false, Ordering::Relaxed)
    }

    /// Viewers that connected so far.
    pub fn viewers(&self) -> u64 {
        self.viewers.connected.load(Ordering::Relaxed)
    }

    /// Waits until some viewer has subscribed to a topic, `stop` is set, or (with
    /// `patience`) that time passed; whether one subscribed.
    pub fn wait_for_subscriber(&self, stop: &AtomicBool, patience: Option<Duration>) -> bool {
        let until = patience.map(|p| std::time::Instant::now() + p);
        let Ok(mut n) = self.viewers.subscriptions.lock() else {
            return false;
        };
        while *n == 0 {
            if stop.load(Ordering::Relaxed) || until.is_some_and(|u| std::time::Instant::now() >= u)
            {
                return false;
            }
            // Timed, so a stop (a signal handler only sets a flag) is seen.
            match self
                .viewers
                .changed
                .wait_timeout(n, Duration::from_millis(200))
            {
                Ok((guard, _)) => n = guard,
                Err(_) => return false,
            }
        }
        true
    }

    /// Stops serving: viewers are disconnected; waits at most a moment for them to close.
    pub fn stop(mut self) {
        if let Some(f) = self.front.take() {
            f.stop();
        }
        if let Some(h) = self.handle.take() {
            let shutdown = h.stop();
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                shutdown.wait_blocking();
                let _ = tx.send(());
            });
            // A viewer that never reads cannot hold the process: its task is dropped.
            let _ = rx.recv_timeout(Duration::from_secs(2));
        }
    }
}

/// Logs `bytes` on `channel` at simulated time `log_time` (ns).
pub fn log(channel: &RawChannel, log_time: u64, bytes: &[u8]) {
    channel.log_with_meta(
        bytes,
        PartialMetadata {
            log_time: Some(log_time),
        },
    );
}

/// A warning for an address others can reach.
pub fn exposure_warning(addr: &SocketAddr) -> Option<String> {
    (!addr.ip().is_loopback()).then(|| {
        format!(
            "the live view on {addr} can be reached from other machines: anyone who reaches it \
             can watch the run (use 127.0.0.1 to keep it to this machine)"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_parse_and_bad_ones_say_why() {
        assert_eq!(
            parse_addr("127.0.0.1:8765").unwrap().to_string(),
            "127.0.0.1:8765"
        );
        assert_eq!(parse_addr("9000").unwrap().to_string(), "127.0.0.1:9000");
        assert_eq!(
            parse_addr("localhost:9001").unwrap().to_string(),
            "127.0.0.1:9001"
        );
        assert_eq!(parse_addr("[::1]:9002").unwrap().to_string(), "[::1]:9002");
        assert!(parse_addr("0.0.0.0:8765").is_ok());
        assert!(parse_addr("runs/a.mcap")
            .unwrap_err()
            .contains("before --live"));
        for bad in [
            "",
            "x",
            "127.0.0.1",
            "127.0.0.1:99999",
            "a b:1",
            "no-such-host-x:80",
        ] {
            let e = parse_addr(bad).unwrap_err();
            assert!(e.contains(bad.trim()), "{e}");
        }
    }

    #[test]
    fn only_loopback_is_quiet() {
        assert!(exposure_warning(&parse_addr("127.0.0.1:1").unwrap()).is_none());
        assert!(exposure_warning(&parse_addr("0.0.0.0:1").unwrap()).is_some());
    }

    #[test]
    fn a_taken_port_is_a_clear_error() {
        let first = LiveServer::start(parse_addr("127.0.0.1:0").unwrap(), HashMap::new()).unwrap();
        let e = LiveServer::start(first.addr, HashMap::new())
            .err()
            .expect("the port is taken");
        let text = e.to_string();
        assert!(text.contains(&first.addr.to_string()), "{text}");
        assert!(text.contains("choose another"), "{text}");
        first.stop();
    }
}
