//! `swarm run`: one experiment, with a world-server process and robot-agent processes (or
//! the in-process engine), ending with the summary.

use crate::command::run_agents::{external_hint, AgentStart};
use crate::command::run_live::{LiveReport, LiveRun, WatchFlags};
use crate::launch::Launch;
use crate::supervise::{ChaosPlan, RestartPolicy, Supervisor, EXHAUSTED};
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use swarmlab_analysis::report;
use swarmlab_engine::offthread::OffThread;
use swarmlab_engine::Engine;
use swarmlab_ipc::{self as ipc, Side};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::RunSummary;
use swarmlab_protocol::{Config, RunState};
use swarmlab_trace::{file, RecorderOptions, RunEnd, TraceMeta, TraceWriter};
use swarmlab_world_server::flags::ScenarioFlags;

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
    /// Print no progress bar and no summary table (errors still go to stderr, the exit
    /// code still says how the run ended; with --json the JSON is still printed).
    #[arg(short, long)]
    pub quiet: bool,
    /// Run prefix for the iceoryx2 services [default: a fresh unique one].
    #[arg(long)]
    pub run_prefix: Option<String>,
    /// Trace file (MCAP) [default: runs/<model>-seed<seed>-<YYYYmmdd-HHMMSS>.mcap, UTC].
    #[arg(long, value_name = "PATH", conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Do not record a trace.
    #[arg(long)]
    pub no_record: bool,
    /// Draw the Foxglove scene (`/scene`, `/transforms`: robots, pucks and the arena for
    /// the 3D panel) into the trace: 18.7 instead of 15.5 bytes per robot-tick in the paper's
    /// run. Without it, `swarm replay TRACE --live` draws the scene from the trace's records,
    /// and `--live` always serves it.
    #[arg(long, conflicts_with = "no_record")]
    pub scene: bool,
    /// Seconds the set-up may take: the world's services, every agent and the recorder
    /// joining (given to each process as its --connect-timeout).
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub connect_timeout: f64,
    /// Fault injection: kill a random agent process every TICKS ticks.
    #[arg(long, value_name = "TICKS")]
    pub chaos_kill_every: Option<u64>,
    /// Signal of the chaos kills.
    #[arg(long, default_value = "KILL", value_parser = ["KILL", "TERM"])]
    pub chaos_signal: String,
    /// Start a chaos-killed agent again TICKS ticks after the kill (it resumes its robots).
    #[arg(long, value_name = "TICKS")]
    pub chaos_restart_after: Option<u64>,
    /// Seed of the choice of chaos victims [default: the scenario's seed].
    #[arg(long)]
    pub chaos_seed: Option<u64>,
    /// What to do when an agent dies on its own: never restart it, or restart it on failure
    /// (backoff from 100 ms, doubling, at most 5 times per agent).
    #[arg(long, default_value = "never", value_parser = ["never", "on-failure"])]
    pub restart: String,
    /// Leave agent block K to an agent process the user starts (repeatable); the world waits
    /// for its hello up to --connect-timeout. Such a block is not supervised.
    #[arg(long, value_name = "K")]
    pub external_agent: Vec<u32>,
    /// Start CMD instead of robot-agent for every block (split into words as a shell would),
    /// with `--run P --agent K --connect-timeout S` appended and SWARMLAB_RUN, SWARMLAB_AGENT,
    /// SWARMLAB_ROBOTS and SWARMLAB_CONNECT_TIMEOUT in its environment.
    #[arg(long, value_name = "CMD")]
    pub agent_cmd: Option<String>,
    #[command(flatten)]
    pub watch: WatchFlags,
    #[command(flatten)]
    pub remote: crate::command::run_remote::RemoteArgs,
}

