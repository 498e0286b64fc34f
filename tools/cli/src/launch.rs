//! The launcher: starts a run's world-server, robot-agent and recorder processes (binaries
//! found next to this executable, children from [`swarmlab_proc`]), watches them, and on
//! drop stops every one still running (SIGTERM, then SIGKILL after a grace) and reaps it, so
//! no run leaks a process. It writes no file of its own: the scenario, validated once before
//! the launch, travels on the world's and the recorder's command lines as one TOML document
//! (`--scenario-toml`, see [`swarmlab_world_server::flags::document_args`]) and the summary
//! on the world's standard output, so there is no scratch folder to guess, race for or leave
//! behind.

use anyhow::Context;
use iceoryx2::prelude::Node;
use std::io::Read;
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use swarmlab_ipc::{self as ipc, Ipc, Side};
use swarmlab_proc::{find_binary, Options, Proc};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::Config;

/// The processes of one run.
pub struct Launch {
    /// The run prefix they share.
    pub run: RunPrefix,
    /// The world-server.
    pub world: Proc,
    /// The agents, by block; `None` for a block left to an external agent
    /// (`--external-agent`), which the launcher neither starts nor supervises.
    pub agents: Vec<Option<Proc>>,
    /// The recorder (`swarm record`), when the run is recorded.
    pub recorder: Option<Proc>,
    /// How agents are started: robot-agent, or the user's `--agent-cmd`.
    agent_cmd: AgentCmd,
    /// `swarm`, to start recorders with.
    swarm_bin: PathBuf,
    /// The scenario document (`Config::to_toml`), for recorders.
    scenario_toml: String,
    /// Every child's --connect-timeout, in seconds.
    connect: String,
    /// The run's nonce, from the world's run information: recorders check it.
    nonce: u64,
    /// Robots and blocks of the run (for the agents' `SWARMLAB_ROBOTS`).
    robots: u32,
    blocks: u32,
    /// Reads the world's standard output (its summary, as JSON) to its end.
    world_out: Option<JoinHandle<Vec<u8>>>,
    /// Flags added to every agent's command line (its network transport).
    agent_args: Vec<String>,
    /// Recorders draw the Foxglove scene (`--scene`).
    scene: bool,
}

/// Starts a child that dies with its parent (SIGTERM on the launcher's death), so a killed
/// launcher never leaves orphans behind; `own_group`: out of the terminal's process group,
/// so a Ctrl-C there does not reach it (the recorder: it must outlive the world to finish
/// the trace).
fn spawn(role: String, program: &Path, args: &[String], own_group: bool) -> anyhow::Result<Proc> {
    spawn_with(role, program, args, own_group, Stdio::inherit())
}

fn spawn_with(
    role: String,
    program: &Path,
    args: &[String],
    own_group: bool,
    stdout: Stdio,
) -> anyhow::Result<Proc> {
    let mut cmd = Command::new(program);
    cmd.args(args).stdin(Stdio::null()).stdout(stdout);
    Ok(Proc::spawn(
        role,
        cmd,
        Options::default().own_group(own_group),
    )?)
}

/// The program an agent block runs, with its arguments before the block's own.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AgentCmd {
    /// The program (a path, or a name looked up in `PATH`).
    pub program: PathBuf,
    /// Its arguments, before `--run P --agent K --connect-timeout S`.
    pub args: Vec<String>,
    /// Whether it is the user's `--agent-cmd` (not robot-agent).
    pub custom: bool,
}

impl AgentCmd {
    /// Splits a `--agent-cmd` value as a POSIX shell would split words (quotes and
    /// backslashes; no variables, globs or redirections).
    pub fn parse(cmd: &str) -> Result<AgentCmd, AgentCmdError> {
        let words = shlex::split(cmd).ok_or_else(|| AgentCmdError::Unbalanced(cmd.into()))?;
        let (program, args) = words.split_first().ok_or(AgentCmdError::Empty)?;
        Ok(AgentCmd {
            program: PathBuf::from(program),
            args: args.to_vec(),
            custom: true,
        })
    }

    /// The arguments and environment variables that tell an agent its run and block, as
    /// `--agent-cmd` programs get them (README, "Python agents").
    pub fn contract(run: &RunPrefix, k: usize, robots: &str, connect: &str) -> ContractArgs {
        ContractArgs {
            args: vec![
                "--run".into(),
                run.to_string(),
                "--agent".into(),
                k.to_string(),
                "--connect-timeout".into(),
                connect.into(),
            ],
            env: vec![
                ("SWARMLAB_RUN", run.to_string()),
                ("SWARMLAB_AGENT", k.to_string()),
                ("SWARMLAB_ROBOTS", robots.to_string()),
                ("SWARMLAB_CONNECT_TIMEOUT", connect.to_string()),
            ],
        }
    }
}

