//! `ipc`: the iceoryx2 set-up both sides of every service share. The world creates each
//! service, agents and observers open it; both go through these functions so the limits
//! (nodes, publishers, buffers, event ids) always agree. The defaults that bite are set
//! explicitly: a service admits 20 nodes by default, and every listener wait walks all
//! event ids up to `event_id_max_value`.

use crate::command::{CommandHeader, RobotCommand};
use crate::frame::{FrameHeader, RobotFrame};
use crate::info::{RunInfo, WorldStatus};
use crate::names::RunPrefix;
use crate::state::{ControllerState, ResumeHeader};
use crate::trace::{
    trace_buffer, PuckRecord, RecorderAck, RobotRecord, ScenarioText, TraceEvent, TraceHeader,
};
use iceoryx2::port::event_id::EventId;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::fmt::Debug;

/// The iceoryx2 service flavour every process uses: shared memory between processes.
pub type Ipc = ipc::Service;
/// [`Ipc`] with ports that may move to, and be shared with, other threads.
pub type IpcThreadSafe = ipc_threadsafe::Service;

/// Event id an agent notifies after publishing commands.
pub const EVENT_COMMANDS: EventId = EventId::new(0);
/// Event id the world notifies after publishing frames.
pub const EVENT_FRAMES: EventId = EventId::new(0);
/// Event id the world notifies when trace samples wait for the recorder.
pub const EVENT_TRACE: EventId = EventId::new(0);
/// Event id iceoryx2 sends when a dead notifier's resources are cleaned up.
pub const EVENT_NOTIFIER_DEAD: EventId = EventId::new(1);

/// Observers (recorder, progress bars, tests) a service admits beyond the run's own processes.
pub const OBSERVERS: usize = 8;

/// An iceoryx2 operation failed; names the operation and the service.
#[derive(Debug, thiserror::Error)]
#[error("{what} '{service}': {detail}")]
pub struct IpcError {
    /// What was attempted.
    pub what: &'static str,
    /// The service or node name.
    pub service: String,
    /// The iceoryx2 error.
    pub detail: String,
}

impl IpcError {
    /// Builds the error from any iceoryx2 error.
    pub fn new(what: &'static str, service: &str, e: impl Debug) -> IpcError {
        IpcError {
            what,
            service: service.to_string(),
            detail: format!("{e:?}"),
        }
    }
}

/// Whether this side creates a service (the world) or opens one that exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Create it; fails if it exists.
    Create,
    /// Open it; fails if it does not exist (yet).
    Open,
}

/// How long node creation may take before it is given up: iceoryx2 opens its management
/// segment in a loop that a segment of size 0 never leaves, so the call is bounded here.
pub const NODE_CREATION_LIMIT: std::time::Duration = std::time::Duration::from_secs(10);

/// The effective user id of this process.
pub fn uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The folder of this user's iceoryx2 files (`/tmp/swarmlab-ipc-<uid>`), created 0700; one that
/// exists must be a real folder (not a symlink) owned by this user, with no access for
/// group or others.
pub fn private_root() -> std::path::PathBuf {
    std::path::PathBuf::from(format!("/tmp/swarmlab-ipc-{}", uid()))
}

/// The environment variable that names a separate iceoryx2 domain of this user (letters and
/// digits, at most 16): processes with another domain, or none, never see each other. The
/// domain only narrows [`file_prefix`] and the root path; it cannot leave the user's own.
pub const DOMAIN_ENV: &str = "SWARMLAB_IPC_DOMAIN";

fn domain() -> Option<String> {
    let d = std::env::var(DOMAIN_ENV).ok()?;
    let ok = !d.is_empty() && d.len() <= 16 && d.bytes().all(|b| b.is_ascii_alphanumeric());
    ok.then_some(d)
}

/// The file name prefix of every iceoryx2 file and shared-memory segment of this user
/// (`swarmlab_<uid>_`, or `swarmlab_<uid>_<domain>_` with [`DOMAIN_ENV`]).
pub fn file_prefix() -> String {
    match domain() {
        Some(d) => format!("swarmlab_{}_{d}_", uid()),
        None => format!("swarmlab_{}_", uid()),
    }
}

