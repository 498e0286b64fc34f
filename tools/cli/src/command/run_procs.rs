//! `swarm run` with processes: starting them, then the loop that reads the run's events
//! ([`crate::command::run_events`]), applies the policy to them (the supervisor's chaos
//! kills and restarts, recorder restarts) and shows them ([`crate::command::run_progress`]),
//! and the end: the world's exit and its summary.

use crate::command::run_agents::external_hint;
use crate::command::run_events::{self, Events};
use crate::command::run_live::LiveRun;
use crate::command::run_plan::RunPlan;
use crate::command::run_progress::{say, show_status};
use crate::command::run_remote::remote_hint;
use crate::launch::Launch;
use crate::supervise::{Supervisor, EXHAUSTED};
use anyhow::{bail, Context};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use swarmlab_ipc as ipc;
use swarmlab_protocol::RunSummary;
use swarmlab_trace::file;

/// Times `swarm run` starts a recorder again after one died mid-run; after that, the run
/// goes on unrecorded.
pub const RECORDER_RESTARTS: usize = 3;

/// What the run does for a person watching: the world-server's flags, and the live view.
pub struct Watching<'a> {
    /// The recorder draws the Foxglove scene into the trace (`--scene`).
    pub scene: bool,
    /// The world-server's flags for `--live` and `--realtime`.
    pub world_args: Vec<String>,
    /// The live view, when the run is served.
    pub live: Option<&'a mut LiveRun>,
}

/// What became of a run's recording: every recorder that died, and the continuation files
/// of those started again.
#[derive(Debug, Default)]
pub struct Recording {
    reasons: Vec<String>,
    /// Continuations of the trace, one per recorder started again.
    pub continuations: Vec<PathBuf>,
    /// The recorder restarts are used up: the run goes on unrecorded.
    given_up: bool,
}

impl Recording {
    /// Why the recording is incomplete, if it is.
    pub fn incomplete(&self) -> Option<String> {
        (!self.reasons.is_empty()).then(|| self.reasons.join("; "))
    }
}

/// Runs the plan's processes to the end: the world's summary and what became of the
/// recording, or `None` when a signal stopped the run before the world said anything.
pub fn run_processes(
    plan: &RunPlan,
    stop: &AtomicBool,
    bar: &ProgressBar,
    trace: Option<&Path>,
    watch: Watching,
) -> anyhow::Result<Option<(RunSummary, Recording)>> {
    let run = &plan.run;
    let node = match ipc::node(&run.node("swarm-run")) {
        Err(_) if stop.load(Ordering::Relaxed) => return Ok(None),
        other => other?,
    };
    let start = crate::launch::Start {
        trace,
        scene: watch.scene,
        connect_timeout: plan.connect_timeout,
        stop,
        agent_cmd: plan.agent_cmd.clone(),
        external: &plan.external,
        world_args: watch
            .world_args
            .iter()
            .chain(&plan.net.world_args)
            .cloned()
            .collect(),
        agent_args: &plan.net.agent_args,
    };
    say_waiting(plan, bar);
    let mut launch = match Launch::start_recorded(run.clone(), &plan.config, &start, &node) {
        Err(_) if stop.load(Ordering::Relaxed) => return Ok(None),
        other => other?,
    };
    if let Some(live) = watch.live {
        live.start_feed(run, &plan.config, plan.connect_timeout);
    }
    let mut supervisor = Supervisor::new(plan.chaos, plan.policy, plan.config.agents as usize);
    let chaos = supervisor.active();
    let mut events = Events::new(chaos);
    let mut recording = Recording::default();
    let world_status = loop {
        if stop.load(Ordering::Relaxed) {
            launch.stop_all(libc::SIGTERM, Duration::from_secs(3));
        }
        if let Some(s) = launch.world.poll() {
            break s;
        }
        for st in events.statuses(&node, run) {
            show_status(bar, &st);
        }
        if !stop.load(Ordering::Relaxed) {
            supervise(&mut supervisor, events.tick, &mut launch, bar)?;
        }
        for (role, s) in events.early_exits(&mut launch) {
            say(bar, format_args!("swarm: {role} exited early ({s})"));
        }
        if let Some(s) = run_events::recorder_failed(&mut launch) {
            if !stop.load(Ordering::Relaxed) && !recording.given_up {
                let at = (events.started, events.tick);
                recorder_died(s, at, trace, &mut recording, &mut launch, bar)?;
            }
        }
        // Under chaos the supervisor follows the world closely (status comes every 16 ticks).
        std::thread::sleep(Duration::from_millis(if chaos { 2 } else { 50 }));
    };
    let interrupted = stop.load(Ordering::Relaxed);
    if !world_status.success() && !interrupted {
        launch.stop_all(libc::SIGTERM, Duration::from_secs(3));
        return Err(world_failed(plan, world_status, events.started));
    }
    finish(launch, &supervisor, recording, interrupted, bar)
}

/// The local blocks left to external agents (not the remote ones).
fn local_external(plan: &RunPlan) -> Vec<u32> {
    let remote = &plan.remote;
    let external = plan.external.iter().copied();
    external.filter(|k| !remote.contains(k)).collect()
}

/// How to start the agents the run waits for: the external ones' commands, and the remote
/// ones' (with the endpoint they connect to).
fn hints(plan: &RunPlan) -> (Option<String>, Option<String>) {
    let local = local_external(plan);
    let external = (!local.is_empty()).then(|| external_hint(&plan.run, &plan.config, &local));
    let remote = &plan.remote;
    let remote = match (remote.is_empty(), &plan.net.connect) {
        (false, Some(connect)) => Some(remote_hint(
            &plan.run,
            &plan.config,
            remote,
            connect,
            plan.zenoh_security.as_deref(),
        )),
        _ => None,
    };
    (external, remote)
}

