//! `swarm run`: one experiment, with a world-server process and robot-agent processes (or
//! the in-process engine), ending with the summary. The flags ([`RunArgs`], in
//! [`crate::command::run_args`]) become one
//! checked [`RunPlan`] first; the processes' loop is in [`crate::command::run_procs`], the
//! report in [`crate::command::run_report`].

use crate::command::run_live::LiveRun;
use crate::command::run_plan::{BadInput, RunPlan};
use crate::command::run_procs::{run_processes, Watching};
use crate::command::run_progress;
use anyhow::Context;
use indicatif::ProgressBar;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use swarmlab_engine::offthread::OffThread;
use swarmlab_engine::Engine;
use swarmlab_protocol::Config;
use swarmlab_protocol::RunSummary;
use swarmlab_trace::{file, RecorderOptions, RunEnd, TraceMeta, TraceWriter};

pub use crate::command::run_args::RunArgs;
pub use crate::command::run_procs::RECORDER_RESTARTS;
pub use crate::command::run_report::{print, RunReport};

/// How a run ended.
pub enum Outcome {
    /// Finished, or stopped early by a signal (then `summary.aborted`).
    Done(Box<RunReport>),
    /// Stopped by a signal before the world stepped a tick.
    Interrupted,
}

/// Why `swarm run` failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The flags or the scenario were refused (nothing of the run was started).
    #[error("{0}")]
    BadInput(#[from] BadInput),
    /// The run failed once started.
    #[error(transparent)]
    Failed(#[from] anyhow::Error),
}

/// Runs the experiment the flags describe. `stop` is set by a signal handler.
pub fn run(args: &RunArgs, stop: Arc<AtomicBool>) -> Result<Outcome, RunError> {
    let plan = RunPlan::new(args)?;
    // Before the trace file and any process: a taken port fails the run at once.
    let mut live = LiveRun::start(&args.watch, &plan.config, &plan.run, args.quiet)?;
    let trace = match &plan.trace {
        Some(wanted) => Some(
            file::create_unique(wanted)
                .with_context(|| format!("creating the trace file {}", wanted.display()))?,
        ),
        None => None,
    };
    let bar = run_progress::bar(plan.config.steps, args.json || args.quiet);
    let mut recording_incomplete = None;
    let mut continuations = Vec::new();
    let (summary, trace) = if args.in_process {
        let path = trace.as_ref().map(|(p, _)| p.clone());
        let summary = run_in_process(&plan.config, trace, args.scene, &stop, &bar)?;
        (summary, path)
    } else {
        let path = trace.map(|(path, _)| path);
        let watch = Watching {
            scene: args.scene,
            world_args: args.watch.world_args(),
            live: live.as_mut(),
        };
        match run_processes(&plan, &stop, &bar, path.as_deref(), watch) {
            Ok(Some((s, recording))) => {
                recording_incomplete = recording.incomplete();
                // Every continuation started is listed, one whose recorder died before it
                // wrote a tick too (its ticks then read as none in the `recording` object).
                continuations = recording.continuations;
                (s, path)
            }
            Ok(None) => {
                remove_if_empty(path.as_deref());
                return Ok(Outcome::Interrupted);
            }
            Err(e) => {
                remove_if_empty(path.as_deref());
                return Err(match e.downcast::<crate::launch::RunInUse>() {
                    Ok(in_use) => BadInput::InUse(in_use).into(),
                    Err(e) => e.into(),
                });
            }
        }
    };
    bar.finish_and_clear();
    let live = live.map(LiveRun::finish);
    if let Some(l) = live.as_ref().filter(|_| !args.quiet) {
        eprintln!("swarm run: {}", l.line());
    }
    Ok(Outcome::Done(Box::new(RunReport {
        summary,
        trace,
        recording_incomplete,
        continuations,
        live,
    })))
}

/// The in-process engine, recording into `trace` when given.
fn run_in_process(
    config: &Config,
    trace: Option<(PathBuf, BufWriter<File>)>,
    scene: bool,
    stop: &AtomicBool,
    bar: &ProgressBar,
) -> anyhow::Result<RunSummary> {
    let mut engine = Engine::new(config)?;
    match trace {
        None => Ok(
            engine.run(&mut swarmlab_world_server::NoEvents, Some(stop), |w| {
                bar.set_position(w.tick())
            }),
        ),
        Some((path, out)) => record_in_process(&mut engine, config, out, &path, scene, stop, bar),
    }
}

/// Removes a trace file the recorder never wrote to.
fn remove_if_empty(path: Option<&Path>) {
    if let Some(p) = path {
        if std::fs::metadata(p).is_ok_and(|m| m.len() == 0) {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// The in-process engine with the recorder core in its loop (no IPC): the same records the
/// world-server publishes, written after every step.
fn record_in_process(
    engine: &mut Engine,
    config: &Config,
    out: BufWriter<File>,
    path: &Path,
    scene: bool,
    stop: &AtomicBool,
    bar: &ProgressBar,
) -> anyhow::Result<RunSummary> {
    let meta = TraceMeta {
        config: config.clone(),
        scenario_source: "engine".into(),
        engine: "in-process".into(),
        resumed: false,
        started_utc: file::now_utc(),
    };
    let options = RecorderOptions {
        scene,
        ..RecorderOptions::default()
    };
    let writer = TraceWriter::new(out, &meta, options)
        .with_context(|| format!("starting the trace {}", path.display()))?;
    // Encoding and compression run on a thread of their own, off the stepping loop.
    let mut writer = OffThread::spawn(writer).context("starting the trace writer thread")?;
    let summary = engine.run_observed(
        Some(stop),
        |w| bar.set_position(w.tick()),
        |w, events| writer.sample(w, events),
    );
    let summary = match summary {
        Ok(s) => s,
        // The thread's own error says more than that it stopped.
        Err(e) => {
            let why = writer.finish(&RunEnd::default()).err().unwrap_or(e);
            return Err(why).with_context(|| format!("writing the trace {}", path.display()));
        }
    };
    let end = RunEnd {
        reason: if summary.aborted {
            "interrupted"
        } else {
            "final"
        }
        .into(),
        state_digest: summary.state_digest.clone(),
        ticks_per_second: summary.ticks_per_second,
        input_gaps: 0,
    };
    let (_, out) = writer
        .finish(&end)
        .with_context(|| format!("finishing the trace {}", path.display()))?;
    let f = out
        .into_inner()
        .map_err(|e| e.into_error())
        .with_context(|| format!("closing {}", path.display()))?;
    f.sync_all()
        .with_context(|| format!("closing {}", path.display()))?;
    Ok(summary)
}
