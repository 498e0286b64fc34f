//! The benchmark's child processes and what `/proc` says about them: every child is started
//! with `PR_SET_PDEATHSIG` (it dies with the benchmark) and killed and reaped when its
//! [`Children`] set is dropped, on every exit path; peak resident memory (`VmHWM`) and CPU
//! time (`utime + stime`) are read from `/proc/<pid>`.

use anyhow::{bail, Context};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

/// Processes one measurement started; on drop, every one still running is killed
/// (SIGKILL) and every one reaped.
#[derive(Default)]
pub struct Children {
    list: Vec<(String, Child)>,
}

/// Adds the death signal so no child outlives the benchmark, even after a SIGKILL.
pub fn die_with_parent(cmd: &mut Command) -> &mut Command {
    // SAFETY: prctl is async-signal-safe and only touches the child.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            Ok(())
        })
    }
}

impl Children {
    /// Starts `cmd` (stdin closed); returns its pid.
    pub fn spawn(&mut self, role: &str, mut cmd: Command) -> anyhow::Result<u32> {
        cmd.stdin(Stdio::null());
        die_with_parent(&mut cmd);
        let child = cmd.spawn().with_context(|| format!("starting {role}"))?;
        let pid = child.id();
        self.list.push((role.to_string(), child));
        Ok(pid)
    }

    /// Waits for child `i` until `timeout`, then kills it. Returns its output if its stdout
    /// and stderr were piped, with the exit status.
    pub fn wait_output(&mut self, i: usize, timeout: Duration) -> anyhow::Result<Output> {
        let until = Instant::now() + timeout;
        let (role, child) = &mut self.list[i];
        // Read the pipes on threads, so a chatty child never blocks on a full pipe.
        let out = child.stdout.take().map(read_all);
        let err = child.stderr.take().map(read_all);
        let status = loop {
            if let Some(s) = child.try_wait()? {
                break s;
            }
            if Instant::now() >= until {
                let _ = child.kill();
                let s = child.wait()?;
                bail!("{role} did not finish within {timeout:?} (killed: {s})");
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let stdout = out
            .map(|h| h.join().unwrap_or_default())
            .unwrap_or_default();
        let stderr = err
            .map(|h| h.join().unwrap_or_default())
            .unwrap_or_default();
        Ok(Output {
            status,
            stdout,
            stderr,
        })
    }

    /// Waits for every child until `timeout`; false if some had to be killed.
    pub fn wait_all(&mut self, timeout: Duration) -> Vec<(String, Option<ExitStatus>)> {
        let until = Instant::now() + timeout;
        let mut statuses = Vec::with_capacity(self.list.len());
        for (role, child) in self.list.iter_mut() {
            let status = loop {
                match child.try_wait() {
                    Ok(Some(s)) => break Some(s),
                    Ok(None) if Instant::now() < until => {
                        std::thread::sleep(Duration::from_millis(2))
                    }
                    _ => {
                        let _ = child.kill();
                        let _ = child.wait();
                        break None;
                    }
                }
            };
            statuses.push((role.clone(), status));
        }
        statuses
    }

    /// Sends `sig` to child `i` if it is still running.
    pub fn signal(&mut self, i: usize, sig: i32) {
        let (_, child) = &mut self.list[i];
        if let Ok(None) = child.try_wait() {
            // SAFETY: kill(2) on our own child's pid.
            unsafe {
                libc::kill(child.id() as i32, sig);
            }
        }
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        for (_, child) in self.list.iter_mut() {
            if let Ok(None) = child.try_wait() {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
    }
}

fn read_all(mut r: impl std::io::Read + Send + 'static) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = r.read_to_end(&mut v);
        v
    })
}

/// A `/proc/<pid>/status` field in kB, as bytes.
fn status_kb(pid: u32, field: &str) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line[field.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// Peak resident set (`VmHWM`) of a live process, bytes.
pub fn peak_rss(pid: u32) -> Option<u64> {
    status_kb(pid, "VmHWM:")
}

/// Shared memory of a live process: bytes of iceoryx2 segments mapped (`/dev/shm/iox2_*`,
/// preallocated address space) and resident (`RssShmem`, pages touched).
pub fn shm(pid: u32) -> Option<(u64, u64)> {
    let maps = std::fs::read_to_string(format!("/proc/{pid}/maps")).ok()?;
    let mapped = maps
        .lines()
        .filter(|l| l.contains("/dev/shm/iox2_"))
        .filter_map(|l| {
            let (a, b) = l.split_whitespace().next()?.split_once('-')?;
            let a = u64::from_str_radix(a, 16).ok()?;
            let b = u64::from_str_radix(b, 16).ok()?;
            Some(b.saturating_sub(a))
        })
        .sum();
    Some((mapped, status_kb(pid, "RssShmem:").unwrap_or(0)))
}

/// CPU time a live process has used so far (user + system), seconds.
pub fn cpu_seconds(pid: u32) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest = &text[text.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of stat; `rest` starts at field 3.
    let utime: u64 = f.get(11)?.parse().ok()?;
    let stime: u64 = f.get(12)?.parse().ok()?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    Some((utime + stime) as f64 / hz)
}

/// The command name of a live process.
pub fn comm(pid: u32) -> Option<String> {
    std::fs::read_to_string(format!("/proc/{pid}/comm"))
        .ok()
        .map(|s| s.trim().to_string())
}

/// Every live descendant of `root`, from the parent links of all processes.
pub fn descendants(root: u32) -> Vec<u32> {
    let mut parent: Vec<(u32, u32)> = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
                continue;
            };
            let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
                continue;
            };
            let Some(close) = stat.rfind(')') else {
                continue;
            };
            let ppid = stat[close + 2..]
                .split_whitespace()
                .nth(1)
                .and_then(|s| s.parse::<u32>().ok());
            if let Some(ppid) = ppid {
                parent.push((pid, ppid));
            }
        }
    }
    let mut found = vec![root];
    let mut i = 0;
    while i < found.len() {
        let p = found[i];
        found.extend(parent.iter().filter(|(_, pp)| *pp == p).map(|(c, _)| *c));
        i += 1;
    }
    found.remove(0);
    found
}

