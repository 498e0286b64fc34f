//! [`TraceWriter`]: encodes a run, tick by tick, into an MCAP file: chunked, zstd, indexed,
//! with a summary and every schema embedded. It owns no file and reads no clock: it writes
//! to any `Write + Seek` it is given, so a unit test round-trips it in memory. The
//! `scenario` metadata record goes first (a truncated file still has it); a `run_end`
//! record goes last, before the summary.

use super::schema;
use crate::encode::TickEncoder;
pub use crate::sample::{RecorderOptions, TickSample, TICKS_PER_SECOND, TICK_NS};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use swarmlab_protocol::{Config, Tick};

/// The MCAP profile written in the header.
pub const PROFILE: &str = "swarmlab";

/// Why writing a trace failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed (I/O underneath, or a record it refused).
    #[error("MCAP write failed: {0}")]
    Mcap(#[from] mcap::McapError),
    /// The thread that writes the trace stopped (panicked, or failed before).
    #[error("the trace writer thread {0}")]
    Thread(&'static str),
    /// A sample came out of order.
    #[error("tick {} written after tick {}: samples must come in tick order", .tick.0, .last.0)]
    OutOfOrder {
        /// The sample's tick.
        tick: Tick,
        /// The last tick written.
        last: Tick,
    },
}

/// What the `scenario` metadata record says about the run.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceMeta {
    /// The validated scenario.
    pub config: Config,
    /// Where the scenario came from (`file`, `scenario service`, `run info`, `engine`).
    pub scenario_source: String,
    /// `multi-process` or `in-process`.
    pub engine: String,
    /// Whether this file continues a run already going (`swarm record --resume`).
    pub resumed: bool,
    /// When the recording started, wall-clock UTC (`2026-12-15T04:30:00Z`); it goes to the
    /// `recording` metadata record, never into a message, so it does not touch what two
    /// runs of a seed must share.
    pub started_utc: String,
}

/// How a recording ended, for the `run_end` metadata record.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunEnd {
    /// `final` (the world said the run is over), `interrupted` (signal), `world_died`,
    /// `error`.
    pub reason: String,
    /// The world's state digest, when the recorder knows it (in-process).
    pub state_digest: Option<String>,
    /// Ticks per second of the stepping loop, when known.
    pub ticks_per_second: Option<f64>,
    /// Sequence gaps the recorder saw on its inputs (samples lost before they reached it).
    pub input_gaps: u64,
}

/// What a finished trace holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TraceStats {
    /// First tick written.
    pub first_tick: Option<Tick>,
    /// Last tick written.
    pub last_tick: Option<Tick>,
    /// Ticks written.
    pub ticks: u64,
    /// Messages written on `/robots`, `/pucks`, `/events`, `/scene`, `/transforms`.
    pub messages: [u64; 5],
}

/// Encodes a run into MCAP records.
pub struct TraceWriter<W: Write + Seek> {
    mcap: Writer<W>,
    /// The channel of each topic, in [`TOPICS`] order.
    channels: [u16; 5],
    ticks: TickEncoder,
    last_seq: u64,
    last_flush: u64,
    stats: TraceStats,
}

/// Writes one message of topic `slot` at `time_ns` with sequence `seq`.
fn put<W: Write + Seek>(
    mcap: &mut Writer<W>,
    channels: &[u16; 5],
    stats: &mut TraceStats,
    (slot, seq, time_ns): (usize, u64, u64),
    bytes: &[u8],
) -> Result<(), RecordError> {
    mcap.write_to_known_channel(
        &MessageHeader {
            channel_id: channels[slot],
            sequence: seq as u32,
            log_time: time_ns,
            publish_time: time_ns,
        },
        bytes,
    )?;
    stats.messages[slot] += 1;
    Ok(())
}

/// Topics, in [`TraceStats::messages`] order.
pub const TOPICS: [&str; 5] = ["/robots", "/pucks", "/events", "/scene", "/transforms"];

/// The trace format this writer writes (`trace_format` in the `scenario` record): 2,
/// protobuf messages with embedded descriptors. Format 1 (JSON messages with JSON Schemas)
/// had no such key.
pub const TRACE_FORMAT: u32 = 2;