fn ensure_private_root() -> Result<std::path::PathBuf, IpcError> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    let root = private_root();
    let shown = root.display().to_string();
    match std::fs::DirBuilder::new().mode(0o700).create(&root) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(IpcError::new("cannot create the private folder", &shown, e)),
    }
    let meta = std::fs::symlink_metadata(&root)
        .map_err(|e| IpcError::new("cannot read the private folder", &shown, e))?;
    if !meta.file_type().is_dir() || meta.uid() != uid() || meta.mode() & 0o077 != 0 {
        return Err(IpcError {
            what: "refusing the private folder",
            service: shown,
            detail: format!(
                "it must be a folder (not a symlink) owned by uid {} with mode 0700, but it is \
                 a {} owned by uid {} with mode {:o}; remove it (another user may have made it)",
                uid(),
                if meta.file_type().is_symlink() {
                    "symlink"
                } else if meta.is_dir() {
                    "folder"
                } else {
                    "file"
                },
                meta.uid(),
                meta.mode() & 0o7777
            ),
        });
    }
    Ok(root)
}

/// The iceoryx2 configuration of every swarmlab process, built here and never read from a
/// file a user or the current folder provides (iceoryx2 would otherwise load
/// `./config/iceoryx2.toml`, then the user's and the system's `iceoryx2.toml`). Its files
/// live in [`private_root`] and its shared-memory segments are named with [`file_prefix`],
/// so the runs of different users never meet. It is also installed as iceoryx2's global
/// configuration, so that no fallback inside iceoryx2 reads a file either.
pub fn config() -> Result<&'static Config, IpcError> {
    static CONFIG: std::sync::OnceLock<Config> = std::sync::OnceLock::new();
    if let Some(c) = CONFIG.get() {
        return Ok(c);
    }
    // iceoryx2 warns on stderr about config files; errors still show.
    set_log_level_from_env_or(LogLevel::Error);
    raise_fd_limit();
    let root = ensure_private_root()?;
    if std::env::var_os(DOMAIN_ENV).is_some() && domain().is_none() {
        return Err(IpcError::new(
            "invalid",
            DOMAIN_ENV,
            "letters and digits only, at most 16",
        ));
    }
    let mut cfg = Config::default();
    let iox_root = match domain() {
        Some(d) => format!("{}/iceoryx2-{d}/", root.display()),
        None => format!("{}/iceoryx2/", root.display()),
    };
    let root_path = iceoryx2::prelude::Path::new(iox_root.as_bytes())
        .map_err(|e| IpcError::new("invalid iceoryx2 root path", &iox_root, e))?;
    cfg.global.set_root_path(&root_path);
    // Dead nodes are cleared once per node creation (`node`) and by the world when an agent
    // dies. iceoryx2 would also clear them on creation (a second scan of every node) and on
    // every service open (a scan of the service's nodes: with N agents, N opens of services
    // that have N nodes each, which starves a start of hundreds of agents).
    cfg.global.node.cleanup_dead_nodes_on_creation = false;
    cfg.global.service.cleanup_dead_nodes_on_open = false;
    let prefix = file_prefix();
    cfg.global.prefix = FileName::new(prefix.as_bytes())
        .map_err(|e| IpcError::new("invalid iceoryx2 file prefix", &prefix, e))?;
    // Pin iceoryx2's global configuration to this one: written into the private folder
    // (under a unique name, then renamed, so concurrent processes never read half a file).
    let text = toml::to_string(&cfg)
        .map_err(|e| IpcError::new("cannot write the iceoryx2 configuration", &iox_root, e))?;
    let file = root.join(match domain() {
        Some(d) => format!("iceoryx2-{d}.toml"),
        None => "iceoryx2.toml".into(),
    });
    if std::fs::read_to_string(&file).ok().as_deref() != Some(text.as_str()) {
        let tmp = root.join(format!(".iceoryx2.toml.{}", std::process::id()));
        std::fs::write(&tmp, &text)
            .and_then(|()| std::fs::rename(&tmp, &file))
            .map_err(|e| IpcError::new("cannot write", &file.display().to_string(), e))?;
    }
    let shown = file.display().to_string();
    let path =
        FilePath::new(shown.as_bytes()).map_err(|e| IpcError::new("invalid path", &shown, e))?;
    let global = Config::setup_global_config_from_file(&path)
        .map_err(|e| IpcError::new("cannot load", &shown, e))?;
    if global != &cfg {
        return Err(IpcError {
            what: "iceoryx2's global configuration was set up before swarmlab's",
            service: shown,
            detail: "every iceoryx2 use must go through swarmlab_services::ipc".into(),
        });
    }
    Ok(CONFIG.get_or_init(|| cfg))
}

