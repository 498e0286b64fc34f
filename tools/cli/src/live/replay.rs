//! `swarm replay TRACE --live`: a recorded trace served to live viewers, each message as it
//! is in the file (its channel's topic, schema and encoding, its bytes), at its simulated
//! time times a factor. Playback starts when the first viewer subscribes, so the viewer
//! gets the first tick's keyframe; a viewer that joins later has the whole scene at the
//! file's next keyframe (one every simulated second).

use super::{log, LiveServer};
use foxglove::{RawChannel, Schema};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

/// The trace's bytes, checked to be a readable trace of a format this build knows.
pub fn load(path: &Path) -> anyhow::Result<Vec<u8>> {
    // The reader's checks (a regular file, MCAP, a known trace format) with its messages.
    swarmlab_trace::read::read_trace(path)?;
    Ok(std::fs::read(path)?)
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

/// The SDK channels of the trace's channels, by the file's channel id.
pub fn advertise(
    server: &LiveServer,
    buf: &[u8],
) -> anyhow::Result<BTreeMap<u16, Arc<RawChannel>>> {
    let mut out = BTreeMap::new();
    for (id, c) in channels(buf)? {
        let schema = c
            .schema
            .as_ref()
            .map(|s| Schema::new(s.name.clone(), s.encoding.clone(), s.data.to_vec()));
        out.insert(id, server.channel(&c.topic, &c.message_encoding, schema)?);
    }
    Ok(out)
}

/// Plays every message of `buf` on `channels` at `factor` times its simulated time, until
/// the end or `stop`.
pub fn play(
    server: &LiveServer,
    buf: &[u8],
    channels: &BTreeMap<u16, Arc<RawChannel>>,
    factor: f64,
    stop: &AtomicBool,
) -> anyhow::Result<Replayed> {
    let mut done = Replayed::default();
    let mut start: Option<(Instant, u64)> = None;
    for m in messages(buf)? {
        // A file cut short ends at its first damaged record.
        let Ok(m) = m else { break };
        let (t0_wall, t0) = *start.get_or_insert((Instant::now(), m.log_time));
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
        if let Some(ch) = channels.get(&m.channel.id) {
            log(ch, m.log_time, &m.data);
            done.messages += 1;
            let tick = m.log_time / swarmlab_trace::TICK_NS;
            done.ticks = Some(done.ticks.map_or((tick, tick), |(a, _)| (a, tick)));
        }
    }
    done.viewers = server.viewers();
    Ok(done)
}
