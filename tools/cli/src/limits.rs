//! What a multi-process run needs of the machine, worked out before anything starts: open
//! file descriptors (the world-server holds some for every agent block, through iceoryx2's
//! services, ports and connections) and shared memory in `/dev/shm`. The launcher raises
//! its soft descriptor limit to the hard one (its children inherit it) and refuses a run
//! that still cannot fit, naming the limit and how to lift it.
//!
//! iceoryx2 itself has no machine-wide limit on nodes or services: each service's limits
//! (nodes, publishers, subscribers, notifiers) are set from the run's agent count where the
//! service is built (`swarmlab_ipc`).

use swarmlab_protocol::Config;

/// File descriptors the world-server holds for each agent block (measured: the descriptors
/// in `/proc/<world>/fd` grow by this much per block; see BENCHMARKS.md).
pub const WORLD_FDS_PER_AGENT: u64 = 22;
/// File descriptors the world-server holds whatever the agent count (its own services, the
/// trace's, standard streams: about 50 measured), with room to spare.
pub const WORLD_FDS_BASE: u64 = 96;
/// File descriptors the launcher holds for each child process it watches.
pub const LAUNCHER_FDS_PER_CHILD: u64 = 2;
/// Shared memory one agent block takes in `/dev/shm` (its services' segments, measured),
/// rounded up.
pub const SHM_PER_AGENT: u64 = 256 * 1024;
/// Shared memory a run takes whatever its agent count (run and trace services).
pub const SHM_BASE: u64 = 16 * 1024 * 1024;

/// What a run needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Needs {
    /// Open file descriptors of the world-server (the largest of any process of the run).
    pub world_fds: u64,
    /// Open file descriptors of the launcher.
    pub launcher_fds: u64,
    /// Bytes of `/dev/shm`.
    pub shm_bytes: u64,
}

/// What a run of `config` needs.
pub fn needs(config: &Config) -> Needs {
    let agents = config.agents as u64;
    Needs {
        world_fds: WORLD_FDS_BASE + WORLD_FDS_PER_AGENT * agents,
        launcher_fds: WORLD_FDS_BASE + LAUNCHER_FDS_PER_CHILD * (agents + 2),
        shm_bytes: SHM_BASE + SHM_PER_AGENT * agents,
    }
}

/// A run that does not fit the machine, with the limit it hits and how to lift it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LimitError {
    /// Too few file descriptors, even at the hard limit.
    #[error(
        "{agents} agent processes need about {needed} open file descriptors in the world-server \
         ({WORLD_FDS_BASE} + {WORLD_FDS_PER_AGENT} per agent), but the hard limit \
         (RLIMIT_NOFILE, `ulimit -Hn`) is {hard}; lift it (as root: `ulimit -Hn {needed}` in \
         the shell that starts swarm, LimitNOFILE= in a systemd unit, `nofile` in \
         /etc/security/limits.conf, or docker run --ulimit nofile={needed}) or run fewer \
         --agents (at most {fit} fit)"
    )]
    Descriptors {
        /// Agent processes asked for.
        agents: u32,
        /// Descriptors needed.
        needed: u64,
        /// The hard limit.
        hard: u64,
        /// Agents that fit.
        fit: u64,
    },
    /// Too little shared memory free in `/dev/shm`.
    #[error(
        "{agents} agent processes need about {needed_mib} MiB of shared memory in /dev/shm, but \
         only {free_mib} MiB are free; enlarge it (as root: `mount -o remount,size=1G /dev/shm`, \
         or docker run --shm-size=1g) or run fewer --agents"
    )]
    SharedMemory {
        /// Agent processes asked for.
        agents: u32,
        /// MiB needed.
        needed_mib: u64,
        /// MiB free.
        free_mib: u64,
    },
}

/// Free bytes of the file system at `path`, if it can be read.
fn free_bytes(path: &str) -> Option<u64> {
    let c = std::ffi::CString::new(path).ok()?;
    // SAFETY: an all-zero statvfs is a valid value for statvfs to overwrite.
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a NUL-terminated path and `s` a writable statvfs.
    if unsafe { libc::statvfs(c.as_ptr(), &mut s) } != 0 {
        return None;
    }
    Some(s.f_bavail as u64 * s.f_frsize as u64)
}

/// Checks that a run of `config` fits: raises the soft descriptor limit to the hard one
/// first (children inherit it), then compares what the run needs with the hard limit and
/// the free space of `/dev/shm`. Takes no measurable time.
pub fn check(config: &Config) -> Result<Needs, LimitError> {
    let n = needs(config);
    swarmlab_ipc::raise_fd_limit();
    let (_, hard) = swarmlab_ipc::fd_limits();
    check_against(config, n, hard, free_bytes("/dev/shm"))?;
    Ok(n)
}

/// [`check`] with the limits given: the hard descriptor limit and the free bytes of
/// `/dev/shm` (unknown: not checked).
pub fn check_against(
    config: &Config,
    n: Needs,
    hard: u64,
    shm_free: Option<u64>,
) -> Result<(), LimitError> {
    let needed = n.world_fds.max(n.launcher_fds);
    if needed > hard {
        return Err(LimitError::Descriptors {
            agents: config.agents,
            needed,
            hard,
            fit: hard.saturating_sub(WORLD_FDS_BASE) / WORLD_FDS_PER_AGENT,
        });
    }
    if let Some(free) = shm_free {
        if n.shm_bytes > free {
            return Err(LimitError::SharedMemory {
                agents: config.agents,
                needed_mib: n.shm_bytes.div_ceil(1 << 20),
                free_mib: free >> 20,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(agents: u32) -> Config {
        swarmlab_protocol::Scenario::from_toml(&format!("robots = {agents}\nagents = {agents}\n"))
            .unwrap()
            .validate()
            .unwrap()
    }

    #[test]
    fn a_run_that_fits_passes() {
        let c = config(20);
        assert_eq!(check_against(&c, needs(&c), 1024, Some(1 << 30)), Ok(()));
    }

    #[test]
    fn too_few_descriptors_name_the_limit_and_the_agents_that_fit() {
        let c = config(500);
        let e = check_against(&c, needs(&c), 1024, None).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("RLIMIT_NOFILE"), "{text}");
        assert!(text.contains("hard limit"), "{text}");
        assert!(text.contains("is 1024"), "{text}");
        let fit = (1024 - WORLD_FDS_BASE) / WORLD_FDS_PER_AGENT;
        assert!(text.contains(&format!("at most {fit} fit")), "{text}");
        // And that many do fit.
        let c = config(fit as u32);
        assert_eq!(check_against(&c, needs(&c), 1024, None), Ok(()));
    }

    #[test]
    fn too_little_shared_memory_names_dev_shm() {
        let c = config(200);
        let e = check_against(&c, needs(&c), 1 << 20, Some(8 << 20)).unwrap_err();
        assert!(e.to_string().contains("/dev/shm"), "{e}");
    }
}
