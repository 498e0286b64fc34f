//! The `swarm` subcommands, one file per verb.

pub mod ablation;
pub mod analyze;
pub mod bench;
pub mod experiment;
pub mod kill;
pub mod record;
pub mod run;

/// Exit code of `swarm run` for a run that completed with faults it did not recover from
/// (agents lost and not restored, restarts exhausted, recording incomplete).
pub const EXIT_FAULTS: u8 = 3;
/// Exit code for bad input (flags, scenario file).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code after an interrupt (Ctrl-C, SIGTERM).
pub const EXIT_INTERRUPTED: u8 = 130;
