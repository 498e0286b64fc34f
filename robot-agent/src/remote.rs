//! The agent's side of the network transport (Zenoh): a [`WorldLink`] that joins a world
//! listening with `--zenoh-listen`, or one connected to the same Zenoh router (the agent is
//! a Zenoh client of whichever it connects to), with the same hello, resume, frames and
//! commands as over shared memory, as the same bytes behind a checked envelope
//! ([`swarmlab_remote::wire`]). The agent asks the world for the run information,
//! refuses to claim a block whose liveliness token another agent holds, declares its own
//! token (the world sees it go when this process dies or its link is cut), and watches the
//! world's.

use crate::link::{
    check_info, resolve_block, AgentError, AgentOptions, Answer, Joined, RemoteJoin, WorldLink,
    JOIN_POLL, WAIT_SLICE,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use swarmlab_ipc as ipc;
use swarmlab_ipc::spin::Spin;
use swarmlab_protocol::command::COMMAND_HELLO;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{
    layout, CommandHeader, ControllerState, FrameHeader, ResumeHeader, RobotCommand, RobotFrame,
    RunInfo,
};
use swarmlab_remote::wire::{self, Expect, Kind};
use swarmlab_remote::{self as remote, RemoteError, Role};
use zenoh::handlers::FifoChannelHandler;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

/// How long one query for the run information waits for the world's answer.
const QUERY: Duration = Duration::from_millis(500);

/// The Zenoh session to `r.connect`, tried again while nothing takes the connection (the
/// world or router not up yet, or credentials refused), as a local agent waits for its
/// world; `None` when stopped by a signal meanwhile.
fn connect(
    opts: &AgentOptions,
    r: &RemoteJoin,
    until: Instant,
) -> Result<Option<zenoh::Session>, AgentError> {
    let cfg = remote::session_config(
        &Role::Connect(&r.connect),
        r.security.as_ref(),
        &ipc::private_root(),
    )?;
    match remote::open_connected(&cfg, until, &opts.stop) {
        Ok(s) => Ok(s),
        Err(e) => Err(AgentError::NoWorld {
            run: opts.run.to_string(),
            waited: opts.connect_timeout,
            last: format!("no Zenoh session at {}: {e}", r.connect),
        }),
    }
}

/// Refuses block `k` while another agent's token says it drives it (the world refuses a
/// second hello too, for the agents that race here).
fn refuse_if_claimed(
    session: &zenoh::Session,
    run: &RunPrefix,
    k: u32,
    block: &std::ops::Range<u32>,
) -> Result<(), AgentError> {
    let holders = session
        .liveliness()
        .get(format!("swarmlab/{run}/agent/{k}/alive/*"))
        .timeout(QUERY)
        .wait()
        .map_err(|e| RemoteError::zenoh("liveliness query", e))?;
    if holders.recv().is_ok() {
        return Err(AgentError::AlreadyOwned {
            first: block.start,
            last: block.end - 1,
            run: run.to_string(),
        });
    }
    Ok(())
}

/// Watches the world's liveliness token: the flag is set once it goes.
fn watch_world(
    session: &zenoh::Session,
    run: &RunPrefix,
) -> Result<(Arc<AtomicBool>, zenoh::pubsub::Subscriber<()>), AgentError> {
    let world_gone = Arc::new(AtomicBool::new(false));
    let gone = world_gone.clone();
    let watch = session
        .liveliness()
        .declare_subscriber(run.world_alive())
        .history(true)
        .callback(move |s| {
            if s.kind() == SampleKind::Delete {
                gone.store(true, Ordering::Release);
            }
        })
        .wait()
        .map_err(|e| RemoteError::zenoh("liveliness subscriber", e))?;
    Ok((world_gone, watch))
}

/// The world over the network.
pub(crate) struct RemoteLink {
    k: u32,
    nonce: u64,
    peer: u64,
    key_frames: String,
    key_resume: String,
    // Declarations before the session: they are undeclared before it closes.
    _token: zenoh::liveliness::LivelinessToken,
    _world_watch: zenoh::pubsub::Subscriber<()>,
    world_gone: Arc<AtomicBool>,
    /// The endpoint connected to, and whether a Zenoh router answered there (the world
    /// connects to the same router) rather than the world itself.
    endpoint: String,
    via_router: bool,
    commands: zenoh::pubsub::Publisher<'static>,
    frames: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    resume: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    /// A frame sample taken by [`WorldLink::wait`], not yet answered.
    next: Option<Sample>,
    /// The frames of the sample being answered, copied out aligned.
    got: Vec<RobotFrame>,
    /// The commands being sent.
    out: Vec<RobotCommand>,
    /// Bytes of one commands message.
    out_len: usize,
    session: zenoh::Session,
}

impl RemoteLink {
    /// Connects to `r.connect` (the world, or the router the world connects to), learns the
    /// run and claims the block; `None` when stopped by a signal meanwhile.
    pub(crate) fn join(
        opts: &AgentOptions,
        r: &RemoteJoin,
    ) -> Result<Option<Joined<RemoteLink>>, AgentError> {
        let run = &opts.run;
        let until = Instant::now() + opts.connect_timeout;
        let Some(session) = connect(opts, r, until)? else {
            return Ok(None);
        };
        let Some(info) = ask_info(&session, opts, r, until)? else {
            return Ok(None);
        };
        check_info(&info)?;
        let k = resolve_block(opts.select, &info)?;
        let block = layout::block(info.robots, info.agents, k);
        refuse_if_claimed(&session, run, k, &block)?;
        let (world_gone, world_watch) = watch_world(&session, run)?;
        // Subscribed before the hello goes out on the same link: the world's answer and
        // frames find the subscriptions.
        let frames = session
            .declare_subscriber(run.agent_frame(k))
            .wait()
            .map_err(|e| RemoteError::zenoh("subscriber", e))?;
        let resume = session
            .declare_subscriber(run.agent_resume(k))
            .wait()
            .map_err(|e| RemoteError::zenoh("subscriber", e))?;
        let commands = session
            .declare_publisher(run.agent_command(k))
            .congestion_control(CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(|e| RemoteError::zenoh("publisher", e))?;
        let peer = remote::random_peer();
        let token = session
            .liveliness()
            .declare_token(run.agent_alive(k, peer))
            .wait()
            .map_err(|e| RemoteError::zenoh("liveliness token", e))?;
        let via_router = session.info().routers_zid().wait().next().is_some();
        let n = block.len();
        Ok(Some(Joined {
            info,
            k,
            link: RemoteLink {
                k,
                nonce: info.nonce,
                peer,
                key_frames: run.agent_frame(k),
                key_resume: run.agent_resume(k),
                _token: token,
                _world_watch: world_watch,
                world_gone,
                endpoint: r.connect.clone(),
                via_router,
                commands,
                frames,
                resume,
                next: None,
                got: Vec::with_capacity(n),
                out: Vec::with_capacity(n),
                out_len: size_of::<wire::Envelope>()
                    + size_of::<CommandHeader>()
                    + n * size_of::<RobotCommand>(),
                session,
            },
        }))
    }

    fn expect(&self, kind: Kind) -> Expect {
        Expect {
            kind,
            nonce: Some(self.nonce),
            block: self.k,
        }
    }

    fn send(&mut self, header: &CommandHeader, n: usize) -> Result<(), AgentError> {
        let mut buf = Vec::with_capacity(self.out_len);
        wire::encode(
            &mut buf,
            &wire::envelope(Kind::Commands, self.nonce, self.k, self.peer),
            header,
            &self.out[..n],
        );
        self.commands
            .put(buf)
            .wait()
            .map_err(|e| RemoteError::zenoh("put commands", e).into())
    }
}

/// Asks the world for the run information until it answers, `until` passes or the agent is
/// stopped (`None`).
fn ask_info(
    session: &zenoh::Session,
    opts: &AgentOptions,
    r: &RemoteJoin,
    until: Instant,
) -> Result<Option<RunInfo>, AgentError> {
    let run: &RunPrefix = &opts.run;
    let expect = Expect {
        kind: Kind::Info,
        nonce: None,
        block: 0,
    };
    let mut last = "no answer".to_string();
    loop {
        if opts.stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let replies = session
            .get(run.info())
            .timeout(QUERY)
            .wait()
            .map_err(|e| RemoteError::zenoh("query", e))?;
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => {
                    let bytes = sample.payload().to_bytes();
                    match wire::decode_head::<RunInfo>(&bytes, &expect) {
                        Ok((env, info, _)) if env.nonce == info.nonce && info.nonce != 0 => {
                            return Ok(Some(info))
                        }
                        Ok(_) => last = "run information with a nonce that does not match".into(),
                        Err(why) => {
                            return Err(AgentError::BadMessage {
                                key: run.info(),
                                why,
                            })
                        }
                    }
                }
                Err(e) => {
                    let why = e
                        .payload()
                        .try_to_string()
                        .map(|s| s.into_owned())
                        .unwrap_or_else(|_| "refused".into());
                    return Err(AgentError::WrongRun {
                        endpoint: r.connect.clone(),
                        run: run.to_string(),
                        why,
                    });
                }
            }
        }
        if Instant::now() >= until {
            return Err(AgentError::NoWorld {
                run: run.to_string(),
                waited: opts.connect_timeout,
                last: format!("{last} over Zenoh from {}", r.connect),
            });
        }
        std::thread::sleep(JOIN_POLL.min(until.saturating_duration_since(Instant::now())));
    }
}

