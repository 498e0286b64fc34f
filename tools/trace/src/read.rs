//! Reading a trace: every record of an MCAP file in file order, chunks unpacked, as far as
//! the file is intact. A file cut short (a killed recorder), even by its last byte, yields
//! what its closed chunks hold and is flagged truncated; only a regular file is read, up to
//! its size; a file that is not MCAP is an error naming it. Sequence
//! numbers of the per-tick topics are checked for gaps. A message that does not decode is
//! skipped and counted; the first such error (topic, tick, column) is kept.

use crate::messages::{EventsIn, PucksIn, RobotsIn};
use crate::schema::MESSAGE_ENCODING;
use crate::TICK_NS;
use mcap::read::parse_record;
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use swarmlab_protocol::{Config, Scenario};

/// Why a trace could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The path is not a regular file (a device, a FIFO, a folder, a socket): a trace is
    /// never read from one, as it may never end.
    #[error("{path} is not a regular file but {kind}: a trace is read only from a file")]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What it is instead.
        kind: &'static str,
    },
    /// The file does not start with the MCAP magic.
    #[error("{0} is not an MCAP file (no MCAP magic at its start)")]
    NotMcap(PathBuf),
    /// No `scenario` metadata record: not a swarmlab trace, or cut before it.
    #[error("{0} has no `scenario` metadata record: not a swarmlab trace (or cut before it)")]
    NoScenario(PathBuf),
    /// The `scenario` record does not validate.
    #[error("{0}: the trace's scenario is invalid: {1}")]
    BadScenario(PathBuf, String),
    /// The trace is of a format this swarmlab does not read.
    #[error(
        "{path} is a swarmlab trace of format version {found} ({what}); this swarmlab reads format version {}, protobuf messages (docs/trace-format.md describes both){hint}",
        crate::writer::TRACE_FORMAT,
        what = format_name(*.found),
        hint = if *.found < crate::writer::TRACE_FORMAT {
            "; analyse it with the swarmlab that wrote it, or record the run again"
        } else {
            "; it was written by a newer swarmlab"
        }
    )]
    Format {
        /// The file.
        path: PathBuf,
        /// Its format version.
        found: u32,
    },
}

fn format_name(version: u32) -> &'static str {
    match version {
        1 => "JSON messages with JSON Schemas",
        2 => "protobuf messages",
        _ => "unknown to this swarmlab",
    }
}

/// Samples lost on one topic: the sequence jumped from `after` to `after + missing + 1`.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Gap {
    /// The topic.
    pub topic: String,
    /// The last sequence number before the gap.
    pub after: u32,
    /// Sequence numbers missing.
    pub missing: u32,
}

/// A channel of a trace.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize)]
pub struct ChannelInfo {
    /// Its schema's name (`swarmlab.Robots`, `foxglove.SceneUpdate`).
    pub schema: String,
    /// Its schema's encoding (`protobuf`).
    pub schema_encoding: String,
    /// Its messages' encoding (`protobuf`).
    pub message_encoding: String,
}

/// A trace as read.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// The file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: u64,
    /// The `scenario` metadata record.
    pub scenario: BTreeMap<String, String>,
    /// The `recording` metadata record: when and by what the file was made (format 2).
    pub recording: Option<BTreeMap<String, String>>,
    /// Every channel: topic → its schema's name and encoding and its message encoding.
    pub channels: BTreeMap<String, ChannelInfo>,
    /// The `run_end` metadata record (absent in a truncated file).
    pub run_end: Option<BTreeMap<String, String>>,
    /// `/robots`, in file order.
    pub robots: Vec<RobotsIn>,
    /// `/events`, in file order.
    pub events: Vec<EventsIn>,
    /// `/pucks`, in file order: the puck set at the first tick and at every tick where it
    /// changed (in between, the last message holds).
    pub pucks: Vec<PucksIn>,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Bytes of message data per topic (as written, before compression).
    pub message_bytes: BTreeMap<String, u64>,
    /// Sequence gaps on the per-tick topics.
    pub gaps: Vec<Gap>,
    /// The file ends before its footer (recorder killed, disk full, file cut).
    pub truncated: bool,
    /// What the reader stopped at, when it stopped early.
    pub damage: Option<String>,
    /// The trace format version (`trace_format` in the `scenario` record; 1 for a trace that
    /// predates the key; 0 when the file has neither a scenario nor a channel to tell).
    pub format: u32,
    /// Messages that did not decode (skipped).
    pub undecodable: u64,
    /// Why the first of them did not decode: the topic, its tick and, for `/robots`, the
    /// column at fault.
    pub decode_error: Option<String>,
}

