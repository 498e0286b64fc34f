//! The agent lifecycle: each block's ports ([`AgentPorts`]), the hellos before tick 0, the
//! frames sent every tick, a restarted agent rejoining and resuming its robots' controller
//! states, the liveness checks that tell a late agent from a dead one, and the counts of
//! agents coming and going ([`AgentFaults`]).

use super::remote::RemoteLink;
use super::run_ports::RunPorts;
use super::trace_out::TracePorts;
use super::{ServerError, ServerOptions, WAIT_SLICE};
use crate::world::World;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;
use iceoryx2::service::port_factory::publish_subscribe;
use std::ops::Range;
use std::sync::atomic::Ordering;
use std::time::Instant;
use swarmlab_ipc::watch::PeerWatch;
use swarmlab_ipc::{self as ipc, Ipc, IpcError, Side};
use swarmlab_protocol::command::COMMAND_HELLO;
use swarmlab_protocol::frame::{FRAME_FINAL, FRAME_SPIN};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::state::{RESUME_REFUSED, RESUME_VALID};
use swarmlab_protocol::{
    CommandHeader, Config, ControllerState, FrameHeader, ResumeHeader, RobotCommand, RobotFrame,
    RobotId, TraceEvent, TraceEventKind,
};

/// The link a block's agent drives it over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Via {
    /// Shared memory (iceoryx2).
    Local,
    /// The network (Zenoh), by the agent process with this id.
    Remote(u64),
}

/// One agent block's ports and where its agent stands.
pub(super) struct AgentPorts {
    pub(super) block: Range<u32>,
    frames: Publisher<Ipc, [RobotFrame], FrameHeader>,
    pub(super) commands: Subscriber<Ipc, [RobotCommand], CommandHeader>,
    command_service: publish_subscribe::PortFactory<Ipc, [RobotCommand], CommandHeader>,
    wake: Notifier<Ipc>,
    resume: Publisher<Ipc, [ControllerState], ResumeHeader>,
    connected: bool,
    pub(super) online: bool,
    pub(super) answered: bool,
    /// This tick's commands of the block are in the world's command array.
    pub(super) fresh: bool,
    /// Found dead while the world waited for this tick's commands.
    gone: bool,
    /// The process of the agent that said the last hello, taken at the first liveness
    /// check after it: asking it costs a `poll`, not a listing of every node.
    owner: Option<PeerWatch>,
    /// The block's Zenoh link, when the world accepts remote agents.
    pub(super) remote: Option<RemoteLink>,
    /// The link of the agent that said the last accepted hello.
    pub(super) via: Via,
}

impl Via {
    fn name(self) -> &'static str {
        match self {
            Via::Local => "shared memory",
            Via::Remote(_) => "the network",
        }
    }
}