/// The git commit swarmlab was built from (`unknown` without git).
pub const COMMIT: &str = env!("SWARMLAB_COMMIT");

/// The `recording` metadata record's key-value pairs: when and by what the file was made.
/// Kept out of every message, as it differs between two runs of the same seed.
pub fn recording_metadata(meta: &TraceMeta) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("started_utc".to_string(), meta.started_utc.clone());
    m.insert(
        "swarmlab_version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    m.insert("swarmlab_commit".to_string(), COMMIT.to_string());
    m.insert("trace_format".to_string(), TRACE_FORMAT.to_string());
    m
}

/// The `scenario` metadata record's key-value pairs.
pub fn scenario_metadata(meta: &TraceMeta) -> BTreeMap<String, String> {
    let c = &meta.config;
    let mut m = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        m.insert(k.to_string(), v);
    };
    put("robots", c.robots.to_string());
    put("pucks", c.pucks.to_string());
    put("steps", c.steps.to_string());
    put("agents", c.agents.to_string());
    put("model", c.model.name().to_string());
    put("queue_len", c.queue_len.to_string());
    put("seed", c.seed.to_string());
    put("schedule", c.schedule.to_flag());
    put("deadline_ms", c.deadline_ms.to_string());
    put("arena_radius", c.arena_radius.to_string());
    for key in swarmlab_protocol::readings::KEYS {
        put(key, c.readings.get(key).unwrap_or_default().to_string());
    }
    put("scenario_toml", c.to_toml());
    put("scenario_source", meta.scenario_source.clone());
    put("engine", meta.engine.clone());
    put("resumed", meta.resumed.to_string());
    put("swarmlab_version", env!("CARGO_PKG_VERSION").to_string());
    put(
        "protocol_version",
        swarmlab_protocol::info::PROTOCOL_VERSION.to_string(),
    );
    put("tick_ns", TICK_NS.to_string());
    put("trace_format", TRACE_FORMAT.to_string());
    put("frame_id", super::scene::FRAME_ID.to_string());
    m
}

impl<W: Write + Seek> TraceWriter<W> {
    /// Starts a trace: header, schemas, channels and the `scenario` and `recording`
    /// metadata records.
    pub fn new(w: W, meta: &TraceMeta, options: RecorderOptions) -> Result<Self, RecordError> {
        let mut mcap = WriteOptions::new()
            .profile(PROFILE)
            .library(concat!(
                "swarmlab ",
                env!("CARGO_PKG_VERSION"),
                " / mcap 0.26"
            ))
            .compression(Some(Compression::Zstd))
            .compression_level(options.compression_level)
            // The recorder shares two cores with the simulation: compress on this thread.
            .compression_threads(0)
            // Chunks are closed by tick count (see `flush_ticks`), or at 8 MiB.
            .chunk_size(Some(8 * 1024 * 1024))
            .create(w)?;
        // The metadata first: writing a metadata record closes the open chunk, and after the
        // schemas and channels that chunk would hold no message (no message index, which
        // Foxglove Studio 1.x and Lichtblick refuse). So the first chunk holds the schemas, the
        // channels and the first tick's messages.
        mcap.write_metadata(&Metadata {
            name: "scenario".into(),
            metadata: scenario_metadata(meta),
        })?;
        mcap.write_metadata(&Metadata {
            name: "recording".into(),
            metadata: recording_metadata(meta),
        })?;
        let none = BTreeMap::new();
        let ours = schema::swarmlab_descriptor_set();
        let mut channel = |name: &str, data: &[u8], topic: &str| {
            let id = mcap.add_schema(name, schema::SCHEMA_ENCODING, data)?;
            mcap.add_channel(id, topic, schema::MESSAGE_ENCODING, &none)
        };
        let robots = channel(schema::ROBOTS, &ours, TOPICS[0])?;
        let pucks = channel(schema::PUCKS, &ours, TOPICS[1])?;
        let events = channel(schema::EVENTS, &ours, TOPICS[2])?;
        // A file without the scene has no scene channels (and not their schemas, 6.5 kB of
        // descriptors): its topics are the ones it holds messages of. Their slots are never
        // written (`write_tick` does not want them).
        let (scene, transforms) = if options.scene {
            (
                channel(schema::SCENE, &schema::scene(), TOPICS[3])?,
                channel(schema::TRANSFORMS, &schema::transforms(), TOPICS[4])?,
            )
        } else {
            (u16::MAX, u16::MAX)
        };
        let channels = [robots, pucks, events, scene, transforms];
        let c = &meta.config;
        Ok(TraceWriter {
            mcap,
            channels,
            ticks: TickEncoder::new(c.arena_radius, c.robots as usize, c.pucks as usize, options),
            last_seq: 0,
            last_flush: 0,
            stats: TraceStats::default(),
        })
    }