/// The soft and hard limits of open file descriptors (`RLIMIT_NOFILE`) of this process.
pub fn fd_limits() -> (u64, u64) {
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the struct it is given and nothing else.
    unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut r) };
    #[allow(clippy::unnecessary_cast)] // rlim_t is not u64 everywhere
    (r.rlim_cur as u64, r.rlim_max as u64)
}

/// Raises this process's soft limit of open file descriptors to its hard limit (iceoryx2
/// holds descriptors per service, port and connection: a world holds some per agent);
/// children inherit it. Returns the limit now in force.
pub fn raise_fd_limit() -> u64 {
    let (soft, hard) = fd_limits();
    if soft < hard {
        let r = libc::rlimit {
            rlim_cur: hard as libc::rlim_t,
            rlim_max: hard as libc::rlim_t,
        };
        // SAFETY: setrlimit reads the struct it is given; raising the soft limit up to the
        // hard one needs no privilege.
        if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &r) } == 0 {
            return hard;
        }
    }
    soft
}

/// The shared-memory segments of iceoryx2's management data for this user
/// (`/dev/shm/<prefix>…global_mgmt`). iceoryx2 creates them readable and writable by
/// everyone; with a per-user prefix only this user needs them.
fn management_segments() -> Vec<std::path::PathBuf> {
    let prefix = file_prefix();
    let Ok(dir) = std::fs::read_dir("/dev/shm") else {
        return Vec::new();
    };
    let mut out: Vec<_> = dir
        .flatten()
        .filter(|e| {
            let n = e.file_name();
            let n = n.to_string_lossy();
            n.starts_with(&prefix) && n.ends_with(".global_mgmt")
        })
        .map(|e| e.path())
        .collect();
    out.sort();
    out
}

/// How long an empty management segment is given to grow before it counts as truncated:
/// a process that creates one makes it empty and sizes it a moment later, so an agent
/// starting beside it can see it empty.
const SEGMENT_GROWTH_GRACE: std::time::Duration = std::time::Duration::from_millis(500);

/// Whether the empty segment `path` is still there and still empty after
/// [`SEGMENT_GROWTH_GRACE`] (checked every few milliseconds; a segment being created grows
/// within microseconds).
fn stays_empty(path: &std::path::Path) -> bool {
    let until = std::time::Instant::now() + SEGMENT_GROWTH_GRACE;
    while std::time::Instant::now() < until {
        std::thread::sleep(std::time::Duration::from_millis(5));
        match std::fs::symlink_metadata(path) {
            Ok(m) if m.len() == 0 => {}
            _ => return false,
        }
    }
    true
}

/// Refuses a management segment that iceoryx2 would spin on or that another user controls:
/// not a regular file, not owned by this user, or empty (iceoryx2 waits for an empty
/// segment to grow, for ever).
fn check_management_segments() -> Result<(), IpcError> {
    use std::os::unix::fs::MetadataExt;
    for path in management_segments() {
        let shown = path.display().to_string();
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        let problem = if !meta.file_type().is_file() {
            Some("it is not a regular file".to_string())
        } else if meta.uid() != uid() {
            Some(format!(
                "it belongs to uid {}, not to uid {}",
                meta.uid(),
                uid()
            ))
        } else if meta.len() == 0 && stays_empty(&path) {
            Some("it is empty (truncated)".to_string())
        } else {
            None
        };
        if let Some(problem) = problem {
            return Err(IpcError {
                what: "damaged iceoryx2 management segment",
                service: shown.clone(),
                detail: format!(
                    "{problem}; when no swarmlab process of this user runs, remove it \
                     (rm {shown}) and start again"
                ),
            });
        }
    }
    Ok(())
}

