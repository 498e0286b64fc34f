//! The Zenoh floor: the runtime's lockstep with no simulation in it, over Zenoh on the
//! loopback. The leader listens on a free loopback port (its agents learn it from
//! `SWARMLAB_FLOOR_ZENOH`), publishes each block's frames (header and slice, the runtime's
//! sizes) and waits for every block's commands on one subscriber before the next tick;
//! each agent answers a frame message with a command message. Zenoh's threads hand the
//! messages over; nothing else wakes anyone.

use crate::floor_base::{Agents, WARMUP_TICKS};
use anyhow::{bail, Context};
use std::time::{Duration, Instant};
use swarmlab_protocol::command::COMMAND_HELLO;
use swarmlab_protocol::frame::FRAME_FINAL;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{CommandHeader, FrameHeader, RobotCommand, RobotFrame};
use swarmlab_remote::wire;
use swarmlab_remote::{self as remote, Role};
use zenoh::handlers::FifoChannelHandler;
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::Wait;

/// The environment variable that tells a floor agent the leader's endpoint.
pub const ENDPOINT_ENV: &str = "SWARMLAB_FLOOR_ZENOH";
const CONNECT_TIMEOUT: Duration = Duration::from_secs(20);

fn zerr(what: &'static str) -> impl Fn(zenoh::Error) -> anyhow::Error {
    move |e| anyhow::anyhow!("zenoh {what}: {e}")
}

fn bytes<H: wire::Plain, T: wire::Plain>(h: &H, v: &[T]) -> Vec<u8> {
    let mut out = Vec::with_capacity(std::mem::size_of::<H>() + std::mem::size_of_val(v));
    out.extend_from_slice(wire::bytes_of(std::slice::from_ref(h)));
    out.extend_from_slice(wire::bytes_of(v));
    out
}

fn header<H: wire::Plain>(b: &[u8]) -> Option<H> {
    let n = std::mem::size_of::<H>();
    let mut out = [H::default()];
    let src = b.get(..n)?;
    // Copied into an aligned value (a network buffer has no alignment).
    wire::copy_plain(src, &mut out);
    Some(out[0])
}

/// The leader of a Zenoh floor; ticks per second.
pub fn lead(agents: &mut Agents) -> anyhow::Result<f64> {
    let (run, shape) = (agents.run.clone(), agents.shape);
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())?;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let dict = std::env::temp_dir().join(format!("swarmlab-floor-{run}"));
    let session = remote::open(remote::session_config(
        &Role::Listen(&endpoint),
        None,
        &dict,
    )?)?;
    let commands = session
        .declare_subscriber(format!("swarmlab/{run}/agent/*/command"))
        .wait()
        .map_err(zerr("subscriber"))?;
    let mut pubs = Vec::new();
    let mut lens = Vec::new();
    for k in 0..shape.agents {
        lens.push(swarmlab_protocol::layout::block(shape.robots, shape.agents, k).len());
        pubs.push(
            session
                .declare_publisher(run.agent_frame(k))
                .congestion_control(CongestionControl::Block)
                .express(true)
                .wait()
                .map_err(zerr("publisher"))?,
        );
    }
    agents.spawn_with_env(ENDPOINT_ENV, &endpoint)?;
    await_hellos(&commands, shape.agents as usize)?;
    let max = lens.iter().copied().max().unwrap_or(0);
    let mut frames = vec![RobotFrame::default(); max];
    let mut sink = vec![RobotCommand::default(); shape.robots as usize];
    let total = WARMUP_TICKS + shape.ticks;
    let mut started = Instant::now();
    for tick in 0..total {
        if tick == WARMUP_TICKS {
            started = Instant::now();
        }
        for (p, &len) in pubs.iter().zip(&lens) {
            for f in frames[..len].iter_mut() {
                f.tick = tick;
            }
            let h = FrameHeader {
                tick,
                flags: 0,
                robots: len as u32,
            };
            p.put(bytes(&h, &frames[..len]))
                .wait()
                .map_err(zerr("put"))?;
        }
        collect(&commands, tick, &lens, &mut sink)?;
    }
    let tps = shape.ticks as f64 / started.elapsed().as_secs_f64();
    agents.read_peaks();
    let fin = FrameHeader {
        tick: u64::MAX,
        flags: FRAME_FINAL,
        robots: 0,
    };
    for p in &pubs {
        let _ = p.put(bytes::<FrameHeader, u8>(&fin, &[])).wait();
    }
    Ok(tps)
}

/// The leader's subscription to every agent's commands.
type Commands = zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>;