/// Why a `--agent-cmd` value was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AgentCmdError {
    /// Its quotes do not close, or it ends in a backslash.
    #[error("--agent-cmd '{0}': unbalanced quotes or a trailing backslash")]
    Unbalanced(String),
    /// It names no program.
    #[error("--agent-cmd is empty: give a program and its arguments")]
    Empty,
}

/// What an agent process is given: arguments appended to its command, and environment.
pub struct ContractArgs {
    /// `--run P --agent K --connect-timeout S`.
    pub args: Vec<String>,
    /// `SWARMLAB_RUN`, `SWARMLAB_AGENT`, `SWARMLAB_ROBOTS` (`A-B`), `SWARMLAB_CONNECT_TIMEOUT`.
    pub env: Vec<(&'static str, String)>,
}

/// Another run is live under the run prefix: refused before anything of it was touched.
#[derive(Debug, thiserror::Error)]
#[error("run prefix '{run}' is in use by a live run{}; choose another --run-prefix", pid.map(|p| format!(" (world-server pid {p})")).unwrap_or_default())]
pub struct RunInUse {
    /// The run prefix.
    pub run: String,
    /// The live world's process, when known.
    pub pid: Option<i32>,
}

/// Refuses a run prefix that a live world (or a live `swarm run`) holds.
pub fn check_prefix_free(run: &RunPrefix) -> Result<(), RunInUse> {
    if let Some(pid) = ipc::live_node_pid(&run.node("world")) {
        return Err(RunInUse {
            run: run.to_string(),
            pid: Some(pid),
        });
    }
    if ipc::live_node_pid(&run.node("swarm-run")).is_some() {
        return Err(RunInUse {
            run: run.to_string(),
            pid: None,
        });
    }
    Ok(())
}

/// How the launcher starts a run.
pub struct Start<'a> {
    /// The trace, when the run is recorded (created empty by the caller).
    pub trace: Option<&'a Path>,
    /// The recorder draws the Foxglove scene into the trace (`swarm record --scene`).
    pub scene: bool,
    /// How long the set-up may take (each child's --connect-timeout too).
    pub connect_timeout: Duration,
    /// Set by a signal handler: the set-up is given up.
    pub stop: &'a AtomicBool,
    /// The user's `--agent-cmd`, started instead of robot-agent for every block.
    pub agent_cmd: Option<AgentCmd>,
    /// Blocks left to agents the user starts (`--external-agent`).
    pub external: &'a [u32],
    /// More world-server flags (`--live`, `--realtime`, its network transport).
    pub world_args: Vec<String>,
    /// Flags added to every agent's command line (its network transport).
    pub agent_args: &'a [String],
}