/// Process-wide stop flag that bounded iceoryx2 calls give up on (a signal handler's).
static STOP: std::sync::OnceLock<std::sync::Arc<std::sync::atomic::AtomicBool>> =
    std::sync::OnceLock::new();

/// Registers the process's stop flag (set by its signal handler): node creation gives up
/// when it is set, so SIGTERM and Ctrl-C are honoured during set-up too.
pub fn watch_stop(stop: std::sync::Arc<std::sync::atomic::AtomicBool>) {
    let _ = STOP.set(stop);
}

fn stopped() -> bool {
    STOP.get()
        .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
}

/// Creates this process's node with swarmlab's configuration ([`config`]), with iceoryx2's
/// own signal handling off (processes install their own), and clears what dead nodes of
/// earlier runs left behind. The creation runs on a thread of its own and is given up after
/// [`NODE_CREATION_LIMIT`] or when the stop flag ([`watch_stop`]) is set: a damaged
/// management segment makes iceoryx2 loop inside the call.
pub fn node(name: &str) -> Result<Node<Ipc>, IpcError> {
    node_with(name, NODE_CREATION_LIMIT, true)
}

/// [`node`] for one of many processes that start at once (an agent): given up after
/// `limit` (at least [`NODE_CREATION_LIMIT`]: hundreds of agents creating their nodes on a
/// busy machine take longer than one), and with no clean-up of dead nodes unless `cleanup`
/// (a clean-up lists every node of the system: 500 agents doing it at start-up read 250,000
/// node states). An agent cleans up only when a dead node holds its block
/// ([`clear_dead_publisher`]).
pub fn node_with(
    name: &str,
    limit: std::time::Duration,
    cleanup: bool,
) -> Result<Node<Ipc>, IpcError> {
    node_of::<Ipc>(name, limit, cleanup)
}

/// [`node_with`] of any iceoryx2 service type: [`IpcThreadSafe`] for ports that another
/// thread uses (the same services, the same processes see them: the two types differ only
/// in the locks around a port).
pub fn node_of<S: iceoryx2::service::Service + 'static>(
    name: &str,
    limit: std::time::Duration,
    cleanup: bool,
) -> Result<Node<S>, IpcError>
where
    Node<S>: Send,
{
    let limit = limit.max(NODE_CREATION_LIMIT);
    let cfg = config()?;
    let node_name: NodeName = name
        .try_into()
        .map_err(|e| IpcError::new("invalid node name", name, e))?;
    check_management_segments()?;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::Builder::new()
        .name("iceoryx2-node".into())
        .spawn(move || {
            let node = NodeBuilder::new()
                .name(&node_name)
                .config(cfg)
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<S>()
                .inspect(|node| {
                    if cleanup {
                        let _ = node.try_cleanup_dead_nodes();
                    }
                })
                .map_err(|e| format!("{e:?}"));
            let _ = tx.send(node);
        })
        .map_err(|e| IpcError::new("cannot start node creation", name, e))?;
    let until = std::time::Instant::now() + limit;
    loop {
        match rx.recv_timeout(std::time::Duration::from_millis(20)) {
            Ok(Ok(node)) => {
                restrict_management_segments();
                return Ok(node);
            }
            Ok(Err(e)) => return Err(IpcError::new("cannot create node", name, e)),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(IpcError::new("cannot create node", name, "the thread died"))
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) if stopped() => {
                return Err(IpcError::new(
                    "node creation stopped by a signal",
                    name,
                    "set-up",
                ))
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout)
                if std::time::Instant::now() >= until =>
            {
                let segments: Vec<String> = management_segments()
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect();
                return Err(IpcError {
                    what: "node creation did not finish",
                    service: name.to_string(),
                    detail: format!(
                        "iceoryx2 gave no answer within {limit:?}; its \
                         management segment ({}) may be damaged: when no swarmlab process of \
                         this user runs, remove it and start again",
                        if segments.is_empty() {
                            "none found".to_string()
                        } else {
                            segments.join(", ")
                        }
                    ),
                });
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
        }
    }
}

