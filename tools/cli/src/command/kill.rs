//! `swarm kill`: kill one process of a run that is already going (started in another
//! terminal), found through iceoryx2 by the services it publishes on: the world by the run
//! information, an agent by its block's command service, the recorder by its acks.

use anyhow::{bail, Context};
use std::time::{Duration, Instant};
use swarmlab_ipc::{self as ipc, Side};
use swarmlab_protocol::layout;
use swarmlab_protocol::names::RunPrefix;

/// Flags of `swarm kill`.
#[derive(Debug, Clone, clap::Args)]
#[command(group(clap::ArgGroup::new("target").required(true).args(["agent", "robot", "recorder", "world"])))]
pub struct KillArgs {
    /// Run prefix of the run (as given to `--run-prefix` / `--run`).
    #[arg(long)]
    pub run: String,
    /// Kill the agent process of block K.
    #[arg(long)]
    pub agent: Option<u32>,
    /// Kill the agent process that drives robot R.
    #[arg(long)]
    pub robot: Option<u32>,
    /// Kill the recorder.
    #[arg(long)]
    pub recorder: bool,
    /// Kill the world-server.
    #[arg(long)]
    pub world: bool,
    /// Signal to send: KILL (no clean-up, the default) or TERM.
    #[arg(long, default_value = "KILL", value_parser = ["KILL", "TERM", "INT"])]
    pub signal: String,
}

/// The signal number of a signal name accepted by `--signal`.
pub fn signal_number(name: &str) -> i32 {
    match name {
        "TERM" => libc::SIGTERM,
        "INT" => libc::SIGINT,
        _ => libc::SIGKILL,
    }
}

/// Finds the process and signals it; returns what was killed.
pub fn kill(args: &KillArgs) -> anyhow::Result<String> {
    let run = RunPrefix::new(&args.run).map_err(|e| super::Usage(e.to_string()))?;
    let node = ipc::node(&run.node("swarm-kill"))?;
    let no_run = || format!("no run '{run}' is going on this machine");
    let (what, pids) = if args.world {
        let s = ipc::info_service(&node, &run, 0, Side::Open).with_context(no_run)?;
        ("world-server".to_string(), ipc::publisher_pids(&node, &s))
    } else if args.recorder {
        let s = ipc::recorder_ack_service(&node, &run, Side::Open).with_context(no_run)?;
        ("recorder".to_string(), ipc::publisher_pids(&node, &s))
    } else {
        let info_service = ipc::info_service(&node, &run, 0, Side::Open).with_context(no_run)?;
        let sub = info_service
            .subscriber_builder()
            .history_request(1)
            .create()
            .map_err(|e| anyhow::anyhow!("cannot read the run information: {e:?}"))?;
        let until = Instant::now() + Duration::from_secs(2);
        let info = loop {
            if let Ok(Some(s)) = sub.receive() {
                break *s.payload();
            }
            if Instant::now() >= until {
                bail!("the world of run '{run}' published no run information");
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let k = match (args.agent, args.robot) {
            (Some(k), _) if k < info.agents => k,
            (Some(k), _) => bail!("run '{run}' has agents 0..{}, not {k}", info.agents),
            (None, Some(r)) if r < info.robots => (0..info.agents)
                .find(|&k| layout::block(info.robots, info.agents, k).contains(&r))
                .expect("every robot is in a block"),
            (None, Some(r)) => bail!("run '{run}' has robots 0..{}, not {r}", info.robots),
            (None, None) => unreachable!("clap requires a target"),
        };
        let b = layout::block(info.robots, info.agents, k);
        let s = ipc::command_service(&node, &run, k, Side::Open)?;
        (
            format!("robot-agent {k} (robots {}-{})", b.start, b.end - 1),
            ipc::publisher_pids(&node, &s),
        )
    };
    let Some(&pid) = pids.first() else {
        bail!("{what} of run '{run}' is not running");
    };
    let sig = signal_number(&args.signal);
    // SAFETY: kill(2) with a pid read from the run's live node.
    if unsafe { libc::kill(pid, sig) } != 0 {
        bail!(
            "cannot signal {what} (pid {pid}): {}",
            std::io::Error::last_os_error()
        );
    }
    Ok(format!(
        "sent SIG{} to {what} of run '{run}' (pid {pid})",
        args.signal
    ))
}
