//! The `swarm` command's library: one module per verb in [`command`], the launcher
//! ([`launch`]), what a run needs of the machine ([`limits`]), the live view ([`live`]) and the supervisor ([`supervise`]). The
//! binary in `main.rs` only parses flags and dispatches to `command`.

pub mod command;
pub mod launch;
pub mod limits;
pub mod live;
pub mod supervise;
