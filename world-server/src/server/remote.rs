//! The world's side of remote agents, over Zenoh: one session ([`RemoteHub`]) that listens
//! on the run's endpoint (peer to peer) or connects to a Zenoh router (the agents connect to
//! the same router), the run information answered to every agent that asks, the
//! world's liveliness token (a remote agent watches it) and the agents' tokens (the world
//! watches them), and one [`RemoteLink`] per block: its frames and resume publishers and
//! its commands subscriber. Received commands are queued by Zenoh's threads, which wake the
//! world through its own `world/wake` listener (a thread-safe notifier), so the loop
//! waits on one listener whatever the transport. Zenoh owns every buffer it sends or
//! receives: a message costs one allocation on each side (the local path's samples are
//! loaned, none).

use crate::world::World;
use std::collections::VecDeque;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use swarmlab_ipc::{self as ipc, IpcError, IpcThreadSafe, Side};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::state::RESUME_REFUSED;
use swarmlab_protocol::{CommandHeader, ControllerState, ResumeHeader, RobotCommand, RobotFrame};
use swarmlab_protocol::{FrameHeader, RunInfo};
use swarmlab_remote::wire::{self, Expect, Kind};
use swarmlab_remote::{self as remote, RemoteError, Role, Security};
use zenoh::bytes::ZBytes;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// Messages a block's inbox holds before the oldest is dropped (one per tick is normal).
const INBOX: usize = 64;
/// How often a kind of refusal is logged at most in full: the first, then every this many.
const LOG_EVERY: u64 = 1000;

/// How the world meets its remote agents.
#[derive(Debug, Clone)]
pub enum Topology {
    /// Peer to peer: the world listens on this endpoint, each agent connects to it.
    Listen(String),
    /// Through a Zenoh router: the world connects to the router at this endpoint, and so do
    /// the agents.
    Router(String),
}

impl Topology {
    /// The endpoint a remote agent connects to (the world's own, or the router's).
    pub fn agent_endpoint(&self) -> &str {
        match self {
            Topology::Listen(e) | Topology::Router(e) => e,
        }
    }
}

/// How the world accepts remote agents.
#[derive(Debug, Clone)]
pub struct RemoteOptions {
    /// Listen, or connect to a router; a Zenoh endpoint `tcp/HOST:PORT`.
    pub topology: Topology,
    /// User/password authentication, from a security file: required of every agent when the
    /// world listens, presented to the router when it connects to one.
    pub security: Option<Security>,
}

/// The world's Zenoh session and what it shares with every block's link.
pub(super) struct RemoteHub {
    // Declarations first: they are undeclared before the session closes.
    _info: zenoh::query::Queryable<()>,
    _world_token: zenoh::liveliness::LivelinessToken,
    _alive: zenoh::pubsub::Subscriber<()>,
    /// The live agent ids of each block, from their liveliness tokens.
    live: Arc<Mutex<Vec<Vec<u64>>>>,
    /// Set by Zenoh when a token went away: the world checks its agents at once.
    pub(super) changed: Arc<AtomicBool>,
    wake: Arc<Waker>,
    nonce: u64,
    run: RunPrefix,
    session: zenoh::Session,
}

impl RemoteHub {
    /// Opens the session (listening, or connected to the router: tried again until
    /// `until`, or `stop`), answers run information queries, declares the world's token,
    /// watches the agents', and opens the wake-up notifier.
    pub(super) fn open(
        opts: &RemoteOptions,
        run: &RunPrefix,
        info: RunInfo,
        until: std::time::Instant,
        stop: &AtomicBool,
    ) -> Result<RemoteHub, RemoteError> {
        let session = open_session(opts, until, stop)?;
        let wake = Arc::new(Waker::open(run, info.agents as usize)?);
        let info_q = answer_info(&session, opts, run, info)?;
        let world_token = session
            .liveliness()
            .declare_token(run.world_alive())
            .wait()
            .map_err(|e| RemoteError::zenoh("liveliness token", e))?;
        let live = Arc::new(Mutex::new(vec![Vec::new(); info.agents as usize]));
        let changed = Arc::new(AtomicBool::new(false));
        let alive = watch_agents(&session, run, &live, &changed, &wake)?;
        Ok(RemoteHub {
            _info: info_q,
            _world_token: world_token,
            _alive: alive,
            live,
            changed,
            wake,
            nonce: info.nonce,
            run: run.clone(),
            session,
        })
    }

