//! The launcher: starts a run's world-server and robot-agent processes (binaries found next
//! to this executable), watches them, and on drop stops and reaps every one still running,
//! so no run leaks a process.

use anyhow::{bail, Context};
use services::names::RunPrefix;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Finds a sibling binary: next to the current executable, or one level up (when the
/// current executable is a test harness in `target/<profile>/deps`).
pub fn find_binary(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the current executable")?;
    let dir = exe
        .parent()
        .context("the current executable has no folder")?;
    for candidate in [dir.join(name), dir.join("..").join(name)] {
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    bail!(
        "cannot find the {name} binary next to {}; build the workspace first (cargo build --release)",
        exe.display()
    )
}

/// One started process, with a role for messages.
pub struct Proc {
    /// `world-server` or `robot-agent k`.
    pub role: String,
    /// The child.
    pub child: Child,
    /// Its exit status, once reaped.
    pub status: Option<ExitStatus>,
}

impl Proc {
    /// Reaps the process if it has exited; returns its status.
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            if let Ok(Some(s)) = self.child.try_wait() {
                self.status = Some(s);
            }
        }
        self.status
    }

    /// Sends a signal if still running.
    pub fn signal(&mut self, sig: i32) {
        if self.poll().is_none() {
            // SAFETY: kill(2) on our own child's pid.
            unsafe {
                libc::kill(self.child.id() as i32, sig);
            }
        }
    }
}

/// The processes of one run.
pub struct Launch {
    /// The run prefix they share.
    pub run: RunPrefix,
    /// The world-server.
    pub world: Proc,
    /// The agents, by block.
    pub agents: Vec<Proc>,
    /// The recorder (`swarm record`), when the run is recorded.
    pub recorder: Option<Proc>,
    agent_bin: PathBuf,
    scratch: PathBuf,
}

/// Starts a child that dies with its parent (PR_SET_PDEATHSIG), so a killed launcher never
/// leaves orphans behind.
fn spawn(role: String, program: &Path, args: &[String]) -> anyhow::Result<Proc> {
    spawn_with(role, program, args, false)
}

/// [`spawn`], optionally in a process group of its own, so a Ctrl-C at the terminal does not
/// reach it (the recorder: it must outlive the world to finish the trace).
fn spawn_with(
    role: String,
    program: &Path,
    args: &[String],
    own_group: bool,
) -> anyhow::Result<Proc> {
    let mut cmd = Command::new(program);
    cmd.args(args).stdin(Stdio::null());
    // SAFETY: prctl and setpgid are async-signal-safe and touch only the child.
    unsafe {
        cmd.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            if own_group {
                libc::setpgid(0, 0);
            }
            Ok(())
        });
    }
    let child = cmd
        .spawn()
        .with_context(|| format!("starting {role} ({})", program.display()))?;
    Ok(Proc {
        role,
        child,
        status: None,
    })
}

impl Launch {
    /// Starts the world-server with `config` and `agents` robot-agent processes.
    pub fn start(run: RunPrefix, config: &services::Config) -> anyhow::Result<Launch> {
        Launch::start_recorded(run, config, None)
    }

    /// [`Launch::start`], and when `trace` is given, first a recorder (`swarm record`, this
    /// executable) writing to that file (created empty by the caller); the world then waits
    /// for the recorder before tick 0, so no tick is lost.
    pub fn start_recorded(
        run: RunPrefix,
        config: &services::Config,
        trace: Option<&Path>,
    ) -> anyhow::Result<Launch> {
        let world_bin = find_binary("world-server")?;
        let agent_bin = find_binary("robot-agent")?;
        let scratch = std::env::temp_dir().join(format!("swarmlab-{run}"));
        std::fs::create_dir_all(&scratch)
            .with_context(|| format!("creating {}", scratch.display()))?;
        let config_path = scratch.join("scenario.toml");
        std::fs::write(&config_path, config.to_toml())
            .with_context(|| format!("writing {}", config_path.display()))?;
        let recorder = match trace {
            Some(path) => {
                let exe = std::env::current_exe().context("locating the swarm executable")?;
                let swarm = if exe.file_name().is_some_and(|n| n == "swarm") {
                    exe
                } else {
                    find_binary("swarm")?
                };
                Some(spawn_with(
                    "recorder".into(),
                    &swarm,
                    &[
                        "record".into(),
                        "--run".into(),
                        run.to_string(),
                        "--out".into(),
                        path.display().to_string(),
                        "--scenario".into(),
                        config_path.display().to_string(),
                        "--claimed".into(),
                        "--quiet".into(),
                    ],
                    true,
                )?)
            }
            None => None,
        };
        let mut world_args = vec![
            "--run".into(),
            run.to_string(),
            "--config".into(),
            config_path.display().to_string(),
            "--summary-out".into(),
            scratch.join("summary.json").display().to_string(),
        ];
        if recorder.is_some() {
            world_args.push("--expect-recorder".into());
        }
        let world = spawn("world-server".into(), &world_bin, &world_args)?;
        let mut launch = Launch {
            run,
            world,
            agents: Vec::new(),
            recorder,
            agent_bin,
            scratch,
        };
        for k in 0..config.agents as usize {
            let agent = launch.spawn_agent(k)?;
            launch.agents.push(agent);
        }
        Ok(launch)
    }

