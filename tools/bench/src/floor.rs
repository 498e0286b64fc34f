//! The IPC floors: the runtime's lockstep with no simulation in it. A leader process (the
//! world's place) publishes one tick of frames to each of K agent processes, each answers
//! with its block's commands, and the leader waits for all K before the next tick.
//!
//! - `iceoryx2`: the runtime's own services (`swarmlab_ipc`, the same payload types, slice
//!   lengths and limits, a unique run prefix), written in place into loaned samples, woken
//!   by the same events and waited for the same way: `Listener::timed_wait` with a short
//!   slice, then a drain of every pending subscriber.
//! - `uds`: the same bytes over one Unix stream socket per agent (blocking reads).
//!
//! The leader spawns its agents as `swarm bench-probe floor-agent ...` and kills and reaps
//! them on every exit path; agents also die with the leader (`PR_SET_PDEATHSIG`).

use crate::floor_base::{Agents, WARMUP_TICKS};
pub use crate::floor_base::{FloorResult, Shape, Transport};
use anyhow::{bail, Context};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::Node;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::time::{Duration, Instant};
use swarmlab_ipc::{self as ipc, Ipc, IpcError, Side};
use swarmlab_protocol::command::COMMAND_HELLO;
use swarmlab_protocol::frame::FRAME_FINAL;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{CommandHeader, FrameHeader, RobotCommand, RobotFrame};

/// Longest single wait, as in the runtime: a lost wake-up costs at most this.
const WAIT_SLICE: Duration = Duration::from_millis(20);
/// How long the leader waits for its agents to connect.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(20);
/// Bytes of one robot's frame and command on the wire.
const FRAME_BYTES: usize = std::mem::size_of::<RobotFrame>();
const COMMAND_BYTES: usize = std::mem::size_of::<RobotCommand>();

/// Runs one floor measurement as the leader: spawns K agents, runs the lockstep, stops and
/// reaps them.
pub fn lead(transport: Transport, shape: &Shape) -> anyhow::Result<FloorResult> {
    if shape.agents == 0 || shape.agents > shape.robots {
        bail!("need 1 ≤ agents ≤ robots");
    }
    let mut agents = Agents::new(transport, RunPrefix::unique("floor"), *shape);
    let tps = match transport {
        Transport::Iceoryx2 | Transport::Iceoryx2Batched => lead_iceoryx2(&mut agents)?,
        Transport::Uds => lead_uds(&mut agents)?,
        Transport::Zenoh => super::floor_zenoh::lead(&mut agents)?,
    };
    for (role, status) in agents.wait_all(Duration::from_secs(5)) {
        match status {
            Some(s) if s.success() => {}
            Some(s) => bail!("{role} exited with {s}"),
            None => bail!("{role} did not exit after the last tick (killed)"),
        }
    }
    Ok(FloorResult {
        ticks_per_second: tps,
        leader_rss: agents.peaks().0,
        agent_rss: agents.peaks().1,
    })
}

/// The leader's ports to one agent of an iceoryx2 floor.
struct Port {
    len: usize,
    frames: iceoryx2::port::publisher::Publisher<Ipc, [RobotFrame], FrameHeader>,
    commands: iceoryx2::port::subscriber::Subscriber<Ipc, [RobotCommand], CommandHeader>,
    wake: iceoryx2::port::notifier::Notifier<Ipc>,
    answered: bool,
}

/// The iceoryx2 floor's leader: the runtime's services, its agents spawned, then the timed
/// lockstep; ticks per second.
fn lead_iceoryx2(agents: &mut Agents) -> anyhow::Result<f64> {
    let batched = agents.transport() == Transport::Iceoryx2Batched;
    let (run, shape) = (&agents.run.clone(), agents.shape);
    let node = ipc::node(&run.node("floor-world"))?;
    let k_all = shape.agents as usize;
    let listener = ipc::world_wake_service(&node, run, k_all, Side::Create)?
        .listener_builder()
        .create()
        .map_err(|e| IpcError::new("cannot create listener on", &run.world_wake(), e))?;
    let mut ports = Vec::with_capacity(k_all);
    for k in 0..shape.agents {
        ports.push(open_port(&node, run, shape, k)?);
    }
    agents.spawn()?;
    await_hellos(&mut ports, &listener)?;

    let mut sink = vec![RobotCommand::default(); shape.robots as usize];
    let total = WARMUP_TICKS + shape.ticks;
    let mut started = Instant::now();
    for tick in 0..total {
        if tick == WARMUP_TICKS {
            started = Instant::now();
        }
        send_tick(&mut ports, tick, batched)?;
        collect(&mut ports, &listener, &mut sink, tick)?;
    }
    let tps = shape.ticks as f64 / started.elapsed().as_secs_f64();
    agents.read_peaks();
    send_final(&mut ports)?;
    Ok(tps)
}

