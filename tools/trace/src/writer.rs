//! [`TraceWriter`]: encodes a run, tick by tick, into an MCAP file: chunked, zstd, indexed,
//! with a summary and every schema embedded. It owns no file and reads no clock: it writes
//! to any `Write + Seek` it is given, so a unit test round-trips it in memory. The
//! `scenario` metadata record goes first (a truncated file still has it); a `run_end`
//! record goes last, before the summary.

use super::scene::{Arena, SceneOut};
use super::schema;
use crate::messages::{EventJson, EventsOut, MapSeq, PuckJson, RobotsOut};
use crate::numbers::TraceFormatter;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use swarmlab_services::{Config, PuckRecord, RobotRecord, TraceEvent};

/// Simulated time of one tick: 10 ms, so 100 ticks are one simulated second and the
/// paper's 3000-step run plays in 30 s.
pub const TICK_NS: u64 = 10_000_000;
/// Ticks per simulated second.
pub const TICKS_PER_SECOND: u64 = 1_000_000_000 / TICK_NS;
/// `/scene` redraws the pucks at most this often (ticks), when they changed.
pub const SCENE_PUCKS_EVERY: u64 = 10;
/// The MCAP profile written in the header.
pub const PROFILE: &str = "swarmlab";

/// Why writing a trace failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed (I/O underneath, or a record it refused).
    #[error("MCAP write failed: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message could not be encoded as JSON.
    #[error("JSON encoding of a {topic} message failed: {source}")]
    Json {
        /// The topic.
        topic: &'static str,
        /// The encoder's error.
        source: serde_json::Error,
    },
    /// A sample came out of order.
    #[error("tick {tick} written after tick {last}: samples must come in tick order")]
    OutOfOrder {
        /// The sample's tick.
        tick: u64,
        /// The last tick written.
        last: u64,
    },
}

/// How the recorder encodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderOptions {
    /// A chunk is closed (and so safe on disk) at least every this many ticks.
    pub flush_ticks: u64,
    /// Write the `/scene` topic.
    pub scene: bool,
    /// Write `/scene` every this many ticks (default 5: 20 frames per simulated second, as
    /// much as a display needs; per message it is the costliest topic to encode).
    pub scene_every: u64,
    /// zstd level (0 = the library's default, 3). Default 1: on traces it is both faster
    /// and smaller than 3 (the fast strategy finds the same repeats across ticks).
    pub compression_level: u32,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            flush_ticks: TICKS_PER_SECOND,
            scene: true,
            scene_every: 5,
            compression_level: 1,
        }
    }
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
    pub first_tick: Option<u64>,
    /// Last tick written.
    pub last_tick: Option<u64>,
    /// Ticks written.
    pub ticks: u64,
    /// Messages written on `/robots`, `/pucks`, `/events`, `/scene`.
    pub messages: [u64; 4],
}

/// One trace sample: the state after `tick` steps and the events of the step that led to it.
#[derive(Debug, Clone, Copy)]
pub struct TickSample<'a> {
    /// Sequence number of the sample (the world's trace `seq`).
    pub seq: u64,
    /// Steps done.
    pub tick: u64,
    /// Every robot.
    pub robots: &'a [RobotRecord],
    /// Every puck (`None`: the puck sample of this tick was lost).
    pub pucks: Option<&'a [PuckRecord]>,
    /// The step's events (`None`: the event sample of this tick was lost).
    pub events: Option<&'a [TraceEvent]>,
}

struct Channels {
    robots: u16,
    pucks: u16,
    events: u16,
    scene: u16,
}

/// Encodes a run into MCAP records.
pub struct TraceWriter<W: Write + Seek> {
    mcap: Writer<W>,
    channels: Channels,
    options: RecorderOptions,
    arena: Arena,
    buf: Vec<u8>,
    pucks: PuckCache,
    last_flush: u64,
    last_scene: u64,
    last_scene_pucks: u64,
    scene_pucks_stale: bool,
    stats: TraceStats,
}

/// The pucks last written, with the JSON of each: a `/pucks` message after a grasp
/// re-encodes only the pucks that changed (one or two of fifty, typically) and copies the
/// rest. The message is byte for byte what [`PucksOut`](super::messages::PucksOut) gives (a
/// unit test holds them equal).
#[derive(Debug, Default)]
pub struct PuckCache {
    records: Vec<PuckRecord>,
    json: Vec<Vec<u8>>,
}