/// Waits until `world` publishes the run's information (it then holds every service of the
/// prefix), or exits: exit code 2 there is a prefix that a live run holds. Gives up after
/// the connect time-out, or when `stop` is set. Returns the run's nonce.
fn wait_until_owned(
    world: &mut Proc,
    run: &RunPrefix,
    node: &Node<Ipc>,
    start: &Start,
) -> anyhow::Result<u64> {
    let pid = world.pid() as i32;
    let until = Instant::now() + start.connect_timeout;
    let mut info_sub = None;
    loop {
        if let Some(s) = world.poll() {
            if s.code() == Some(2) {
                return Err(RunInUse {
                    run: run.to_string(),
                    pid: None,
                }
                .into());
            }
            anyhow::bail!(
                "the world-server exited with {s} while setting up; see its message above"
            );
        }
        if info_sub.is_none() {
            if let Ok(info) = ipc::info_service(node, run, 0, Side::Open) {
                if ipc::publisher_pids(node, &info).contains(&pid) {
                    info_sub = Some(
                        info.subscriber_builder()
                            .history_request(1)
                            .create()
                            .map_err(|e| anyhow::anyhow!("subscribing to {}: {e:?}", run.info()))?,
                    );
                }
            }
        }
        // The world publishes its run information once, with history, before it waits for
        // anyone; it reaches this subscriber once the world updates its connections.
        if let Some(sub) = &info_sub {
            if let Ok(Some(sample)) = sub.receive() {
                return Ok(sample.payload().nonce);
            }
        }
        if start.stop.load(Ordering::Relaxed) {
            anyhow::bail!("stopped while the world-server was setting up");
        }
        if Instant::now() >= until {
            anyhow::bail!(
                "the world-server did not set up its services within {:?} (--connect-timeout)",
                start.connect_timeout
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

impl Launch {
    /// Starts the world-server with `config`, and when `start.trace` is given, a recorder
    /// (`swarm record`, this executable) writing to that file; the world then waits for the
    /// recorder before tick 0, so no tick is lost; then the robot-agent processes. `node` is
    /// the launcher's own, to watch the world with. Nothing is written outside the trace:
    /// the scenario goes to the world and the recorder on their command lines as one
    /// document (the agents read it from the world), and the world's summary comes back on
    /// its standard output.
    pub fn start_recorded(
        run: RunPrefix,
        config: &Config,
        start: &Start,
        node: &Node<Ipc>,
    ) -> anyhow::Result<Launch> {
        let trace = start.trace;
        let connect = format!("{}", start.connect_timeout.as_secs_f64());
        let world_bin = find_binary("world-server")?;
        let agent_cmd = match &start.agent_cmd {
            Some(c) => c.clone(),
            None => AgentCmd {
                program: find_binary("robot-agent")?,
                args: Vec::new(),
                custom: false,
            },
        };
        // The world first, and nothing else until it owns the run prefix: a recorder or an
        // agent started beside a world that lost the prefix to a live run would join that
        // run.
        let mut world_args = vec![
            "--run".into(),
            run.to_string(),
            "--json".into(),
            "--connect-timeout".into(),
            connect.clone(),
        ];
        world_args.extend(swarmlab_world_server::flags::document_args(config));
        world_args.extend(start.world_args.iter().cloned());
        if trace.is_some() {
            world_args.push("--expect-recorder".into());
        }
        let mut world = spawn_with(
            "world-server".into(),
            &world_bin,
            &world_args,
            false,
            Stdio::piped(),
        )?;
        let world_out = world.child_mut().stdout.take().map(|mut out| {
            std::thread::spawn(move || {
                let mut buf = Vec::new();
                let _ = out.read_to_end(&mut buf);
                buf
            })
        });
        let nonce = wait_until_owned(&mut world, &run, node, start)?;
        let swarm_bin = match trace {
            Some(_) => {
                let exe = std::env::current_exe().context("locating the swarm executable")?;
                if exe.file_name().is_some_and(|n| n == "swarm") {
                    exe
                } else {
                    find_binary("swarm")?
                }
            }
            None => PathBuf::new(),
        };
        let mut launch = Launch {
            run,
            world,
            agents: Vec::new(),
            recorder: None,
            agent_cmd,
            swarm_bin,
            robots: config.robots,
            blocks: config.agents,
            scenario_toml: config.to_toml(),
            connect,
            nonce,
            world_out,
            agent_args: start.agent_args.to_vec(),
            scene: start.scene,
        };
        if let Some(path) = trace {
            launch.recorder = Some(launch.spawn_recorder(path, false)?);
        }
        for k in 0..config.agents as usize {
            if start.stop.load(Ordering::Relaxed) {
                anyhow::bail!("stopped while the agents were starting");
            }
            if start.external.contains(&(k as u32)) {
                launch.agents.push(None);
                continue;
            }
            let agent = launch.spawn_agent(k)?;
            launch.agents.push(Some(agent));
        }
        Ok(launch)
    }

    /// Starts a recorder writing to `out` (created empty by the caller); `resume`: attached
    /// to the run going on, from its current tick (a continuation after a recorder died).
    fn spawn_recorder(&self, out: &Path, resume: bool) -> anyhow::Result<Proc> {
        let mut args: Vec<String> = vec![
            "record".into(),
            "--run".into(),
            self.run.to_string(),
            "--out".into(),
            out.display().to_string(),
            "--scenario-toml".into(),
            self.scenario_toml.clone(),
            "--claimed".into(),
            "--quiet".into(),
            "--connect-timeout".into(),
            self.connect.clone(),
            "--run-nonce".into(),
            format!("{:x}", self.nonce),
        ];
        if resume {
            args.push("--resume".into());
        }
        if self.scene {
            args.push("--scene".into());
        }
        spawn("recorder".into(), &self.swarm_bin, &args, true)
    }

    /// Starts a new recorder, after the last one died, that writes a continuation of the
    /// trace to `out` (created empty by the caller) from the world's current tick.
    pub fn restart_recorder(&mut self, out: &Path) -> anyhow::Result<()> {
        if let Some(old) = self.recorder.as_mut() {
            old.kill();
        }
        self.recorder = Some(self.spawn_recorder(out, true)?);
        Ok(())
    }

    fn spawn_agent(&self, k: usize) -> anyhow::Result<Proc> {
        let block = swarmlab_protocol::layout::block(self.robots, self.blocks, k as u32);
        let robots = format!("{}-{}", block.start, block.end - 1);
        let contract = AgentCmd::contract(&self.run, k, &robots, &self.connect);
        let cmd = &self.agent_cmd;
        let mut c = Command::new(&cmd.program);
        c.args(&cmd.args)
            .args(&contract.args)
            .args(&self.agent_args)
            .envs(contract.env)
            .stdin(Stdio::null());
        if cmd.custom {
            // What a user's controller prints goes to stderr: stdout is the run's summary
            // (`swarm run --json`).
            if let Ok(err) = std::io::stderr().as_fd().try_clone_to_owned() {
                c.stdout(Stdio::from(err));
            }
        }
        let role = if cmd.custom {
            format!("agent {k} ({})", cmd.program.display())
        } else {
            format!("robot-agent {k}")
        };
        Proc::spawn(role, c, Options::default())
            .with_context(|| format!("starting the agent of block {k}: {}", cmd.program.display()))
    }

    /// Starts agent `k` again (after it was killed or crashed); it resumes its robots.
    /// A block left to an external agent is not started here.
    pub fn respawn_agent(&mut self, k: usize) -> anyhow::Result<()> {
        if let Some(old) = self.agents[k].as_mut() {
            old.kill();
            self.agents[k] = Some(self.spawn_agent(k)?);
        }
        Ok(())
    }

    /// The agents the launcher started (not the external ones).
    fn own_agents(&mut self) -> impl Iterator<Item = &mut Proc> {
        self.agents.iter_mut().flatten()
    }

    /// What the world-server printed on its standard output (its summary as JSON, or
    /// nothing when it stopped before it had one), once it has exited; `None` when already
    /// taken.
    pub fn world_output(&mut self) -> Option<String> {
        let out = self.world_out.take()?.join().unwrap_or_default();
        Some(String::from_utf8_lossy(&out).into_owned())
    }

    /// Signals every process still running, waits up to `grace`, then kills the rest.
    pub fn stop_all(&mut self, sig: i32, grace: Duration) {
        self.world.signal(sig);
        for p in self.own_agents() {
            p.signal(sig);
        }
        let until = Instant::now() + grace;
        while Instant::now() < until {
            let world = self.world.poll().is_none() as usize;
            let agents: usize = self.own_agents().map(|p| p.poll().is_none() as usize).sum();
            let running = world + agents;
            if running == 0 {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.world.kill();
        for p in self.own_agents() {
            p.kill();
        }
    }

    /// Waits for the recorder to finish its file and exit (after the world ended), up to
    /// `grace`, then stops it (SIGTERM: it still finishes the file) and, 5 s later, kills it.
    /// Returns its exit status, `None` when there is no recorder.
    pub fn wait_recorder(&mut self, grace: Duration) -> Option<ExitStatus> {
        let rec = self.recorder.as_mut()?;
        if let Some(s) = rec.wait_timeout(grace) {
            return Some(s);
        }
        rec.signal(libc::SIGTERM);
        if let Some(s) = rec.wait_timeout(Duration::from_secs(5)) {
            return Some(s);
        }
        rec.kill()
    }

    /// Waits for every agent to exit on its own (after the world finished), up to `grace`.
    pub fn wait_agents(&mut self, grace: Duration) -> bool {
        let until = Instant::now() + grace;
        loop {
            if self.own_agents().all(|p| p.poll().is_some()) {
                return true;
            }
            if Instant::now() >= until {
                return false;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// The launcher's agents, as the supervisor drives them.
impl crate::supervise::Agents for Launch {
    fn count(&self) -> usize {
        self.agents.len()
    }
    // An external block reads as neither running nor failed: never a chaos victim, never
    // restarted (its process is the user's).
    fn running(&mut self, k: usize) -> bool {
        self.agents[k].as_mut().is_some_and(|p| p.poll().is_none())
    }
    fn failed(&mut self, k: usize) -> bool {
        self.agents[k]
            .as_mut()
            .is_some_and(|p| p.poll().is_some_and(|s| !s.success()))
    }
    fn signal(&mut self, k: usize, signal: i32) {
        if let Some(p) = self.agents[k].as_mut() {
            p.signal(signal);
        }
    }
    fn respawn(&mut self, k: usize) -> anyhow::Result<()> {
        self.respawn_agent(k)
    }
}

impl Drop for Launch {
    fn drop(&mut self) {
        self.stop_all(libc::SIGTERM, Duration::from_secs(2));
        self.wait_recorder(Duration::from_secs(2));
    }
}
