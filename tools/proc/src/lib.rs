//! Child processes of swarmlab, in one place for the launcher, the benchmarks, `swarm
//! experiment` and the tests: a [`Proc`] is started with a parent-death signal (it never
//! outlives the process that started it, even one killed with SIGKILL) and killed and reaped
//! when dropped, on every exit path; [`Children`] is a set of them; [`procfs`] reads what
//! `/proc` says of a process; [`find_binary`] locates a sibling binary of the workspace;
//! [`netns`] makes a pair of network namespaces to run a world and its agents apart.

mod child;
pub mod netns;
pub mod procfs;

pub use child::{Children, Options, Proc, ProcError};

use std::path::PathBuf;

/// Finds a sibling binary: next to the current executable, or one level up (when the
/// current executable is a test harness in `target/<profile>/deps`).
pub fn find_binary(name: &str) -> Result<PathBuf, ProcError> {
    let exe = std::env::current_exe().map_err(|source| ProcError::Io {
        what: "locating the current executable".into(),
        source,
    })?;
    if let Some(dir) = exe.parent() {
        for candidate in [dir.join(name), dir.join("..").join(name)] {
            if candidate.is_file() {
                return Ok(candidate);
            }
        }
    }
    Err(ProcError::NoBinary {
        name: name.to_string(),
        next_to: exe,
    })
}
