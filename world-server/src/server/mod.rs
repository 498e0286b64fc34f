//! The world-server loop: publishes each tick's frames to every agent block over iceoryx2,
//! waits (event-driven, with a deadline) for their commands, steps the [`World`]. It only
//! moves data in and out; all simulation is in `World::step` and `World::sense`.
//!
//! This module owns the loop itself ([`serve`], its set-up and tear-down, the tick round);
//! the agent lifecycle is in `agents`, trace output and recorder pacing in `trace_out`, the
//! run's info, scenario and status ports in `run_ports`, and the pure merging of received
//! commands into the world's command array in `merge`.

mod agents;
mod live_out;
mod merge;
pub mod remote;
mod run_ports;
mod streams;
mod trace_out;

use crate::events::WorldEvent;
use crate::summary::summarise;
use crate::world::{World, WorldError};
use agents::{AgentFaults, AgentPorts, Via};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::Node;
use remote::{RemoteHub, RemoteOptions};
use run_ports::RunPorts;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use swarmlab_ipc::spin::{Spin, SpinMode};
use swarmlab_ipc::{self as ipc, Ipc, IpcError};
use swarmlab_protocol::command::COMMAND_HELLO;
use swarmlab_protocol::frame::FRAME_SPIN;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::RunSummary;
use swarmlab_protocol::{Config, RobotCommand, RunInfo, RunState, TraceEventKind};
use trace_out::TracePorts;

pub use live_out::{parse_realtime, Watch, SIM_TICKS_PER_SECOND};

/// Longest single wait on the wake-up listener: a lost wake-up costs at most this.
const WAIT_SLICE: Duration = Duration::from_millis(20);
/// While commands are late, the world checks this often whether their agents still live.
const LIVENESS_CHECK: Duration = Duration::from_millis(50);
/// The longest interval between two liveness checks of one wait.
const LIVENESS_CHECK_MAX: Duration = Duration::from_millis(400);
/// Status (progress) is published every this many ticks.
const STATUS_EVERY: u64 = 16;

/// How to serve a run.
#[derive(Debug, Clone)]
pub struct ServerOptions {
    /// The run prefix every service name carries.
    pub run: RunPrefix,
    /// The validated scenario.
    pub config: Config,
    /// How long to wait for every agent block to connect before tick 0.
    pub connect_timeout: Duration,
    /// Set from outside (a signal handler) to stop at the next tick boundary: a tick whose
    /// commands are still awaited is abandoned, not stepped.
    pub stop: Arc<AtomicBool>,
    /// Wait for a recorder to attach before tick 0 (as `swarm run` does when recording).
    pub expect_recorder: bool,
    /// A live viewer's samples and real-time pacing (`swarm run --live`, `--realtime`).
    pub watch: Watch,
    /// Also accept agents over the network (Zenoh): listening, or through a router.
    pub remote: Option<RemoteOptions>,
}