/// Makes this user's management segments 0600 (iceoryx2 creates them 0666): nobody else
/// needs them, so nobody else may truncate them.
fn restrict_management_segments() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    for path in management_segments() {
        if let Ok(meta) = std::fs::symlink_metadata(&path) {
            if meta.file_type().is_file() && meta.uid() == uid() && meta.mode() & 0o077 != 0 {
                let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600));
            }
        }
    }
}

/// Opens a service that may not be there yet, or not openable for a moment: its creator is
/// still setting up (the world creates its services one after another), or a dead node's
/// clean-up is under way. `open` is tried again after 10 ms, then at doubling intervals of
/// at most 100 ms (hundreds of processes may wait at once), until it succeeds, `until`
/// passes or `stop` is set; then its last error is returned.
pub fn open_waiting<T>(
    until: std::time::Instant,
    stop: &std::sync::atomic::AtomicBool,
    mut open: impl FnMut() -> Result<T, IpcError>,
) -> Result<T, IpcError> {
    let mut pause = std::time::Duration::from_millis(10);
    loop {
        match open() {
            Ok(v) => return Ok(v),
            Err(e)
                if std::time::Instant::now() >= until
                    || stop.load(std::sync::atomic::Ordering::Relaxed) =>
            {
                return Err(e)
            }
            Err(_) => {
                let left = until.saturating_duration_since(std::time::Instant::now());
                std::thread::sleep(pause.min(left));
                pause = (pause * 2).min(std::time::Duration::from_millis(100));
            }
        }
    }
}

pub(crate) fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    name.try_into()
        .map_err(|e| IpcError::new("invalid service name", name, e))
}

macro_rules! finish {
    ($builder:expr, $side:expr, $name:expr) => {
        match $side {
            Side::Create => $builder
                .create()
                .map_err(|e| IpcError::new("cannot create service", &$name, e)),
            Side::Open => $builder
                .open()
                .map_err(|e| IpcError::new("cannot open service", &$name, e)),
        }
    };
}

/// Run information: one publisher (the world), history of one for late joiners.
pub fn info_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    agents: usize,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, RunInfo, ()>, IpcError> {
    let name = run.info();
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<RunInfo>()
        .max_publishers(1)
        .max_subscribers(agents + OBSERVERS)
        .max_nodes(agents + OBSERVERS + 1)
        .history_size(1)
        .subscriber_max_buffer_size(1);
    finish!(b, side, name)
}

/// Run progress: one publisher (the world), history of one.
pub fn status_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, WorldStatus, ()>, IpcError> {
    let name = run.status();
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<WorldStatus>()
        .max_publishers(1)
        .max_subscribers(OBSERVERS)
        .max_nodes(OBSERVERS + 1)
        .history_size(1)
        .subscriber_max_buffer_size(1);
    finish!(b, side, name)
}

/// The event every agent notifies once its commands are out; the world listens.
pub fn world_wake_service<S: iceoryx2::service::Service>(
    node: &Node<S>,
    run: &RunPrefix,
    agents: usize,
    side: Side,
) -> Result<event::PortFactory<S>, IpcError> {
    let name = run.world_wake();
    let b = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(agents + OBSERVERS)
        .max_listeners(2)
        .max_nodes(agents + OBSERVERS + 1)
        .event_id_max_value(EVENT_NOTIFIER_DEAD.as_value())
        .notifier_dead_event(EVENT_NOTIFIER_DEAD)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event();
    finish!(b, side, name)
}