/// The leader's ports to agent `k`.
fn open_port(node: &Node<Ipc>, run: &RunPrefix, shape: Shape, k: u32) -> anyhow::Result<Port> {
    let len = swarmlab_protocol::layout::block(shape.robots, shape.agents, k).len();
    let frames = ipc::frame_service(node, run, k, Side::Create)?
        .publisher_builder()
        .initial_max_slice_len(len)
        .max_loaned_samples(1)
        .create()
        .map_err(|e| IpcError::new("cannot create publisher on", &run.agent_frame(k), e))?;
    let commands = ipc::command_service(node, run, k, Side::Create)?
        .subscriber_builder()
        .create()
        .map_err(|e| IpcError::new("cannot subscribe to", &run.agent_command(k), e))?;
    let wake = ipc::agent_wake_service(node, run, k, Side::Create)?
        .notifier_builder()
        .default_event_id(ipc::EVENT_FRAMES)
        .create()
        .map_err(|e| IpcError::new("cannot create notifier on", &run.agent_wake(k), e))?;
    Ok(Port {
        len,
        frames,
        commands,
        wake,
        answered: false,
    })
}

/// Hellos: waits until every agent is connected.
fn await_hellos(ports: &mut [Port], listener: &Listener<Ipc>) -> anyhow::Result<()> {
    let until = Instant::now() + CONNECT_TIMEOUT;
    while !ports.iter().all(|p| p.answered) {
        for p in ports.iter_mut() {
            let _ = p.frames.update_connections();
            while let Ok(Some(s)) = p.commands.receive() {
                if s.user_header().flags & COMMAND_HELLO != 0 {
                    p.answered = true;
                }
            }
        }
        if Instant::now() >= until {
            bail!("the floor agents did not connect within {CONNECT_TIMEOUT:?}");
        }
        let _ = listener.timed_wait(|_| {}, WAIT_SLICE);
    }
    Ok(())
}

/// Sends tick `tick`'s frames to every agent and wakes each (in turn, or all after the
/// last frame when `batched`).
fn send_tick(ports: &mut [Port], tick: u64, batched: bool) -> anyhow::Result<()> {
    for p in ports.iter_mut() {
        p.answered = false;
        let mut sample = p
            .frames
            .loan_slice_uninit(p.len)
            .map_err(|e| IpcError::new("cannot loan on", "floor frames", e))?;
        *sample.user_header_mut() = FrameHeader {
            tick,
            flags: 0,
            robots: p.len as u32,
        };
        for slot in sample.payload_mut().iter_mut() {
            slot.write(RobotFrame {
                tick,
                ..RobotFrame::default()
            });
        }
        // SAFETY: every element was written just above.
        unsafe { sample.assume_init() }
            .send()
            .map_err(|e| IpcError::new("cannot send on", "floor frames", e))?;
        if !batched {
            p.wake
                .notify()
                .map_err(|e| IpcError::new("cannot notify on", "floor wake", e))?;
        }
    }
    if batched {
        for p in ports.iter() {
            p.wake
                .notify()
                .map_err(|e| IpcError::new("cannot notify on", "floor wake", e))?;
        }
    }
    Ok(())
}