impl WorldLink for RemoteLink {
    fn hello(&mut self) -> Result<(), AgentError> {
        let header = CommandHeader {
            tick: 0,
            agent: self.k,
            flags: COMMAND_HELLO,
        };
        self.send(&header, 0)
    }

    fn resume(
        &mut self,
        wait: Duration,
    ) -> Result<Option<(ResumeHeader, Vec<ControllerState>)>, AgentError> {
        let Ok(Some(sample)) = self.resume.recv_timeout(wait) else {
            return Ok(None);
        };
        let bytes = sample.payload().to_bytes();
        let bad = |why| AgentError::BadMessage {
            key: self.key_resume.clone(),
            why,
        };
        let (env, header, rest) =
            wire::decode_head::<ResumeHeader>(&bytes, &self.expect(Kind::Resume)).map_err(bad)?;
        if env.peer != self.peer {
            return Ok(None); // the answer to another agent's hello
        }
        let mut states = Vec::new();
        wire::decode_values(rest, header.robots as usize, &mut states).map_err(bad)?;
        Ok(Some((header, states)))
    }

    fn wait(&mut self, _spin: &mut Spin, _world_spins: bool) {
        // The world never asks a remote agent to spin: block until the next frame.
        if self.next.is_none() {
            if let Ok(Some(s)) = self.frames.recv_timeout(WAIT_SLICE) {
                self.next = Some(s);
            }
        }
    }

