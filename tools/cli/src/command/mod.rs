//! The `swarm` subcommands, one file per verb (`swarm run` in several), and how a verb
//! fails: [`Failure`], what it says and the exit code it maps to.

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
pub mod run_args;
pub mod run_events;
pub mod run_live;
pub mod run_plan;
pub mod run_procs;
pub mod run_progress;
pub mod run_remote;
pub mod run_report;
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

/// How a verb failed: what `swarm VERB:` says on stderr ([`Failure::lines`]) and the exit
/// code ([`Failure::exit_code`]).
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// `swarm run` refused its flags or scenario: [`EXIT_BAD_INPUT`].
    #[error("{0}")]
    BadInput(#[from] run_plan::BadInput),
    /// A run completed with faults it did not recover from: [`EXIT_FAULTS`].
    #[error("completed with faults: {}", .0.join("; "))]
    Faults(Vec<String>),
    /// The trace's file system is full: [`EXIT_DISK_FULL`].
    #[error(
        "the file system of {} is full ({why}): the recording stopped there; what was written \
         reads as a truncated trace",
        path.display()
    )]
    DiskFull {
        /// The file being written.
        path: std::path::PathBuf,
        /// The file system's error.
        why: String,
    },
    /// Stopped by a signal: [`EXIT_INTERRUPTED`], saying why when there is something to say.
    #[error("{}", .0.as_deref().unwrap_or_default())]
    Interrupted(Option<String>),
    /// Failed, each line its own message (none: it was said already): exit 1.
    #[error("{}", .0.join("\n"))]
    Failed(Vec<String>),
    /// Any other error: [`EXIT_BAD_INPUT`] for a [`Usage`] error, 1 otherwise.
    #[error(transparent)]
    Error(#[from] anyhow::Error),
}

impl Failure {
    /// A failure with one message, exit 1.
    pub fn failed(message: impl Into<String>) -> Failure {
        Failure::Failed(vec![message.into()])
    }

    /// The exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::BadInput(_) => EXIT_BAD_INPUT,
            Failure::Faults(_) => EXIT_FAULTS,
            Failure::DiskFull { .. } => EXIT_DISK_FULL,
            Failure::Interrupted(_) => EXIT_INTERRUPTED,
            Failure::Failed(_) => 1,
            Failure::Error(e) => exit_code_of(e),
        }
    }

    /// What is said, one message a line, each after `swarm VERB: `.
    pub fn lines(&self) -> Vec<String> {
        match self {
            Failure::Interrupted(None) => Vec::new(),
            Failure::Failed(lines) => lines.clone(),
            other => vec![format!("{other:#}")],
        }
    }
}

impl From<run::RunError> for Failure {
    fn from(e: run::RunError) -> Failure {
        match e {
            run::RunError::BadInput(e) => Failure::BadInput(e),
            run::RunError::Failed(e) => Failure::Error(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_failure_maps_to_its_exit_code_and_says_its_lines() {
        let bad = run_plan::BadInput::ConnectTimeout(0.0);
        let cases: Vec<(Failure, u8, Vec<&str>)> = vec![
            (
                bad.into(),
                EXIT_BAD_INPUT,
                vec!["--connect-timeout must be a positive number of seconds"],
            ),
            (
                Failure::Faults(vec!["a".into(), "b".into()]),
                EXIT_FAULTS,
                vec!["completed with faults: a; b"],
            ),
            (
                Failure::DiskFull {
                    path: "t.mcap".into(),
                    why: "No space left on device".into(),
                },
                EXIT_DISK_FULL,
                vec![
                    "the file system of t.mcap is full (No space left on device): the recording \
                     stopped there; what was written reads as a truncated trace",
                ],
            ),
            (Failure::Interrupted(None), EXIT_INTERRUPTED, vec![]),
            (
                Failure::Interrupted(Some("stopped".into())),
                EXIT_INTERRUPTED,
                vec!["stopped"],
            ),
            (Failure::Failed(vec![]), 1, vec![]),
            (
                Failure::Failed(vec!["x: bad".into(), "y: bad".into()]),
                1,
                vec!["x: bad", "y: bad"],
            ),
            (
                anyhow::Error::from(Usage("--runs must be at least 1".into())).into(),
                EXIT_BAD_INPUT,
                vec!["--runs must be at least 1"],
            ),
            (
                anyhow::anyhow!("inner").context("outer").into(),
                1,
                vec!["outer: inner"],
            ),
        ];
        for (f, code, lines) in cases {
            assert_eq!(f.exit_code(), code, "{f:?}");
            assert_eq!(f.lines(), lines, "{f:?}");
        }
    }
}