impl AgentPorts {
    /// Opens block `k`'s ports: its frames, commands, wake-up and resume services.
    fn open(
        node: &Node<Ipc>,
        run: &RunPrefix,
        cfg: &Config,
        k: u32,
    ) -> Result<AgentPorts, IpcError> {
        let block = swarmlab_protocol::layout::block(cfg.robots, cfg.agents, k);
        let frame_service = ipc::frame_service(node, run, k, Side::Create)?;
        let frames = frame_service
            .publisher_builder()
            .initial_max_slice_len(block.len())
            .max_loaned_samples(1)
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.agent_frame(k), e))?;
        let command_service = ipc::command_service(node, run, k, Side::Create)?;
        let commands = command_service
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::new("cannot subscribe to", &run.agent_command(k), e))?;
        let wake = ipc::agent_wake_service(node, run, k, Side::Create)?
            .notifier_builder()
            .default_event_id(ipc::EVENT_FRAMES)
            .create()
            .map_err(|e| IpcError::new("cannot create notifier on", &run.agent_wake(k), e))?;
        let resume = ipc::resume_service(node, run, k, Side::Create)?
            .publisher_builder()
            .initial_max_slice_len(block.len())
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.agent_resume(k), e))?;
        Ok(AgentPorts {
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
            owner: None,
            remote: None,
            via: Via::Local,
        })
    }

    /// Whether some commands (or a hello) wait on either link.
    pub(super) fn pending(&self) -> bool {
        self.commands.has_samples().unwrap_or(false)
            || self.remote.as_ref().is_some_and(|r| r.pending())
    }

    /// Hands every received command sample to `f` (header, commands, link): the local
    /// samples in place, then the remote messages, checked and copied out.
    pub(super) fn drain(&mut self, mut f: impl FnMut(&CommandHeader, &[RobotCommand], Via)) {
        while let Ok(Some(sample)) = self.commands.receive() {
            f(sample.user_header(), sample.payload(), Via::Local);
        }
        if let Some(r) = &mut self.remote {
            r.drain(|h, c, peer| f(h, c, Via::Remote(peer)));
        }
    }

    /// Whether a hello that came over `via` may take the block: not while another live
    /// agent drives it (two local agents exclude each other through the single publisher
    /// of the commands service; a remote one and any other are told apart here). A refused
    /// agent is told so and the refusal logged.
    pub(super) fn admit(&mut self, node: &Node<Ipc>, via: Via, k: usize) -> bool {
        let taken = self.connected && self.via != via && self.owner_alive(node);
        if !taken {
            return true;
        }
        eprintln!(
            "world-server: refused a second agent for block {k} (robots {}-{}, over {}): {} drives it",
            self.block.start,
            self.block.end - 1,
            via.name(),
            match self.via {
                Via::Local => "a live local agent".to_string(),
                Via::Remote(p) => format!("the live remote agent {p:016x}"),
            }
        );
        match via {
            Via::Remote(peer) => {
                if let Some(r) = &mut self.remote {
                    r.answer(peer, 0, &[], false, true);
                }
            }
            Via::Local => self.send_resume(&[], 0, RESUME_REFUSED),
        }
        false
    }

    /// Whether the process that drives this block still runs.
    fn owner_alive(&mut self, node: &Node<Ipc>) -> bool {
        if let Via::Remote(peer) = self.via {
            return self.remote.as_ref().is_some_and(|r| r.alive(peer));
        }
        if self.owner.is_none() {
            self.owner = PeerWatch::of_publisher(node, &self.command_service);
        }
        match &self.owner {
            Some(w) => w.alive(node, &self.command_service),
            None => false,
        }
    }

    /// The trace event `kind` (joined, left, deadline missed) of this port's block `k`.
    pub(super) fn event(&self, kind: TraceEventKind, k: usize) -> TraceEvent {
        TraceEvent::agent(kind, k as u32, self.block.start, self.block.end - 1)
    }

    /// Answers a hello with the block's controller states: the world's copies when it has
    /// them (`valid`), so a restarted agent resumes each robot where it left off.
    /// The states are those of the commands in the world's command array, which keeps the
    /// state of the last well-formed command of each robot.
    fn answer_hello(&mut self, commands: &[RobotCommand], tick: u64, valid: bool, via: Via) {
        // A new owner: its process is looked up at the next liveness check.
        self.owner = None;
        self.via = via;
        let commands = &commands[self.block.start as usize..self.block.end as usize];
        let flags = if valid { RESUME_VALID } else { 0 };
        match via {
            Via::Local => self.send_resume(commands, tick, flags),
            Via::Remote(peer) => {
                if let Some(r) = &mut self.remote {
                    r.answer(peer, tick, commands, valid, false);
                }
            }
        }
    }

    /// Sends the block's controller states (those of `commands`) over iceoryx2.
    fn send_resume(&mut self, commands: &[RobotCommand], tick: u64, flags: u32) {
        if let Ok(mut sample) = self.resume.loan_slice_uninit(commands.len()) {
            for (slot, c) in sample.payload_mut().iter_mut().zip(commands) {
                slot.write(c.state);
            }
            // SAFETY: one state written for every slot above.
            let mut sample = unsafe { sample.assume_init() };
            *sample.user_header_mut() = ResumeHeader {
                tick,
                flags,
                robots: commands.len() as u32,
            };
            let _ = sample.send();
        }
    }
}