/// Tells every agent the floor is over (a final, empty frame slice).
fn send_final(ports: &mut [Port]) -> anyhow::Result<()> {
    for p in ports.iter_mut() {
        let mut sample = p
            .frames
            .loan_slice_uninit(0)
            .map_err(|e| IpcError::new("cannot loan on", "floor frames", e))?;
        *sample.user_header_mut() = FrameHeader {
            tick: u64::MAX,
            flags: FRAME_FINAL,
            robots: 0,
        };
        // SAFETY: an empty slice.
        let _ = unsafe { sample.assume_init() }.send();
        let _ = p.wake.notify();
    }
    Ok(())
}

/// Waits for every agent's commands of tick `tick` (into `sink`), 10 s at most.
fn collect(
    ports: &mut [Port],
    listener: &Listener<Ipc>,
    sink: &mut [RobotCommand],
    tick: u64,
) -> anyhow::Result<()> {
    let until = Instant::now() + Duration::from_secs(10);
    loop {
        let mut at = 0usize;
        for p in ports.iter_mut() {
            let slots = &mut sink[at..at + p.len];
            at += p.len;
            if p.answered {
                continue;
            }
            while let Ok(Some(s)) = p.commands.receive() {
                if s.user_header().tick != tick {
                    continue;
                }
                let got = s.payload();
                let n = got.len().min(slots.len());
                slots[..n].copy_from_slice(&got[..n]);
                p.answered = true;
            }
        }
        if ports.iter().all(|p| p.answered) {
            return Ok(());
        }
        if Instant::now() >= until {
            bail!("tick {tick}: a floor agent did not answer within 10 s");
        }
        let _ = listener.timed_wait(|_| {}, WAIT_SLICE);
    }
}

/// One agent of an iceoryx2 floor: answers every frame slice with a command slice.
pub fn agent_iceoryx2(run: &RunPrefix, robots: u32, agents: u32, k: u32) -> anyhow::Result<()> {
    let node = ipc::node(&run.node(&format!("floor-agent-{k}")))?;
    let len = swarmlab_protocol::layout::block(robots, agents, k).len();
    let commands = ipc::command_service(&node, run, k, Side::Open)?
        .publisher_builder()
        .initial_max_slice_len(len)
        .max_loaned_samples(1)
        .create()
        .map_err(|e| IpcError::new("cannot publish on", &run.agent_command(k), e))?;
    let frames = ipc::frame_service(&node, run, k, Side::Open)?
        .subscriber_builder()
        .create()
        .map_err(|e| IpcError::new("cannot subscribe to", &run.agent_frame(k), e))?;
    let wake = ipc::agent_wake_service(&node, run, k, Side::Open)?
        .listener_builder()
        .create()
        .map_err(|e| IpcError::new("cannot listen on", &run.agent_wake(k), e))?;
    let world_wake = ipc::world_wake_service(&node, run, agents as usize, Side::Open)?
        .notifier_builder()
        .default_event_id(ipc::EVENT_COMMANDS)
        .create()
        .map_err(|e| IpcError::new("cannot notify on", &run.world_wake(), e))?;
    let mut hello = commands
        .loan_slice_uninit(0)
        .map_err(|e| IpcError::new("cannot loan on", "floor commands", e))?;
    *hello.user_header_mut() = CommandHeader {
        tick: 0,
        agent: k,
        flags: COMMAND_HELLO,
    };
    // SAFETY: an empty slice.
    unsafe { hello.assume_init() }
        .send()
        .map_err(|e| IpcError::new("cannot send on", "floor commands", e))?;
    let _ = world_wake.notify();
    let mut last = Instant::now();
    loop {
        let _ = wake.timed_wait(|_| {}, Duration::from_millis(50));
        while let Ok(Some(sample)) = frames.receive() {
            last = Instant::now();
            let header = *sample.user_header();
            if header.flags & FRAME_FINAL != 0 {
                return Ok(());
            }
            let got = sample.payload();
            let mut out = commands
                .loan_slice_uninit(got.len())
                .map_err(|e| IpcError::new("cannot loan on", "floor commands", e))?;
            *out.user_header_mut() = CommandHeader {
                tick: header.tick,
                agent: k,
                flags: 0,
            };
            for (slot, f) in out.payload_mut().iter_mut().zip(got) {
                slot.write(RobotCommand::null(f.tick, f.robot, 0));
            }
            // SAFETY: every element was written just above.
            unsafe { out.assume_init() }
                .send()
                .map_err(|e| IpcError::new("cannot send on", "floor commands", e))?;
            let _ = world_wake.notify();
        }
        if last.elapsed() > Duration::from_secs(30) {
            bail!("floor agent {k}: no frame for 30 s");
        }
    }
}

