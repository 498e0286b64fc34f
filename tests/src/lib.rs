//! The multi-process test harness: builds the real binaries once, gives each test a
//! [`Setup`] (a unique run prefix, a private scratch folder, starters for `swarm`,
//! `world-server` and `robot-agent`, and a readiness wait on the world's status), and kills
//! and reaps every process it started on `Drop`, so no test leaks a process or blocks the
//! next one.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use swarmlab_proc::{Options, Proc};

/// Paths of the project's binaries, as built for this test run.
#[derive(Debug, Clone)]
pub struct Bins {
    /// `swarm`.
    pub swarm: PathBuf,
    /// `world-server`.
    pub world: PathBuf,
    /// `robot-agent`.
    pub agent: PathBuf,
    /// `my_agent`, the example agent binary of one's own (`robot-agent/examples/my_agent.rs`).
    pub my_agent: PathBuf,
}

/// Builds the binaries (a no-op when they are up to date) with the profile of this test
/// run, once per test process, and returns their paths.
pub fn bins() -> &'static Bins {
    static BINS: OnceLock<Bins> = OnceLock::new();
    BINS.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        // target/<profile>/deps/<test> -> target/<profile>
        let profile_dir = exe
            .parent()
            .and_then(|p| p.parent())
            .expect("target/<profile>/deps layout")
            .to_path_buf();
        let target_dir = profile_dir.parent().expect("target dir").to_path_buf();
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.args([
            "build",
            "--bins",
            "-p",
            "swarmlab-world-server",
            "-p",
            "swarmlab-robot-agent",
            "-p",
            "swarmlab-cli",
            "--example",
            "my_agent",
        ])
        .arg("--target-dir")
        .arg(&target_dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"));
        if release {
            cmd.arg("--release");
        }
        let status = cmd.status().expect("running cargo build for the binaries");
        assert!(status.success(), "building the binaries failed");
        Bins {
            swarm: profile_dir.join("swarm"),
            world: profile_dir.join("world-server"),
            agent: profile_dir.join("robot-agent"),
            my_agent: profile_dir.join("examples").join("my_agent"),
        }
    })
}

/// A fresh run prefix for one test.
pub fn prefix(test: &str) -> String {
    swarmlab_protocol::names::RunPrefix::unique(&format!("t-{test}")).to_string()
}

/// One test's world: a unique run prefix, a private scratch folder (removed on drop) and the
/// processes it started (killed and reaped on drop, before the folder goes), so a failed
/// assert leaves nothing running and nothing behind.
pub struct Setup {
    /// The run prefix of the test's run.
    pub prefix: String,
    /// The test's scratch folder.
    pub dir: PathBuf,
    /// The processes it started.
    pub procs: Procs,
}