    fn spawn_agent(&self, k: usize) -> anyhow::Result<Proc> {
        spawn(
            format!("robot-agent {k}"),
            &self.agent_bin,
            &[
                "--run".into(),
                self.run.to_string(),
                "--agent".into(),
                k.to_string(),
            ],
        )
    }

    /// Starts agent `k` again (after it was killed or crashed); it resumes its robots.
    pub fn respawn_agent(&mut self, k: usize) -> anyhow::Result<()> {
        let old = &mut self.agents[k];
        if old.poll().is_none() {
            old.signal(libc::SIGKILL);
            let _ = old.child.wait();
        }
        self.agents[k] = self.spawn_agent(k)?;
        Ok(())
    }

    /// Where the world-server writes its summary.
    pub fn summary_path(&self) -> PathBuf {
        self.scratch.join("summary.json")
    }

    /// Signals every process still running, waits up to `grace`, then kills the rest.
    pub fn stop_all(&mut self, sig: i32, grace: Duration) {
        for p in std::iter::once(&mut self.world).chain(self.agents.iter_mut()) {
            p.signal(sig);
        }
        let until = Instant::now() + grace;
        while Instant::now() < until {
            let running = std::iter::once(&mut self.world)
                .chain(self.agents.iter_mut())
                .filter_map(|p| if p.poll().is_none() { Some(()) } else { None })
                .count();
            if running == 0 {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        for p in std::iter::once(&mut self.world).chain(self.agents.iter_mut()) {
            if p.poll().is_none() {
                let _ = p.child.kill();
                p.status = p.child.wait().ok();
            }
        }
    }

    /// Waits for the recorder to finish its file and exit (after the world ended), up to
    /// `grace`, then stops it (SIGTERM: it still finishes the file) and, 5 s later, kills it.
    /// Returns its exit status, `None` when there is no recorder.
    pub fn wait_recorder(&mut self, grace: Duration) -> Option<ExitStatus> {
        let rec = self.recorder.as_mut()?;
        let wait = |rec: &mut Proc, d: Duration| {
            let until = Instant::now() + d;
            while rec.poll().is_none() && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(10));
            }
            rec.poll()
        };
        if let Some(s) = wait(rec, grace) {
            return Some(s);
        }
        rec.signal(libc::SIGTERM);
        if let Some(s) = wait(rec, Duration::from_secs(5)) {
            return Some(s);
        }
        let _ = rec.child.kill();
        rec.status = rec.child.wait().ok();
        rec.status
    }

    /// Waits for every agent to exit on its own (after the world finished), up to `grace`.
    pub fn wait_agents(&mut self, grace: Duration) -> bool {
        let until = Instant::now() + grace;
        loop {
            if self.agents.iter_mut().all(|p| p.poll().is_some()) {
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
    fn running(&mut self, k: usize) -> bool {
        self.agents[k].poll().is_none()
    }
    fn failed(&mut self, k: usize) -> bool {
        self.agents[k].poll().is_some_and(|s| !s.success())
    }
    fn signal(&mut self, k: usize, signal: i32) {
        self.agents[k].signal(signal);
    }
    fn respawn(&mut self, k: usize) -> anyhow::Result<()> {
        self.respawn_agent(k)
    }
}

impl Drop for Launch {
    fn drop(&mut self) {
        self.stop_all(libc::SIGTERM, Duration::from_secs(2));
        self.wait_recorder(Duration::from_secs(2));
        let _ = std::fs::remove_dir_all(&self.scratch);
    }
}
