//! This user's iceoryx2 files, configuration and nodes: a private folder (0700), a file
//! prefix of the user's own, a configuration built here and never read from a file, node
//! creation bounded in time, and management segments that no other user can open.

use crate::{Ipc, IpcError};
use iceoryx2::prelude::*;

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
            detail: "every iceoryx2 use must go through swarmlab_ipc".into(),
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