    fn take_frame(
        &mut self,
        mut judge: impl FnMut(&FrameHeader, usize) -> Result<Answer, AgentError>,
        mut decide: impl FnMut(usize, &RobotFrame) -> RobotCommand,
    ) -> Result<Option<Answer>, AgentError> {
        let sample = match self.next.take() {
            Some(s) => s,
            None => match self.frames.try_recv() {
                Ok(Some(s)) => s,
                _ => return Ok(None),
            },
        };
        let bytes = sample.payload().to_bytes();
        let key = &self.key_frames;
        let bad = |why| AgentError::BadMessage {
            key: key.clone(),
            why,
        };
        let expect = Expect {
            kind: Kind::Frames,
            nonce: Some(self.nonce),
            block: self.k,
        };
        let (_, header, rest) = wire::decode_head::<FrameHeader>(&bytes, &expect).map_err(bad)?;
        wire::decode_values(rest, header.robots as usize, &mut self.got).map_err(bad)?;
        let answer = judge(&header, self.got.len())?;
        if answer != Answer::Commands {
            return Ok(Some(answer));
        }
        self.out.clear();
        self.out
            .extend(self.got.iter().enumerate().map(|(i, f)| decide(i, f)));
        let n = self.out.len();
        let header = CommandHeader {
            tick: header.tick,
            agent: self.k,
            flags: 0,
        };
        self.send(&header, n)?;
        Ok(Some(Answer::Commands))
    }

    fn world_alive(&mut self) -> bool {
        !self.world_gone.load(Ordering::Acquire)
    }

    fn world_gone_how(&mut self) -> String {
        let router_up = || self.session.info().routers_zid().wait().next().is_some();
        if self.via_router && !router_up() {
            // The world's token went with the router: the world may still run, and resumes
            // this block's robots when an agent for it comes back.
            format!(
                "the Zenoh router at {} is gone or unreachable, and the world's liveliness \
                 with it (the world may still run: start this agent again once the router is \
                 back, and it resumes its robots)",
                self.endpoint
            )
        } else {
            "its liveliness token went away (the world ended, or its link did)".into()
        }
    }
}
