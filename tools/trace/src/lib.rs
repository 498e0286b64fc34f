//! The swarmlab trace codec: a run as an MCAP file of protobuf messages, with no transport
//! of its own. The world publishes fixed-size records (`swarmlab_protocol::trace`); this
//! crate turns them into MCAP messages and back, and is the one place where the runtime
//! serialises anything. [`proto`] holds the protobuf messages of swarmlab's topics,
//! [`rows`] the rows the analysis works with and [`messages`] the topics' messages as read,
//! [`schema`] the descriptors embedded in every file, [`scene`] the Foxglove scene and
//! transforms, [`sample`] a tick's sample, the trace's clock and the recorder's options,
//! [`encode`] turns ticks into those messages on the trace's schedule, [`writer`] puts them
//! into MCAP records with no I/O of its own, [`file`] picks and creates trace files,
//! [`read`] reads a file back as far as it is intact, [`assemble`] lines the three per-tick
//! streams up into ticks; [`live`] encodes the same messages for a live viewer, [`redraw`]
//! the scene of a file without one. The process that attaches to a running world and writes
//! its trace is `swarmlab-recorder`. `docs/trace-format.md` documents the format.

pub mod assemble;
pub mod encode;
pub mod file;
pub mod live;
pub mod messages;
pub mod numbers;
pub mod proto;
pub mod read;
pub mod redraw;
pub mod rows;
pub mod sample;
pub mod scene;
pub mod schema;
pub mod writer;

pub use writer::{
    RecordError, RecorderOptions, RunEnd, TickSample, TraceMeta, TraceStats, TraceWriter,
    TICKS_PER_SECOND, TICK_NS, TOPICS, TRACE_FORMAT,
};

#[cfg(test)]
mod tests;
