//! The world-server loop: publishes each tick's frames to every agent block over iceoryx2,
//! waits (event-driven, with a deadline) for their commands, steps the [`World`]. It only
//! moves data in and out; all simulation is in `World::step` and `World::sense`.

use crate::events::WorldEvent;
use crate::summary::summarise;
use crate::trace;
use crate::world::{World, WorldError};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{AllocationStrategy, Node};
use iceoryx2::service::port_factory::publish_subscribe;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use swarmlab_services::command::COMMAND_HELLO;
use swarmlab_services::frame::{FRAME_FINAL, FRAME_SPIN};
use swarmlab_services::info::PROTOCOL_VERSION;
use swarmlab_services::ipc::{self, Ipc, IpcError, Side};
use swarmlab_services::names::RunPrefix;
use swarmlab_services::spin::{Spin, SpinMode};
use swarmlab_services::state::RESUME_VALID;
use swarmlab_services::trace::{ScenarioText, ACK_HELLO, TRACE_FINAL};
use swarmlab_services::RunSummary;
use swarmlab_services::{
    CommandHeader, Config, ControllerState, FrameHeader, PuckRecord, RecorderAck, ResumeHeader,
    RobotCommand, RobotFrame, RobotId, RobotRecord, RunInfo, RunState, TraceEvent, TraceEventKind,
    TraceHeader, WorldStatus,
};

/// Longest single wait on the wake-up listener: a lost wake-up costs at most this.
const WAIT_SLICE: Duration = Duration::from_millis(20);
/// While commands are late, the world checks this often whether their agents still live.
const LIVENESS_CHECK: Duration = Duration::from_millis(50);
/// The longest interval between two liveness checks of one wait.
const LIVENESS_CHECK_MAX: Duration = Duration::from_millis(400);
/// Status (progress) is published every this many ticks.
const STATUS_EVERY: u64 = 16;
/// How long the world waits at the end for the recorder to finish its file.
const RECORDER_FINISH_TIMEOUT: Duration = Duration::from_secs(30);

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
    #[error("no agent connected for robots {missing} within {timeout:?} (start robot-agent --run {run} --robots <range> for each)")]
    AgentsMissing {
        /// The blocks, as robot ranges.
        missing: String,
        /// The wait.
        timeout: Duration,
        /// The run prefix.
        run: String,
    },
    /// The recorder it was told to expect never attached.
    #[error("no recorder attached within {timeout:?}")]
    RecorderMissing {
        /// The wait.
        timeout: Duration,
    },
    /// Stopped by a signal before every agent connected.
    #[error("stopped before the run started")]
    StoppedBeforeStart,
    /// The scenario does not fit the scenario service.
    #[error("the scenario's TOML form is longer than 4096 bytes")]
    ScenarioTooLong,
}

struct AgentPorts {
    block: Range<u32>,
    frames: Publisher<Ipc, [RobotFrame], FrameHeader>,
    commands: Subscriber<Ipc, [RobotCommand], CommandHeader>,
    command_service: publish_subscribe::PortFactory<Ipc, [RobotCommand], CommandHeader>,
    wake: Notifier<Ipc>,
    resume: Publisher<Ipc, [ControllerState], ResumeHeader>,
    connected: bool,
    online: bool,
    answered: bool,
    /// This tick's commands of the block are in the world's command array.
    fresh: bool,
    /// Found dead while the world waited for this tick's commands.
    gone: bool,
}

impl AgentPorts {
    /// The trace event `kind` (joined, left, deadline missed) of this port's block `k`.
    fn event(&self, kind: TraceEventKind, k: usize) -> TraceEvent {
        TraceEvent::agent(kind, k as u32, self.block.start, self.block.end - 1)
    }

    /// Answers a hello with the block's controller states: the world's copies when it has
    /// them (`valid`), so a restarted agent resumes each robot where it left off.
    /// The states are those of the commands in the world's command array, which keeps the
    /// state of the last well-formed command of each robot.
    fn answer_hello(&self, commands: &[RobotCommand], tick: u64, valid: bool) {
        let commands = &commands[self.block.start as usize..self.block.end as usize];
        if let Ok(mut sample) = self.resume.loan_slice_uninit(commands.len()) {
            for (slot, c) in sample.payload_mut().iter_mut().zip(commands) {
                slot.write(c.state);
            }
            // SAFETY: one state written for every slot above.
            let mut sample = unsafe { sample.assume_init() };
            *sample.user_header_mut() = ResumeHeader {
                tick,
                flags: if valid { RESUME_VALID } else { 0 },
                robots: commands.len() as u32,
            };
            let _ = sample.send();
        }
    }
}

