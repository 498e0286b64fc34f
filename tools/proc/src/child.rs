//! [`Proc`]: one child process that dies with its parent and is reaped on drop, and
//! [`Children`], a set of them.

use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

/// Why starting or waiting for a process failed.
#[derive(Debug, thiserror::Error)]
pub enum ProcError {
    /// A system call failed.
    #[error("{what}: {source}")]
    Io {
        /// What was attempted.
        what: String,
        /// The error.
        source: std::io::Error,
    },
    /// The process did not exit in time and was killed.
    #[error("{role} did not finish within {timeout:?} (killed)")]
    Timeout {
        /// Its role.
        role: String,
        /// How long it was given.
        timeout: Duration,
    },
    /// A binary of the workspace is not where it should be.
    #[error("cannot find the {name} binary next to {}; build the workspace first (cargo build --release)", next_to.display())]
    NoBinary {
        /// The binary.
        name: String,
        /// The executable it was looked for beside.
        next_to: PathBuf,
    },
}

/// How a child is started.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// The signal it gets when its parent dies (`PR_SET_PDEATHSIG`).
    pub death_signal: i32,
    /// A process group of its own, so a Ctrl-C at the terminal does not reach it (a
    /// recorder must outlive the world to finish its trace).
    pub own_group: bool,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            death_signal: libc::SIGTERM,
            own_group: false,
        }
    }
}

impl Options {
    /// With `signal` as the parent-death signal.
    pub fn death_signal(mut self, signal: i32) -> Options {
        self.death_signal = signal;
        self
    }

    /// In a process group of its own.
    pub fn own_group(mut self, on: bool) -> Options {
        self.own_group = on;
        self
    }
}

/// One started process, with a role for messages. Dropping it kills (SIGKILL) and reaps it
/// if it is still running.
#[derive(Debug)]
pub struct Proc {
    role: String,
    child: Child,
    status: Option<ExitStatus>,
}

impl Proc {
    /// Starts `cmd` (standard input closed unless the caller set it) with `options`.
    pub fn spawn(
        role: impl Into<String>,
        mut cmd: Command,
        options: Options,
    ) -> Result<Proc, ProcError> {
        let role = role.into();
        let Options {
            death_signal,
            own_group,
        } = options;
        // SAFETY: the closure runs in the child between fork and exec and calls only
        // async-signal-safe functions (prctl, setpgid) that touch the child alone.
        unsafe {
            cmd.pre_exec(move || {
                libc::prctl(libc::PR_SET_PDEATHSIG, death_signal);
                if own_group {
                    libc::setpgid(0, 0);
                }
                Ok(())
            });
        }
        let child = cmd.spawn().map_err(|source| ProcError::Io {
            what: format!("starting {role} ({})", cmd.get_program().to_string_lossy()),
            source,
        })?;
        Ok(Proc {
            role,
            child,
            status: None,
        })
    }

    /// Its role, as given at the start.
    pub fn role(&self) -> &str {
        &self.role
    }

    /// Its pid.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The child, for its pipes.
    pub fn child_mut(&mut self) -> &mut Child {
        &mut self.child
    }

