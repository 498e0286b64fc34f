//! The agent's side of shared memory: a [`WorldLink`] over the run's iceoryx2 services,
//! found by polling for the world, the block claimed through its command service (which
//! admits a single publisher, so a second claimant is refused), every sample loaned and
//! written in place.

use crate::link::{
    check_info, resolve_block, AgentError, AgentOptions, Answer, BlockSelect, Joined, WorldLink,
    JOIN_POLL, JOIN_POLL_MAX, WAIT_SLICE,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;
use iceoryx2::service::port_factory::publish_subscribe;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use swarmlab_ipc::spin::Spin;
use swarmlab_ipc::watch::PeerWatch;
use swarmlab_ipc::{self as ipc, Ipc, IpcError, Side};
use swarmlab_protocol::command::COMMAND_HELLO;
use swarmlab_protocol::layout;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{
    CommandHeader, ControllerState, FrameHeader, ResumeHeader, RobotCommand, RobotFrame, RunInfo,
};

/// The world over shared memory: iceoryx2 ports, every sample loaned and written in place.
pub(crate) struct LocalLink {
    k: u32,
    run: RunPrefix,
    node: Node<Ipc>,
    info_service: InfoService,
    world: Option<PeerWatch>,
    commands: Publisher<Ipc, [RobotCommand], CommandHeader>,
    frames: Subscriber<Ipc, [RobotFrame], FrameHeader>,
    wake: Listener<Ipc>,
    resume: Subscriber<Ipc, [ControllerState], ResumeHeader>,
    world_wake: Notifier<Ipc>,
}

/// The run's information service, as the world offers it.
type InfoService = publish_subscribe::PortFactory<Ipc, RunInfo, ()>;

impl LocalLink {
    /// Finds the world, learns the run and claims the block (its command service admits
    /// one publisher); `None` when stopped by a signal meanwhile.
    pub(crate) fn join(opts: &AgentOptions) -> Result<Option<Joined<LocalLink>>, AgentError> {
        let run = &opts.run;
        let spec = match opts.select {
            BlockSelect::Agent(k) => format!("agent-{k}"),
            BlockSelect::Robots(a, b) => format!("robots-{a}-{b}"),
        };
        // Many agents start at once: node creation may take long on a busy machine, and no
        // agent clears dead nodes unless one holds its block (below).
        let node = ipc::node_with(&run.node(&spec), opts.connect_timeout, false)?;

        // Find the world and learn the run.
        let started = Instant::now();
        let Some((info_service, info)) = find_world(&node, opts, started)? else {
            return Ok(None);
        };
        check_info(&info)?;
        let k = resolve_block(opts.select, &info)?;
        // The world's process, watched without listing every node at each check.
        let world = PeerWatch::of_publisher(&node, &info_service);

        // Every service is waited for within the connect time: a restarted agent can find
        // one not openable for a moment while the dead agent's resources are cleaned up.
        let until = started + opts.connect_timeout;
        let Some(commands) = claim(&node, opts, &info, k, until)? else {
            return Ok(None);
        };
        let link = open_ports(node, opts, &info, k, until, (info_service, world, commands))?;
        Ok(Some(Joined { info, k, link }))
    }
}

/// Waits for the world's run information (from `started`, within the connect time); `None`
/// when stopped by a signal meanwhile.
fn find_world(
    node: &Node<Ipc>,
    opts: &AgentOptions,
    started: Instant,
) -> Result<Option<(InfoService, RunInfo)>, AgentError> {
    let run = &opts.run;
    let mut poll = JOIN_POLL;
    let info_service = loop {
        match ipc::info_service(node, run, 0, Side::Open) {
            Ok(s) => break s,
            Err(_) if started.elapsed() < opts.connect_timeout => {
                if opts.stop.load(Ordering::Relaxed) {
                    return Ok(None);
                }
                std::thread::sleep(poll);
                poll = (poll * 2).min(JOIN_POLL_MAX);
            }
            Err(e) => {
                return Err(AgentError::NoWorld {
                    run: run.to_string(),
                    waited: opts.connect_timeout,
                    last: e.to_string(),
                })
            }
        }
    };
    let info_sub = info_service
        .subscriber_builder()
        .history_request(1)
        .create()
        .map_err(|e| IpcError::new("cannot subscribe to", &run.info(), e))?;
    let info: RunInfo = loop {
        if let Ok(Some(sample)) = info_sub.receive() {
            break *sample.payload();
        }
        if started.elapsed() >= opts.connect_timeout {
            return Err(AgentError::NoWorld {
                run: run.to_string(),
                waited: opts.connect_timeout,
                last: "the world published no run information".into(),
            });
        }
        if opts.stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        std::thread::sleep(JOIN_POLL);
    };
    Ok(Some((info_service, info)))
}

/// Claims block `k`: the command service admits one publisher. `None` when stopped by a
/// signal meanwhile.
fn claim(
    node: &Node<Ipc>,
    opts: &AgentOptions,
    info: &RunInfo,
    k: u32,
    until: Instant,
) -> Result<Option<Publisher<Ipc, [RobotCommand], CommandHeader>>, AgentError> {
    let (run, stop) = (&opts.run, &*opts.stop);
    let block = layout::block(info.robots, info.agents, k);
    let command_service = ipc::open_waiting(until, stop, || {
        ipc::command_service(node, run, k, Side::Open)
    })?;
    let owned = || AgentError::AlreadyOwned {
        first: block.start,
        last: block.end - 1,
        run: run.to_string(),
    };
    loop {
        match command_service
            .publisher_builder()
            .initial_max_slice_len(block.len())
            .max_loaned_samples(1)
            .create()
        {
            Ok(p) => return Ok(Some(p)),
            // Held by a live agent: refused. Held by a dead one (killed, and this is its
            // restart): its node is cleared, by this agent or the world, and the block is
            // claimed again.
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers) => {
                if ipc::publisher_alive(node, &command_service) || Instant::now() >= until {
                    return Err(owned());
                }
                if !ipc::clear_dead_publisher(node, &command_service) {
                    std::thread::sleep(Duration::from_millis(10));
                }
                if stop.load(Ordering::Relaxed) {
                    return Ok(None);
                }
            }
            Err(e) => {
                return Err(IpcError::new("cannot publish on", &run.agent_command(k), e).into())
            }
        }
    }
}

