//! The multi-process test harness: builds the real binaries once, starts them under a unique
//! run prefix, and kills and reaps every process it started on `Drop`, so no test leaks a
//! process or blocks the next one.

use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Paths of the project's binaries, as built for this test run.
#[derive(Debug, Clone)]
pub struct Bins {
    /// `swarm`.
    pub swarm: PathBuf,
    /// `world-server`.
    pub world: PathBuf,
    /// `robot-agent`.
    pub agent: PathBuf,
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
            "world-server",
            "-p",
            "robot-agent",
            "-p",
            "swarm-tools",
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
        }
    })
}

/// A fresh run prefix for one test.
pub fn prefix(test: &str) -> String {
    services::names::RunPrefix::unique(&format!("t-{test}")).to_string()
}

/// Processes one test started; all killed and reaped on drop.
#[derive(Default)]
pub struct Procs {
    /// Children still to be reaped (`None` once [`Procs::wait`] collected one).
    children: Vec<Option<Child>>,
    pids: Vec<u32>,
}

impl Procs {
    /// Starts `cmd` with piped output and keeps it for clean-up. Returns its index.
    pub fn spawn(&mut self, mut cmd: Command) -> usize {
        cmd.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let child = cmd.spawn().expect("spawning a test process");
        self.pids.push(child.id());
        self.children.push(Some(child));
        self.children.len() - 1
    }

    /// Pids of every process started.
    pub fn pids(&self) -> Vec<u32> {
        self.pids.clone()
    }

    /// Waits for process `i` to exit, up to `timeout`; returns its output. Panics (after
    /// clean-up in drop) on time-out.
    pub fn wait(&mut self, i: usize, timeout: Duration) -> Output {
        let until = Instant::now() + timeout;
        let child = self.children[i]
            .as_mut()
            .expect("each process is waited for once");
        loop {
            match child.try_wait().expect("try_wait") {
                Some(_) => break,
                None if Instant::now() >= until => {
                    panic!("process {i} still running after {timeout:?}")
                }
                None => std::thread::sleep(Duration::from_millis(20)),
            }
        }
        let child = self.children[i].take().expect("present");
        child.wait_with_output().expect("collecting output")
    }

    /// Sends `sig` to process `i`.
    pub fn signal(&self, i: usize, sig: i32) {
        if self.children[i].is_some() {
            // SAFETY: kill(2) on a child we started and have not reaped.
            unsafe {
                libc::kill(self.pids[i] as i32, sig);
            }
        }
    }
}

impl Drop for Procs {
    fn drop(&mut self) {
        for c in self.children.iter_mut().flatten() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Whether a process with this pid exists and is not a zombie.
pub fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .is_some_and(|rest| rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// Pids of the processes whose parent is `pid`.
pub fn children_of(pid: u32) -> Vec<u32> {
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    dir.filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|p| {
            std::fs::read_to_string(format!("/proc/{p}/stat"))
                .ok()
                .and_then(|s| {
                    let rest = s.rsplit(')').next()?.to_string();
                    rest.split_whitespace().nth(1)?.parse::<u32>().ok()
                })
                == Some(pid)
        })
        .collect()
}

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
