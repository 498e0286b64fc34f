//! `remote`: the Zenoh set-up of agents on other machines, in one of two topologies. Peer
//! to peer: the world listens on one endpoint and each remote agent connects to it. Through
//! a router: a Zenoh router (`swarm zenoh-router`, or a stock `zenohd`) listens, and the
//! world and the agents connect to it as its clients. Either way there is no scouting and
//! no gossip: only the endpoints given are ever reached. Every key expression is a service
//! name of [`swarmlab_protocol::names`], so it carries the run prefix. What a link may do is decided
//! here: a listen address off the loopback needs an explicit permission, and a security
//! file turns on Zenoh's user/password authentication on both sides (the listening side
//! checks, the connecting side presents).
//!
//! The security file (TOML, readable by its owner only):
//!
//! ```toml
//! [usrpwd]
//! user = "swarm"
//! password = "a long random secret"
//! ```
//!
//! The world accepts exactly that user and password (a connection without them, or with
//! others, is refused by Zenoh while the link is established); an agent presents them.

#![warn(missing_docs)]

pub mod wire;

use std::net::IpAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long a silent link stays up: Zenoh's lease. A remote agent that dies closes its TCP
/// connection at once (the world sees its liveliness token go within milliseconds); one
/// cut off by the network is seen gone when the lease runs out without a keep-alive.
pub const LEASE: Duration = Duration::from_millis(1000);
/// Keep-alives per lease.
pub const KEEP_ALIVES_PER_LEASE: u32 = 4;

/// Why a remote set-up was refused.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    /// The endpoint is not `tcp/HOST:PORT`.
    #[error(
        "endpoint '{0}' is not tcp/HOST:PORT (this build speaks TCP only), e.g. tcp/127.0.0.1:7447"
    )]
    BadEndpoint(String),
    /// A listen address off the loopback without permission.
    #[error("{flag} {endpoint} is not a loopback address: other machines could connect to it; add --zenoh-allow-remote to mean it (and use --zenoh-security)")]
    NotLoopback {
        /// The flag that named it (`--zenoh-listen`, `--listen`).
        flag: &'static str,
        /// The endpoint.
        endpoint: String,
    },
    /// The security file could not be read or is malformed.
    #[error("security file {path}: {detail}")]
    Security {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// Zenoh refused the configuration or the session.
    #[error("zenoh {what}: {detail}")]
    Zenoh {
        /// What was attempted.
        what: &'static str,
        /// Zenoh's error.
        detail: String,
    },
}

impl RemoteError {
    /// Builds a Zenoh error.
    pub fn zenoh(what: &'static str, e: impl std::fmt::Display) -> RemoteError {
        RemoteError::Zenoh {
            what,
            detail: e.to_string(),
        }
    }
}

/// The host part of a `tcp/HOST:PORT` endpoint, checked.
pub fn endpoint_host(endpoint: &str) -> Result<&str, RemoteError> {
    let bad = || RemoteError::BadEndpoint(endpoint.to_string());
    let rest = endpoint.strip_prefix("tcp/").ok_or_else(bad)?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(bad)?;
    port.parse::<u16>().map_err(|_| bad())?;
    let host = host
        .strip_prefix('[')
        .and_then(|h| h.strip_suffix(']'))
        .unwrap_or(host);
    if host.is_empty() || host.contains(['/', '#', '?']) {
        return Err(bad());
    }
    Ok(host)
}

/// Checks a listen endpoint given with `flag`: TCP, and on the loopback unless
/// `allow_remote`.
pub fn check_listen(
    endpoint: &str,
    allow_remote: bool,
    flag: &'static str,
) -> Result<(), RemoteError> {
    let host = endpoint_host(endpoint)?;
    let loopback = host == "localhost" || host.parse::<IpAddr>().is_ok_and(|a| a.is_loopback());
    if !loopback && !allow_remote {
        return Err(RemoteError::NotLoopback {
            flag,
            endpoint: endpoint.to_string(),
        });
    }
    Ok(())
}

/// The credentials of a security file.
#[derive(Clone, PartialEq, Eq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UsrPwd {
    /// The user name.
    pub user: String,
    /// The password.
    pub password: String,
}

impl std::fmt::Debug for UsrPwd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "UsrPwd {{ user: {:?}, password: <hidden> }}", self.user)
    }
}

/// A security file's contents.
#[derive(Debug, Clone, PartialEq, Eq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Security {
    /// Zenoh user/password authentication.
    pub usrpwd: UsrPwd,
}