impl Trace {
    /// The validated scenario from the `scenario` record.
    pub fn config(&self) -> Result<Config, ReadError> {
        let toml = self
            .scenario
            .get("scenario_toml")
            .ok_or_else(|| ReadError::NoScenario(self.path.clone()))?;
        // A trace written before a reading had its key was recorded under the reading of
        // that time, not under today's default.
        Scenario::from_toml(toml)
            .map_err(|m| ReadError::BadScenario(self.path.clone(), m))?
            .with_unset_readings(&swarmlab_protocol::readings::BEFORE_KEYS)
            .validate()
            .map_err(|e| ReadError::BadScenario(self.path.clone(), e.to_string()))
    }
}

/// Topics whose messages come one per tick, so their sequence numbers must not jump
/// (`/events` has a message only at ticks with events).
const PER_TICK: [&str; 1] = ["/robots"];

/// Reads `path` as a trace. Only a regular file is read, and no more of it than its size
/// when opened: a device such as `/dev/zero` or a FIFO is refused (opened without blocking,
/// so a FIFO with no writer does not hang), and a file that grows is read as it was.
pub fn read_trace(path: &Path) -> Result<Trace, ReadError> {
    use std::io::Read;
    use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    let t = meta.file_type();
    if !t.is_file() {
        let kind = if t.is_dir() {
            "a folder"
        } else if t.is_char_device() {
            "a character device"
        } else if t.is_block_device() {
            "a block device"
        } else if t.is_fifo() {
            "a FIFO"
        } else if t.is_socket() {
            "a socket"
        } else {
            "not a file"
        };
        return Err(ReadError::NotAFile {
            path: path.to_path_buf(),
            kind,
        });
    }
    let size = meta.len();
    let mut buf = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    file.take(size).read_to_end(&mut buf).map_err(io)?;
    read_trace_bytes(&buf, path)
}

/// The length of a footer record: opcode, length, and its body (summary start, summary
/// offset start, summary CRC).
const FOOTER_RECORD: usize = 1 + 8 + 8 + 8 + 4;

/// Whether `buf` ends as a whole MCAP file does: a footer record, then the closing magic.
/// The reader skips the closing magic (a cut file has none), so this is checked here: a
/// file that lacks even its last byte is not whole.
fn ends_whole(buf: &[u8]) -> bool {
    let magic = mcap::MAGIC.len();
    let Some(footer) = buf.len().checked_sub(magic + FOOTER_RECORD) else {
        return false;
    };
    buf[buf.len() - magic..] == *mcap::MAGIC
        && buf[footer] == 0x02
        && buf[footer + 1..footer + 9] == 20u64.to_le_bytes()
}

/// Reads a trace held in memory; `path` names it in messages.
pub fn read_trace_bytes(buf: &[u8], path: &Path) -> Result<Trace, ReadError> {
    if buf.len() < mcap::MAGIC.len() || buf[..mcap::MAGIC.len()] != *mcap::MAGIC {
        return Err(ReadError::NotMcap(path.to_path_buf()));
    }
    let mut trace = Trace {
        path: path.to_path_buf(),
        bytes: buf.len() as u64,
        truncated: true,
        ..Trace::default()
    };
    // Records longer than the file are refused up front (a damaged length field must not
    // become a huge allocation or an overflow); a reader panic is caught as damage too.
    let scan = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| scan(buf, &mut trace)));
    if scan.is_err() {
        trace.damage = Some("the MCAP reader failed on a damaged record".into());
    }
    if trace.damage.is_some() || !ends_whole(buf) {
        trace.truncated = true;
    }
    if trace.format != 0 && trace.format != crate::writer::TRACE_FORMAT {
        return Err(ReadError::Format {
            path: path.to_path_buf(),
            found: trace.format,
        });
    }
    Ok(trace)
}