/// Tells the user which agents the run waits for, and how to start them.
fn say_waiting(plan: &RunPlan, bar: &ProgressBar) {
    let connect_timeout = plan.connect_timeout;
    let (external, remote) = hints(plan);
    if let Some(hint) = external {
        say(
            bar,
            format_args!(
                "swarm run: waiting up to {connect_timeout:?} (--connect-timeout) for the external agents of {hint}"
            ),
        );
    }
    if let Some(hint) = remote {
        say(
            bar,
            format_args!(
                "swarm run: waiting up to {connect_timeout:?} (--connect-timeout) for the remote agents; start each on its machine:\n  {hint}"
            ),
        );
    }
}

/// The supervisor's turn at tick `tick`: its chaos kills and restarts; an agent out of
/// restarts is said.
fn supervise(
    supervisor: &mut Supervisor,
    tick: u64,
    launch: &mut Launch,
    bar: &ProgressBar,
) -> anyhow::Result<()> {
    let seen = supervisor.log.len();
    supervisor.on_tick(tick, launch)?;
    let exhausted = supervisor.log[seen..]
        .iter()
        .filter(|r| r.action == EXHAUSTED);
    for r in exhausted {
        let k = r.agent as usize;
        say(
            bar,
            format_args!(
                "swarm: robot-agent {k} crashed at tick {} with no restart left; \
                 its robots stay offline",
                r.tick
            ),
        );
    }
    Ok(())
}

/// A recorder that failed with `s`, at `(started, tick)` of the world.
///
/// The world waits for its recorder before tick 0: one that failed then would stall it, so
/// the run fails. Once the run goes, the world goes on without a recorder that died, and so
/// does the run, unrecorded from there. A recorder that dies later is started again (a
/// continuation file from the world's current tick), up to [`RECORDER_RESTARTS`] times,
/// unless the trace's disk is full.
fn recorder_died(
    s: ExitStatus,
    (started, tick): (bool, u64),
    trace: Option<&Path>,
    recording: &mut Recording,
    launch: &mut Launch,
    bar: &ProgressBar,
) -> anyhow::Result<()> {
    if !started {
        launch.stop_all(libc::SIGTERM, Duration::from_secs(3));
        bail!("the recorder exited with {s} before the run started; see its message above (or run with --no-record)");
    }
    let why = format!("the recorder exited with {s} near tick {tick}");
    let full = s.code() == Some(super::EXIT_DISK_FULL.into());
    let next = match trace {
        // A full disk fails a new recorder the same way: none is started.
        _ if full => None,
        Some(first) if recording.continuations.len() < RECORDER_RESTARTS => {
            file::create_unique(first).ok().map(|(p, _)| p)
        }
        _ => None,
    };
    match next {
        Some(next) => {
            launch.restart_recorder(&next)?;
            say(
                bar,
                format_args!(
                    "swarm: {why}; a new recorder continues the trace in {}",
                    next.display()
                ),
            );
            recording
                .reasons
                .push(format!("{why}, continued in {}", next.display()));
            recording.continuations.push(next);
        }
        None if full => {
            let why = format!("the trace's disk is full near tick {tick}");
            say(
                bar,
                format_args!("swarm: {why}; the recording stopped, the run goes on unrecorded"),
            );
            recording.reasons.push(format!("{why}, recording stopped"));
            recording.given_up = true;
        }
        None => {
            say(
                bar,
                format_args!("swarm: {why}; no recorder restart left, the run goes on unrecorded"),
            );
            recording.reasons.push(format!("{why}, not restarted"));
            recording.given_up = true;
        }
    }
    Ok(())
}

/// The error of a world that exited with `status` on its own; before the run started, with
/// the blocks left to external or remote agents, how to start them.
fn world_failed(plan: &RunPlan, status: ExitStatus, started: bool) -> anyhow::Error {
    if !started && !plan.external.is_empty() {
        let (external, remote) = hints(plan);
        let hints: Vec<String> = external.into_iter().chain(remote).collect();
        return anyhow::anyhow!(
            "the world-server exited with {status} before the run started; blocks left \
             to external or remote agents (--external-agent, --remote-agents) must each be \
             taken within --connect-timeout ({:?}), by starting: {}",
            plan.connect_timeout,
            hints.join("; ")
        );
    }
    anyhow::anyhow!("the world-server exited with {status}; see its message above")
}

/// The end of a run whose world exited: the agents and the recorder are waited for, and the
/// world's summary read, with the supervisor's faults.
fn finish(
    mut launch: Launch,
    supervisor: &Supervisor,
    mut recording: Recording,
    interrupted: bool,
    bar: &ProgressBar,
) -> anyhow::Result<Option<(RunSummary, Recording)>> {
    if !launch.wait_agents(Duration::from_secs(2)) {
        eprintln!("swarm: some agents did not exit after the run ended; stopping them");
        launch.stop_all(libc::SIGTERM, Duration::from_secs(2));
    }
    // The world waited for the recorder's last acknowledgement, so it is (nearly) done.
    if let Some(s) = launch.wait_recorder(Duration::from_secs(10)) {
        if !s.success() && !recording.given_up {
            say(
                bar,
                format_args!("swarm: the recorder exited with {s}; the trace may be incomplete"),
            );
            recording
                .reasons
                .push(format!("the recorder exited with {s} at the end"));
        }
    }
    let text = launch.world_output().unwrap_or_default();
    if interrupted && text.trim().is_empty() {
        return Ok(None);
    }
    let mut summary: RunSummary =
        serde_json::from_str(text.trim()).context("parsing the world's summary")?;
    summary.faults.kills = supervisor.kills();
    summary.faults.log = supervisor.log.clone();
    Ok(Some((summary, recording)))
}
