//! The `swarm` subcommands, one file per verb.

pub mod ablation;
pub mod analyze;
pub mod experiment;
pub mod export;
pub mod export_parquet;
pub mod export_table;
pub mod info;
pub mod kill;
pub mod record;
pub mod replay;
pub mod run;
pub mod run_agents;
pub mod run_live;
pub mod run_remote;
pub mod zenoh_router;

/// Exit code of `swarm run` for a run that completed with faults it did not recover from
/// (agents lost and not restored, restarts exhausted, recording incomplete).
pub const EXIT_FAULTS: u8 = 3;
/// Exit code for bad input (flags, scenario file).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code after an interrupt (Ctrl-C, SIGTERM).
pub const EXIT_INTERRUPTED: u8 = 130;
/// Exit code of `swarm record` when the trace's file system is full: a new recorder would
/// fail the same way, so `swarm run` does not start one.
pub const EXIT_DISK_FULL: u8 = 4;

/// A usage error found after clap's parsing (a bad value in a list, flags that do not go
/// together): the verb exits with [`EXIT_BAD_INPUT`], like clap's own errors.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Usage(pub String);

/// Fails with a [`Usage`] error.
macro_rules! usage {
    ($($arg:tt)*) => {
        return Err($crate::command::Usage(format!($($arg)*)).into())
    };
}
pub(crate) use usage;

/// The exit code for a verb's error: [`EXIT_BAD_INPUT`] for a usage error, 1 otherwise.
pub fn exit_code_of(e: &anyhow::Error) -> u8 {
    if e.downcast_ref::<Usage>().is_some() {
        EXIT_BAD_INPUT
    } else {
        1
    }
}
