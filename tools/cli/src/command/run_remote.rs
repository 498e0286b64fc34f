//! `swarm run`'s network transport: `--transport zenoh` (every agent it starts joins over
//! Zenoh on the loopback), `--remote-agents K,...` (blocks left to agents on other machines,
//! with the command that starts each), the world's listening endpoint or the Zenoh router it
//! connects to instead, and security.

use std::path::PathBuf;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::Config;
use swarmlab_remote as remote;

/// The network flags of `swarm run`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RemoteArgs {
    /// Transport of the agents `swarm run` starts: shm (shared memory, zero-copy) or zenoh
    /// (over the network, on the loopback: for tests and benchmarks).
    #[arg(long, default_value = "shm", value_parser = ["shm", "zenoh"])]
    pub transport: String,
    /// Leave blocks K,... to remote agents (other machines, over Zenoh); the command that
    /// starts each is printed. Needs --zenoh-listen.
    #[arg(long, value_name = "K[,K...]", value_delimiter = ',')]
    pub remote_agents: Vec<u32>,
    /// Where the world listens for remote agents, e.g. tcp/127.0.0.1:7447 [with --transport
    /// zenoh: a free loopback port].
    #[arg(long, value_name = "ENDPOINT", conflicts_with = "zenoh_router")]
    pub zenoh_listen: Option<String>,
    /// Instead of listening, the world connects to the Zenoh router at this endpoint (`swarm
    /// zenoh-router`, or zenohd), and every agent over Zenoh connects there too.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_router: Option<String>,
    /// Allow a --zenoh-listen address off the loopback.
    #[arg(long)]
    pub zenoh_allow_remote: bool,
    /// Security file (TOML) of the network link, for the world and the agents it starts.
    #[arg(long, value_name = "FILE")]
    pub zenoh_security: Option<PathBuf>,
}

/// What the flags make of the run's processes.
#[derive(Debug, Clone, Default)]
pub struct RemotePlan {
    /// Flags for the world-server.
    pub world_args: Vec<String>,
    /// Flags for every agent `swarm run` starts.
    pub agent_args: Vec<String>,
    /// The endpoint remote agents connect to.
    pub connect: Option<String>,
}