impl RunArgs {
    /// The chaos plan and restart policy the flags ask for.
    fn supervision(&self, config: &Config) -> Result<(Option<ChaosPlan>, RestartPolicy), String> {
        let plan =
            match self.chaos_kill_every {
                None if self.chaos_restart_after.is_some() => {
                    return Err("--chaos-restart-after needs --chaos-kill-every".into())
                }
                None => None,
                Some(0) => return Err("--chaos-kill-every must be at least 1 tick".into()),
                Some(_) if self.in_process => return Err(
                    "--chaos-kill-every kills agent processes; it has no meaning with --in-process"
                        .into(),
                ),
                Some(every) => Some(ChaosPlan {
                    every,
                    signal: crate::command::kill::signal_number(&self.chaos_signal),
                    restart_after: self.chaos_restart_after,
                    seed: self.chaos_seed.unwrap_or(config.seed),
                    end: config.steps,
                }),
            };
        crate::command::run_agents::check(
            &self.external_agent,
            self.agent_cmd.is_some(),
            self.in_process,
            config.agents,
        )?;
        let policy = match self.restart.as_str() {
            "on-failure" => RestartPolicy::OnFailure { max: 5 },
            _ => RestartPolicy::Never,
        };
        Ok((plan, policy))
    }
}

/// A finished run: its summary and where its trace is.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The summary.
    pub summary: RunSummary,
    /// The trace file, when the run was recorded.
    pub trace: Option<PathBuf>,
    /// Why the recording is incomplete, when it is (a recorder failed).
    pub recording_incomplete: Option<String>,
    /// Continuations of the trace, written by recorders started again after one died.
    pub continuations: Vec<PathBuf>,
    /// What the live view served and dropped, when the run was served (`--live`).
    pub live: Option<LiveReport>,
}

/// Times `swarm run` starts a recorder again after one died mid-run; after that, the run
/// goes on unrecorded.
pub const RECORDER_RESTARTS: usize = 3;

impl RunReport {
    /// The faults the run ended with, unresolved, one phrase each: agents lost and not
    /// restored, agents out of restarts, an incomplete recording. Empty for a clean run.
    pub fn unresolved_faults(&self) -> Vec<String> {
        let f = &self.summary.faults;
        let mut out = Vec::new();
        let offline = f.agents_lost.saturating_sub(f.restarts);
        if offline > 0 {
            out.push(format!(
                "{offline} agent block{} lost and not restored",
                if offline == 1 { "" } else { "s" }
            ));
        }
        for r in f.log.iter().filter(|r| r.action == EXHAUSTED) {
            out.push(format!(
                "robot-agent {} ran out of restarts at tick {}",
                r.agent, r.tick
            ));
        }
        if let Some(why) = &self.recording_incomplete {
            out.push(format!("the recording is incomplete ({why})"));
        }
        out
    }
}

impl std::ops::Deref for RunReport {
    type Target = RunSummary;
    fn deref(&self) -> &RunSummary {
        &self.summary
    }
}