    /// Reaps the process if it has exited; returns its status.
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            if let Ok(Some(s)) = self.child.try_wait() {
                self.status = Some(s);
            }
        }
        self.status
    }

    /// Whether it is still running.
    pub fn running(&mut self) -> bool {
        self.poll().is_none()
    }

    /// Sends `sig` if it is still running.
    pub fn signal(&mut self, sig: i32) {
        if self.running() {
            // SAFETY: kill(2) on the pid of our own child, not yet reaped (so not reused).
            unsafe {
                libc::kill(self.child.id() as i32, sig);
            }
        }
    }

    /// Waits up to `timeout` for it to exit; its status, or `None` if it still runs.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(s) = self.poll() {
                return Some(s);
            }
            if Instant::now() >= until {
                return None;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Kills it (SIGKILL) if it still runs, and reaps it.
    pub fn kill(&mut self) -> Option<ExitStatus> {
        if self.running() {
            let _ = self.child.kill();
            self.status = self.child.wait().ok();
        }
        self.status
    }

    /// Waits for it until `timeout`, then kills it. Returns its output if its stdout and
    /// stderr were piped, with the exit status. The pipes are read on threads, so a chatty
    /// child never blocks on a full pipe.
    pub fn wait_output(&mut self, timeout: Duration) -> Result<Output, ProcError> {
        let out = self.child.stdout.take().map(read_all);
        let err = self.child.stderr.take().map(read_all);
        let status = self.wait_timeout(timeout);
        if status.is_none() {
            self.kill();
        }
        let stdout = out
            .map(|h| h.join().unwrap_or_default())
            .unwrap_or_default();
        let stderr = err
            .map(|h| h.join().unwrap_or_default())
            .unwrap_or_default();
        match status {
            Some(status) => Ok(Output {
                status,
                stdout,
                stderr,
            }),
            None => Err(ProcError::Timeout {
                role: self.role.clone(),
                timeout,
            }),
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

fn read_all(mut r: impl std::io::Read + Send + 'static) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = r.read_to_end(&mut v);
        v
    })
}

/// Processes one task started; on drop, every one still running is killed and every one
/// reaped.
#[derive(Debug, Default)]
pub struct Children {
    list: Vec<Proc>,
}

impl Children {
    /// Starts `cmd` with standard input closed and SIGKILL as its parent-death signal;
    /// returns its index.
    pub fn spawn(&mut self, role: &str, mut cmd: Command) -> Result<usize, ProcError> {
        cmd.stdin(Stdio::null());
        let p = Proc::spawn(role, cmd, Options::default().death_signal(libc::SIGKILL))?;
        self.list.push(p);
        Ok(self.list.len() - 1)
    }

    /// Child `i`.
    pub fn get(&mut self, i: usize) -> &mut Proc {
        &mut self.list[i]
    }

    /// Pids of every child started.
    pub fn pids(&self) -> Vec<u32> {
        self.list.iter().map(Proc::pid).collect()
    }

    /// Waits for every child until `timeout`, killing those still running then; each role
    /// with its status (`None`: killed).
    pub fn wait_all(&mut self, timeout: Duration) -> Vec<(String, Option<ExitStatus>)> {
        let until = Instant::now() + timeout;
        self.list
            .iter_mut()
            .map(|p| {
                let status = p.wait_timeout(until.saturating_duration_since(Instant::now()));
                if status.is_none() {
                    p.kill();
                }
                (p.role.clone(), status)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procfs::alive;

    fn sleeper() -> Command {
        let mut c = Command::new("sleep");
        c.arg("30");
        c
    }

    #[test]
    fn a_dropped_proc_is_killed_and_reaped() {
        let p = Proc::spawn("sleeper", sleeper(), Options::default()).unwrap();
        let pid = p.pid();
        assert!(alive(pid));
        drop(p);
        assert!(!alive(pid), "killed and reaped, not a zombie");
    }

    #[test]
    fn a_proc_past_its_time_is_killed_and_the_error_names_it() {
        let mut c = sleeper();
        c.stdout(Stdio::piped());
        let mut p = Proc::spawn("sleeper", c, Options::default()).unwrap();
        let err = p.wait_output(Duration::from_millis(50)).unwrap_err();
        assert!(err.to_string().contains("sleeper"), "{err}");
        assert!(!p.running());
    }

    #[test]
    fn children_are_all_reaped_on_drop() {
        let mut kids = Children::default();
        for _ in 0..3 {
            kids.spawn("sleeper", sleeper()).unwrap();
        }
        let pids = kids.pids();
        drop(kids);
        assert!(pids.iter().all(|&p| !alive(p)));
    }
}
