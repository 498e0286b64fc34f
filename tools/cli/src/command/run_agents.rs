//! `swarm run`'s agents from outside: how they are started (`--agent-cmd`, `--external-agent`)
//! and what to tell a user who left blocks to external agents.

use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::Config;

/// How a run's agents are started: by `--agent-cmd` or robot-agent, and which blocks are
/// left to external agents.
pub struct AgentStart<'a> {
    /// The user's `--agent-cmd`, when given.
    pub cmd: Option<crate::launch::AgentCmd>,
    /// Blocks left to external agents (remote ones included).
    pub external: &'a [u32],
    /// Of those, the blocks left to remote agents (over Zenoh).
    pub remote: &'a [u32],
    /// The network flags of the world and the agents.
    pub net: &'a crate::command::run_remote::RemotePlan,
    /// The security file of the network link, for the remote agents' command line.
    pub security: Option<&'a std::path::Path>,
}

/// What to tell a user who left blocks to external agents: how to start each.
pub fn external_hint(run: &RunPrefix, config: &Config, external: &[u32]) -> String {
    external
        .iter()
        .map(|&k| {
            let b = swarmlab_protocol::layout::block(config.robots, config.agents, k);
            format!(
                "block {k} (robots {}-{}): `robot-agent --run {run} --agent {k}` or \
                 `python3 examples/python/wander.py --run {run} --agent {k}`",
                b.start,
                b.end - 1
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Why `--external-agent` (or `--agent-cmd`) was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExternalAgentError {
    /// Agents from outside asked of the in-process engine.
    #[error("--external-agent and --agent-cmd name agent processes; they have no meaning with --in-process")]
    InProcess,
    /// A block outside the run's layout.
    #[error("--external-agent {block}: the run has blocks 0..={} (--agents {agents})", agents - 1)]
    NoSuchBlock {
        /// The block given.
        block: u32,
        /// The run's agent blocks.
        agents: u32,
    },
    /// A block given twice.
    #[error("--external-agent {0} is given twice")]
    Twice(u32),
}

/// Refuses `--external-agent` blocks outside the layout or given twice, and agents from
/// outside with `--in-process`.
pub fn check(
    external: &[u32],
    agent_cmd: bool,
    in_process: bool,
    agents: u32,
) -> Result<(), ExternalAgentError> {
    if in_process && (!external.is_empty() || agent_cmd) {
        return Err(ExternalAgentError::InProcess);
    }
    for (i, &k) in external.iter().enumerate() {
        if k >= agents {
            return Err(ExternalAgentError::NoSuchBlock { block: k, agents });
        }
        if external[..i].contains(&k) {
            return Err(ExternalAgentError::Twice(k));
        }
    }
    Ok(())
}