impl PuckCache {
    /// An empty cache for about `pucks` pucks.
    pub fn with_capacity(pucks: usize) -> PuckCache {
        PuckCache {
            records: Vec::with_capacity(pucks),
            json: Vec::with_capacity(pucks),
        }
    }

    /// Takes `pucks` as the current set, re-encoding those that differ from the last set;
    /// whether any did (or the number of pucks changed).
    pub fn update(&mut self, pucks: &[PuckRecord]) -> Result<bool, RecordError> {
        let known = self.records.len().min(pucks.len());
        let mut changed = pucks.len() != self.records.len();
        self.json.resize_with(pucks.len(), Vec::new);
        for (i, p) in pucks.iter().enumerate() {
            if i >= known || self.records[i] != *p {
                json_into(&mut self.json[i], "/pucks", &PuckJson::from_record(p))?;
                changed = true;
            }
        }
        if changed {
            self.records.clear();
            self.records.extend_from_slice(pucks);
        }
        Ok(changed)
    }

    /// The pucks of the last update.
    pub fn records(&self) -> &[PuckRecord] {
        &self.records
    }

    /// The `/pucks` message of the last update at `tick`, into `buf`.
    pub fn message_into(&self, tick: u64, buf: &mut Vec<u8>) {
        buf.clear();
        // Writing into a Vec cannot fail.
        let _ = write!(buf, "{{\"tick\":{tick},\"pucks\":[");
        for (i, j) in self.json.iter().enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            buf.extend_from_slice(j);
        }
        buf.extend_from_slice(b"]}");
    }
}

/// Topics, in [`TraceStats::messages`] order.
pub const TOPICS: [&str; 4] = ["/robots", "/pucks", "/events", "/scene"];

fn json_into(
    buf: &mut Vec<u8>,
    topic: &'static str,
    v: &impl serde::Serialize,
) -> Result<(), RecordError> {
    buf.clear();
    let mut json = serde_json::Serializer::with_formatter(&mut *buf, TraceFormatter);
    v.serialize(&mut json)
        .map_err(|source| RecordError::Json { topic, source })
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
    for key in swarmlab_services::readings::KEYS {
        put(key, c.readings.get(key).unwrap_or_default().to_string());
    }
    put("scenario_toml", c.to_toml());
    put("scenario_source", meta.scenario_source.clone());
    put("engine", meta.engine.clone());
    put("resumed", meta.resumed.to_string());
    put("swarmlab_version", env!("CARGO_PKG_VERSION").to_string());
    put(
        "protocol_version",
        swarmlab_services::info::PROTOCOL_VERSION.to_string(),
    );
    put("tick_ns", TICK_NS.to_string());
    put("frame_id", super::scene::FRAME_ID.to_string());
    m
}