/// Counts of agents coming and going, for the summary.
#[derive(Debug, Default, Clone, Copy)]
struct AgentFaults {
    lost: u64,
    rejoined: u64,
}

/// The trace publishers and the recorder's acknowledgements.
struct TracePorts {
    robots: Publisher<Ipc, [RobotRecord], TraceHeader>,
    pucks: Publisher<Ipc, [PuckRecord], TraceHeader>,
    events: Publisher<Ipc, [TraceEvent], TraceHeader>,
    acks: Subscriber<Ipc, RecorderAck, ()>,
    ack_service: publish_subscribe::PortFactory<Ipc, RecorderAck, ()>,
    /// Wakes the recorder: every `wake_every` samples, before waiting on it, at the end.
    wake: Notifier<Ipc>,
    wake_every: u64,
    /// Samples published since the recorder was last woken.
    unannounced: u64,
    seq: u64,
    /// The next trace tick the recorder waits for; `None` while no recorder is attached.
    recorder_next: Option<u64>,
    window: u64,
    /// Events the server adds to the next sample (agents joining, leaving, missing).
    pending: Vec<TraceEvent>,
}

impl TracePorts {
    fn open(node: &Node<Ipc>, run: &RunPrefix, cfg: &Config) -> Result<TracePorts, IpcError> {
        let robots = ipc::trace_robots_service(node, run, cfg.robots, Side::Create)?
            .publisher_builder()
            .initial_max_slice_len(cfg.robots as usize)
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.trace_robots(), e))?;
        let pucks = ipc::trace_pucks_service(node, run, cfg.robots, Side::Create)?
            .publisher_builder()
            .initial_max_slice_len(cfg.pucks.max(1) as usize)
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.trace_pucks(), e))?;
        let events = ipc::trace_events_service(node, run, cfg.robots, Side::Create)?
            .publisher_builder()
            .initial_max_slice_len(64)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.trace_events(), e))?;
        let ack_service = ipc::recorder_ack_service(node, run, Side::Create)?;
        let acks = ack_service
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::new("cannot subscribe to", &run.recorder_ack(), e))?;
        let wake = ipc::trace_wake_service(node, run, Side::Create)?
            .notifier_builder()
            .default_event_id(ipc::EVENT_TRACE)
            .create()
            .map_err(|e| IpcError::new("cannot create notifier on", &run.trace_wake(), e))?;
        let window = swarmlab_services::trace::trace_window(cfg.robots);
        Ok(TracePorts {
            robots,
            pucks,
            events,
            acks,
            ack_service,
            wake,
            // Half the window: the recorder is woken well before the world would wait on it.
            wake_every: (window / 2).max(1),
            unannounced: 0,
            seq: 0,
            recorder_next: None,
            window,
            pending: Vec::with_capacity(cfg.agents as usize * 2),
        })
    }

    /// Reads the recorder's acknowledgements; a hello attaches it.
    fn drain_acks(&mut self) {
        while let Ok(Some(ack)) = self.acks.receive() {
            let ack = *ack.payload();
            if ack.flags & ACK_HELLO != 0 {
                if self.recorder_next.is_none() {
                    eprintln!("world-server: recorder attached at tick {}", ack.next_tick);
                }
                self.recorder_next = Some(ack.next_tick);
            } else if let Some(next) = self.recorder_next.as_mut() {
                *next = (*next).max(ack.next_tick);
            }
        }
    }

    /// Waits while the recorder is more than a window behind `tick`; detaches a recorder
    /// whose process is gone.
    fn pace(&mut self, node: &Node<Ipc>, listener: &Listener<Ipc>, tick: u64) {
        self.drain_acks();
        while let Some(next) = self.recorder_next {
            if tick < next.saturating_add(self.window) {
                return;
            }
            self.wake_recorder();
            if !ipc::publisher_alive(node, &self.ack_service) {
                eprintln!("world-server: the recorder is gone at tick {tick}; going on without it");
                self.recorder_next = None;
                let _ = node.try_cleanup_dead_nodes();
                return;
            }
            let _ = listener.timed_wait(|_| {}, WAIT_SLICE);
            self.drain_acks();
        }
    }

    /// Publishes trace sample `tick`: every robot, every puck, the step's events.
    fn publish(
        &mut self,
        node: &Node<Ipc>,
        listener: &Listener<Ipc>,
        world: &World,
        events: &[WorldEvent],
    ) -> Result<(), IpcError> {
        let tick = world.tick();
        self.pace(node, listener, tick);
        if self.recorder_next.is_none() {
            self.pending.clear();
            return Ok(());
        }
        let header = |count: usize, seq: u64| TraceHeader {
            seq,
            tick,
            count: count as u32,
            ..TraceHeader::default()
        };
        let robots = world.robots();
        let mut sample = self
            .robots
            .loan_slice_uninit(robots.len())
            .map_err(|e| IpcError::new("cannot loan on", "trace/robots", e))?;
        *sample.user_header_mut() = header(robots.len(), self.seq);
        for (i, (slot, r)) in sample.payload_mut().iter_mut().zip(robots).enumerate() {
            trace::write_robot(i as u32, r, slot.write(RobotRecord::default()));
        }
        // SAFETY: every element was written above.
        let _ = unsafe { sample.assume_init() }.send();

        let pucks = world.pucks();
        let mut sample = self
            .pucks
            .loan_slice_uninit(pucks.len())
            .map_err(|e| IpcError::new("cannot loan on", "trace/pucks", e))?;
        *sample.user_header_mut() = header(pucks.len(), self.seq);
        for (slot, p) in sample.payload_mut().iter_mut().zip(pucks) {
            trace::write_puck(p, slot.write(PuckRecord::default()));
        }
        // SAFETY: every element was written above.
        let _ = unsafe { sample.assume_init() }.send();

        let n = events.len() + self.pending.len();
        let mut sample = self
            .events
            .loan_slice_uninit(n)
            .map_err(|e| IpcError::new("cannot loan on", "trace/events", e))?;
        *sample.user_header_mut() = header(n, self.seq);
        let records = events
            .iter()
            .map(trace::event_record)
            .chain(self.pending.drain(..));
        for (slot, e) in sample.payload_mut().iter_mut().zip(records) {
            slot.write(e);
        }
        // SAFETY: `n` records for `n` slots, all written above.
        let _ = unsafe { sample.assume_init() }.send();
        self.seq += 1;
        self.unannounced += 1;
        if self.unannounced >= self.wake_every {
            self.wake_recorder();
        }
        Ok(())
    }

    /// Tells the recorder that samples are waiting (one wake-up for a batch of ticks: the
    /// recorder is not in the lockstep, and a notification per tick would cost the world a
    /// system call per tick).
    fn wake_recorder(&mut self) {
        let _ = self.wake.notify();
        self.unannounced = 0;
    }

    /// Tells the recorder the run is over and waits (bounded) until it has finished its file.
    fn finish(&mut self, node: &Node<Ipc>, listener: &Listener<Ipc>, world: &World) {
        if self.recorder_next.is_none() {
            return;
        }
        if let Ok(sample) = self.robots.loan_slice_uninit(0) {
            let mut sample = sample;
            let mut digest = [0u8; 64];
            let hex = world.digest_hex();
            let n = hex.len().min(64);
            digest[..n].copy_from_slice(&hex.as_bytes()[..n]);
            *sample.user_header_mut() = TraceHeader {
                seq: self.seq,
                tick: world.tick(),
                flags: TRACE_FINAL,
                count: 0,
                digest,
            };
            // SAFETY: an empty slice.
            let _ = unsafe { sample.assume_init() }.send();
        }
        self.wake_recorder();
        let until = Instant::now() + RECORDER_FINISH_TIMEOUT;
        while Instant::now() < until {
            self.drain_acks();
            match self.recorder_next {
                Some(u64::MAX) | None => return,
                Some(_) if !ipc::publisher_alive(node, &self.ack_service) => return,
                Some(_) => {
                    let _ = listener.timed_wait(|_| {}, WAIT_SLICE);
                }
            }
        }
        eprintln!("world-server: the recorder did not finish its file in time");
    }
}