/// Hellos: waits until each of the `agents` has said hello.
fn await_hellos(commands: &Commands, agents: usize) -> anyhow::Result<()> {
    let mut hellos = vec![false; agents];
    let until = Instant::now() + CONNECT_TIMEOUT;
    while !hellos.iter().all(|&h| h) {
        if let Ok(Some(s)) = commands.recv_timeout(Duration::from_millis(50)) {
            if let Some(h) = header::<CommandHeader>(&s.payload().to_bytes()) {
                if h.flags & COMMAND_HELLO != 0 && (h.agent as usize) < hellos.len() {
                    hellos[h.agent as usize] = true;
                }
            }
        }
        if Instant::now() >= until {
            bail!("the floor agents did not connect within {CONNECT_TIMEOUT:?}");
        }
    }
    Ok(())
}

/// Waits for every agent's commands of tick `tick` (blocks of `lens` robots, into `sink`),
/// 10 s at most.
fn collect(
    commands: &Commands,
    tick: u64,
    lens: &[usize],
    sink: &mut [RobotCommand],
) -> anyhow::Result<()> {
    let agents = lens.len() as u32;
    let mut answered = 0;
    let until = Instant::now() + Duration::from_secs(10);
    while answered < lens.len() {
        let Ok(Some(s)) = commands.recv_timeout(Duration::from_millis(20)) else {
            if Instant::now() >= until {
                bail!("tick {tick}: a floor agent did not answer within 10 s");
            }
            continue;
        };
        let b = s.payload().to_bytes();
        let Some(h) = header::<CommandHeader>(&b) else {
            continue;
        };
        if h.tick != tick || h.flags & COMMAND_HELLO != 0 || h.agent >= agents {
            continue;
        }
        let k = h.agent as usize;
        let at: usize = lens[..k].iter().sum();
        let rest = &b[std::mem::size_of::<CommandHeader>()..];
        let n = (rest.len() / std::mem::size_of::<RobotCommand>()).min(lens[k]);
        wire::copy_plain(
            &rest[..n * std::mem::size_of::<RobotCommand>()],
            &mut sink[at..at + n],
        );
        answered += 1;
    }
    Ok(())
}

/// One agent of a Zenoh floor.
pub fn agent(run: &RunPrefix, robots: u32, agents: u32, k: u32) -> anyhow::Result<()> {
    let endpoint = std::env::var(ENDPOINT_ENV).with_context(|| format!("{ENDPOINT_ENV} unset"))?;
    let dict = std::env::temp_dir();
    let cfg = remote::session_config(&Role::Connect(&endpoint), None, &dict)?;
    let never = std::sync::atomic::AtomicBool::new(false);
    let session = remote::open_connected(&cfg, Instant::now() + CONNECT_TIMEOUT, &never)?
        .context("no session")?;
    let frames = session
        .declare_subscriber(run.agent_frame(k))
        .wait()
        .map_err(zerr("subscriber"))?;
    let commands = session
        .declare_publisher(run.agent_command(k))
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(zerr("publisher"))?;
    let len = swarmlab_protocol::layout::block(robots, agents, k).len();
    let hello = CommandHeader {
        tick: 0,
        agent: k,
        flags: COMMAND_HELLO,
    };
    // The leader may not have the link yet: say hello until the first frame comes.
    let mut got = vec![RobotFrame::default(); len];
    let mut out = vec![RobotCommand::default(); len];
    let mut said = false;
    let mut last = Instant::now();
    loop {
        let s = match frames.recv_timeout(Duration::from_millis(if said { 50 } else { 100 })) {
            Ok(Some(s)) => s,
            _ => {
                if !said {
                    commands
                        .put(bytes::<CommandHeader, u8>(&hello, &[]))
                        .wait()
                        .map_err(zerr("put"))?;
                }
                if last.elapsed() > Duration::from_secs(30) {
                    bail!("floor agent {k}: no frame for 30 s");
                }
                continue;
            }
        };
        said = true;
        last = Instant::now();
        let b = s.payload().to_bytes();
        let Some(h) = header::<FrameHeader>(&b) else {
            bail!("floor agent {k}: a frame message of {} bytes", b.len());
        };
        if h.flags & FRAME_FINAL != 0 {
            return Ok(());
        }
        let rest = &b[std::mem::size_of::<FrameHeader>()..];
        let n = (rest.len() / std::mem::size_of::<RobotFrame>()).min(len);
        wire::copy_plain(
            &rest[..n * std::mem::size_of::<RobotFrame>()],
            &mut got[..n],
        );
        for (o, f) in out.iter_mut().zip(&got[..n]) {
            *o = RobotCommand::null(f.tick, f.robot, 0);
        }
        let ch = CommandHeader {
            tick: h.tick,
            agent: k,
            flags: 0,
        };
        commands
            .put(bytes(&ch, &out[..n]))
            .wait()
            .map_err(zerr("put"))?;
    }
}