impl<W: Write + Seek> TraceWriter<W> {
    /// Starts a trace: header, schemas, channels and the `scenario` metadata record.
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
        let none = BTreeMap::new();
        let mut channel = |name: &str, schema: serde_json::Value, topic: &str| {
            let id = mcap.add_schema(name, "jsonschema", schema.to_string().as_bytes())?;
            mcap.add_channel(id, topic, "json", &none)
        };
        let channels = Channels {
            robots: channel(schema::ROBOTS, schema::robots(), TOPICS[0])?,
            pucks: channel(schema::PUCKS, schema::pucks(), TOPICS[1])?,
            events: channel(schema::EVENTS, schema::events(), TOPICS[2])?,
            scene: channel(schema::SCENE, schema::scene(), TOPICS[3])?,
        };
        mcap.write_metadata(&Metadata {
            name: "scenario".into(),
            metadata: scenario_metadata(meta),
        })?;
        Ok(TraceWriter {
            mcap,
            channels,
            arena: Arena::new(meta.config.arena_radius),
            buf: Vec::with_capacity(64 * 1024),
            pucks: PuckCache::with_capacity(meta.config.pucks as usize),
            last_flush: 0,
            last_scene: 0,
            last_scene_pucks: 0,
            scene_pucks_stale: false,
            options,
            stats: TraceStats::default(),
        })
    }

    /// What has been written so far.
    pub fn stats(&self) -> TraceStats {
        self.stats
    }

    fn put(&mut self, channel: u16, slot: usize, seq: u64, tick: u64) -> Result<(), RecordError> {
        let t = tick.saturating_mul(TICK_NS);
        self.mcap.write_to_known_channel(
            &MessageHeader {
                channel_id: channel,
                sequence: seq as u32,
                log_time: t,
                publish_time: t,
            },
            &self.buf,
        )?;
        self.stats.messages[slot] += 1;
        Ok(())
    }

    /// Writes one tick: `/robots` always, `/events` when the step had events (and at the
    /// first tick), `/pucks` when the pucks changed (and
    /// at the first tick), `/scene` every `scene_every` ticks with the robots, plus the pucks
    /// when they changed since the last scene and the arena at the first tick and every
    /// `flush_ticks`. Closes the chunk every `flush_ticks` ticks.
    pub fn write_tick(&mut self, s: &TickSample<'_>) -> Result<(), RecordError> {
        if let Some(last) = self.stats.last_tick {
            if s.tick <= last {
                return Err(RecordError::OutOfOrder { tick: s.tick, last });
            }
        }
        let first = self.stats.first_tick.is_none();
        if first {
            self.stats.first_tick = Some(s.tick);
            self.last_flush = s.tick;
        }
        json_into(
            &mut self.buf,
            "/robots",
            &RobotsOut {
                tick: s.tick,
                robots: s.robots,
            },
        )?;
        self.put(self.channels.robots, 0, s.seq, s.tick)?;
        // Most steps have no events: a message only when there are some (and at the first
        // tick, so every file has the topic), which saves a message and its index entry per
        // tick.
        if let Some(events) = s.events.filter(|e| first || !e.is_empty()) {
            json_into(
                &mut self.buf,
                "/events",
                &EventsOut {
                    tick: s.tick,
                    events: MapSeq(events, EventJson::from_record),
                },
            )?;
            self.put(self.channels.events, 2, s.seq, s.tick)?;
        }
        let changed = match s.pucks {
            Some(p) => self.pucks.update(p)? || first,
            None => false,
        };
        if changed {
            self.pucks.message_into(s.tick, &mut self.buf);
            self.put(self.channels.pucks, 1, s.seq, s.tick)?;
        }
        self.scene_pucks_stale |= changed;
        let keyframe = first || s.tick.saturating_sub(self.last_flush) >= self.options.flush_ticks;
        let scene_due = first || s.tick.saturating_sub(self.last_scene) >= self.options.scene_every;
        if self.options.scene && (scene_due || keyframe) {
            // Redrawing all pucks is most of a scene's bytes: at most every
            // `SCENE_PUCKS_EVERY` ticks, so a grasped puck lingers on screen that long.
            let pucks_due = keyframe
                || (self.scene_pucks_stale
                    && s.tick.saturating_sub(self.last_scene_pucks) >= SCENE_PUCKS_EVERY);
            let scene = SceneOut {
                time_ns: s.tick.saturating_mul(TICK_NS),
                robots: s.robots,
                pucks: pucks_due.then_some(self.pucks.records()),
                arena: keyframe.then_some(&self.arena),
            };
            json_into(&mut self.buf, "/scene", &scene)?;
            self.put(self.channels.scene, 3, s.seq, s.tick)?;
            self.last_scene = s.tick;
            if pucks_due {
                self.last_scene_pucks = s.tick;
                self.scene_pucks_stale = false;
            }
        }
        self.stats.last_tick = Some(s.tick);
        self.stats.ticks += 1;
        if keyframe && !first {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk, so everything written so far survives a crash.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.mcap.flush()?;
        if let Some(t) = self.stats.last_tick {
            self.last_flush = t;
        }
        Ok(())
    }

    /// Writes the `run_end` record and the summary; returns what was written and the sink.
    pub fn finish(mut self, end: &RunEnd) -> Result<(TraceStats, W), RecordError> {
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
            m.insert("first_tick".to_string(), t.to_string());
        }
        if let Some(t) = self.stats.last_tick {
            m.insert("last_tick".to_string(), t.to_string());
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