/// Why serving a run failed.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// iceoryx2 set-up or transport failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The world could not be built.
    #[error(transparent)]
    World(#[from] WorldError),
    /// Some agent blocks never connected.
    #[error("no agent connected for {missing} within {timeout:?}; start one for each, e.g. `robot-agent --run {run} --agent K` (or an agent of your own, such as `python3 examples/python/wander.py --run {run} --agent K`){network}")]
    AgentsMissing {
        /// The blocks, each as `block K (robots A-B)`.
        missing: String,
        /// The wait.
        timeout: Duration,
        /// The run prefix.
        run: String,
        /// When the world also listens on the network: how a remote agent takes a block.
        network: String,
    },
    /// The recorder it was told to expect never attached.
    #[error("no recorder attached within {timeout:?}")]
    RecorderMissing {
        /// The wait.
        timeout: Duration,
    },
    /// Another world of the same run prefix is live: nothing of its run was touched.
    #[error("run prefix '{run}' is in use by a live world-server{}; choose another prefix", pid.map(|p| format!(" (pid {p})")).unwrap_or_default())]
    RunInUse {
        /// The run prefix.
        run: String,
        /// The live world's process, when known.
        pid: Option<i32>,
    },
    /// Stopped by a signal before every agent connected.
    #[error("stopped before the run started")]
    StoppedBeforeStart,
    /// The network transport of remote agents could not be set up.
    #[error("remote agents: {0}")]
    Remote(#[from] swarmlab_remote::RemoteError),
    /// The scenario does not fit the scenario service.
    #[error("the scenario's TOML form is longer than 4096 bytes")]
    ScenarioTooLong,
}

/// Serves one run to completion (or until `stop`), returning its summary: the set-up
/// (`set_up`), the lockstep, tick by tick, and the tear-down (the agents' final frames,
/// `finish_outputs`, `sum_up`).
pub fn serve(opts: &ServerOptions) -> Result<RunSummary, ServerError> {
    let run = &opts.run;
    let Setup {
        mut world,
        node,
        run_ports,
        mut tracer,
        mut live,
        mut pacer,
        mut ports,
        hub,
        mut commands,
        mut faults,
        mut events,
        deadline,
        mut spin,
    } = set_up(opts)?;
    let listener = &run_ports.listener;
    let started = Instant::now();
    while !world.finished() && !opts.stop.load(Ordering::Relaxed) {
        let tick = world.tick();
        if let Some(p) = pacer.as_mut() {
            p.wait(tick, &opts.stop);
        }
        // Agents spin only when the world does: only the world knows the whole lockstep.
        let frame_flags = if spin.enabled() { FRAME_SPIN } else { 0 };
        agents::rejoin_returning(
            &node,
            &mut world,
            &mut ports,
            &commands,
            &mut tracer,
            &mut faults,
        );
        agents::send_frames(&mut world, &mut ports, tick, frame_flags, run)?;
        let mut round = Round {
            world: &mut world,
            commands: &mut commands,
            tracer: &mut tracer,
            faults: &mut faults,
            run,
            spin: &mut spin,
            frame_flags,
            remote: hub.as_ref(),
        };
        if !round.collect(&node, &mut ports, listener, tick, deadline, &opts.stop)? {
            // Stopped while commands were due: the agents are being stopped too, so the
            // tick is not stepped and no agent that exits now counts as lost.
            break;
        }
        agents::settle_unanswered(
            &node,
            &mut world,
            &mut ports,
            &mut tracer,
            &mut faults,
            tick,
        );
        // Robots without a command this tick stand still.
        for p in ports.iter().filter(|p| !p.fresh) {
            merge::stand_still(&world, &p.block, &mut commands, tick);
        }
        events.clear();
        world.step(&commands, &mut events);
        if let Some(l) = live.as_mut() {
            l.publish(&world, &events, &tracer.pending);
        }
        tracer.publish(&node, listener, &world, &events)?;
        if world.tick().is_multiple_of(STATUS_EVERY) {
            run_ports.update_connections();
            let online = ports.iter().filter(|p| p.online).count() as u32;
            run_ports.publish_status(&world, RunState::Running, online);
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    agents::send_final_frames(&mut world, &mut ports, run);
    finish_outputs(&node, listener, &world, live.as_mut(), &mut tracer);
    Ok(sum_up(&run_ports, &world, &ports, faults, elapsed, opts))
}

/// What the lockstep runs on, from [`set_up`] (in the order it is set up; the loop's
/// variables, dropped in the reverse order).
struct Setup {
    world: World,
    node: Node<Ipc>,
    run_ports: RunPorts,
    tracer: TracePorts,
    live: Option<live_out::LivePorts>,
    pacer: Option<live_out::Pacer>,
    ports: Vec<AgentPorts>,
    /// The Zenoh side, when remote agents may join.
    hub: Option<RemoteHub>,
    /// The commands the next step applies (see [`set_up`]).
    commands: Vec<RobotCommand>,
    faults: AgentFaults,
    /// A tick's world events (cleared every tick, never reallocated in a normal tick).
    events: Vec<WorldEvent>,
    /// The per-tick deadline for an agent's commands.
    deadline: Duration,
    spin: Spin,
}

/// Everything before the loop: the world, the run's services (one world per run prefix),
/// the trace, live and agents' ports, the run information, the remote agents' links, every
/// agent's hello (and the recorder's, if expected) and sample 0 published; then the spin
/// policy for the processes in the lockstep.
fn set_up(opts: &ServerOptions) -> Result<Setup, ServerError> {
    let cfg = &opts.config;
    let run = &opts.run;
    let world = World::new(cfg)?;
    let (node, run_ports) = claim_prefix(run, cfg)?;
    let agents = cfg.agents as usize;
    let mut tracer = TracePorts::open(&node, run, cfg)?;
    let mut live = match opts.watch.live {
        true => Some(live_out::LivePorts::open(&node, run, cfg)?),
        false => None,
    };
    let pacer = opts.watch.realtime.map(live_out::Pacer::new);
    let mut ports = agents::open_ports(&node, run, cfg, &opts.stop)?;
    // Drawn from the system's randomness, not the seed: two runs of one seed differ in it.
    let nonce = rand::random::<u64>();
    let info = run_ports.announce(run, cfg, nonce)?;
    let hub = open_remote(opts, info, &mut ports)?;
    run_ports.publish_status(&world, RunState::Waiting, 0);

    // The commands the next step applies; each keeps the controller state of its robot's
    // last well-formed command (see `merge::take_commands`), which a restarted agent
    // resumes from.
    let commands = vec![RobotCommand::default(); cfg.robots as usize];
    let faults = AgentFaults::default();
    start(&node, &run_ports, &mut ports, &mut tracer, &commands, opts)?;
    // Sample 0, with the agents joining, for the viewer too.
    if let Some(l) = live.as_mut() {
        l.publish(&world, &[], &tracer.pending);
    }
    tracer.publish(&node, &run_ports.listener, &world, &[])?;
    let events: Vec<WorldEvent> = Vec::with_capacity(64);

    let deadline = Duration::from_millis(cfg.deadline_ms as u64);
    // The world and every agent wait on each other in turn; a recorder needs a core too.
    // (Not the live viewer's feed: it is not in the lockstep, and idles while nobody
    // watches; the spin policy's load check sees it when it works.)
    let recorder = tracer.recorder_next.is_some() as usize;
    let spin = Spin::new(agents + 1 + recorder, SpinMode::from_env());
    Ok(Setup {
        world,
        node,
        run_ports,
        tracer,
        live,
        pacer,
        ports,
        hub,
        commands,
        faults,
        events,
        deadline,
        spin,
    })
}

/// The run prefix taken for this world: its node and its run ports. One world per run
/// prefix: a live one is left alone (checked before this world has a node, and again,
/// against a race, by the first service's creation).
fn claim_prefix(run: &RunPrefix, cfg: &Config) -> Result<(Node<Ipc>, RunPorts), ServerError> {
    let in_use = |pid| ServerError::RunInUse {
        run: run.to_string(),
        pid,
    };
    if let Some(pid) = ipc::live_node_pid(&run.node("world")) {
        return Err(in_use(Some(pid)));
    }
    let node = ipc::node(&run.node("world"))?;
    let run_ports = match RunPorts::open(&node, run, cfg) {
        Err(ServerError::Ipc(e)) if e.detail.contains("AlreadyExists") => return Err(in_use(None)),
        other => other?,
    };
    Ok((node, run_ports))
}

/// Remote agents, when the options allow them: a Zenoh session beside the local services,
/// and a link for every block (a block is driven over whichever link its agent's hello
/// comes on).
fn open_remote(
    opts: &ServerOptions,
    info: RunInfo,
    ports: &mut [AgentPorts],
) -> Result<Option<RemoteHub>, ServerError> {
    let hub = match &opts.remote {
        Some(r) => Some(RemoteHub::open(
            r,
            &opts.run,
            info,
            std::time::Instant::now() + opts.connect_timeout,
            &opts.stop,
        )?),
        None => None,
    };
    if let Some(hub) = &hub {
        for (k, p) in ports.iter_mut().enumerate() {
            p.remote = Some(hub.link(k as u32, p.block.clone())?);
        }
    }
    Ok(hub)
}

/// The outputs' ends, after the agents' final frames: the live viewer's last sample, then
/// the trace's final sample (waiting, bounded, for the recorder's file).
fn finish_outputs(
    node: &Node<Ipc>,
    listener: &Listener<Ipc>,
    world: &World,
    live: Option<&mut live_out::LivePorts>,
    tracer: &mut TracePorts,
) {
    if let Some(l) = live {
        l.finish(world);
    }
    tracer.finish(node, listener, world);
}

/// Set-up before tick 0: waits for every agent's hello (and the recorder, if expected),
/// then adds the agents joining to trace sample 0 (a sample without world events), which
/// the caller publishes.
fn start(
    node: &Node<Ipc>,
    run_ports: &RunPorts,
    ports: &mut [AgentPorts],
    tracer: &mut TracePorts,
    commands: &[RobotCommand],
    opts: &ServerOptions,
) -> Result<(), ServerError> {
    agents::await_hellos(node, ports, run_ports, tracer, commands, opts)?;
    for (k, p) in ports.iter().enumerate() {
        tracer.pending.push(p.event(TraceEventKind::AgentJoined, k));
    }
    Ok(())
}

/// Tear-down, once the agents have their final frames and the recorder its file: publishes
/// the final status and sums the run up; `elapsed` is the loop's time in seconds.
fn sum_up(
    run_ports: &RunPorts,
    world: &World,
    ports: &[AgentPorts],
    faults: AgentFaults,
    elapsed: f64,
    opts: &ServerOptions,
) -> RunSummary {
    let tps = if elapsed > 0.0 {
        world.tick() as f64 / elapsed
    } else {
        0.0
    };
    let online = ports.iter().filter(|p| p.online).count() as u32;
    let state = if world.finished() {
        RunState::Finished
    } else {
        RunState::Aborted
    };
    run_ports.publish_status(world, state, online);
    let mut summary = summarise(world, "multi-process", opts.config.agents, tps);
    summary.faults.agents_lost = faults.lost;
    summary.faults.restarts = faults.rejoined;
    summary
}

/// One tick's collection of commands, with what it updates.
struct Round<'a> {
    world: &'a mut World,
    commands: &'a mut [RobotCommand],
    tracer: &'a mut TracePorts,
    faults: &'a mut AgentFaults,
    run: &'a RunPrefix,
    spin: &'a mut Spin,
    /// The flags of this tick's frames.
    frame_flags: u32,
    /// The Zenoh side, when remote agents may join.
    remote: Option<&'a RemoteHub>,
}

impl Round<'_> {
    /// Drains commands until every online block answered `tick` or the deadline passed
    /// (`true`), or until `stop` is set (`false`: the tick is abandoned).
    /// Waits on the listener between drains, never longer than [`WAIT_SLICE`], so a lost
    /// wake-up costs little. A hello from a block means its agent was replaced: the new one
    /// gets the controller states and this tick's frames again.
    fn collect(
        &mut self,
        node: &Node<Ipc>,
        ports: &mut [AgentPorts],
        listener: &Listener<Ipc>,
        tick: u64,
        deadline: Duration,
        stop: &AtomicBool,
    ) -> Result<bool, IpcError> {
        let started = Instant::now();
        let until = started + deadline;
        let remote = self.remote;
        let mut check_every = LIVENESS_CHECK;
        let mut next_check = started + check_every;
        loop {
            for (k, p) in ports.iter_mut().enumerate().filter(|(_, p)| !p.answered) {
                let mut hellos: [Option<Via>; 4] = [None; 4];
                let mut n_hellos = 0;
                let mut got = false;
                let owner = p.via;
                let block = p.block.clone();
                let (world, commands) = (&*self.world, &mut *self.commands);
                p.drain(|header, payload, via| {
                    if header.flags & COMMAND_HELLO != 0 {
                        if n_hellos < hellos.len() {
                            hellos[n_hellos] = Some(via);
                            n_hellos += 1;
                        }
                        return;
                    }
                    // Only the block's owner commands it; only this tick counts.
                    if via != owner || header.tick != tick {
                        return;
                    }
                    merge::take_commands(world, &block, payload, commands, tick);
                    got = true;
                });
                if got {
                    p.answered = true;
                    p.fresh = true;
                }
                for via in hellos.into_iter().flatten() {
                    if !p.answered && p.admit(node, via, k) {
                        agents::rejoin(
                            self.world,
                            p,
                            k,
                            self.commands,
                            self.tracer,
                            self.faults,
                            via,
                        );
                        let flags = FRAME_SPIN & self.frame_flags;
                        agents::publish_frames(self.world, p, tick, flags, self.run)?;
                    }
                }
            }
            if ports.iter().all(|p| p.answered) {
                return Ok(true);
            }
            if stop.load(Ordering::Relaxed) {
                return Ok(false);
            }
            let now = Instant::now();
            if now >= until {
                return Ok(true);
            }
            let remote_changed = remote.is_some_and(|r| r.take_changed());
            if now >= next_check || remote_changed {
                // A killed agent never answers: find out now rather than at the deadline. The
                // check lists the run's nodes; a long wait (a stalled agent, a long deadline)
                // checks ever less often, so waiting costs next to no CPU.
                check_every = (check_every * 2).min(LIVENESS_CHECK_MAX);
                next_check = now + check_every;
                agents::mark_dead(node, ports);
                continue;
            }
            let pending = |p: &AgentPorts| !p.answered && p.pending();
            if self.spin.until(|| ports.iter().any(pending)) {
                // Commands are here; take the wake-ups that came with them, without blocking.
                let _ = listener.try_wait(|_| {});
                continue;
            }
            let _ =
                listener.timed_wait(|_| {}, (until - now).min(WAIT_SLICE).min(next_check - now));
        }
    }
}
