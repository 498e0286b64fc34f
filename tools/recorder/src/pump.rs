//! The receive-write-acknowledge loop: drains the trace subscribers into the file, tick by
//! tick, acknowledges how far it has written, and ends on the world's final sample, a stop,
//! or the world's death.

use crate::lineup::Round;
use crate::ports::Ports;
use crate::trace_file::Writer;
use crate::Ending;
use iceoryx2::prelude::Node;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use swarmlab_ipc::watch::PeerWatch;
use swarmlab_ipc::Ipc;
use swarmlab_protocol::trace::ACK_HELLO;
use swarmlab_trace::RecordError;

/// Longest wait for the world's wake-up after a round that found nothing (the world wakes
/// the recorder every few ticks; the timeout bounds a lost wake-up and paces the hello and
/// liveness checks while the world is quiet).
const IDLE_WAIT: Duration = Duration::from_millis(20);
/// Acknowledge at least every this many ticks (the world requires at least every 16).
const ACK_EVERY: u64 = 8;
/// Close a chunk at least this often in wall-clock time, whatever the tick rate.
const FLUSH_WALL: Duration = Duration::from_secs(1);
/// How often the world's liveness is checked while idle.
const LIVENESS_EVERY: Duration = Duration::from_millis(100);

/// The receive-write-acknowledge loop. Returns how it ended, the input gaps and the tick rate
/// seen.
pub(crate) fn pump(
    node: &Node<Ipc>,
    ports: &mut Ports,
    writer: &mut Writer,
    first_tick: u64,
    stop: &AtomicBool,
    digest: &mut Option<String>,
) -> Result<(Ending, u64, Option<f64>), RecordError> {
    let mut acked = first_tick;
    // The world notified `trace/wake` since the last acknowledgement that woke it: it does
    // so every half window and whenever it waits on the recorder.
    let mut world_called = false;
    let mut got_any = false;
    let mut last_hello = Instant::now();
    let mut last_flush = Instant::now();
    let mut last_liveness = Instant::now();
    let mut first_at: Option<(Instant, u64)> = None;
    let mut last_at: Option<(Instant, u64)> = None;
    let mut world_gone = false;
    // The world's process, watched without listing every node of the system (a listing
    // every 100 ms was most of the recorder's CPU time beside 20 agent processes).
    let world = PeerWatch::of_publisher_or_ask(node, &ports.services.robots);
    let ending = loop {
        let round = ports.lineup.round(world_gone, |s| writer.write_tick(s))?;
        got_any |= !matches!(round, Round::Empty);
        let progressed = match round {
            Round::Final(h) => {
                *digest = h.digest().map(str::to_string);
                break Ending::Final;
            }
            Round::Tick(head) => {
                let now = Instant::now();
                first_at.get_or_insert((now, head.tick));
                last_at = Some((now, head.tick));
                true
            }
            Round::Moved => true,
            Round::Waiting | Round::Empty => false,
        };
        ack_written(ports, &mut acked, &mut world_called, progressed);
        if last_flush.elapsed() >= FLUSH_WALL {
            writer.flush()?;
            last_flush = Instant::now();
        }
        // Checked every round: a recorder that keeps up is never idle.
        if stop.load(Ordering::Relaxed) {
            break Ending::Interrupted;
        }
        if progressed {
            continue;
        }
        if world_gone {
            break Ending::WorldDied;
        }
        if !got_any && last_hello.elapsed() >= Duration::from_millis(100) {
            // The world's acknowledgement subscriber may not have been connected yet.
            ports.ack(first_tick, ACK_HELLO, true);
            last_hello = Instant::now();
        }
        if last_liveness.elapsed() >= LIVENESS_EVERY {
            last_liveness = Instant::now();
            if !world.alive(node, &ports.services.robots) {
                // Drain what it sent before it died, then stop.
                world_gone = true;
                continue;
            }
        }
        let _ = ports.samples.timed_wait(|_| world_called = true, IDLE_WAIT);
    };
    let gaps = ports.lineup.gaps();
    Ok((ending, gaps, tick_rate(first_at, last_at)))
}

/// Acknowledges what is written, once it is [`ACK_EVERY`] ticks ahead of `acked` or the
/// round made no progress; `world_called`: the world notified `trace/wake` since the last
/// acknowledgement that woke it.
fn ack_written(ports: &Ports, acked: &mut u64, world_called: &mut bool, progressed: bool) {
    if let Some(t) = ports.lineup.written_to() {
        if t + 1 >= *acked + ACK_EVERY || (!progressed && t + 1 > *acked) {
            // Wake the world only when it may be waiting: it called (it calls when it
            // blocks on the recorder, and every half window), or this acknowledgement
            // moves half a window at once.
            let _ = ports.samples.try_wait(|_| *world_called = true);
            let wake = *world_called || t + 1 >= *acked + ports.window / 2;
            *acked = t + 1;
            ports.ack(*acked, 0, wake);
            if wake {
                *world_called = false;
            }
        }
    }
}

/// The ticks per second between the first and the last tick seen (when at least two were
/// seen, in some time).
fn tick_rate(first_at: Option<(Instant, u64)>, last_at: Option<(Instant, u64)>) -> Option<f64> {
    match (first_at, last_at) {
        (Some((t0, k0)), Some((t1, k1))) if k1 > k0 => {
            let dt = (t1 - t0).as_secs_f64();
            (dt > 0.0).then(|| (k1 - k0) as f64 / dt)
        }
        _ => None,
    }
}
