//! `swarm record`: the recorder verb. Its flags, the CPU priority and the messages; the
//! recording itself is [`swarmlab_recorder`].

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_recorder::{record, Recorded, Recording};

pub use swarmlab_recorder::Ending;

/// Flags of `swarm record`.
#[derive(Debug, Clone, clap::Args)]
pub struct RecordArgs {
    /// Run prefix of the world to record (as given to `world-server --run`).
    #[arg(long)]
    pub run: String,
    /// Trace file [default: runs/<model>-seed<seed>-<YYYYmmdd-HHMMSS>.mcap].
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
    /// The run's scenario file (TOML); without it the scenario comes from the world.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// The run's scenario as TOML text (how `swarm run` hands it over, with no file).
    #[arg(long, value_name = "TOML", hide = true, conflicts_with = "scenario")]
    pub scenario_toml: Option<String>,
    /// Attach to a run already going and write a continuation file from its current tick.
    #[arg(long)]
    pub resume: bool,
    /// Seconds to wait for the world's services to appear.
    #[arg(long, default_value_t = 60.0)]
    pub connect_timeout: f64,
    /// Draw the Foxglove scene (`/scene`, `/transforms`: robots, pucks and the arena for the
    /// 3D panel) into the file: 18.7 instead of 15.5 bytes per robot-tick in the paper's
    /// run. Without it, `swarm replay TRACE --live` draws the scene from the file's records.
    #[arg(long)]
    pub scene: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// `--out` was created (empty) by the launcher for this recorder: write it as it is.
    #[arg(long, hide = true)]
    pub claimed: bool,
    /// The nonce of the run to record (hex, from the world's run information): a world of
    /// the prefix with another one is another run and is refused. `swarm run` passes it.
    #[arg(long, value_name = "HEX", value_parser = parse_nonce)]
    pub run_nonce: Option<u64>,
    /// CPU priority: `normal` competes like any process; `idle` runs the recorder only on
    /// cores nothing else wants (Linux SCHED_IDLE), so it never preempts the world or an
    /// agent, but on a machine busy with other work it starves and the world waits for it
    /// (a process cannot leave SCHED_IDLE again without privileges). For a dedicated machine.
    #[arg(long, value_enum, default_value_t = Priority::Normal)]
    pub priority: Priority,
}

fn parse_nonce(s: &str) -> Result<u64, String> {
    u64::from_str_radix(s, 16).map_err(|e| format!("not a hexadecimal u64 ({e})"))
}

/// The I/O error at the root of `e`, when it is a full file system (or quota): the trace's
/// path and the system's message.
pub fn disk_full(e: &anyhow::Error) -> Option<(PathBuf, String)> {
    use swarmlab_recorder::RecorderError;
    let path = match e.downcast_ref::<RecorderError>()? {
        RecorderError::Write { path, .. } | RecorderError::Io { path, .. } => path.clone(),
        _ => return None,
    };
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .find(|io| {
            io.kind() == std::io::ErrorKind::StorageFull
                || io.kind() == std::io::ErrorKind::QuotaExceeded
                || matches!(io.raw_os_error(), Some(libc::ENOSPC | libc::EDQUOT))
        })
        .map(|io| (path, io.to_string()))
}

/// The recorder's CPU priority.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Priority {
    /// Only cores nothing else wants (SCHED_IDLE).
    Idle,
    /// Like any process.
    Normal,
}

/// Moves this process to the SCHED_IDLE policy. On a quiet machine, a recorder of normal
/// priority woken by the world preempts the world (or an agent) in the middle of its
/// lockstep: recording cost 12 % of a 20-agent run's ticks per second against 6 % at idle
/// priority (medians of six 6000-tick runs). But with two CPU-bound processes beside it, a
/// 4-agent recorded run fell from 5,989 to 160 ticks/s at idle priority: the recorder
/// starves and the world waits for it. Hence not the default. Where the policy is refused,
/// the recorder stays at normal priority.
fn set_idle_priority() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: sched_setscheduler(2) on this process (pid 0) with a valid parameter.
    let refused = unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) } != 0;
    if refused {
        eprintln!(
            "swarm record: cannot take the idle CPU priority ({}); recording at normal priority",
            std::io::Error::last_os_error()
        );
    }
}

/// Records the run `args.run` until it ends, a signal sets `stop`, or the world dies.
pub fn run(args: &RecordArgs, stop: &AtomicBool) -> anyhow::Result<Recorded> {
    let run = RunPrefix::new(&args.run).map_err(|e| super::Usage(e.to_string()))?;
    if !(args.connect_timeout.is_finite() && args.connect_timeout > 0.0) {
        super::usage!("--connect-timeout must be a positive number of seconds");
    }
    if args.priority == Priority::Idle {
        set_idle_priority();
    }
    let quiet = args.quiet;
    let started = |path: &std::path::Path| {
        if !quiet {
            eprintln!(
                "swarm record: recording run '{}' to {}",
                args.run,
                path.display()
            );
        }
    };
    Ok(record(
        &Recording {
            run,
            out: args.out.clone(),
            scenario: args.scenario.clone(),
            scenario_toml: args.scenario_toml.clone(),
            resume: args.resume,
            connect_timeout: Duration::from_secs_f64(args.connect_timeout),
            scene: args.scene,
            claimed: args.claimed,
            nonce: args.run_nonce,
            started: &started,
        },
        stop,
    )?)
}