    /// Block `k`'s link: its publishers and its commands subscriber.
    pub(super) fn link(&self, k: u32, block: Range<u32>) -> Result<RemoteLink, RemoteError> {
        let frames = self
            .session
            .declare_publisher(self.run.agent_frame(k))
            .congestion_control(CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(|e| RemoteError::zenoh("publisher", e))?;
        let resume = self
            .session
            .declare_publisher(self.run.agent_resume(k))
            .congestion_control(CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(|e| RemoteError::zenoh("publisher", e))?;
        let inbox: Arc<Mutex<VecDeque<ZBytes>>> = Arc::new(Mutex::new(VecDeque::new()));
        let commands = {
            let inbox = inbox.clone();
            let wake = self.wake.clone();
            self.session
                .declare_subscriber(self.run.agent_command(k))
                .callback(move |sample| {
                    let mut q = inbox.lock().unwrap_or_else(|e| e.into_inner());
                    if q.len() >= INBOX {
                        q.pop_front();
                    }
                    q.push_back(sample.payload().clone());
                    drop(q);
                    wake.wake();
                })
                .wait()
                .map_err(|e| RemoteError::zenoh("subscriber", e))?
        };
        let n = block.len();
        Ok(RemoteLink {
            k,
            nonce: self.nonce,
            live: self.live.clone(),
            frames,
            resume,
            _commands: commands,
            inbox,
            taken: VecDeque::with_capacity(INBOX),
            cmds: Vec::with_capacity(n),
            frame_scratch: vec![RobotFrame::default(); n],
            states: Vec::with_capacity(n),
            buf_len: std::mem::size_of::<wire::Envelope>()
                + std::mem::size_of::<FrameHeader>()
                + n * std::mem::size_of::<RobotFrame>(),
            refused: 0,
        })
    }

    /// Whether a token went away since the last call (and clears it).
    pub(super) fn take_changed(&self) -> bool {
        self.changed.swap(false, Ordering::AcqRel)
    }
}

/// `swarmlab/P/agent/K/alive/PEER` → (K, PEER).
fn parse_token(key: &str, prefix: &str) -> Option<(u32, u64)> {
    let rest = key.strip_prefix(prefix)?;
    let (k, rest) = rest.split_once('/')?;
    let peer = rest.strip_prefix("alive/")?;
    Some((k.parse().ok()?, u64::from_str_radix(peer, 16).ok()?))
}

/// The world's Zenoh session: listening on its endpoint (the users' dictionary, if any, is
/// removed once Zenoh has read it), or connected to the router (tried again until `until`,
/// or `stop`).
fn open_session(
    opts: &RemoteOptions,
    until: std::time::Instant,
    stop: &AtomicBool,
) -> Result<zenoh::Session, RemoteError> {
    Ok(match &opts.topology {
        Topology::Listen(e) => {
            let dictionary =
                ipc::private_root().join(format!("zenoh-users-{}", std::process::id()));
            let cfg =
                remote::session_config(&Role::Listen(e), opts.security.as_ref(), &dictionary)?;
            let session = remote::open(cfg);
            // Zenoh has read the dictionary: it need not stay on disk.
            let _ = std::fs::remove_file(&dictionary);
            session?
        }
        Topology::Router(e) => {
            let cfg = remote::session_config(
                &Role::ViaRouter(e),
                opts.security.as_ref(),
                &ipc::private_root(),
            )?;
            match remote::open_connected(&cfg, until, stop) {
                Ok(Some(s)) => s,
                Ok(None) => return Err(RemoteError::zenoh("router", "stopped by a signal")),
                Err(err) => {
                    return Err(RemoteError::zenoh(
                        "router",
                        format!(
                            "no Zenoh router took the connection at {e} ({err}); start one \
                             (`swarm zenoh-router --listen {e}`) or check --zenoh-connect \
                             and --zenoh-security"
                        ),
                    ))
                }
            }
        }
    })
}

/// Run information for every agent that asks. Peer to peer, the world is all there is at
/// its endpoint: an agent asking for another run is refused, and the refusal logged. A
/// router may carry several runs: the world answers for its own only.
fn answer_info(
    session: &zenoh::Session,
    opts: &RemoteOptions,
    run: &RunPrefix,
    info: RunInfo,
) -> Result<zenoh::query::Queryable<()>, RemoteError> {
    let mut answer = Vec::new();
    wire::encode::<RunInfo, u8>(
        &mut answer,
        &wire::envelope(Kind::Info, info.nonce, 0, 0),
        &info,
        &[],
    );
    let ours = run.info();
    let shown = run.to_string();
    let asked_for = match opts.topology {
        Topology::Listen(_) => "swarmlab/*/info".to_string(),
        Topology::Router(_) => run.info(),
    };
    session
        .declare_queryable(asked_for)
        .callback(move |query| {
            let asked = query.key_expr().as_str().to_string();
            if asked == ours {
                let _ = query.reply(asked, answer.clone()).wait();
            } else {
                let other = asked
                    .strip_prefix("swarmlab/")
                    .and_then(|r| r.strip_suffix("/info"))
                    .unwrap_or(&asked);
                eprintln!(
                    "world-server: refused a remote agent of run '{other}': this world serves run '{shown}'"
                );
                let _ = query
                    .reply_err(format!("this world serves run '{shown}', not '{other}'"))
                    .wait();
            }
        })
        .wait()
        .map_err(|e| RemoteError::zenoh("queryable", e))
}

/// Watches the agents' liveliness tokens (with their history): a token keeps its peer in
/// its block's entry of `live`; one that goes away sets `changed` and wakes the world.
fn watch_agents(
    session: &zenoh::Session,
    run: &RunPrefix,
    live: &Arc<Mutex<Vec<Vec<u64>>>>,
    changed: &Arc<AtomicBool>,
    wake: &Arc<Waker>,
) -> Result<zenoh::pubsub::Subscriber<()>, RemoteError> {
    let prefix = format!("swarmlab/{run}/agent/");
    let live = live.clone();
    let changed = changed.clone();
    let wake = wake.clone();
    session
        .liveliness()
        .declare_subscriber(run.agent_alive_all())
        .history(true)
        .callback(move |sample| {
            let Some((k, peer)) = parse_token(sample.key_expr().as_str(), &prefix) else {
                return;
            };
            let mut live = live.lock().unwrap_or_else(|e| e.into_inner());
            let Some(peers) = live.get_mut(k as usize) else {
                return;
            };
            match sample.kind() {
                SampleKind::Put => {
                    if !peers.contains(&peer) {
                        peers.push(peer);
                    }
                }
                SampleKind::Delete => {
                    peers.retain(|&p| p != peer);
                    changed.store(true, Ordering::Release);
                    wake.wake();
                }
            }
        })
        .wait()
        .map_err(|e| RemoteError::zenoh("liveliness subscriber", e))
}

/// Wakes the world's listener from Zenoh's threads: a node and a notifier of `world/wake`
/// of the thread-safe service type (the same service the world listens on), called straight
/// from the callbacks that queue an arrival, so a commands message costs the world one
/// wake-up, not a hand-over to a thread of ours first.
pub(super) struct Waker {
    // The port before its node.
    notifier: iceoryx2::port::notifier::Notifier<IpcThreadSafe>,
    _node: iceoryx2::node::Node<IpcThreadSafe>,
}

impl Waker {
    fn open(run: &RunPrefix, agents: usize) -> Result<Waker, RemoteError> {
        let node = ipc::node_of::<IpcThreadSafe>(
            &run.node("world-zenoh"),
            ipc::NODE_CREATION_LIMIT,
            false,
        )
        .map_err(|e| RemoteError::zenoh("wake-up notifier", e))?;
        let notifier = ipc::world_wake_service(&node, run, agents, Side::Open)
            .map_err(|e| RemoteError::zenoh("wake-up notifier", e))?
            .notifier_builder()
            .default_event_id(ipc::EVENT_COMMANDS)
            .create()
            .map_err(|e| {
                RemoteError::zenoh(
                    "wake-up notifier",
                    IpcError::new("cannot notify on", &run.world_wake(), e),
                )
            })?;
        Ok(Waker {
            notifier,
            _node: node,
        })
    }

    /// Wakes the world (a lost wake-up costs at most one wait slice: the world looks at
    /// every inbox whenever its wait ends).
    fn wake(&self) {
        let _ = self.notifier.notify();
    }
}

/// One block's Zenoh ports and scratch buffers.
pub(super) struct RemoteLink {
    k: u32,
    nonce: u64,
    live: Arc<Mutex<Vec<Vec<u64>>>>,
    frames: zenoh::pubsub::Publisher<'static>,
    resume: zenoh::pubsub::Publisher<'static>,
    _commands: zenoh::pubsub::Subscriber<()>,
    inbox: Arc<Mutex<VecDeque<ZBytes>>>,
    /// Messages taken out of the inbox (the lock is held only to swap them over).
    taken: VecDeque<ZBytes>,
    /// The commands of the message being read, copied out aligned.
    cmds: Vec<RobotCommand>,
    /// The frames being written, before they are sent as bytes.
    frame_scratch: Vec<RobotFrame>,
    states: Vec<ControllerState>,
    /// Bytes of one frames message.
    buf_len: usize,
    /// Messages refused so far (logged sparsely).
    refused: u64,
}

impl RemoteLink {
    /// Whether some message waits.
    pub(super) fn pending(&self) -> bool {
        !self.taken.is_empty()
            || !self
                .inbox
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .is_empty()
    }

    /// Whether agent `peer` of this block still holds its liveliness token.
    pub(super) fn alive(&self, peer: u64) -> bool {
        let live = self.live.lock().unwrap_or_else(|e| e.into_inner());
        live.get(self.k as usize).is_some_and(|p| p.contains(&peer))
    }

    /// Hands every well-formed received message to `f` (header, commands, sender); a
    /// malformed one, or one of another run or block, is refused and logged.
    pub(super) fn drain(&mut self, mut f: impl FnMut(&CommandHeader, &[RobotCommand], u64)) {
        {
            let mut q = self.inbox.lock().unwrap_or_else(|e| e.into_inner());
            std::mem::swap(&mut *q, &mut self.taken);
        }
        let expect = Expect {
            kind: Kind::Commands,
            nonce: Some(self.nonce),
            block: self.k,
        };
        while let Some(msg) = self.taken.pop_front() {
            let bytes = msg.to_bytes();
            let checked = wire::decode_head::<CommandHeader>(&bytes, &expect).and_then(
                |(env, header, rest)| {
                    wire::decode_values(
                        rest,
                        rest.len() / size_of::<RobotCommand>(),
                        &mut self.cmds,
                    )
                    .map(|()| (env, header))
                },
            );
            match checked {
                Ok((env, header)) if header.agent == self.k => f(&header, &self.cmds, env.peer),
                Ok((_, header)) => self.refuse(&format!("its header names block {}", header.agent)),
                Err(e) => self.refuse(&e.to_string()),
            }
        }
    }

    fn refuse(&mut self, why: &str) {
        if self.refused.is_multiple_of(LOG_EVERY) {
            eprintln!(
                "world-server: refused a remote message for block {} ({why}); {} refused so far",
                self.k,
                self.refused + 1
            );
        }
        self.refused += 1;
    }

    /// Writes block `block`'s frames for `tick` (none when `final_`) and sends them.
    pub(super) fn publish_frames(
        &mut self,
        world: &mut World,
        block: &Range<u32>,
        tick: u64,
        flags: u32,
        final_: bool,
    ) -> Result<(), RemoteError> {
        let len = if final_ { 0 } else { block.len() };
        for (j, slot) in self.frame_scratch[..len].iter_mut().enumerate() {
            *slot = RobotFrame::default();
            world.sense(block.start + j as u32, slot);
        }
        let mut buf = Vec::with_capacity(self.buf_len);
        wire::encode(
            &mut buf,
            &wire::envelope(Kind::Frames, self.nonce, self.k, 0),
            &FrameHeader {
                tick,
                flags,
                robots: len as u32,
            },
            &self.frame_scratch[..len],
        );
        self.frames
            .put(buf)
            .wait()
            .map_err(|e| RemoteError::zenoh("put frames", e))
    }

    /// Answers agent `peer`'s hello with `states` (`valid`: the world's copies), or refuses
    /// it (`refused`: the block is driven by another live agent).
    pub(super) fn answer(
        &mut self,
        peer: u64,
        tick: u64,
        commands: &[RobotCommand],
        valid: bool,
        refused: bool,
    ) {
        self.states.clear();
        if !refused {
            self.states.extend(commands.iter().map(|c| c.state));
        }
        let mut flags = if valid {
            swarmlab_protocol::state::RESUME_VALID
        } else {
            0
        };
        if refused {
            flags |= RESUME_REFUSED;
        }
        let mut buf = Vec::new();
        wire::encode(
            &mut buf,
            &wire::envelope(Kind::Resume, self.nonce, self.k, peer),
            &ResumeHeader {
                tick,
                flags,
                robots: self.states.len() as u32,
            },
            &self.states,
        );
        let _ = self.resume.put(buf).wait();
    }
}

/// Logs every network connection Zenoh refuses while it is established (no credentials,
/// an unknown user, a wrong password) on standard error as `WHO: refused a network
/// connection: ...`, as the world's other refusals: Zenoh reports them only through
/// `tracing`, at debug level, and says nothing otherwise.
pub fn log_refused_connections(who: &'static str) {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    let _ = tracing_subscriber::registry()
        .with(Refusals(who))
        .try_init();
}

/// A `tracing` layer that prints Zenoh's authentication failures and nothing else, under
/// the name of the program.
struct Refusals(&'static str);

struct Message(String);

impl tracing::field::Visit for Message {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for Refusals {
    fn enabled(
        &self,
        metadata: &tracing::Metadata<'_>,
        _ctx: tracing_subscriber::layer::Context<'_, S>,
    ) -> bool {
        metadata
            .target()
            .starts_with("zenoh_transport::unicast::establishment")
    }

    fn on_event(
        &self,
        event: &tracing::Event<'_>,
        _ctx: tracing_subscriber::layer::Context<'_, S>,
    ) {
        let mut m = Message(String::new());
        event.record(&mut m);
        if m.0.contains("UsrPwd") {
            eprintln!("{}: refused a network connection: {}", self.0, m.0);
        }
    }
}