/// Serves one run to completion (or until `stop`), returning its summary.
pub fn serve(opts: &ServerOptions) -> Result<RunSummary, ServerError> {
    let cfg = &opts.config;
    let run = &opts.run;
    let mut world = World::new(cfg)?;
    let node = ipc::node(&run.node("world"))?;
    let agents = cfg.agents as usize;

    let info_service = ipc::info_service(&node, run, agents, Side::Create)?;
    let info = info_service
        .publisher_builder()
        .create()
        .map_err(|e| IpcError::new("cannot create publisher on", &run.info(), e))?;
    let status_service = ipc::status_service(&node, run, Side::Create)?;
    let status = status_service
        .publisher_builder()
        .create()
        .map_err(|e| IpcError::new("cannot create publisher on", &run.status(), e))?;
    let wake_service = ipc::world_wake_service(&node, run, agents, Side::Create)?;
    let listener = wake_service
        .listener_builder()
        .create()
        .map_err(|e| IpcError::new("cannot create listener on", &run.world_wake(), e))?;

    let scenario_service = ipc::scenario_service(&node, run, Side::Create)?;
    let scenario = scenario_service
        .publisher_builder()
        .create()
        .map_err(|e| IpcError::new("cannot create publisher on", &run.scenario(), e))?;
    scenario
        .send_copy(ScenarioText::new(&cfg.to_toml()).ok_or(ServerError::ScenarioTooLong)?)
        .map_err(|e| IpcError::new("cannot publish on", &run.scenario(), e))?;
    let mut tracer = TracePorts::open(&node, run, cfg)?;

    let mut ports = Vec::with_capacity(agents);
    for k in 0..cfg.agents {
        let block = swarmlab_services::layout::block(cfg.robots, cfg.agents, k);
        let frame_service = ipc::frame_service(&node, run, k, Side::Create)?;
        let frames = frame_service
            .publisher_builder()
            .initial_max_slice_len(block.len())
            .max_loaned_samples(1)
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.agent_frame(k), e))?;
        let command_service = ipc::command_service(&node, run, k, Side::Create)?;
        let commands = command_service
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::new("cannot subscribe to", &run.agent_command(k), e))?;
        let wake = ipc::agent_wake_service(&node, run, k, Side::Create)?
            .notifier_builder()
            .default_event_id(ipc::EVENT_FRAMES)
            .create()
            .map_err(|e| IpcError::new("cannot create notifier on", &run.agent_wake(k), e))?;
        let resume = ipc::resume_service(&node, run, k, Side::Create)?
            .publisher_builder()
            .initial_max_slice_len(block.len())
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.agent_resume(k), e))?;
        ports.push(AgentPorts {
            block,
            frames,
            commands,
            command_service,
            wake,
            resume,
            connected: false,
            online: true,
            answered: false,
            fresh: false,
            gone: false,
        });
    }

    info.send_copy(RunInfo {
        protocol: PROTOCOL_VERSION,
        robots: cfg.robots,
        agents: cfg.agents,
        queue_len: cfg.queue_len,
        seed: cfg.seed,
        steps: cfg.steps,
        model: cfg.model.to_wire(),
        pad: [0; 7],
    })
    .map_err(|e| IpcError::new("cannot publish on", &run.info(), e))?;
    let publish_status = |world: &World, state: RunState, online: u32| {
        let foraged = world.robots().iter().fold([0u32; 2], |acc, r| {
            [acc[0] + r.foraged[0], acc[1] + r.foraged[1]]
        });
        let _ = status.send_copy(WorldStatus {
            tick: world.tick(),
            steps: world.config().steps,
            foraged,
            agents_online: online,
            state: state as u8,
            pad: [0; 3],
        });
    };
    publish_status(&world, RunState::Waiting, 0);

    // The commands the next step applies; each keeps the controller state of its robot's
    // last well-formed command (see `take_commands`), which a restarted agent resumes from.
    let mut commands = vec![RobotCommand::default(); cfg.robots as usize];
    let mut faults = AgentFaults::default();
    await_hellos(
        &mut ports,
        &listener,
        &info,
        &scenario,
        &mut tracer,
        &commands,
        opts,
    )?;
    for (k, p) in ports.iter().enumerate() {
        tracer.pending.push(p.event(TraceEventKind::AgentJoined, k));
    }
    let mut events: Vec<WorldEvent> = Vec::with_capacity(64);
    tracer.publish(&node, &listener, &world, &events)?;

    let deadline = Duration::from_millis(cfg.deadline_ms as u64);
    // The world and every agent wait on each other in turn; a recorder needs a core too.
    let recorder = tracer.recorder_next.is_some() as usize;
    let mut spin = Spin::new(agents + 1 + recorder, SpinMode::from_env());
    let started = Instant::now();
    while !world.finished() && !opts.stop.load(Ordering::Relaxed) {
        let tick = world.tick();
        // Agents spin only when the world does: only the world knows the whole lockstep.
        let frame_flags = if spin.enabled() { FRAME_SPIN } else { 0 };
        for (k, p) in ports.iter_mut().enumerate().filter(|(_, p)| !p.online) {
            if take_hello(p) {
                rejoin(&mut world, p, k, &commands, &mut tracer, &mut faults);
            }
        }
        for p in ports.iter_mut() {
            p.answered = !p.online;
            p.fresh = false;
            if !p.online {
                for id in p.block.clone() {
                    world.count_missed(RobotId(id));
                }
            }
            if p.online {
                publish_frames(&mut world, p, tick, frame_flags, run)?;
            }
        }
        let mut round = Round {
            world: &mut world,
            commands: &mut commands,
            tracer: &mut tracer,
            faults: &mut faults,
            run,
            spin: &mut spin,
            frame_flags,
        };
        if !round.collect(&node, &mut ports, &listener, tick, deadline, &opts.stop)? {
            // Stopped while commands were due: the agents are being stopped too, so the
            // tick is not stepped and no agent that exits now counts as lost.
            break;
        }
        for (k, p) in ports.iter_mut().enumerate() {
            if p.answered && !p.gone {
                continue;
            }
            if !p.gone && ipc::publisher_alive(&node, &p.command_service) {
                for id in p.block.clone() {
                    world.count_missed(RobotId(id));
                }
                tracer
                    .pending
                    .push(p.event(TraceEventKind::DeadlineMissed, k));
                eprintln!(
                    "world-server: tick {tick}: agent {k} (robots {}-{}) missed its deadline",
                    p.block.start,
                    p.block.end - 1
                );
            } else {
                p.online = false;
                p.gone = false;
                faults.lost += 1;
                for id in p.block.clone() {
                    world.set_online(RobotId(id), false);
                    world.count_missed(RobotId(id));
                }
                tracer.pending.push(p.event(TraceEventKind::AgentLeft, k));
                let _ = node.try_cleanup_dead_nodes();
                eprintln!(
                    "world-server: tick {tick}: agent {k} (robots {}-{}) is gone; its robots are offline",
                    p.block.start,
                    p.block.end - 1
                );
            }
        }
        // Robots without a command this tick stand still.
        for p in ports.iter().filter(|p| !p.fresh) {
            for id in p.block.clone() {
                let color = world.robots()[id as usize].color.to_wire();
                set_motion(
                    &mut commands[id as usize],
                    &RobotCommand::null(tick, id, color),
                );
            }
        }
        events.clear();
        world.step(&commands, &mut events);
        tracer.publish(&node, &listener, &world, &events)?;
        if world.tick().is_multiple_of(STATUS_EVERY) {
            let _ = info.update_connections();
            let _ = scenario.update_connections();
            let online = ports.iter().filter(|p| p.online).count() as u32;
            publish_status(&world, RunState::Running, online);
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    let tps = if elapsed > 0.0 {
        world.tick() as f64 / elapsed
    } else {
        0.0
    };
    for p in ports.iter_mut().filter(|p| p.online) {
        let _ = publish_frames(&mut world, p, u64::MAX, FRAME_FINAL, run);
    }
    tracer.finish(&node, &listener, &world);
    let online = ports.iter().filter(|p| p.online).count() as u32;
    let state = if world.finished() {
        RunState::Finished
    } else {
        RunState::Aborted
    };
    publish_status(&world, state, online);
    let mut summary = summarise(&world, "multi-process", cfg.agents, tps);
    summary.faults.agents_lost = faults.lost;
    summary.faults.restarts = faults.rejoined;
    Ok(summary)
}

/// Waits until every block's agent has said hello.
fn await_hellos(
    ports: &mut [AgentPorts],
    listener: &Listener<Ipc>,
    info: &Publisher<Ipc, RunInfo, ()>,
    scenario: &Publisher<Ipc, ScenarioText, ()>,
    tracer: &mut TracePorts,
    commands: &[RobotCommand],
    opts: &ServerOptions,
) -> Result<(), ServerError> {
    let until = Instant::now() + opts.connect_timeout;
    loop {
        // A subscriber that joined after the info was sent gets it from the history only
        // once the publisher updates its connections.
        let _ = info.update_connections();
        let _ = scenario.update_connections();
        for p in ports.iter_mut().filter(|p| !p.connected) {
            if take_hello(p) {
                p.answer_hello(commands, 0, false);
                p.connected = true;
            }
        }
        tracer.drain_acks();
        let recorder_ready = !opts.expect_recorder || tracer.recorder_next.is_some();
        if ports.iter().all(|p| p.connected) && recorder_ready {
            return Ok(());
        }
        if opts.stop.load(Ordering::Relaxed) {
            return Err(ServerError::StoppedBeforeStart);
        }
        let now = Instant::now();
        if now >= until {
            if ports.iter().all(|p| p.connected) {
                return Err(ServerError::RecorderMissing {
                    timeout: opts.connect_timeout,
                });
            }
            let missing = ports
                .iter()
                .filter(|p| !p.connected)
                .map(|p| format!("{}-{}", p.block.start, p.block.end - 1))
                .collect::<Vec<_>>()
                .join(", ");
            return Err(ServerError::AgentsMissing {
                missing,
                timeout: opts.connect_timeout,
                run: opts.run.to_string(),
            });
        }
        let _ = listener.timed_wait(|_| {}, (until - now).min(WAIT_SLICE));
    }
}

/// Writes block `p`'s frames for `tick` in place into a loaned sample, sends it and wakes
/// the agent.
fn publish_frames(
    world: &mut World,
    p: &mut AgentPorts,
    tick: u64,
    flags: u32,
    run: &RunPrefix,
) -> Result<(), IpcError> {
    let len = if flags & FRAME_FINAL != 0 {
        0
    } else {
        p.block.len()
    };
    let mut sample = p
        .frames
        .loan_slice_uninit(len)
        .map_err(|e| IpcError::new("cannot loan a frame sample on", "agent frames", e))?;
    *sample.user_header_mut() = FrameHeader {
        tick,
        flags,
        robots: len as u32,
    };
    for (j, slot) in sample.payload_mut().iter_mut().enumerate() {
        let frame = slot.write(RobotFrame::default());
        world.sense(p.block.start + j as u32, frame);
    }
    // SAFETY: every element of the slice was written just above.
    let sample = unsafe { sample.assume_init() };
    sample
        .send()
        .map_err(|e| IpcError::new("cannot send frames of", run.as_str(), e))?;
    p.wake
        .notify()
        .map_err(|e| IpcError::new("cannot wake agent of", run.as_str(), e))?;
    Ok(())
}

/// Drains a block's command subscriber; whether it held a hello.
fn take_hello(p: &mut AgentPorts) -> bool {
    let mut hello = false;
    while let Ok(Some(sample)) = p.commands.receive() {
        hello |= sample.user_header().flags & COMMAND_HELLO != 0;
    }
    hello
}

/// Takes block `k` back online after its agent (restarted) said hello.
fn rejoin(
    world: &mut World,
    p: &mut AgentPorts,
    k: usize,
    commands: &[RobotCommand],
    tracer: &mut TracePorts,
    faults: &mut AgentFaults,
) {
    p.answer_hello(commands, world.tick(), true);
    p.online = true;
    faults.rejoined += 1;
    for id in p.block.clone() {
        world.set_online(RobotId(id), true);
    }
    tracer.pending.push(p.event(TraceEventKind::AgentJoined, k));
    eprintln!(
        "world-server: tick {}: agent {k} (robots {}-{}) is back; its robots resume",
        world.tick(),
        p.block.start,
        p.block.end - 1
    );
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
        let mut check_every = LIVENESS_CHECK;
        let mut next_check = started + check_every;
        loop {
            for (k, p) in ports.iter_mut().enumerate().filter(|(_, p)| !p.answered) {
                let mut hello = false;
                while let Ok(Some(sample)) = p.commands.receive() {
                    let header = sample.user_header();
                    if header.flags & COMMAND_HELLO != 0 {
                        hello = true;
                        continue;
                    }
                    if header.tick != tick {
                        continue;
                    }
                    take_commands(self.world, &p.block, sample.payload(), self.commands, tick);
                    p.answered = true;
                    p.fresh = true;
                }
                if hello && !p.answered {
                    rejoin(self.world, p, k, self.commands, self.tracer, self.faults);
                    publish_frames(self.world, p, tick, FRAME_SPIN & self.frame_flags, self.run)?;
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
            if now >= next_check {
                // A killed agent never answers: find out now rather than at the deadline. The
                // check lists the run's nodes; a long wait (a stalled agent, a long deadline)
                // checks ever less often, so waiting costs next to no CPU.
                check_every = (check_every * 2).min(LIVENESS_CHECK_MAX);
                next_check = now + check_every;
                for p in ports.iter_mut().filter(|p| !p.answered) {
                    if !ipc::publisher_alive(node, &p.command_service) {
                        p.gone = true;
                        p.answered = true;
                    }
                }
                continue;
            }
            let pending = |p: &AgentPorts| !p.answered && p.commands.has_samples().unwrap_or(false);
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

/// Copies block `block`'s commands for `tick` out of the agent's sample into `commands`. A
/// well-formed command (its own robot and tick) is copied whole, with the controller state;
/// any other keeps the state of the robot's last well-formed one (the world refuses the
/// command itself when it steps). Robots the sample is short of stand still.
fn take_commands(
    world: &World,
    block: &Range<u32>,
    got: &[RobotCommand],
    commands: &mut [RobotCommand],
    tick: u64,
) {
    let slots = &mut commands[block.start as usize..block.end as usize];
    let n = got.len().min(slots.len());
    for (i, (slot, cmd)) in (block.start..).zip(slots.iter_mut().zip(&got[..n])) {
        if cmd.robot == i && cmd.tick == tick {
            *slot = *cmd;
        } else {
            set_motion(slot, cmd);
        }
    }
    for (i, slot) in (block.start + n as u32..).zip(&mut slots[n..]) {
        let color = world.robots()[i as usize].color.to_wire();
        set_motion(slot, &RobotCommand::null(tick, i, color));
    }
}

/// Copies every field of `cmd` but the controller state into `slot` (no copy of the state:
/// it is most of a command).
fn set_motion(slot: &mut RobotCommand, cmd: &RobotCommand) {
    let &RobotCommand {
        tick,
        robot,
        grasp,
        turn,
        speed,
        color,
        behaviour,
        shot,
        pad,
        report,
        state: _,
    } = cmd;
    slot.tick = tick;
    slot.robot = robot;
    slot.grasp = grasp;
    slot.turn = turn;
    slot.speed = speed;
    slot.color = color;
    slot.behaviour = behaviour;
    slot.shot = shot;
    slot.pad = pad;
    slot.report = report;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_state(tick: u64, robot: u32, marker: u32) -> RobotCommand {
        let mut c = RobotCommand::null(tick, robot, 0);
        c.speed = 0.1;
        c.state.shots = marker;
        c.state.valid = 1;
        c
    }

    #[test]
    fn commands_keep_the_state_of_the_last_well_formed_one() {
        let world = World::new(&Config::default()).unwrap();
        let block = 2..6;
        let mut commands = vec![RobotCommand::default(); 8];
        let first: Vec<_> = block.clone().map(|i| with_state(7, i, 100 + i)).collect();
        take_commands(&world, &block, &first, &mut commands, 7);
        assert_eq!(commands[2..6], first[..]);

        // Tick 8: robot 2 well formed, robot 3 names the wrong robot, robot 4 the wrong
        // tick, robot 5 is missing from a short sample.
        let second = [
            with_state(8, 2, 900),
            with_state(8, 2, 901),
            with_state(3, 4, 902),
        ];
        take_commands(&world, &block, &second, &mut commands, 8);
        let shots: Vec<u32> = commands[2..6].iter().map(|c| c.state.shots).collect();
        assert_eq!(shots, [900, 103, 104, 105]);
        // The malformed commands themselves are kept for the world to refuse...
        assert_eq!((commands[3].robot, commands[3].tick), (2, 8));
        assert_eq!((commands[4].robot, commands[4].tick), (4, 3));
        // ...and the missing robot stands still.
        assert_eq!((commands[5].robot, commands[5].tick), (5, 8));
        assert_eq!(commands[5].speed, 0.0);
        assert_eq!(
            commands[5].behaviour,
            swarmlab_services::Behaviour::Idle as u8
        );
        // Robots outside the block are untouched.
        assert_eq!(commands[0], RobotCommand::default());
        assert_eq!(commands[6], RobotCommand::default());
    }
}