impl Security {
    /// Reads and checks a security file: owned by this user, not readable by group or
    /// others, a user and a password of printable characters (no ':' in the user, which
    /// Zenoh's dictionary format reserves), a password of at least 8 characters.
    pub fn from_file(path: &Path) -> Result<Security, RemoteError> {
        use std::os::unix::fs::MetadataExt;
        let err = |detail: String| RemoteError::Security {
            path: path.to_path_buf(),
            detail,
        };
        let meta = std::fs::metadata(path).map_err(|e| err(e.to_string()))?;
        if meta.mode() & 0o077 != 0 {
            return Err(err(format!(
                "it is readable or writable by others (mode {:o}); chmod 600 it",
                meta.mode() & 0o777
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let s: Security = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
        let printable = |v: &str| !v.is_empty() && v.chars().all(|c| c.is_ascii_graphic());
        if !printable(&s.usrpwd.user) || s.usrpwd.user.contains(':') {
            return Err(err(
                "usrpwd.user must be printable ASCII without spaces or ':'".into(),
            ));
        }
        if !printable(&s.usrpwd.password) || s.usrpwd.password.len() < 8 {
            return Err(err(
                "usrpwd.password must be at least 8 printable ASCII characters without spaces"
                    .into(),
            ));
        }
        Ok(s)
    }
}

/// Which side of the link a session is.
#[derive(Debug, Clone)]
pub enum Role<'a> {
    /// The world, peer to peer: listens on the endpoint (Zenoh's peer mode).
    Listen(&'a str),
    /// An agent: connects to the endpoint, a world that listens or a router (Zenoh's client
    /// mode: everything it sends and receives goes through the one session it connects to).
    Connect(&'a str),
    /// The world through a router: connects to the router's endpoint (client mode).
    ViaRouter(&'a str),
    /// A router (`swarm zenoh-router`): listens on the endpoint (Zenoh's router mode) and
    /// routes between its clients.
    Router(&'a str),
}

impl Role<'_> {
    /// The endpoint of the role.
    pub fn endpoint(&self) -> &str {
        match self {
            Role::Listen(e) | Role::Connect(e) | Role::ViaRouter(e) | Role::Router(e) => e,
        }
    }

    /// Whether the session listens (and so checks credentials, with a dictionary).
    pub fn listens(&self) -> bool {
        matches!(self, Role::Listen(_) | Role::Router(_))
    }
}

fn set(cfg: &mut zenoh::Config, key: &str, json: &str) -> Result<(), RemoteError> {
    cfg.insert_json5(key, json)
        .map_err(|e| RemoteError::zenoh("configuration", format!("{key} = {json}: {e}")))
}

fn json_str(s: &str) -> String {
    // JSON string quoting (the security file's characters are printable ASCII).
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        if c == '"' || c == '\\' {
            out.push('\\');
        }
        out.push(c);
    }
    out.push('"');
    out
}

/// The Zenoh configuration of a session: the mode of `role` (a listening world is a peer,
/// a session that connects is a client, a router a router), no multicast scouting and no
/// gossip (only `role`'s endpoint), the lease of [`LEASE`], and with `security`,
/// user/password authentication (a listening side's dictionary is written to `dictionary`,
/// 0600; Zenoh reads it while the session opens).
pub fn session_config(
    role: &Role<'_>,
    security: Option<&Security>,
    dictionary: &Path,
) -> Result<zenoh::Config, RemoteError> {
    let mut cfg = zenoh::Config::default();
    let mode = match role {
        Role::Listen(_) => "peer",
        Role::Connect(_) | Role::ViaRouter(_) => "client",
        Role::Router(_) => "router",
    };
    set(&mut cfg, "mode", &json_str(mode))?;
    set(&mut cfg, "scouting/multicast/enabled", "false")?;
    set(&mut cfg, "scouting/gossip/enabled", "false")?;
    set(&mut cfg, "timestamping/enabled", "false")?;
    set(
        &mut cfg,
        "transport/link/tx/lease",
        &LEASE.as_millis().to_string(),
    )?;
    set(
        &mut cfg,
        "transport/link/tx/keep_alive",
        &KEEP_ALIVES_PER_LEASE.to_string(),
    )?;
    let e = role.endpoint();
    endpoint_host(e)?;
    let one = format!("[{}]", json_str(e));
    if role.listens() {
        set(&mut cfg, "listen/endpoints", &one)?;
        set(&mut cfg, "connect/endpoints", "[]")?;
    } else {
        set(&mut cfg, "listen/endpoints", "[]")?;
        set(&mut cfg, "connect/endpoints", &one)?;
        // One attempt per open: [`open_connected`] tries again while the other side is not
        // up yet, bounded by the caller's connect timeout and its stop flag.
        set(&mut cfg, "connect/timeout_ms", "0")?;
        set(&mut cfg, "connect/exit_on_failure", "true")?;
    }
    if let Some(s) = security {
        let u = &s.usrpwd;
        set(&mut cfg, "transport/auth/usrpwd/user", &json_str(&u.user))?;
        set(
            &mut cfg,
            "transport/auth/usrpwd/password",
            &json_str(&u.password),
        )?;
        if role.listens() {
            write_private(dictionary, &format!("{}:{}\n", u.user, u.password))?;
            let shown = dictionary.display().to_string();
            set(
                &mut cfg,
                "transport/auth/usrpwd/dictionary_file",
                &json_str(&shown),
            )?;
        }
    }
    Ok(cfg)
}

fn write_private(path: &Path, text: &str) -> Result<(), RemoteError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let err = |e: std::io::Error| RemoteError::Security {
        path: path.to_path_buf(),
        detail: format!("cannot write Zenoh's dictionary: {e}"),
    };
    let _ = std::fs::remove_file(path);
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)
        .map_err(err)?;
    f.write_all(text.as_bytes()).map_err(err)
}

/// Opens a Zenoh session (blocking).
pub fn open(cfg: zenoh::Config) -> Result<zenoh::Session, RemoteError> {
    use zenoh::Wait;
    zenoh::open(cfg)
        .wait()
        .map_err(|e| RemoteError::zenoh("session", e))
}

/// How long [`open_connected`] waits between two attempts.
pub const CONNECT_RETRY: Duration = Duration::from_millis(250);

/// Opens a session that connects (a [`Role::Connect`] or [`Role::ViaRouter`] config), trying
/// again every [`CONNECT_RETRY`] while the endpoint does not take it (nothing listens yet,
/// or it refused the credentials), until `until` passes (the last error) or `stop` is set
/// (`Ok(None)`).
pub fn open_connected(
    cfg: &zenoh::Config,
    until: Instant,
    stop: &AtomicBool,
) -> Result<Option<zenoh::Session>, RemoteError> {
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        match open(cfg.clone()) {
            Ok(s) => return Ok(Some(s)),
            Err(e) if Instant::now() >= until => return Err(e),
            Err(_) => std::thread::sleep(
                CONNECT_RETRY.min(until.saturating_duration_since(Instant::now())),
            ),
        }
    }
}

/// A random id for this process as a remote agent (never 0).
pub fn random_peer() -> u64 {
    rand::random::<u64>() | 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listen_endpoints_are_checked() {
        let f = "--zenoh-listen";
        assert!(check_listen("tcp/127.0.0.1:7447", false, f).is_ok());
        assert!(check_listen("tcp/[::1]:7447", false, f).is_ok());
        assert!(check_listen("tcp/localhost:7447", false, f).is_ok());
        let e = check_listen("tcp/10.1.2.3:7447", false, "--listen").unwrap_err();
        assert!(matches!(e, RemoteError::NotLoopback { .. }));
        assert!(
            e.to_string().starts_with("--listen tcp/10.1.2.3:7447 "),
            "{e}"
        );
        assert!(check_listen("tcp/10.1.2.3:7447", true, f).is_ok());
        for bad in [
            "udp/127.0.0.1:1",
            "tcp/127.0.0.1",
            "tcp/:1",
            "127.0.0.1:7447",
            "tcp/h:x",
        ] {
            assert!(
                matches!(check_listen(bad, true, f), Err(RemoteError::BadEndpoint(_))),
                "{bad}"
            );
        }
    }

    #[test]
    fn security_files_are_checked() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("swarmlab-sec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("s.toml");
        std::fs::write(&f, "[usrpwd]\nuser = \"swarm\"\npassword = \"abcdefgh1\"\n").unwrap();
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o644)).unwrap();
        assert!(Security::from_file(&f)
            .unwrap_err()
            .to_string()
            .contains("chmod 600"));
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600)).unwrap();
        let s = Security::from_file(&f).unwrap();
        assert_eq!(s.usrpwd.user, "swarm");
        assert!(!format!("{s:?}").contains("abcdefgh1"));
        std::fs::write(&f, "[usrpwd]\nuser = \"a:b\"\npassword = \"abcdefgh1\"\n").unwrap();
        assert!(Security::from_file(&f).is_err());
        std::fs::write(&f, "[usrpwd]\nuser = \"a\"\npassword = \"short\"\n").unwrap();
        assert!(Security::from_file(&f).is_err());
        for role in [
            Role::Listen("tcp/127.0.0.1:7447"),
            Role::Connect("tcp/127.0.0.1:7447"),
            Role::ViaRouter("tcp/127.0.0.1:7447"),
            Role::Router("tcp/127.0.0.1:7447"),
        ] {
            let cfg = session_config(&role, Some(&s), &dir.join("d"));
            assert!(cfg.is_ok(), "{role:?}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
