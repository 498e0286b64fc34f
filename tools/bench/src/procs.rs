//! The peak memory of the processes under one benchmark launcher, sampled through `/proc`
//! while it runs (children come from [`swarmlab_proc`], which kills and reaps them on every
//! exit path).

use std::collections::BTreeMap;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use swarmlab_proc::procfs::{comm, descendants, peak_rss, shm};
use swarmlab_proc::Children;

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

    /// Largest peak among processes whose name starts with `prefix` (`python` for
    /// `python3`, `python3.11`, ...).
    pub fn max_prefixed(&self, prefix: &str) -> Option<u64> {
        self.by_pid
            .values()
            .filter(|(n, _)| n.starts_with(prefix))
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
    run_sampled_under(cmd, role, expect, every, timeout, None)
}

/// [`run_sampled`], sampling the descendants of `root` (a process that started others
/// beside `cmd`, such as this one) instead of `cmd`'s own.
pub fn run_sampled_under(
    cmd: Command,
    role: &str,
    expect: usize,
    every: Duration,
    timeout: Duration,
    root: Option<u32>,
) -> anyhow::Result<(Output, PeakRss)> {
    let mut cmd = cmd;
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut kids = Children::default();
    let i = kids.spawn(role, cmd)?;
    let pid = root.unwrap_or(kids.get(i).pid());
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
        let out = kids
            .get(i)
            .wait_output(until.saturating_duration_since(Instant::now()));
        let _ = tx.send(());
        (out, h.join().expect("the sampler thread"))
    });
    let (out, peaks) = sampler;
    Ok((out?, peaks))
}