/// Peak memory of the processes under one launcher, by kind.
#[derive(Debug, Clone, Default)]
pub struct PeakRss {
    by_pid: BTreeMap<u32, (String, u64)>,
    /// Largest `(mapped, resident)` iceoryx2 shared memory seen in a `world-server`.
    pub world_shm: (u64, u64),
}

impl PeakRss {
    /// Reads the current peak of every descendant of `root` (and of processes seen before).
    pub fn sample(&mut self, root: u32, rediscover: bool) {
        if rediscover {
            for pid in descendants(root) {
                if let Some(name) = comm(pid) {
                    self.by_pid.entry(pid).or_insert((name, 0));
                }
            }
        }
        for (pid, (name, peak)) in self.by_pid.iter_mut() {
            if let Some(p) = peak_rss(*pid) {
                *peak = (*peak).max(p);
            }
            if name == "world-server" {
                if let Some((m, r)) = shm(*pid) {
                    self.world_shm = (self.world_shm.0.max(m), self.world_shm.1.max(r));
                }
            }
        }
    }

    /// Number of processes seen named `name`.
    pub fn count(&self, name: &str) -> usize {
        self.by_pid.values().filter(|(n, _)| n == name).count()
    }

    /// Largest peak among processes named `name`.
    pub fn max(&self, name: &str) -> Option<u64> {
        self.by_pid
            .values()
            .filter(|(n, _)| n == name)
            .map(|(_, p)| *p)
            .max()
    }

    /// Sum of the peaks of processes named `name`.
    pub fn sum(&self, name: &str) -> u64 {
        self.by_pid
            .values()
            .filter(|(n, _)| n == name)
            .map(|(_, p)| *p)
            .sum()
    }
}

/// Runs `cmd` to completion with piped output, sampling the peak memory of its descendants
/// every `every` until it exits (or `timeout`, then it is killed). `expect` is how many
/// descendants to look for before sampling only the known ones. (A terminal's Ctrl-C reaches
/// the child through the process group; it then stops as after any interrupt.)
pub fn run_sampled(
    cmd: Command,
    role: &str,
    expect: usize,
    every: Duration,
    timeout: Duration,
) -> anyhow::Result<(Output, PeakRss)> {
    let mut cmd = cmd;
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut kids = Children::default();
    let pid = kids.spawn(role, cmd)?;
    let (tx, rx) = std::sync::mpsc::channel();
    let until = Instant::now() + timeout;
    let sampler = std::thread::scope(|s| {
        let h = s.spawn(move || {
            let mut peaks = PeakRss::default();
            let mut seen = 0;
            loop {
                match rx.recv_timeout(every) {
                    Ok(()) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                }
                peaks.sample(pid, seen < expect);
                seen = peaks.by_pid.len();
            }
            peaks
        });
        let out = kids.wait_output(0, until.saturating_duration_since(Instant::now()));
        let _ = tx.send(());
        (out, h.join().expect("the sampler thread"))
    });
    let (out, peaks) = sampler;
    Ok((out?, peaks))
}