/// Counts of agents coming and going, for the summary.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct AgentFaults {
    pub(super) lost: u64,
    pub(super) rejoined: u64,
}

/// Opens the ports of every agent block, in block order; gives up when `stop` is set (a
/// signal while many blocks are being set up).
pub(super) fn open_ports(
    node: &Node<Ipc>,
    run: &RunPrefix,
    cfg: &Config,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Vec<AgentPorts>, ServerError> {
    let mut ports = Vec::with_capacity(cfg.agents as usize);
    for k in 0..cfg.agents {
        if stop.load(Ordering::Relaxed) {
            return Err(ServerError::StoppedBeforeStart);
        }
        ports.push(AgentPorts::open(node, run, cfg, k)?);
    }
    Ok(ports)
}

/// Waits until every block's agent has said hello.
pub(super) fn await_hellos(
    node: &Node<Ipc>,
    ports: &mut [AgentPorts],
    run_ports: &RunPorts,
    tracer: &mut TracePorts,
    commands: &[RobotCommand],
    opts: &ServerOptions,
) -> Result<(), ServerError> {
    let until = Instant::now() + opts.connect_timeout;
    loop {
        // A subscriber that joined after the info was sent gets it from the history only
        // once the publisher updates its connections.
        run_ports.update_connections();
        for (k, p) in ports.iter_mut().enumerate() {
            if let Some(via) = take_hello(node, p, k) {
                if !p.connected {
                    p.answer_hello(commands, 0, false, via);
                    p.connected = true;
                }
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
                .enumerate()
                .filter(|(_, p)| !p.connected)
                .map(|(k, p)| format!("block {k} (robots {}-{})", p.block.start, p.block.end - 1))
                .collect::<Vec<_>>()
                .join(", ");
            let network = opts
                .remote
                .as_ref()
                .map(|r| {
                    format!(
                        "; or, from another machine, `robot-agent --zenoh-connect {}{} --run {} --agent K`",
                        r.topology.agent_endpoint(),
                        if r.security.is_some() { " --zenoh-security FILE" } else { "" },
                        opts.run
                    )
                })
                .unwrap_or_default();
            return Err(ServerError::AgentsMissing {
                missing,
                timeout: opts.connect_timeout,
                run: opts.run.to_string(),
                network,
            });
        }
        let _ = run_ports
            .listener
            .timed_wait(|_| {}, (until - now).min(WAIT_SLICE));
    }
}

/// Starts tick `tick` for every block: an offline block counts as answered (its robots
/// miss the tick), an online one gets its frames.
pub(super) fn send_frames(
    world: &mut World,
    ports: &mut [AgentPorts],
    tick: u64,
    frame_flags: u32,
    run: &RunPrefix,
) -> Result<(), IpcError> {
    for p in ports.iter_mut() {
        p.answered = !p.online;
        p.fresh = false;
        if !p.online {
            for id in p.block.clone() {
                world.count_missed(RobotId(id));
            }
        }
        if p.online {
            publish_frames(world, p, tick, frame_flags, run)?;
        }
    }
    Ok(())
}

/// Writes block `p`'s frames for `tick` in place into a loaned sample, sends it and wakes
/// the agent.
pub(super) fn publish_frames(
    world: &mut World,
    p: &mut AgentPorts,
    tick: u64,
    flags: u32,
    run: &RunPrefix,
) -> Result<(), IpcError> {
    let final_ = flags & FRAME_FINAL != 0;
    if let (Via::Remote(_), Some(r)) = (p.via, &mut p.remote) {
        // A remote agent never spins: its wake-up comes over the network.
        return r
            .publish_frames(world, &p.block, tick, flags & !FRAME_SPIN, final_)
            .map_err(|e| IpcError::new("cannot send frames of", run.as_str(), e));
    }
    let len = if final_ { 0 } else { p.block.len() };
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

/// Sends every online block its final frames (no robots): the run is over.
pub(super) fn send_final_frames(world: &mut World, ports: &mut [AgentPorts], run: &RunPrefix) {
    for p in ports.iter_mut().filter(|p| p.online) {
        let _ = publish_frames(world, p, u64::MAX, FRAME_FINAL, run);
    }
}

/// Drains a block's commands; the link of the last admitted hello among them, if any.
fn take_hello(node: &Node<Ipc>, p: &mut AgentPorts, k: usize) -> Option<Via> {
    let mut hellos: [Option<Via>; 4] = [None; 4];
    let mut n = 0;
    p.drain(|header, _, via| {
        if header.flags & COMMAND_HELLO != 0 && n < hellos.len() {
            hellos[n] = Some(via);
            n += 1;
        }
    });
    let mut admitted = None;
    for via in hellos.into_iter().flatten() {
        if p.admit(node, via, k) {
            admitted = Some(via);
        }
    }
    admitted
}

/// Takes back online every offline block whose agent (restarted) said hello.
pub(super) fn rejoin_returning(
    node: &Node<Ipc>,
    world: &mut World,
    ports: &mut [AgentPorts],
    commands: &[RobotCommand],
    tracer: &mut TracePorts,
    faults: &mut AgentFaults,
) {
    for (k, p) in ports.iter_mut().enumerate().filter(|(_, p)| !p.online) {
        if let Some(via) = take_hello(node, p, k) {
            rejoin(world, p, k, commands, tracer, faults, via);
        }
    }
}

/// Takes block `k` back online after its agent (restarted) said hello.
pub(super) fn rejoin(
    world: &mut World,
    p: &mut AgentPorts,
    k: usize,
    commands: &[RobotCommand],
    tracer: &mut TracePorts,
    faults: &mut AgentFaults,
    via: Via,
) {
    p.answer_hello(commands, world.tick(), true, via);
    p.online = true;
    faults.rejoined += 1;
    for id in p.block.clone() {
        world.set_online(RobotId(id), true);
    }
    tracer.pending.push(p.event(TraceEventKind::AgentJoined, k));
    eprintln!(
        "world-server: tick {}: agent {k} (robots {}-{}) is back over {}; its robots resume",
        world.tick(),
        p.block.start,
        p.block.end - 1,
        via.name()
    );
}

/// Marks every block that has not answered and whose agent is dead as gone (and answered:
/// nothing more is awaited from it).
pub(super) fn mark_dead(node: &Node<Ipc>, ports: &mut [AgentPorts]) {
    for p in ports.iter_mut().filter(|p| !p.answered) {
        if !p.owner_alive(node) {
            p.gone = true;
            p.answered = true;
        }
    }
}

/// After tick `tick`'s commands were collected, settles every block that did not answer:
/// one whose agent still lives missed its deadline; one whose agent is gone goes offline,
/// with its robots.
pub(super) fn settle_unanswered(
    node: &Node<Ipc>,
    world: &mut World,
    ports: &mut [AgentPorts],
    tracer: &mut TracePorts,
    faults: &mut AgentFaults,
    tick: u64,
) {
    for (k, p) in ports.iter_mut().enumerate() {
        if p.answered && !p.gone {
            continue;
        }
        if !p.gone && p.owner_alive(node) {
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
            if p.via == Via::Local {
                let _ = node.try_cleanup_dead_nodes();
            }
            eprintln!(
                "world-server: tick {tick}: agent {k} (robots {}-{}) is gone; its robots are offline",
                p.block.start,
                p.block.end - 1
            );
        }
    }
}
