//! What `/proc` says of a process: whether it lives, its children, peak memory, shared
//! memory, CPU time (in clock ticks, and to the nanosecond) and name. Linux only; a process
//! that is gone reads as `None` or empty.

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
    parents()
        .into_iter()
        .filter(|&(_, pp)| pp == pid)
        .map(|(p, _)| p)
        .collect()
}

/// Every live process with its parent's pid.
fn parents() -> Vec<(u32, u32)> {
    let mut parent = Vec::new();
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
    parent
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

/// Shared memory of a live process: bytes of shared-memory segments mapped (`/dev/shm/*`, iceoryx2's
/// preallocated address space) and resident (`RssShmem`, pages touched).
pub fn shm(pid: u32) -> Option<(u64, u64)> {
    let maps = std::fs::read_to_string(format!("/proc/{pid}/maps")).ok()?;
    let mapped = maps
        .lines()
        .filter(|l| l.contains("/dev/shm/"))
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

/// CPU time every thread of a live process has run so far, seconds, to the nanosecond
/// (the scheduler's own account, `/proc/PID/task/TID/schedstat`; `stat`'s user and system
/// times, [`cpu_seconds`], count in clock ticks of 10 ms). Threads that have ended are not
/// counted.
pub fn run_seconds(pid: u32) -> Option<f64> {
    let mut ns = 0u64;
    for task in std::fs::read_dir(format!("/proc/{pid}/task"))
        .ok()?
        .flatten()
    {
        let text = std::fs::read_to_string(task.path().join("schedstat")).unwrap_or_default();
        ns += text
            .split_whitespace()
            .next()
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0);
    }
    Some(ns as f64 / 1e9)
}

/// The command name of a live process.
pub fn comm(pid: u32) -> Option<String> {
    std::fs::read_to_string(format!("/proc/{pid}/comm"))
        .ok()
        .map(|s| s.trim().to_string())
}

/// Every live descendant of `root`, from the parent links of all processes.
pub fn descendants(root: u32) -> Vec<u32> {
    let parent = parents();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_is_alive_and_has_a_name_memory_and_cpu_time() {
        let me = std::process::id();
        assert!(alive(me));
        assert!(comm(me).is_some_and(|c| !c.is_empty()));
        assert!(peak_rss(me).is_some_and(|b| b > 0));
        assert!(cpu_seconds(me).is_some());
        // Some work, so the scheduler has counted a run time.
        let spent: u64 = (0..200_000u64).map(std::hint::black_box).sum();
        assert!(spent > 0);
        assert!(run_seconds(me).is_some_and(|s| s > 0.0));
        assert!(run_seconds(u32::MAX).is_none());
        assert!(!alive(u32::MAX));
    }
}
