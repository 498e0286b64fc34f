//! The `swarm` command's library: the in-process engine, the process launcher, and the
//! summary report. The binary in `main.rs` only parses flags and dispatches to `command`.

pub mod analysis;
pub mod bench;
pub mod command;
pub mod engine;
pub mod launch;
pub mod recorder;
pub mod report;
pub mod supervise;
