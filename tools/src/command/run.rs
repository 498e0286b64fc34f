//! `swarm run`: one experiment, with a world-server process and robot-agent processes (or
//! the in-process engine), ending with the summary.

use crate::engine::Engine;
use crate::launch::Launch;
use crate::report;
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use services::ipc::{self, Side};
use services::names::RunPrefix;
use services::scenario::ScenarioFlags;
use services::{Config, RunState};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use world_server::RunSummary;

/// Flags of `swarm run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// Run the in-process engine (same world and controllers, no IPC) instead of processes.
    #[arg(long)]
    pub in_process: bool,
    /// Print the summary as one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Run prefix for the iceoryx2 services [default: a fresh unique one].
    #[arg(long)]
    pub run_prefix: Option<String>,
}

/// How a run ended.
pub enum Outcome {
    /// Finished, or stopped early by a signal (then `summary.aborted`).
    Done(Box<RunSummary>),
    /// The flags or scenario were refused.
    BadInput(String),
    /// Stopped by a signal before the world stepped a tick.
    Interrupted,
}

/// Runs the experiment the flags describe. `stop` is set by a signal handler.
pub fn run(args: &RunArgs, stop: Arc<AtomicBool>) -> anyhow::Result<Outcome> {
    let config = match args.scenario.resolve() {
        Ok(c) => c,
        Err(e) => return Ok(Outcome::BadInput(e.to_string())),
    };
    let run = match &args.run_prefix {
        Some(p) => match RunPrefix::new(p) {
            Ok(r) => r,
            Err(e) => return Ok(Outcome::BadInput(e.to_string())),
        },
        None => RunPrefix::unique("run"),
    };
    let bar = progress_bar(config.steps, args.json);
    let summary = if args.in_process {
        let mut engine = Engine::new(&config)?;
        engine.run(&mut world_server::NoEvents, Some(&stop), |w| {
            bar.set_position(w.tick())
        })
    } else {
        match run_processes(run, &config, &stop, &bar)? {
            Some(s) => s,
            None => return Ok(Outcome::Interrupted),
        }
    };
    bar.finish_and_clear();
    Ok(Outcome::Done(Box::new(summary)))
}

/// Prints a finished run's summary.
pub fn print(summary: &RunSummary, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string(summary)?);
    } else {
        print!("{}", report::render(summary));
    }
    Ok(())
}

fn progress_bar(steps: u64, quiet: bool) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(steps)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} tick {pos}/{len} [{bar:40}] {per_sec} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

fn run_processes(
    run: RunPrefix,
    config: &Config,
    stop: &AtomicBool,
    bar: &ProgressBar,
) -> anyhow::Result<Option<RunSummary>> {
    let mut launch = Launch::start(run.clone(), config)?;
    let node = ipc::node(&run.node("swarm-run"))?;
    let mut status = None;
    let world_status = loop {
        if stop.load(Ordering::Relaxed) {
            launch.stop_all(libc::SIGTERM, Duration::from_secs(3));
        }
        if let Some(s) = launch.world.poll() {
            break s;
        }
        if status.is_none() {
            status = ipc::status_service(&node, &run, Side::Open)
                .ok()
                .and_then(|s| s.subscriber_builder().history_request(1).create().ok());
        }
        if let Some(sub) = &status {
            while let Ok(Some(sample)) = sub.receive() {
                let st = *sample.payload();
                bar.set_position(st.tick);
                if RunState::from_wire(st.state) == RunState::Waiting {
                    bar.set_message("waiting for agents");
                } else {
                    bar.set_message(format!(
                        "foraged {}/{}, agents online {}",
                        st.foraged[0], st.foraged[1], st.agents_online
                    ));
                }
            }
        }
        for a in launch.agents.iter_mut() {
            if let Some(s) = a.poll() {
                if !s.success() && !a.role.ends_with("(reported)") {
                    bar.suspend(|| eprintln!("swarm: {} exited early ({s})", a.role));
                    a.role.push_str(" (reported)");
                }
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let interrupted = stop.load(Ordering::Relaxed);
    if !world_status.success() && !interrupted {
        launch.stop_all(libc::SIGTERM, Duration::from_secs(3));
        bail!("the world-server exited with {world_status}; see its message above");
    }
    if !launch.wait_agents(Duration::from_secs(5)) {
        eprintln!("swarm: some agents did not exit after the run ended; stopping them");
        launch.stop_all(libc::SIGTERM, Duration::from_secs(2));
    }
    let path = launch.summary_path();
    if interrupted && !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("reading the world's summary {}", path.display()))?;
    let summary: RunSummary = serde_json::from_str(&text).context("parsing the world's summary")?;
    Ok(Some(summary))
}
