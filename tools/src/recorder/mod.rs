//! The recorder: a run as an MCAP trace. [`writer`] encodes ticks into MCAP records with no
//! I/O of its own; [`capture`] turns an in-process world into the same records the
//! world-server publishes; [`file`] picks and creates trace files. The IPC side (attaching
//! to a running world) is `command::record`. `docs/trace-format.md` documents the format.

pub mod capture;
pub mod file;
pub mod messages;
pub mod scene;
pub mod schema;
pub mod writer;

pub use writer::{
    RecordError, RecorderOptions, RunEnd, TickSample, TraceMeta, TraceStats, TraceWriter,
    TICKS_PER_SECOND, TICK_NS, TOPICS,
};

#[cfg(test)]
mod tests;