/// How a run ended.
pub enum Outcome {
    /// Finished, or stopped early by a signal (then `summary.aborted`).
    Done(Box<RunReport>),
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
    let (plan, policy) = match args.supervision(&config) {
        Ok(x) => x,
        Err(e) => return Ok(Outcome::BadInput(e)),
    };
    if let Err(e) = args.watch.check(args.in_process) {
        return Ok(Outcome::BadInput(e));
    }
    let agent_cmd = match args
        .agent_cmd
        .as_deref()
        .map(crate::launch::AgentCmd::parse)
    {
        Some(Err(e)) => return Ok(Outcome::BadInput(e)),
        Some(Ok(c)) => Some(c),
        None => None,
    };
    let net = match args
        .remote
        .plan(&config, args.in_process, agent_cmd.is_some())
    {
        Ok(n) => n,
        Err(e) => return Ok(Outcome::BadInput(e)),
    };
    let mut supervisor = Supervisor::new(plan, policy, config.agents as usize);
    let run = match &args.run_prefix {
        Some(p) => match RunPrefix::new(p) {
            Ok(r) => r,
            Err(e) => return Ok(Outcome::BadInput(e.to_string())),
        },
        None => RunPrefix::unique("run"),
    };
    if !(args.connect_timeout.is_finite() && args.connect_timeout > 0.0) {
        return Ok(Outcome::BadInput(
            "--connect-timeout must be a positive number of seconds".into(),
        ));
    }
    if !args.in_process {
        // What the run needs of the machine, before anything of it starts.
        if let Err(e) = crate::limits::check(&config) {
            return Ok(Outcome::BadInput(e.to_string()));
        }
        if let Err(e) = crate::launch::check_prefix_free(&run) {
            return Ok(Outcome::BadInput(e.to_string()));
        }
    }
    // Before the trace file and any process: a taken port fails the run at once.
    let mut live = LiveRun::start(&args.watch, &config, &run, args.quiet)?;
    let trace = if args.no_record {
        None
    } else {
        let wanted = match &args.record {
            Some(p) => p.clone(),
            None => file::default_path(Path::new("runs"), &config),
        };
        Some(
            file::create_unique(&wanted)
                .with_context(|| format!("creating the trace file {}", wanted.display()))?,
        )
    };
    let bar = progress_bar(config.steps, args.json || args.quiet);
    let mut recording_incomplete = None;
    let mut continuations = Vec::new();
    let (summary, trace) = if args.in_process {
        let mut engine = Engine::new(&config)?;
        match trace {
            None => (
                engine.run(&mut swarmlab_world_server::NoEvents, Some(&stop), |w| {
                    bar.set_position(w.tick())
                }),
                None,
            ),
            Some((path, out)) => {
                let summary =
                    record_in_process(&mut engine, &config, out, &path, args.scene, &stop, &bar)?;
                (summary, Some(path))
            }
        }
    } else {
        let path = trace.map(|(path, _)| path);
        let connect = Duration::from_secs_f64(args.connect_timeout);
        // Blocks left to remote agents are started by nobody here, as external ones.
        let mut external = args.external_agent.clone();
        for &k in &args.remote.remote_agents {
            if !external.contains(&k) {
                external.push(k);
            }
        }
        let agents = AgentStart {
            cmd: agent_cmd,
            external: &external,
            remote: &args.remote.remote_agents,
            net: &net,
            security: args.remote.zenoh_security.as_deref(),
        };
        let watch = Watching {
            scene: args.scene,
            world_args: args.watch.world_args(),
            live: live.as_mut(),
        };
        let procs = run_processes(
            run,
            &config,
            &stop,
            &bar,
            path.as_deref(),
            &mut supervisor,
            connect,
            agents,
            watch,
        );
        match procs {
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
                if let Some(in_use) = e.downcast_ref::<crate::launch::RunInUse>() {
                    return Ok(Outcome::BadInput(in_use.to_string()));
                }
                return Err(e);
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

/// What was recorded: whether the recording is complete and, when it is not, each file
/// (the trace and its continuations) with the ticks it holds, whether it was cut and the
/// samples it lost (read back from the files).
fn recording_json(trace: &Path, report: &RunReport) -> serde_json::Value {
    let Some(why) = &report.recording_incomplete else {
        return serde_json::json!({
            "complete": true,
            "files": [{ "path": trace.display().to_string() }],
        });
    };
    let files: Vec<serde_json::Value> = std::iter::once(trace)
        .chain(report.continuations.iter().map(PathBuf::as_path))
        .map(|p| match swarmlab_trace::read::read_trace(p) {
            Ok(t) => serde_json::json!({
                "path": p.display().to_string(),
                "first_tick": t.robots.first().map(|r| r.tick),
                "last_tick": t.robots.last().map(|r| r.tick),
                "truncated": t.truncated,
                "gaps": t.gaps.len(),
            }),
            Err(e) => serde_json::json!({
                "path": p.display().to_string(),
                "unreadable": e.to_string(),
            }),
        })
        .collect();
    serde_json::json!({ "complete": false, "incomplete": why, "files": files })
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
    out: std::io::BufWriter<std::fs::File>,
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

/// Prints a finished run's summary (and, with `--json`, the trace path as `"trace"`).
pub fn print(report: &RunReport, json: bool) -> anyhow::Result<()> {
    if json {
        let mut v = serde_json::to_value(&report.summary)?;
        if let (Some(obj), Some(trace)) = (v.as_object_mut(), &report.trace) {
            obj.insert(
                "trace".into(),
                serde_json::Value::String(trace.display().to_string()),
            );
            if !report.continuations.is_empty() {
                let files = report.continuations.iter();
                obj.insert(
                    "trace_continuations".into(),
                    files.map(|p| p.display().to_string()).collect(),
                );
            }
            obj.insert("recording".into(), recording_json(trace, report));
        }
        if let (Some(obj), Some(live)) = (v.as_object_mut(), &report.live) {
            obj.insert("live".into(), live.json());
        }
        println!("{}", serde_json::to_string(&v)?);
    } else {
        let mut text = String::new();
        report::render_summary(&report.summary, report::Format::Text, &mut text);
        print!("{text}");
        if let Some(trace) = &report.trace {
            println!("trace: {}", trace.display());
        }
        for more in &report.continuations {
            println!("trace continued in: {}", more.display());
        }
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

#[allow(clippy::too_many_arguments)] // the run's parts, each from its own flag
fn run_processes(
    run: RunPrefix,
    config: &Config,
    stop: &AtomicBool,
    bar: &ProgressBar,
    trace: Option<&Path>,
    supervisor: &mut Supervisor,
    connect_timeout: Duration,
    agents: AgentStart,
    watch: Watching,
) -> anyhow::Result<Option<(RunSummary, Recording)>> {
    let external = agents.external;
    let node = match ipc::node(&run.node("swarm-run")) {
        Err(_) if stop.load(Ordering::Relaxed) => return Ok(None),
        other => other?,
    };
    let started = crate::launch::Start {
        trace,
        scene: watch.scene,
        connect_timeout,
        stop,
        agent_cmd: agents.cmd,
        external,
        world_args: watch
            .world_args
            .iter()
            .chain(&agents.net.world_args)
            .cloned()
            .collect(),
        agent_args: &agents.net.agent_args,
    };
    let local_external: Vec<u32> = external
        .iter()
        .copied()
        .filter(|k| !agents.remote.contains(k))
        .collect();
    if !local_external.is_empty() {
        bar.suspend(|| {
            eprintln!(
                "swarm run: waiting up to {connect_timeout:?} (--connect-timeout) for the external agents of {}",
                external_hint(&run, config, &local_external)
            )
        });
    }
    if let (false, Some(connect)) = (agents.remote.is_empty(), &agents.net.connect) {
        bar.suspend(|| {
            eprintln!(
                "swarm run: waiting up to {connect_timeout:?} (--connect-timeout) for the remote agents; start each on its machine:\n  {}",
                crate::command::run_remote::remote_hint(&run, config, agents.remote, connect, agents.security)
            )
        });
    }
    let mut launch = match Launch::start_recorded(run.clone(), config, &started, &node) {
        Err(_) if stop.load(Ordering::Relaxed) => return Ok(None),
        other => other?,
    };
    if let Some(live) = watch.live {
        live.start_feed(&run, config, connect_timeout);
    }
    let chaos = supervisor.active();
    // Agents whose early exit was reported (block, pid): each exit is said once.
    let mut reported: Vec<(usize, u32)> = Vec::new();
    let mut tick = 0;
    // Whether the world left its set-up (its status said so).
    let mut started = false;
    // What became of the recording.
    let mut recording = Recording::default();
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
                tick = st.tick;
                started |= RunState::from_wire(st.state) != RunState::Waiting;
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
        if !stop.load(Ordering::Relaxed) {
            let seen = supervisor.log.len();
            supervisor.on_tick(tick, &mut launch)?;
            for r in supervisor.log[seen..]
                .iter()
                .filter(|r| r.action == EXHAUSTED)
            {
                let k = r.agent as usize;
                bar.suspend(|| {
                    eprintln!(
                        "swarm: robot-agent {k} crashed at tick {} with no restart left; \
                         its robots stay offline",
                        r.tick
                    )
                });
            }
        }
        let own = launch.agents.iter_mut().enumerate();
        for (k, a) in own
            .filter_map(|(k, a)| Some((k, a.as_mut()?)))
            .filter(|_| !chaos)
        {
            if let Some(s) = a.poll() {
                if !s.success() && !reported.contains(&(k, a.pid())) {
                    bar.suspend(|| eprintln!("swarm: {} exited early ({s})", a.role()));
                    reported.push((k, a.pid()));
                }
            }
        }
        // The world waits for its recorder before tick 0: one that failed then would stall
        // it. Once the run goes, the world goes on without a recorder that died, and so does
        // the run, unrecorded from there.
        // A recorder that dies later is started again (a continuation file from the
        // world's current tick), up to RECORDER_RESTARTS times.
        if let Some(s) = launch.recorder.as_mut().and_then(|r| r.poll()) {
            if !s.success() && !stop.load(Ordering::Relaxed) && !recording.given_up {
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
                        bar.suspend(|| {
                            eprintln!(
                                "swarm: {why}; a new recorder continues the trace in {}",
                                next.display()
                            )
                        });
                        recording
                            .reasons
                            .push(format!("{why}, continued in {}", next.display()));
                        recording.continuations.push(next);
                    }
                    None if full => {
                        let why = format!("the trace's disk is full near tick {tick}");
                        bar.suspend(|| {
                            eprintln!(
                                "swarm: {why}; the recording stopped, the run goes on unrecorded"
                            )
                        });
                        recording.reasons.push(format!("{why}, recording stopped"));
                        recording.given_up = true;
                    }
                    None => {
                        bar.suspend(|| {
                            eprintln!("swarm: {why}; no recorder restart left, the run goes on unrecorded")
                        });
                        recording.reasons.push(format!("{why}, not restarted"));
                        recording.given_up = true;
                    }
                }
            }
        }
        // Under chaos the supervisor follows the world closely (status comes every 16 ticks).
        std::thread::sleep(Duration::from_millis(if chaos { 2 } else { 50 }));
    };
    let interrupted = stop.load(Ordering::Relaxed);
    if !world_status.success() && !interrupted {
        launch.stop_all(libc::SIGTERM, Duration::from_secs(3));
        if !started && !external.is_empty() {
            let mut hints = Vec::new();
            if !local_external.is_empty() {
                hints.push(external_hint(&run, config, &local_external));
            }
            if let (false, Some(connect)) = (agents.remote.is_empty(), &agents.net.connect) {
                hints.push(crate::command::run_remote::remote_hint(
                    &run,
                    config,
                    agents.remote,
                    connect,
                    agents.security,
                ));
            }
            bail!(
                "the world-server exited with {world_status} before the run started; blocks left \
                 to external or remote agents (--external-agent, --remote-agents) must each be \
                 taken within --connect-timeout ({connect_timeout:?}), by starting: {}",
                hints.join("; ")
            );
        }
        bail!("the world-server exited with {world_status}; see its message above");
    }
    if !launch.wait_agents(Duration::from_secs(2)) {
        eprintln!("swarm: some agents did not exit after the run ended; stopping them");
        launch.stop_all(libc::SIGTERM, Duration::from_secs(2));
    }
    // The world waited for the recorder's last acknowledgement, so it is (nearly) done.
    if let Some(s) = launch.wait_recorder(Duration::from_secs(10)) {
        if !s.success() && !recording.given_up {
            bar.suspend(|| {
                eprintln!("swarm: the recorder exited with {s}; the trace may be incomplete")
            });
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

/// What the run does for a person watching: the world-server's flags, and the live view.
struct Watching<'a> {
    /// The recorder draws the Foxglove scene into the trace (`--scene`).
    scene: bool,
    world_args: Vec<String>,
    live: Option<&'a mut LiveRun>,
}

/// What became of a run's recording: every recorder that died, and the continuation files
/// of those started again.
#[derive(Debug, Default)]
struct Recording {
    reasons: Vec<String>,
    continuations: Vec<PathBuf>,
    /// The recorder restarts are used up: the run goes on unrecorded.
    given_up: bool,
}

impl Recording {
    /// Why the recording is incomplete, if it is.
    fn incomplete(&self) -> Option<String> {
        (!self.reasons.is_empty()).then(|| self.reasons.join("; "))
    }
}

#[cfg(test)]
#[path = "run_tests.rs"]
mod tests;