    /// What has been written so far.
    pub fn stats(&self) -> TraceStats {
        self.stats
    }

    /// Writes one tick: `/robots` always, `/events` when the step had events (and at the
    /// first tick), `/pucks` when the pucks changed (and at the first tick), `/transforms`
    /// and `/scene` every `scene_every` ticks of the clock (tick multiples) and at the first
    /// tick. A keyframe (the first tick and every `keyframe_every`-th) draws every entity.
    /// Which ticks get a scene and what it holds depend on the ticks and their data only,
    /// so the same run gives the same bytes. Closes the chunk every `flush_ticks` ticks.
    pub fn write_tick(&mut self, s: &TickSample<'_>) -> Result<(), RecordError> {
        if let Some(last) = self.stats.last_tick {
            if s.tick <= last {
                return Err(RecordError::OutOfOrder { tick: s.tick, last });
            }
        }
        let first = self.stats.first_tick.is_none();
        if first {
            self.stats.first_tick = Some(s.tick);
            self.last_flush = s.tick.0;
        }
        let scene = self.ticks.options().scene;
        let wanted = [true, true, true, scene, scene];
        let (mcap, channels, stats) = (&mut self.mcap, &self.channels, &mut self.stats);
        self.ticks.encode_tick(s, wanted, |slot, t, bytes| {
            put(mcap, channels, stats, (slot, s.seq, t), bytes)
        })?;
        self.last_seq = s.seq;
        self.stats.last_tick = Some(s.tick);
        self.stats.ticks += 1;
        if !first && s.tick.0.saturating_sub(self.last_flush) >= self.ticks.options().flush_ticks {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk, so everything written so far survives a crash.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.mcap.flush()?;
        if let Some(t) = self.stats.last_tick {
            self.last_flush = t.0;
        }
        Ok(())
    }

    /// Draws the last tick written if it had no scene yet (so the final state is always on
    /// screen), writes the `run_end` record and the summary; returns what was written and
    /// the sink.
    pub fn finish(mut self, end: &RunEnd) -> Result<(TraceStats, W), RecordError> {
        if self.ticks.options().scene {
            // The sequence of the last tick: the same on every topic of a tick.
            let (mcap, channels, stats, seq) = (
                &mut self.mcap,
                &self.channels,
                &mut self.stats,
                self.last_seq,
            );
            self.ticks
                .encode_last(|slot, t, bytes| put(mcap, channels, stats, (slot, seq, t), bytes))?;
        }
        let mut m = BTreeMap::new();
        m.insert("reason".to_string(), end.reason.clone());
        if let Some(d) = &end.state_digest {
            m.insert("state_digest".to_string(), d.clone());
        }
        if let Some(t) = end.ticks_per_second {
            m.insert("ticks_per_second".to_string(), t.to_string());
        }
        m.insert("input_gaps".to_string(), end.input_gaps.to_string());
        m.insert("ticks_written".to_string(), self.stats.ticks.to_string());
        if let Some(t) = self.stats.first_tick {
            m.insert("first_tick".to_string(), t.0.to_string());
        }
        if let Some(t) = self.stats.last_tick {
            m.insert("last_tick".to_string(), t.0.to_string());
        }
        self.mcap.write_metadata(&Metadata {
            name: "run_end".into(),
            metadata: m,
        })?;
        self.mcap.finish()?;
        let stats = self.stats;
        Ok((stats, self.mcap.into_inner()))
    }
}