/// The block's other ports (frames, wake-up, resume, the world's wake-up), each waited for
/// until `until`, and the link made of them all.
fn open_ports(
    node: Node<Ipc>,
    opts: &AgentOptions,
    info: &RunInfo,
    k: u32,
    until: Instant,
    (info_service, world, commands): (
        InfoService,
        Option<PeerWatch>,
        Publisher<Ipc, [RobotCommand], CommandHeader>,
    ),
) -> Result<LocalLink, AgentError> {
    let (run, stop) = (&opts.run, &*opts.stop);
    let frames = ipc::open_waiting(until, stop, || {
        ipc::frame_service(&node, run, k, Side::Open)
    })?
    .subscriber_builder()
    .create()
    .map_err(|e| IpcError::new("cannot subscribe to", &run.agent_frame(k), e))?;
    let wake = ipc::open_waiting(until, stop, || {
        ipc::agent_wake_service(&node, run, k, Side::Open)
    })?
    .listener_builder()
    .create()
    .map_err(|e| IpcError::new("cannot listen on", &run.agent_wake(k), e))?;
    let resume = ipc::open_waiting(until, stop, || {
        ipc::resume_service(&node, run, k, Side::Open)
    })?
    .subscriber_builder()
    .create()
    .map_err(|e| IpcError::new("cannot subscribe to", &run.agent_resume(k), e))?;
    let world_wake = ipc::open_waiting(until, stop, || {
        ipc::world_wake_service(&node, run, info.agents as usize, Side::Open)
    })?
    .notifier_builder()
    .default_event_id(ipc::EVENT_COMMANDS)
    .create()
    .map_err(|e| IpcError::new("cannot notify on", &run.world_wake(), e))?;
    Ok(LocalLink {
        k,
        run: run.clone(),
        node,
        info_service,
        world,
        commands,
        frames,
        wake,
        resume,
        world_wake,
    })
}

impl WorldLink for LocalLink {
    fn hello(&mut self) -> Result<(), AgentError> {
        let run = &self.run;
        let mut hello = self
            .commands
            .loan_slice_uninit(0)
            .map_err(|e| IpcError::new("cannot loan on", &run.agent_command(self.k), e))?;
        *hello.user_header_mut() = CommandHeader {
            tick: 0,
            agent: self.k,
            flags: COMMAND_HELLO,
        };
        // SAFETY: a slice of length zero has nothing to initialise.
        unsafe { hello.assume_init() }
            .send()
            .map_err(|e| IpcError::new("cannot send on", &run.agent_command(self.k), e))?;
        let _ = self.world_wake.notify();
        Ok(())
    }

    fn resume(
        &mut self,
        wait: Duration,
    ) -> Result<Option<(ResumeHeader, Vec<ControllerState>)>, AgentError> {
        if let Ok(Some(sample)) = self.resume.receive() {
            return Ok(Some((*sample.user_header(), sample.payload().to_vec())));
        }
        let _ = self.wake.timed_wait(|_| {}, wait);
        Ok(None)
    }

    fn wait(&mut self, spin: &mut Spin, world_spins: bool) {
        let frames = &self.frames;
        if world_spins && spin.until(|| frames.has_samples().unwrap_or(false)) {
            // The frames are here; take the wake-up that came with them, without blocking.
            let _ = self.wake.try_wait(|_| {});
        } else {
            let _ = self.wake.timed_wait(|_| {}, WAIT_SLICE);
        }
    }

    fn take_frame(
        &mut self,
        mut judge: impl FnMut(&FrameHeader, usize) -> Result<Answer, AgentError>,
        mut decide: impl FnMut(usize, &RobotFrame) -> RobotCommand,
    ) -> Result<Option<Answer>, AgentError> {
        let Ok(Some(sample)) = self.frames.receive() else {
            return Ok(None);
        };
        let header = *sample.user_header();
        let got = sample.payload();
        let answer = judge(&header, got.len())?;
        if answer != Answer::Commands {
            return Ok(Some(answer));
        }
        let run = &self.run;
        let mut out = self
            .commands
            .loan_slice_uninit(got.len())
            .map_err(|e| IpcError::new("cannot loan on", &run.agent_command(self.k), e))?;
        *out.user_header_mut() = CommandHeader {
            tick: header.tick,
            agent: self.k,
            flags: 0,
        };
        for (i, (slot, frame)) in out.payload_mut().iter_mut().zip(got).enumerate() {
            slot.write(decide(i, frame));
        }
        // SAFETY: every element was written in the loop above.
        unsafe { out.assume_init() }
            .send()
            .map_err(|e| IpcError::new("cannot send on", &run.agent_command(self.k), e))?;
        let _ = self.world_wake.notify();
        Ok(Some(Answer::Commands))
    }

    fn world_alive(&mut self) -> bool {
        match &self.world {
            Some(w) => w.alive(&self.node, &self.info_service),
            None => ipc::publisher_alive(&self.node, &self.info_service),
        }
    }

    fn world_gone_how(&mut self) -> String {
        "its process ended".into()
    }
}