/// A fresh [`Setup`] for the test `name`.
pub fn setup(name: &str) -> Setup {
    let prefix = prefix(name);
    let dir = std::env::temp_dir().join(format!("swarmlab-test-{prefix}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("creating the test's scratch folder");
    Setup {
        prefix,
        dir,
        procs: Procs::default(),
    }
}

impl Setup {
    /// `swarm`, to run in the scratch folder.
    pub fn swarm(&self) -> Command {
        let mut c = Command::new(&bins().swarm);
        c.current_dir(&self.dir);
        c
    }

    /// `swarm`, to run in the scratch folder with its limit of open file descriptors set to
    /// `soft` and `hard` (`RLIMIT_NOFILE`, as `ulimit -Sn` / `-Hn` would), for tests of what
    /// a run needs.
    pub fn swarm_with_fd_limit(&self, soft: u64, hard: u64) -> Command {
        use std::os::unix::process::CommandExt;
        let mut c = self.swarm();
        // SAFETY: setrlimit is async-signal-safe, and only it runs between fork and exec.
        unsafe {
            c.pre_exec(move || {
                let r = libc::rlimit {
                    rlim_cur: soft as libc::rlim_t,
                    rlim_max: hard as libc::rlim_t,
                };
                if libc::setrlimit(libc::RLIMIT_NOFILE, &r) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        c
    }

    /// `swarm run --run-prefix <prefix>`, to run in the scratch folder; the caller adds the
    /// run's flags.
    pub fn swarm_run(&self) -> Command {
        let mut c = self.swarm();
        c.args(["run", "--run-prefix", &self.prefix]);
        c
    }

    /// `world-server --run <prefix>`.
    pub fn world(&self) -> Command {
        let mut c = Command::new(&bins().world);
        c.args(["--run", &self.prefix]).current_dir(&self.dir);
        c
    }

    /// `robot-agent --run <prefix> --agent k`.
    pub fn agent(&self, k: u32) -> Command {
        let mut c = Command::new(&bins().agent);
        c.args(["--run", &self.prefix, "--agent", &k.to_string()])
            .current_dir(&self.dir);
        c
    }

    /// `my_agent --run <prefix> --agent k`: the example agent binary of one's own.
    pub fn my_agent(&self, k: u32) -> Command {
        let mut c = Command::new(&bins().my_agent);
        c.args(["--run", &self.prefix, "--agent", &k.to_string()])
            .current_dir(&self.dir);
        c
    }

    /// `robot-agent --run <prefix> --robots <range>`: an agent that names its robots
    /// instead of its block.
    pub fn agent_for(&self, robots: &str) -> Command {
        let mut c = Command::new(&bins().agent);
        c.args(["--run", &self.prefix, "--robots", robots])
            .current_dir(&self.dir);
        c
    }

    /// Starts `cmd` (piped output) as one of the test's processes; its index.
    pub fn spawn(&mut self, cmd: Command) -> usize {
        self.procs.spawn(cmd)
    }

    /// Runs `cmd` to its end as one of the test's processes (killed on time-out, and on a
    /// failed assert of the caller) and returns its output.
    pub fn output(&mut self, cmd: Command, timeout: Duration) -> Output {
        let i = self.procs.spawn(cmd);
        self.procs.wait(i, timeout)
    }

    /// Waits until the world of the test's run reports a tick of at least `tick` on its
    /// status service (so a process is known to be running its lockstep), up to `timeout`.
    pub fn wait_for_tick(&self, tick: u64, timeout: Duration) -> bool {
        wait_for_tick(&self.prefix, tick, timeout)
    }

    /// Waits until an agent has claimed block `k` of the test's run (it holds the block's one
    /// command publisher), up to `timeout`; whether one did.
    pub fn wait_for_agent(&self, k: u32, timeout: Duration) -> bool {
        use iceoryx2::service::port_factory::PortFactory;
        use swarmlab_ipc::{self as ipc, Side};
        use swarmlab_protocol::names::RunPrefix;
        let Ok(run) = RunPrefix::new(&self.prefix) else {
            return false;
        };
        let Ok(node) = ipc::node(&run.node("test-probe")) else {
            return false;
        };
        let until = Instant::now() + timeout;
        while Instant::now() < until {
            if let Ok(service) = ipc::command_service(&node, &run, k, Side::Open) {
                if service.dynamic_config().number_of_publishers() > 0 {
                    return true;
                }
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    }

    /// The pid of the test's process `i`.
    pub fn pid(&self, i: usize) -> u32 {
        self.procs.pids()[i]
    }

    /// Sends `sig` to the test's process `i`.
    pub fn signal(&mut self, i: usize, sig: i32) {
        self.procs.signal(i, sig);
    }

    /// Waits for the test's process `i` to exit, up to `timeout`; its output.
    pub fn wait(&mut self, i: usize, timeout: Duration) -> Output {
        self.procs.wait(i, timeout)
    }

    /// A path for a file in the test's scratch folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

impl Drop for Setup {
    fn drop(&mut self) {
        self.procs.kill_all();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Waits until the world of run `prefix` reports a tick of at least `tick` on its status
/// service, up to `timeout`; whether it did.
pub fn wait_for_tick(prefix: &str, tick: u64, timeout: Duration) -> bool {
    wait_for_status(prefix, timeout, |s| s.tick >= tick)
}

/// The tick the world of run `prefix` last published on its status service, if a world of
/// that prefix is up.
pub fn world_tick(prefix: &str) -> Option<u64> {
    world_status(prefix).map(|s| s.tick)
}

/// Waits until the world of run `prefix` says `n` agent blocks are connected and alive, up
/// to `timeout`; whether it did.
pub fn wait_for_agents_online(prefix: &str, n: u32, timeout: Duration) -> bool {
    wait_for_status(prefix, timeout, |s| s.agents_online == n)
}

/// Waits until a status the world of run `prefix` publishes satisfies `done`, up to
/// `timeout`; whether one did.
fn wait_for_status(
    prefix: &str,
    timeout: Duration,
    done: impl Fn(&swarmlab_protocol::WorldStatus) -> bool,
) -> bool {
    let until = Instant::now() + timeout;
    while Instant::now() < until {
        if world_status(prefix).is_some_and(|s| done(&s)) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// The status the world of run `prefix` last published, if a world of that prefix is up.
pub fn world_status(prefix: &str) -> Option<swarmlab_protocol::WorldStatus> {
    use swarmlab_ipc::{self as ipc, Side};
    use swarmlab_protocol::names::RunPrefix;
    let run = RunPrefix::new(prefix).ok()?;
    let node = ipc::node(&run.node("test-probe")).ok()?;
    let sub = ipc::status_service(&node, &run, Side::Open)
        .ok()?
        .subscriber_builder()
        .history_request(1)
        .create()
        .ok()?;
    let until = Instant::now() + Duration::from_millis(300);
    let mut last = None;
    while Instant::now() < until {
        while let Ok(Some(s)) = sub.receive() {
            last = Some(*s.payload());
        }
        if last.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    last
}

/// Processes one test started; all killed and reaped on drop.
#[derive(Default)]
pub struct Procs {
    /// Children still to be reaped (`None` once [`Procs::wait`] collected one).
    children: Vec<Option<Proc>>,
    pids: Vec<u32>,
}

impl Procs {
    /// Starts `cmd` with piped output and keeps it for clean-up. Returns its index.
    pub fn spawn(&mut self, mut cmd: Command) -> usize {
        cmd.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let role = format!("{:?}", cmd.get_program());
        let p = Proc::spawn(role, cmd, Options::default().death_signal(libc::SIGKILL))
            .expect("spawning a test process");
        self.pids.push(p.pid());
        self.children.push(Some(p));
        self.children.len() - 1
    }

    /// Pids of every process started.
    pub fn pids(&self) -> Vec<u32> {
        self.pids.clone()
    }

    /// Waits for process `i` to exit, up to `timeout`; returns its output. Panics (after
    /// clean-up in drop) on time-out.
    pub fn wait(&mut self, i: usize, timeout: Duration) -> Output {
        let mut p = self.children[i]
            .take()
            .expect("each process is waited for once");
        p.wait_output(timeout)
            .unwrap_or_else(|e| panic!("process {i}: {e}"))
    }

    /// Sends `sig` to process `i`.
    pub fn signal(&mut self, i: usize, sig: i32) {
        if let Some(p) = self.children[i].as_mut() {
            p.signal(sig);
        }
    }

    /// Kills and reaps every process still running.
    pub fn kill_all(&mut self) {
        for p in self.children.iter_mut().flatten() {
            p.kill();
        }
    }
}

/// Whether a process with this pid exists and is not a zombie.
pub use swarmlab_proc::procfs::alive;
/// Pids of the processes whose parent is `pid`.
pub use swarmlab_proc::procfs::children_of;

/// Parses the one JSON object `swarm run --json` prints.
pub fn json(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "not one JSON object ({e}): stdout {text:?}, stderr {:?}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// A finished process's standard error, as text (for assertion messages).
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}