/// Why the network flags were refused.
#[derive(Debug, thiserror::Error)]
pub enum RemoteFlagError {
    /// Security flags with no network link to apply them to.
    #[error("--zenoh-allow-remote and --zenoh-security need --zenoh-listen, --zenoh-router or --transport zenoh")]
    NoNetwork,
    /// Network flags with the in-process engine.
    #[error("--transport zenoh, --remote-agents, --zenoh-listen and --zenoh-router name agent processes; they have no meaning with --in-process")]
    InProcess,
    /// `--zenoh-allow-remote` with `--zenoh-router`.
    #[error("--zenoh-allow-remote is for --zenoh-listen: with --zenoh-router the world listens nowhere (the router's own --listen decides who may connect)")]
    RouterAllowRemote,
    /// `--transport zenoh` with `--agent-cmd`.
    #[error("--transport zenoh starts robot-agent over the network; an --agent-cmd program speaks shared memory only")]
    ZenohAgentCmd,
    /// A remote block outside the run's layout.
    #[error("--remote-agents {block}: the run has blocks 0..={} (--agents {agents})", agents - 1)]
    NoSuchBlock {
        /// The block given.
        block: u32,
        /// The run's agent blocks.
        agents: u32,
    },
    /// A remote block given twice.
    #[error("--remote-agents {0} is given twice")]
    Twice(u32),
    /// `--remote-agents` with no endpoint for them.
    #[error("--remote-agents needs --zenoh-listen ENDPOINT (e.g. tcp/127.0.0.1:7447) or --zenoh-router ENDPOINT")]
    NoEndpoint,
    /// A bad `--zenoh-router` endpoint.
    #[error("--zenoh-router: {0}")]
    Router(remote::RemoteError),
    /// A bad security file or `--zenoh-listen` endpoint.
    #[error("{0}")]
    Remote(#[from] remote::RemoteError),
    /// No loopback port was free for `--transport zenoh`.
    #[error("finding a free loopback port for --transport zenoh: {0}")]
    FreePort(std::io::Error),
}

impl RemoteArgs {
    /// Checks the flags against the run and turns them into the processes' flags.
    pub fn plan(
        &self,
        config: &Config,
        in_process: bool,
        agent_cmd: bool,
    ) -> Result<RemotePlan, RemoteFlagError> {
        let zenoh = self.transport == "zenoh";
        let any = zenoh
            || !self.remote_agents.is_empty()
            || self.zenoh_listen.is_some()
            || self.zenoh_router.is_some();
        if !any {
            if self.zenoh_allow_remote || self.zenoh_security.is_some() {
                return Err(RemoteFlagError::NoNetwork);
            }
            return Ok(RemotePlan::default());
        }
        if in_process {
            return Err(RemoteFlagError::InProcess);
        }
        if self.zenoh_router.is_some() && self.zenoh_allow_remote {
            return Err(RemoteFlagError::RouterAllowRemote);
        }
        if zenoh && agent_cmd {
            return Err(RemoteFlagError::ZenohAgentCmd);
        }
        for (i, &k) in self.remote_agents.iter().enumerate() {
            if k >= config.agents {
                return Err(RemoteFlagError::NoSuchBlock {
                    block: k,
                    agents: config.agents,
                });
            }
            if self.remote_agents[..i].contains(&k) {
                return Err(RemoteFlagError::Twice(k));
            }
        }
        if let Some(f) = &self.zenoh_security {
            remote::Security::from_file(f)?;
        }
        let (mut world_args, connect) = if let Some(router) = &self.zenoh_router {
            remote::endpoint_host(router).map_err(RemoteFlagError::Router)?;
            let args = vec!["--zenoh-connect".to_string(), router.clone()];
            (args, router.clone())
        } else {
            let listen = match &self.zenoh_listen {
                Some(l) => l.clone(),
                None if zenoh => format!("tcp/127.0.0.1:{}", free_port()?),
                None => return Err(RemoteFlagError::NoEndpoint),
            };
            remote::check_listen(&listen, self.zenoh_allow_remote, "--zenoh-listen")?;
            let mut args = vec!["--zenoh-listen".to_string(), listen.clone()];
            if self.zenoh_allow_remote {
                args.push("--zenoh-allow-remote".into());
            }
            (args, connect_endpoint(&listen))
        };
        let security = self
            .zenoh_security
            .as_ref()
            .map(|f| f.display().to_string());
        if let Some(f) = &security {
            world_args.extend(["--zenoh-security".into(), f.clone()]);
        }
        let mut agent_args = Vec::new();
        if zenoh {
            agent_args.extend(["--zenoh-connect".into(), connect.clone()]);
            if let Some(f) = &security {
                agent_args.extend(["--zenoh-security".into(), f.clone()]);
            }
        }
        Ok(RemotePlan {
            world_args,
            agent_args,
            connect: Some(connect),
        })
    }
}

/// The endpoint to connect to for a listen endpoint: the same, but a wildcard address
/// (0.0.0.0, [::]) becomes this machine's loopback.
fn connect_endpoint(listen: &str) -> String {
    for (wild, lo) in [
        ("tcp/0.0.0.0:", "tcp/127.0.0.1:"),
        ("tcp/[::]:", "tcp/[::1]:"),
    ] {
        if let Some(port) = listen.strip_prefix(wild) {
            return format!("{lo}{port}");
        }
    }
    listen.to_string()
}

/// A loopback TCP port free now (the world binds it moments later).
fn free_port() -> Result<u16, RemoteFlagError> {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(RemoteFlagError::FreePort)
}

/// What to tell a user who left blocks to remote agents: the command that starts each.
pub fn remote_hint(
    run: &RunPrefix,
    config: &Config,
    blocks: &[u32],
    connect: &str,
    security: Option<&std::path::Path>,
) -> String {
    let sec = security
        .map(|f| format!(" --zenoh-security {}", f.display()))
        .unwrap_or_default();
    blocks
        .iter()
        .map(|&k| {
            let b = swarmlab_protocol::layout::block(config.robots, config.agents, k);
            format!(
                "block {k} (robots {}-{}): `robot-agent --zenoh-connect {connect}{sec} --run {run} --agent {k}`",
                b.start,
                b.end - 1
            )
        })
        .collect::<Vec<_>>()
        .join("\n  ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards_connect_on_the_loopback() {
        assert_eq!(connect_endpoint("tcp/0.0.0.0:7447"), "tcp/127.0.0.1:7447");
        assert_eq!(connect_endpoint("tcp/[::]:7"), "tcp/[::1]:7");
        assert_eq!(connect_endpoint("tcp/127.0.0.1:7"), "tcp/127.0.0.1:7");
    }
}