fn socket_path(run: &RunPrefix) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("swarmlab-{run}.sock"))
}

fn lead_uds(agents: &mut Agents) -> anyhow::Result<f64> {
    let (run, shape) = (&agents.run.clone(), agents.shape);
    let path = socket_path(run);
    let _ = std::fs::remove_file(&path);
    let server =
        UnixListener::bind(&path).with_context(|| format!("binding {}", path.display()))?;
    struct Unlink(std::path::PathBuf);
    impl Drop for Unlink {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }
    let _unlink = Unlink(path);
    agents.spawn()?;
    server.set_nonblocking(true)?;
    let mut streams: Vec<Option<UnixStream>> = (0..shape.agents).map(|_| None).collect();
    let until = Instant::now() + CONNECT_TIMEOUT;
    while streams.iter().any(|s| s.is_none()) {
        match server.accept() {
            Ok((mut s, _)) => {
                s.set_nonblocking(false)?;
                let mut k = [0u8; 4];
                s.read_exact(&mut k)?;
                let k = u32::from_le_bytes(k) as usize;
                if k >= streams.len() {
                    bail!("a floor agent named block {k}");
                }
                s.set_read_timeout(Some(Duration::from_secs(10)))?;
                streams[k] = Some(s);
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if Instant::now() >= until {
                    bail!("the floor agents did not connect within {CONNECT_TIMEOUT:?}");
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => return Err(e.into()),
        }
    }
    let mut streams: Vec<UnixStream> = streams.into_iter().flatten().collect();
    let lens: Vec<usize> = (0..shape.agents)
        .map(|k| swarmlab_protocol::layout::block(shape.robots, shape.agents, k).len())
        .collect();
    // The payloads' sizes are what matters here, not their contents.
    let max = lens.iter().copied().max().unwrap_or(0);
    let mut frames = vec![0u8; 8 + max * FRAME_BYTES];
    let mut commands = vec![0u8; shape.robots as usize * COMMAND_BYTES];
    let total = WARMUP_TICKS + shape.ticks;
    let mut started = Instant::now();
    for tick in 0..total {
        if tick == WARMUP_TICKS {
            started = Instant::now();
        }
        frames[..8].copy_from_slice(&tick.to_le_bytes());
        for (s, &len) in streams.iter_mut().zip(&lens) {
            s.write_all(&frames[..8 + len * FRAME_BYTES])?;
        }
        let mut at = 0;
        for (s, &len) in streams.iter_mut().zip(&lens) {
            let n = len * COMMAND_BYTES;
            s.read_exact(&mut commands[at..at + n])
                .with_context(|| format!("tick {tick}: reading a floor agent's commands"))?;
            at += n;
        }
    }
    let tps = shape.ticks as f64 / started.elapsed().as_secs_f64();
    agents.read_peaks();
    for s in streams.iter_mut() {
        s.write_all(&u64::MAX.to_le_bytes())?;
    }
    Ok(tps)
}

/// One agent of a Unix-socket floor.
pub fn agent_uds(run: &RunPrefix, robots: u32, agents: u32, k: u32) -> anyhow::Result<()> {
    let path = socket_path(run);
    let mut s =
        UnixStream::connect(&path).with_context(|| format!("connecting {}", path.display()))?;
    s.write_all(&k.to_le_bytes())?;
    s.set_read_timeout(Some(Duration::from_secs(30)))?;
    let len = swarmlab_protocol::layout::block(robots, agents, k).len();
    let mut frames = vec![0u8; len * FRAME_BYTES];
    let commands = vec![0u8; len * COMMAND_BYTES];
    loop {
        let mut t = [0u8; 8];
        s.read_exact(&mut t)?;
        if u64::from_le_bytes(t) == u64::MAX {
            return Ok(());
        }
        s.read_exact(&mut frames)?;
        s.write_all(&commands)?;
    }
}
