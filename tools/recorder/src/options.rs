//! What a recording is told ([`Recording`]), how it fails ([`RecorderError`]), and what
//! it hands back ([`Recorded`], with its [`Ending`]).

use std::path::{Path, PathBuf};
use std::time::Duration;
use swarmlab_ipc::IpcError;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_trace::RecordError;

/// What to record and how.
pub struct Recording<'a> {
    /// The run to attach to.
    pub run: RunPrefix,
    /// The trace file [default: `runs/<model>-seed<seed>-<time>.mcap`].
    pub out: Option<PathBuf>,
    /// The run's scenario file; without it (or `scenario_toml`) the scenario comes from the
    /// world.
    pub scenario: Option<PathBuf>,
    /// The run's scenario as TOML text (takes the place of `scenario`).
    pub scenario_toml: Option<String>,
    /// Attach to a run already going and start the file at its current tick.
    pub resume: bool,
    /// How long to wait for the world's services.
    pub connect_timeout: Duration,
    /// Write the Foxglove scene (`/scene`, `/transforms`); see
    /// [`RecorderOptions::scene`](swarmlab_trace::RecorderOptions::scene).
    pub scene: bool,
    /// `out` was created (empty) by the launcher for this recorder: write it as it is.
    pub claimed: bool,
    /// The nonce of the run this recorder is for (from the world's run information, as the
    /// launcher read it): a world with another is another run, and is not recorded.
    pub nonce: Option<u64>,
    /// Called once the file is open, with its path.
    pub started: &'a dyn Fn(&Path),
}

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// An iceoryx2 operation failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The scenario could not be had or does not validate.
    #[error("{0}")]
    Scenario(String),
    /// No world of the run prefix appeared in time.
    #[error("no world with run prefix '{run}' {what} in time{detail}")]
    NoWorld {
        /// The run prefix.
        run: String,
        /// What did not happen.
        what: &'static str,
        /// The last error, if any.
        detail: String,
    },
    /// The world under the run prefix is not the run this recorder was started for, or
    /// does not run the scenario the recorder was given.
    #[error(
        "the world of run prefix '{run}' is not the run to record: {why}; nothing was recorded"
    )]
    OtherRun {
        /// The run prefix.
        run: String,
        /// What differs.
        why: String,
    },
    /// A stop (signal) came before the recording started.
    #[error("stopped {0}")]
    Stopped(&'static str),
    /// The trace file could not be opened, created or closed.
    #[error("{what} {path}: {source}")]
    Io {
        /// What was attempted.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Encoding or writing the trace failed.
    #[error("writing the trace {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        source: RecordError,
    },
}

/// How a recording ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// The world sent its final sample.
    Final,
    /// A signal stopped the recorder.
    Interrupted,
    /// The world's process is gone without a final sample.
    WorldDied,
}

impl Ending {
    /// As the `run_end` record spells it.
    pub fn reason(self) -> &'static str {
        match self {
            Ending::Final => "final",
            Ending::Interrupted => "interrupted",
            Ending::WorldDied => "world_died",
        }
    }
}

/// A finished recording.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The trace file.
    pub path: PathBuf,
    /// How it ended.
    pub ending: Ending,
    /// First and last tick written.
    pub ticks: Option<(u64, u64)>,
    /// Sequence gaps seen on the inputs.
    pub gaps: u64,
}
