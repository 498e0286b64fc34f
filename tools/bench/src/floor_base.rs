//! What every floor shares, whatever its transport: the transports and a measurement's
//! shape and result, the warm-up, and the leader's agent processes ([`Agents`]). The
//! transports' leaders ([`crate::floor`], `floor_zenoh`) build on it; it knows none of them.

use anyhow::Context;
use std::process::Command;
use swarmlab_proc::Children;
use swarmlab_protocol::names::RunPrefix;

/// Ticks before the clock starts.
pub(crate) const WARMUP_TICKS: u64 = 200;
/// The transport a floor measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    /// iceoryx2 shared memory with event wake-ups, each block's frames sent and its agent
    /// woken in turn (as the runtime's world does).
    Iceoryx2,
    /// The same, but every block's frames are sent before the first agent is woken.
    Iceoryx2Batched,
    /// Unix domain stream sockets.
    Uds,
    /// Zenoh over TCP on the loopback (the remote agents' transport).
    Zenoh,
}

/// One floor measurement's shape.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    /// Robots in all (the payload is split into K blocks like the runtime's).
    pub robots: u32,
    /// Agent processes K.
    pub agents: u32,
    /// Timed ticks.
    pub ticks: u64,
}

/// What one floor run measured.
#[derive(Debug, Clone, Copy)]
pub struct FloorResult {
    /// Lockstep rounds per second.
    pub ticks_per_second: f64,
    /// Peak resident memory of the leader, bytes.
    pub leader_rss: u64,
    /// Largest peak resident memory of one agent, bytes.
    pub agent_rss: u64,
}

fn agent_command(
    transport: Transport,
    run: &str,
    shape: &Shape,
    k: u32,
) -> anyhow::Result<Command> {
    let exe = std::env::current_exe().context("locating the swarm executable")?;
    let mut cmd = Command::new(exe);
    cmd.args([
        "bench-probe",
        "floor-agent",
        "--transport",
        match transport {
            Transport::Iceoryx2 | Transport::Iceoryx2Batched => "iceoryx2",
            Transport::Uds => "uds",
            Transport::Zenoh => "zenoh",
        },
        "--run",
        run,
        "--robots",
        &shape.robots.to_string(),
        "--agents",
        &shape.agents.to_string(),
        "--agent",
        &k.to_string(),
    ]);
    Ok(cmd)
}

/// A floor's agent processes.
pub(crate) struct Agents {
    transport: Transport,
    pub(crate) run: RunPrefix,
    pub(crate) shape: Shape,
    kids: Children,
    pids: Vec<u32>,
    /// Peak memory of the leader and of the largest agent, read before they exit.
    peaks: (u64, u64),
}

impl Agents {
    /// Agents of `transport` for a floor of `shape` under `run`, not spawned yet.
    pub(crate) fn new(transport: Transport, run: RunPrefix, shape: Shape) -> Agents {
        Agents {
            transport,
            run,
            shape,
            kids: Children::default(),
            pids: Vec::new(),
            peaks: (0, 0),
        }
    }

    /// The transport measured.
    pub(crate) fn transport(&self) -> Transport {
        self.transport
    }

    /// Peak memory of the leader and of the largest agent (after [`Agents::read_peaks`]).
    pub(crate) fn peaks(&self) -> (u64, u64) {
        self.peaks
    }

    /// Waits for the agents to exit: each one's role and exit status.
    pub(crate) fn wait_all(
        &mut self,
        timeout: std::time::Duration,
    ) -> Vec<(String, Option<std::process::ExitStatus>)> {
        self.kids.wait_all(timeout)
    }

    /// Spawns the agents.
    pub(crate) fn spawn(&mut self) -> anyhow::Result<()> {
        self.spawn_with_env("SWARMLAB_FLOOR", "1")
    }

    /// Spawns the agents with `var=value` in their environment.
    pub(crate) fn spawn_with_env(&mut self, var: &str, value: &str) -> anyhow::Result<()> {
        for k in 0..self.shape.agents {
            let mut cmd = agent_command(self.transport, self.run.as_str(), &self.shape, k)?;
            cmd.env(var, value);
            let i = self.kids.spawn(&format!("floor agent {k}"), cmd)?;
            let pid = self.kids.get(i).pid();
            self.pids.push(pid);
        }
        Ok(())
    }

    /// Reads the peaks; call before telling the agents to exit.
    pub(crate) fn read_peaks(&mut self) {
        let leader = swarmlab_proc::procfs::peak_rss(std::process::id()).unwrap_or(0);
        let agent = self
            .pids
            .iter()
            .filter_map(|&p| swarmlab_proc::procfs::peak_rss(p))
            .max()
            .unwrap_or(0);
        self.peaks = (leader, agent);
    }
}
