//! `swarm replay TRACE --live`: a recorded trace served to live viewers, each message as it
//! is in the file (its channel's topic, schema and encoding, its bytes), at its simulated
//! time times a factor. Playback starts when the first viewer subscribes, so the viewer
//! gets the first tick's keyframe; a viewer that joins later has the whole scene at the
//! file's next keyframe (one every simulated second). A file recorded without the scene
//! (the default) gets one drawn from its `/robots` and `/pucks` as they play
//! ([`swarmlab_trace::redraw`]), on the schedule of a file with it; a viewer that subscribes
//! to it gets a whole scene at the next tick.

use super::{log, LiveServer};
use foxglove::{RawChannel, Schema};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use swarmlab_trace::encode::slot;
use swarmlab_trace::redraw::SceneRedraw;

/// What a replay did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Replayed {
    /// Messages played.
    pub messages: u64,
    /// First and last tick played (log times over the tick length).
    pub ticks: Option<(u64, u64)>,
    /// Whether a stop (Ctrl-C) ended it early.
    pub interrupted: bool,
    /// Viewers that connected.
    pub viewers: u64,
}

/// A trace to play.
pub struct Loaded {
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// The arena's radius, metres (its scenario's), for a scene drawn from the records.
    pub arena_radius: f64,
}

/// The trace's bytes, checked to be a readable trace of a format this build knows.
pub fn load(path: &Path) -> anyhow::Result<Loaded> {
    // The reader's checks (a regular file, MCAP, a known trace format) with its messages.
    let trace = swarmlab_trace::read::read_trace(path)?;
    let radius = trace.scenario.get("arena_radius").ok_or_else(|| {
        anyhow::anyhow!(
            "{}: its scenario record has no arena_radius",
            path.display()
        )
    })?;
    let arena_radius = radius.parse::<f64>().map_err(|e| {
        anyhow::anyhow!(
            "{}: the scenario's arena_radius '{radius}' is not a number ({e})",
            path.display()
        )
    })?;
    Ok(Loaded {
        bytes: std::fs::read(path)?,
        arena_radius,
    })
}

/// The trace's channels by id, from its summary or, in a file cut short, from its messages.
fn channels(buf: &[u8]) -> anyhow::Result<BTreeMap<u16, Arc<mcap::Channel<'static>>>> {
    if let Ok(Some(summary)) = mcap::Summary::read(buf) {
        return Ok(summary.channels.into_iter().collect());
    }
    let mut out = BTreeMap::new();
    for m in messages(buf)? {
        let Ok(m) = m else { break };
        out.entry(m.channel.id).or_insert(m.channel.clone());
    }
    Ok(out)
}

fn messages(buf: &[u8]) -> anyhow::Result<mcap::MessageStream<'_>> {
    Ok(mcap::MessageStream::new_with_options(
        buf,
        mcap::read::Options::IgnoreEndMagic.into(),
    )?)
}

/// The channels a replay serves.
pub struct Channels {
    /// The SDK channel of each of the file's channels, by the file's channel id.
    by_id: BTreeMap<u16, Arc<RawChannel>>,
    /// `/scene` and `/transforms`, when the file has no scene and the replay draws it.
    drawn: Option<[Arc<RawChannel>; 2]>,
}

/// The SDK channels of the trace's channels, and the scene's channels when the file holds
/// no `/scene`.
pub fn advertise(server: &LiveServer, buf: &[u8]) -> anyhow::Result<Channels> {
    let mut by_id = BTreeMap::new();
    let mut has_scene = false;
    for (id, c) in channels(buf)? {
        let schema = c
            .schema
            .as_ref()
            .map(|s| Schema::new(s.name.clone(), s.encoding.clone(), s.data.to_vec()));
        has_scene |= c.topic == "/scene";
        by_id.insert(id, server.channel(&c.topic, &c.message_encoding, schema)?);
    }
    let drawn = if has_scene {
        None
    } else {
        let [.., scene, transforms] = swarmlab_trace::live::schemas();
        let make = |topic: &str, (name, encoding, data): (&str, &str, Vec<u8>)| {
            server.channel(
                topic,
                swarmlab_trace::schema::MESSAGE_ENCODING,
                Some(Schema::new(name, encoding, data)),
            )
        };
        Some([
            make(swarmlab_trace::TOPICS[slot::SCENE], scene)?,
            make(swarmlab_trace::TOPICS[slot::TRANSFORMS], transforms)?,
        ])
    };
    Ok(Channels { by_id, drawn })
}

/// Plays every message of `trace` on `channels` at `factor` times its simulated time, until
/// the end or `stop`; draws the scene of a file without one.
pub fn play(
    server: &LiveServer,
    trace: &Loaded,
    channels: &Channels,
    factor: f64,
    stop: &AtomicBool,
) -> anyhow::Result<Replayed> {
    let mut done = Replayed::default();
    let mut start: Option<(Instant, u64)> = None;
    let mut redraw = channels
        .drawn
        .as_ref()
        .map(|_| SceneRedraw::new(trace.arena_radius));
    let drawn = |slot: usize, t: u64, bytes: &[u8]| {
        if let Some([scene, transforms]) = &channels.drawn {
            log(
                if slot == slot::SCENE {
                    scene
                } else {
                    transforms
                },
                t,
                bytes,
            );
        }
    };
    for m in messages(&trace.bytes)? {
        // A file cut short ends at its first damaged record.
        let Ok(m) = m else { break };
        let (t0_wall, t0) = *start.get_or_insert((Instant::now(), m.log_time));
        if let Some(r) = redraw.as_mut() {
            if server.take_subscribed() {
                // A new viewer: the next drawing is whole.
                r.restart();
            }
            // The scene of the tick before this message's, before the wait for this one.
            r.before(m.log_time, drawn);
        }
        let due =
            t0_wall + Duration::from_secs_f64(m.log_time.saturating_sub(t0) as f64 / 1e9 / factor);
        loop {
            if stop.load(Ordering::Relaxed) {
                done.interrupted = true;
                done.viewers = server.viewers();
                return Ok(done);
            }
            let left = due.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            std::thread::sleep(left.min(Duration::from_millis(50)));
        }
        if let Some(r) = redraw.as_mut() {
            r.read(&m.channel.topic, m.log_time, &m.data)?;
        }
        if let Some(ch) = channels.by_id.get(&m.channel.id) {
            log(ch, m.log_time, &m.data);
            done.messages += 1;
            let tick = m.log_time / swarmlab_trace::TICK_NS;
            done.ticks = Some(done.ticks.map_or((tick, tick), |(a, _)| (a, tick)));
        }
    }
    if let Some(r) = redraw.as_mut() {
        r.finish(drawn);
    }
    done.viewers = server.viewers();
    Ok(done)
}