/// Frames of agent block `k`: the world publishes one slice of `RobotFrame` per tick.
pub fn frame_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    k: u32,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [RobotFrame], FrameHeader>, IpcError> {
    let name = run.agent_frame(k);
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[RobotFrame]>()
        .user_header::<FrameHeader>()
        .max_publishers(1)
        .max_subscribers(2 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(4)
        .history_size(1)
        .enable_safe_overflow(true);
    finish!(b, side, name)
}

/// Commands of agent block `k`: exactly one publisher may exist, so exactly one live
/// process owns the block's robots.
pub fn command_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    k: u32,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [RobotCommand], CommandHeader>, IpcError> {
    let name = run.agent_command(k);
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[RobotCommand]>()
        .user_header::<CommandHeader>()
        .max_publishers(1)
        .max_subscribers(1 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(4)
        .history_size(0)
        .enable_safe_overflow(true);
    finish!(b, side, name)
}

/// The world's answer to block `k`'s hello: one slice of controller states. No history: an
/// agent subscribes before its hello, so it receives exactly the answer to it.
pub fn resume_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    k: u32,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [ControllerState], ResumeHeader>, IpcError> {
    let name = run.agent_resume(k);
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[ControllerState]>()
        .user_header::<ResumeHeader>()
        .max_publishers(1)
        .max_subscribers(2 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(2)
        .history_size(0)
        .enable_safe_overflow(true);
    finish!(b, side, name)
}

/// The event the world notifies once block `k`'s frames are out; the agent listens.
pub fn agent_wake_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    k: u32,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    let name = run.agent_wake(k);
    let b = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(1 + OBSERVERS)
        .max_listeners(2)
        .max_nodes(2 + OBSERVERS)
        .event_id_max_value(EVENT_NOTIFIER_DEAD.as_value())
        .notifier_dead_event(EVENT_NOTIFIER_DEAD)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event();
    finish!(b, side, name)
}

/// Subscribers a trace service admits: the recorder, and a resumed recorder beside a dying one.
pub const TRACE_SUBSCRIBERS: usize = 2;

/// How one of the world's record streams (robots, pucks or events after each step) is
/// served: `trace/*` for the recorder, `live/*` for a live viewer.
#[derive(Debug, Clone, Copy)]
pub struct StreamLimits {
    /// Subscribers the service admits.
    pub subscribers: usize,
    /// Nodes the service admits.
    pub nodes: usize,
    /// Samples a subscriber holds.
    pub buffer: usize,
    /// A full subscriber loses its oldest sample (`live/*`) rather than holding the
    /// publisher back (`trace/*`).
    pub safe_overflow: bool,
}

/// The service of a record stream named `name`: one publisher (the world), slices of `R`
/// behind a [`TraceHeader`], no history.
pub fn stream_service<R: Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: String,
    limits: StreamLimits,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, [R], TraceHeader>, IpcError> {
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[R]>()
        .user_header::<TraceHeader>()
        .max_publishers(1)
        .max_subscribers(limits.subscribers)
        .max_nodes(limits.nodes)
        .subscriber_max_buffer_size(limits.buffer)
        .history_size(0)
        .enable_safe_overflow(limits.safe_overflow);
    finish!(b, side, name)
}

/// The limits of the `trace/*` streams: lossless, paced by the recorder's acknowledgements.
fn trace_limits(robots: u32) -> StreamLimits {
    StreamLimits {
        subscribers: TRACE_SUBSCRIBERS,
        nodes: TRACE_SUBSCRIBERS + 2,
        buffer: trace_buffer(robots),
        safe_overflow: false,
    }
}

macro_rules! trace_service {
    ($(#[$doc:meta])* $fn:ident, $name:ident, $record:ty) => {
        $(#[$doc])*
        pub fn $fn(
            node: &Node<Ipc>,
            run: &RunPrefix,
            robots: u32,
            side: Side,
        ) -> Result<publish_subscribe::PortFactory<Ipc, [$record], TraceHeader>, IpcError> {
            stream_service(node, run.$name(), trace_limits(robots), side)
        }
    };
}

trace_service!(
    /// Robot records after each step; lossless (no overflow), paced by the recorder's acks.
    trace_robots_service,
    trace_robots,
    RobotRecord
);
trace_service!(
    /// Puck records after each step.
    trace_pucks_service,
    trace_pucks,
    PuckRecord
);
trace_service!(
    /// The events of each step (a slice that may be empty).
    trace_events_service,
    trace_events,
    TraceEvent
);

/// The event the world notifies when trace samples wait for the recorder (every few ticks,
/// before it waits on the recorder, and after the final sample); the recorder listens, and
/// its listener also wakes when the world's process dies.
pub fn trace_wake_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    // Only the limits' subscriber and node counts apply to an event.
    stream_wake_service(node, run.trace_wake(), trace_limits(0), side)
}

/// The wake-up event of a record stream's readers, named `name`: one notifier (the world),
/// as many listeners as the streams have subscribers; a listener also wakes when the world's
/// process dies.
pub fn stream_wake_service(
    node: &Node<Ipc>,
    name: String,
    limits: StreamLimits,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    let b = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(1)
        .max_listeners(limits.subscribers)
        .max_nodes(limits.nodes)
        .event_id_max_value(EVENT_NOTIFIER_DEAD.as_value())
        .notifier_dead_event(EVENT_NOTIFIER_DEAD)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event();
    finish!(b, side, name)
}

/// The recorder's acknowledgements: it publishes how far it has written, then notifies
/// `world/wake`.
pub fn recorder_ack_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, RecorderAck, ()>, IpcError> {
    let name = run.recorder_ack();
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<RecorderAck>()
        .max_publishers(TRACE_SUBSCRIBERS)
        .max_subscribers(1)
        .max_nodes(TRACE_SUBSCRIBERS + 2)
        .subscriber_max_buffer_size(16)
        .history_size(0)
        .enable_safe_overflow(true);
    finish!(b, side, name)
}

/// The validated scenario as TOML, one publisher (the world), history of one.
pub fn scenario_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<publish_subscribe::PortFactory<Ipc, ScenarioText, ()>, IpcError> {
    let name = run.scenario();
    let b = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<ScenarioText>()
        .max_publishers(1)
        .max_subscribers(OBSERVERS)
        .max_nodes(OBSERVERS + 1)
        .history_size(1)
        .subscriber_max_buffer_size(1);
    finish!(b, side, name)
}

/// Whether some publisher of `service` belongs to a node whose process is alive. A process
/// killed without clean-up leaves its publisher registered; its node reads as dead.
pub fn publisher_alive<P, H>(
    node: &Node<Ipc>,
    service: &publish_subscribe::PortFactory<Ipc, P, H>,
) -> bool
where
    P: IceoryxSend + Debug + ?Sized,
    H: Debug + ZeroCopySend,
{
    let mut alive = false;
    service.dynamic_config().list_publishers(|details| {
        if let Ok(Some(NodeState::Alive(_))) = Node::<Ipc>::state_of(node.config(), details.node_id)
        {
            alive = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    });
    alive
}

/// Clears the resources of dead nodes when the only publishers of `service` are dead ones
/// (a killed agent's, which still holds the block a restarted agent claims); whether it
/// did.
pub fn clear_dead_publisher<P, H>(
    node: &Node<Ipc>,
    service: &publish_subscribe::PortFactory<Ipc, P, H>,
) -> bool
where
    P: IceoryxSend + Debug + ?Sized,
    H: Debug + ZeroCopySend,
{
    if publisher_alive(node, service) {
        return false;
    }
    node.try_cleanup_dead_nodes().cleanups > 0
}

/// The pid of a live process with a node named `name` (a world of the same run prefix,
/// say), if there is one. Dead nodes do not count.
pub fn live_node_pid(name: &str) -> Option<i32> {
    use iceoryx2::node::NodeView;
    let Ok(cfg) = config() else {
        return None;
    };
    let mut pid = None;
    let _ = Node::<Ipc>::list(cfg, |state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = view.details() {
                if d.name().as_str() == name {
                    pid = Some(d.process_id().value());
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    });
    pid
}

/// Process ids of the live processes that publish on `service` (the owner of a block, the
/// world, the recorder).
pub fn publisher_pids<P, H>(
    node: &Node<Ipc>,
    service: &publish_subscribe::PortFactory<Ipc, P, H>,
) -> Vec<i32>
where
    P: IceoryxSend + Debug + ?Sized,
    H: Debug + ZeroCopySend,
{
    use iceoryx2::node::NodeView;
    let mut pids = Vec::new();
    service.dynamic_config().list_publishers(|details| {
        if let Ok(Some(NodeState::Alive(view))) =
            Node::<Ipc>::state_of(node.config(), details.node_id)
        {
            if let Some(d) = view.details() {
                pids.push(d.process_id().value());
            }
        }
        CallbackProgression::Continue
    });
    pids.sort_unstable();
    pids.dedup();
    pids
}
