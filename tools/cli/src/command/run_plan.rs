//! `swarm run`'s input checked as a whole: the flags become one [`RunPlan`], or the
//! [`BadInput`] that refuses them, before anything of the run starts (no live server, no
//! trace file, no process).

use crate::command::run_agents::ExternalAgentError;
use crate::command::run_args::RunArgs;
use crate::command::run_live::WatchError;
use crate::command::run_remote::{RemoteFlagError, RemotePlan};
use crate::launch::{AgentCmd, AgentCmdError, RunInUse};
use crate::limits::LimitError;
use crate::supervise::{ChaosPlan, RestartPolicy};
use std::path::{Path, PathBuf};
use std::time::Duration;
use swarmlab_protocol::names::{BadRunPrefix, RunPrefix};
use swarmlab_protocol::scenario::ScenarioError;
use swarmlab_protocol::Config;
use swarmlab_trace::file;

/// Why `swarm run` refused its input; the run exits with
/// [`EXIT_BAD_INPUT`](crate::command::EXIT_BAD_INPUT).
#[derive(Debug, thiserror::Error)]
pub enum BadInput {
    /// The scenario (its file or its flags).
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// `--chaos-restart-after` without `--chaos-kill-every`.
    #[error("--chaos-restart-after needs --chaos-kill-every")]
    ChaosRestartAlone,
    /// `--chaos-kill-every 0`.
    #[error("--chaos-kill-every must be at least 1 tick")]
    ChaosEveryZero,
    /// `--chaos-kill-every` with `--in-process`.
    #[error("--chaos-kill-every kills agent processes; it has no meaning with --in-process")]
    ChaosInProcess,
    /// `--external-agent` or `--agent-cmd`.
    #[error("{0}")]
    External(#[from] ExternalAgentError),
    /// `--live` or `--realtime`.
    #[error("{0}")]
    Watch(#[from] WatchError),
    /// `--agent-cmd`'s words.
    #[error("{0}")]
    AgentCmd(#[from] AgentCmdError),
    /// The network flags.
    #[error("{0}")]
    Remote(#[from] RemoteFlagError),
    /// `--run-prefix`.
    #[error("{0}")]
    RunPrefix(#[from] BadRunPrefix),
    /// `--connect-timeout` not a positive number of seconds.
    #[error("--connect-timeout must be a positive number of seconds")]
    ConnectTimeout(f64),
    /// The run does not fit the machine.
    #[error("{0}")]
    Limits(#[from] LimitError),
    /// Another live run holds the run prefix.
    #[error("{0}")]
    InUse(#[from] RunInUse),
}

/// Everything `swarm run` does, checked: what the flags ask for, resolved.
pub struct RunPlan {
    /// The scenario.
    pub config: Config,
    /// The chaos kills (`--chaos-kill-every`), when asked for.
    pub chaos: Option<ChaosPlan>,
    /// What to do when an agent dies on its own (`--restart`).
    pub policy: RestartPolicy,
    /// The user's `--agent-cmd`, split into words.
    pub agent_cmd: Option<AgentCmd>,
    /// The network flags of the world and the agents.
    pub net: RemotePlan,
    /// The run prefix of the iceoryx2 services.
    pub run: RunPrefix,
    /// The set-up's deadline (`--connect-timeout`).
    pub connect_timeout: Duration,
    /// Blocks left to external agents, the remote ones included (started by nobody here).
    pub external: Vec<u32>,
    /// Of those, the blocks left to remote agents (`--remote-agents`).
    pub remote: Vec<u32>,
    /// The security file of the network link, for the remote agents' command line.
    pub zenoh_security: Option<PathBuf>,
    /// The trace file wanted (a free name near it is taken), unless `--no-record`.
    pub trace: Option<PathBuf>,
}

impl RunPlan {
    /// Checks the flags as a whole (and, for processes, the machine and the run prefix)
    /// and resolves them; starts nothing.
    pub fn new(args: &RunArgs) -> Result<RunPlan, BadInput> {
        let config = args.scenario.resolve()?;
        let chaos = chaos_plan(args, &config)?;
        crate::command::run_agents::check(
            &args.external_agent,
            args.agent_cmd.is_some(),
            args.in_process,
            config.agents,
        )?;
        let policy = match args.restart.as_str() {
            "on-failure" => RestartPolicy::OnFailure { max: 5 },
            _ => RestartPolicy::Never,
        };
        args.watch.check(args.in_process)?;
        let agent_cmd = args.agent_cmd.as_deref().map(AgentCmd::parse).transpose()?;
        let net = args
            .remote
            .plan(&config, args.in_process, agent_cmd.is_some())?;
        let run = match &args.run_prefix {
            Some(p) => RunPrefix::new(p)?,
            None => RunPrefix::unique("run"),
        };
        if !(args.connect_timeout.is_finite() && args.connect_timeout > 0.0) {
            return Err(BadInput::ConnectTimeout(args.connect_timeout));
        }
        if !args.in_process {
            // What the run needs of the machine, before anything of it starts.
            crate::limits::check(&config)?;
            crate::launch::check_prefix_free(&run)?;
        }
        let mut external = args.external_agent.clone();
        for &k in &args.remote.remote_agents {
            if !external.contains(&k) {
                external.push(k);
            }
        }
        let trace = (!args.no_record).then(|| match &args.record {
            Some(p) => p.clone(),
            None => file::default_path(Path::new("runs"), &config),
        });
        Ok(RunPlan {
            chaos,
            policy,
            agent_cmd,
            net,
            run,
            connect_timeout: Duration::from_secs_f64(args.connect_timeout),
            external,
            remote: args.remote.remote_agents.clone(),
            zenoh_security: args.remote.zenoh_security.clone(),
            trace,
            config,
        })
    }
}

/// The chaos plan the flags ask for.
fn chaos_plan(args: &RunArgs, config: &Config) -> Result<Option<ChaosPlan>, BadInput> {
    match args.chaos_kill_every {
        None if args.chaos_restart_after.is_some() => Err(BadInput::ChaosRestartAlone),
        None => Ok(None),
        Some(0) => Err(BadInput::ChaosEveryZero),
        Some(_) if args.in_process => Err(BadInput::ChaosInProcess),
        Some(every) => Ok(Some(ChaosPlan {
            every,
            signal: crate::command::kill::signal_number(&args.chaos_signal),
            restart_after: args.chaos_restart_after,
            seed: args.chaos_seed.unwrap_or(config.seed),
            end: config.steps,
        })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    /// `swarm run`'s flags alone.
    #[derive(Debug, Parser)]
    struct Flags {
        #[command(flatten)]
        run: RunArgs,
    }

    fn refusal(flags: &[&str]) -> (BadInput, String) {
        let args = Flags::try_parse_from(std::iter::once("run").chain(flags.iter().copied()))
            .expect("flags clap takes")
            .run;
        let e = RunPlan::new(&args).err().expect("a refusal");
        let text = e.to_string();
        (e, text)
    }

    #[test]
    fn each_refusal_is_its_own_variant_with_the_message_users_see() {
        let cases: &[(&[&str], &str)] = &[
            (
                &["--chaos-kill-every", "0"],
                "--chaos-kill-every must be at least 1 tick",
            ),
            (
                &["--chaos-restart-after", "5"],
                "--chaos-restart-after needs --chaos-kill-every",
            ),
            (
                &["--in-process", "--chaos-kill-every", "5"],
                "--chaos-kill-every kills agent processes; it has no meaning with --in-process",
            ),
            (
                &["--external-agent", "1", "--external-agent", "1"],
                "--external-agent 1 is given twice",
            ),
            (
                &["--agents", "4", "--external-agent", "4"],
                "--external-agent 4: the run has blocks 0..=3 (--agents 4)",
            ),
            (
                &["--in-process", "--realtime", "1"],
                "--realtime paces the world-server; it has no meaning with --in-process",
            ),
            (
                &["--agent-cmd", "a 'b"],
                "--agent-cmd 'a 'b': unbalanced quotes or a trailing backslash",
            ),
            (
                &["--remote-agents", "1"],
                "--remote-agents needs --zenoh-listen ENDPOINT (e.g. tcp/127.0.0.1:7447) or --zenoh-router ENDPOINT",
            ),
            (
                &["--connect-timeout", "0"],
                "--connect-timeout must be a positive number of seconds",
            ),
        ];
        for (flags, message) in cases {
            let (_, text) = refusal(flags);
            assert_eq!(&text, message, "{flags:?}");
        }
        assert!(matches!(
            refusal(&["--external-agent", "1", "--external-agent", "1"]).0,
            BadInput::External(ExternalAgentError::Twice(1))
        ));
        assert!(matches!(
            refusal(&["--connect-timeout=-1"]).0,
            BadInput::ConnectTimeout(t) if t == -1.0
        ));
    }

    #[test]
    fn the_first_refusal_in_the_old_order_wins() {
        // The chaos flags were checked before the watching flags, and those before the
        // connect time-out.
        let (e, _) = refusal(&[
            "--in-process",
            "--live",
            "--chaos-kill-every",
            "0",
            "--connect-timeout",
            "0",
        ]);
        assert!(matches!(e, BadInput::ChaosEveryZero));
        let (e, _) = refusal(&["--in-process", "--live", "--connect-timeout", "0"]);
        assert!(matches!(e, BadInput::Watch(WatchError::LiveInProcess)));
    }

    #[test]
    fn an_in_process_plan_resolves_without_starting_anything() {
        let dir = std::env::temp_dir().join(format!("swarm-plan-{}", std::process::id()));
        let trace = dir.join("t.mcap");
        let args = Flags::try_parse_from([
            "run",
            "--in-process",
            "--record",
            trace.to_str().unwrap(),
            "--connect-timeout",
            "2.5",
        ])
        .unwrap()
        .run;
        let plan = RunPlan::new(&args).unwrap();
        assert_eq!(plan.trace.as_deref(), Some(trace.as_path()));
        assert_eq!(plan.connect_timeout, Duration::from_millis(2500));
        assert!(plan.chaos.is_none() && plan.external.is_empty());
        // The trace file is created by the run, not by the plan.
        assert!(!dir.exists());
    }
}