/// Every record of `buf`, chunks unpacked, until the end or the first damaged record.
fn records(buf: &[u8], mut each: impl FnMut(Record<'_>)) -> Result<(), String> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_record_length_limit(buf.len()),
    );
    let mut rest = buf;
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                each(parse_record(opcode, data).map_err(|e| e.to_string())?)
            }
        }
    }
    Ok(())
}

fn scan(buf: &[u8], trace: &mut Trace) {
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut last_seq: BTreeMap<String, u32> = BTreeMap::new();
    // A channel of another message encoding than protobuf: format 1 wrote `json`.
    let mut other_encoding = false;
    let result = records(buf, |record| match record {
        Record::Schema { header, .. } => {
            schemas.insert(header.id, (header.name, header.encoding));
        }
        Record::Channel(c) => {
            other_encoding |= c.message_encoding != MESSAGE_ENCODING;
            let (schema, schema_encoding) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
            trace.channels.insert(
                c.topic.clone(),
                ChannelInfo {
                    schema,
                    schema_encoding,
                    message_encoding: c.message_encoding,
                },
            );
            topics.insert(c.id, c.topic);
        }
        Record::Metadata(m) if m.name == "recording" => trace.recording = Some(m.metadata),
        Record::Metadata(m) if m.name == "scenario" => trace.scenario = m.metadata,
        Record::Metadata(m) if m.name == "run_end" => trace.run_end = Some(m.metadata),
        Record::Message { header, data } => {
            let Some(topic) = topics.get(&header.channel_id) else {
                trace.undecodable += 1;
                return;
            };
            *trace.messages.entry(topic.clone()).or_default() += 1;
            *trace.message_bytes.entry(topic.clone()).or_default() += data.len() as u64;
            if PER_TICK.contains(&topic.as_str()) {
                if let Some(prev) = last_seq.insert(topic.clone(), header.sequence) {
                    let expected = prev.wrapping_add(1);
                    if header.sequence != expected {
                        trace.gaps.push(Gap {
                            topic: topic.clone(),
                            after: prev,
                            missing: header.sequence.wrapping_sub(expected),
                        });
                    }
                }
            }
            // Where the message sits, for an error: its log time is its tick.
            let whence = || {
                format!(
                    "(sequence {}, logged at tick {})",
                    header.sequence,
                    header.log_time / TICK_NS
                )
            };
            if other_encoding {
                // A format this reader does not decode: only counted (and refused below).
                return;
            }
            let failed = match topic.as_str() {
                "/robots" => match RobotsIn::decode(&data) {
                    Ok(m) => {
                        trace.robots.push(m);
                        None
                    }
                    Err(e) => Some(format!("{e} {}", whence())),
                },
                "/pucks" => match PucksIn::decode(&data) {
                    Ok(m) => {
                        trace.pucks.push(m);
                        None
                    }
                    Err(e) => Some(format!("/pucks message: {e} {}", whence())),
                },
                "/events" => match EventsIn::decode(&data) {
                    Ok(m) => {
                        trace.events.push(m);
                        None
                    }
                    Err(e) => Some(format!("/events message: {e} {}", whence())),
                },
                _ => None,
            };
            if let Some(why) = failed {
                trace.undecodable += 1;
                trace.decode_error.get_or_insert(why);
            }
        }
        Record::Footer(_) => trace.truncated = false,
        _ => {}
    });
    if let Err(e) = result {
        trace.damage = Some(e);
    }
    trace.format = match trace.scenario.get("trace_format") {
        Some(v) => v.parse().unwrap_or(u32::MAX),
        None if other_encoding || !trace.scenario.is_empty() => 1,
        None => 0,
    };
}
