//! `trace`: what the world publishes for the recorder each tick — every robot's state and
//! model internals, every puck, and the tick's events — plus the recorder's acknowledgements
//! that give the world backpressure. Trace sample `k` describes the state after `k` steps
//! (`k = 0` is the initial state); its events happened in the step that led to it.

use crate::command::ModelReport;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// `TraceHeader::flags` bit: the run is over; this sample holds no records.
pub const TRACE_FINAL: u32 = 1;
/// `RecorderAck::flags` bit: a recorder attached (or re-attached) and waits for samples.
pub const ACK_HELLO: u32 = 1;

/// Header of every trace sample.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::TraceHeader")]
pub struct TraceHeader {
    /// Per-service sequence number, from 0, one per sample: a gap means a lost sample.
    pub seq: u64,
    /// Steps done when the state was taken.
    pub tick: u64,
    /// Bit set of `TRACE_*` flags.
    pub flags: u32,
    /// Number of records in the slice.
    pub count: u32,
    /// In the final sample only: the world's state digest as lower-case hex (the same as
    /// the run summary's `state_digest`); zero bytes otherwise.
    pub digest: [u8; 64],
}

impl TraceHeader {
    /// The state digest carried by a final sample, if any.
    pub fn digest(&self) -> Option<&str> {
        let n = self.digest.iter().position(|&b| b == 0).unwrap_or(64);
        std::str::from_utf8(&self.digest[..n])
            .ok()
            .filter(|s| !s.is_empty())
    }
}

impl Default for TraceHeader {
    fn default() -> Self {
        TraceHeader {
            seq: 0,
            tick: 0,
            flags: 0,
            count: 0,
            digest: [0; 64],
        }
    }
}

/// One robot's state after a step.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::RobotRecord")]
pub struct RobotRecord {
    /// Centre x, metres.
    pub x: f64,
    /// Centre y, metres.
    pub y: f64,
    /// Heading, radians.
    pub heading: f64,
    /// Distance travelled, metres.
    pub odometry: f64,
    /// Robot id.
    pub robot: u32,
    /// Colour byte.
    pub color: u8,
    /// Behaviour byte of the command applied in the step ([`crate::Behaviour`]).
    pub behaviour: u8,
    /// 1 while its agent is alive.
    pub online: u8,
    /// 1 when its IR ring saw an obstacle in the step's frame.
    pub blocked: u8,
    /// Pucks foraged so far `[red, green]`.
    pub foraged: [u32; 2],
    /// Colour changes so far to `[red, green]`.
    pub changes_to: [u32; 2],
    /// Commands refused so far.
    pub rejected: u32,
    /// Ticks without a command in time so far.
    pub missed: u32,
    /// The model internals of its latest command.
    pub report: ModelReport,
}

/// One puck.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::PuckRecord")]
pub struct PuckRecord {
    /// Puck id.
    pub id: u32,
    /// Colour byte.
    pub color: u8,
    /// Padding, always zero.
    pub pad: [u8; 3],
    /// Position x, metres.
    pub x: f32,
    /// Position y, metres.
    pub y: f32,
}

/// Kinds of [`TraceEvent`], and what its fields mean for each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum TraceEventKind {
    /// `robot` grasped puck `a` of `color`; replacement `b` appeared at (`x`, `y`).
    Grasp = 0,
    /// `robot` switched from colour `a` to `color`.
    ColorChange = 1,
    /// A schedule phase began: red share `value`, `a` pucks recoloured.
    ScheduleChange = 2,
    /// Puck `a` at (`x`, `y`) became puck `b` of `color` (a schedule change).
    PuckRecolored = 3,
    /// `robot`'s command was refused for reason code `a` (see the world's `Rejection`).
    Rejected = 4,
    /// Agent block `a` (robots `robot..=b`) connected.
    AgentJoined = 5,
    /// Agent block `a` (robots `robot..=b`) is gone; its robots are offline.
    AgentLeft = 6,
    /// Agent block `a` (robots `robot..=b`) missed the tick's deadline.
    DeadlineMissed = 7,
}

impl TraceEventKind {
    /// Decodes a kind byte.
    pub fn from_wire(b: u8) -> Option<TraceEventKind> {
        use TraceEventKind::*;
        [
            Grasp,
            ColorChange,
            ScheduleChange,
            PuckRecolored,
            Rejected,
            AgentJoined,
            AgentLeft,
            DeadlineMissed,
        ]
        .get(b as usize)
        .copied()
    }

    /// Snake-case name, as in traces.
    pub fn name(self) -> &'static str {
        match self {
            TraceEventKind::Grasp => "grasp",
            TraceEventKind::ColorChange => "color_change",
            TraceEventKind::ScheduleChange => "schedule_change",
            TraceEventKind::PuckRecolored => "puck_recolored",
            TraceEventKind::Rejected => "rejected",
            TraceEventKind::AgentJoined => "agent_joined",
            TraceEventKind::AgentLeft => "agent_left",
            TraceEventKind::DeadlineMissed => "deadline_missed",
        }
    }
}

/// Something that happened in a step, in a fixed-size form.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::TraceEvent")]
pub struct TraceEvent {
    /// A [`TraceEventKind`] byte.
    pub kind: u8,
    /// A colour byte, where the kind has one.
    pub color: u8,
    /// Padding, always zero.
    pub pad: [u8; 2],
    /// The robot concerned, where the kind has one.
    pub robot: u32,
    /// First kind-specific value.
    pub a: u32,
    /// Second kind-specific value.
    pub b: u32,
    /// Position x, where the kind has one.
    pub x: f32,
    /// Position y, where the kind has one.
    pub y: f32,
    /// A kind-specific number (a share).
    pub value: f32,
}

impl TraceEvent {
    /// An event about an agent block (`AgentJoined`, `AgentLeft`, `DeadlineMissed`):
    /// `robot` is the block's first robot, `a` the block, `b` its last robot.
    pub fn agent(kind: TraceEventKind, block: u32, first: u32, last: u32) -> TraceEvent {
        TraceEvent {
            kind: kind as u8,
            robot: first,
            a: block,
            b: last,
            ..TraceEvent::default()
        }
    }
}

/// The recorder's progress, published after every sample it has written.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::RecorderAck")]
pub struct RecorderAck {
    /// Trace ticks fully written: the next tick it waits for.
    pub next_tick: u64,
    /// Bit set of `ACK_*` flags.
    pub flags: u32,
    /// Padding, always zero.
    pub pad: u32,
}

/// The validated scenario as TOML text, published once with history for the recorder.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::ScenarioText")]
pub struct ScenarioText {
    /// Bytes used in `text`.
    pub len: u32,
    /// UTF-8 TOML, `len` bytes.
    pub text: [u8; 4096],
}

impl ScenarioText {
    /// Wraps a TOML document; `None` if longer than 4096 bytes.
    pub fn new(toml: &str) -> Option<ScenarioText> {
        let bytes = toml.as_bytes();
        if bytes.len() > 4096 {
            return None;
        }
        let mut text = [0u8; 4096];
        text[..bytes.len()].copy_from_slice(bytes);
        Some(ScenarioText {
            len: bytes.len() as u32,
            text,
        })
    }

    /// The TOML text (empty if malformed).
    pub fn as_str(&self) -> &str {
        let n = (self.len as usize).min(self.text.len());
        std::str::from_utf8(&self.text[..n]).unwrap_or("")
    }
}

/// A record of one of the world's per-tick streams: what its services are named and how
/// its publisher is sized. Every stream's sample is a slice of records behind a
/// [`TraceHeader`], one sample per tick.
pub trait StreamRecord: Copy + Default + std::fmt::Debug + ZeroCopySend + 'static {
    /// The stream's name: its services are `trace/<NAME>` and `live/<NAME>`, its topic
    /// `/<NAME>`.
    const NAME: &'static str;
    /// Records a publisher's first sample holds room for in a run of `config`.
    fn initial_slots(config: &crate::Config) -> usize;
    /// Whether a sample may hold more records than [`StreamRecord::initial_slots`] (the
    /// publisher then grows its slices in powers of two).
    const GROWS: bool = false;
}

impl StreamRecord for RobotRecord {
    const NAME: &'static str = "robots";
    fn initial_slots(config: &crate::Config) -> usize {
        config.robots as usize
    }
}

impl StreamRecord for PuckRecord {
    const NAME: &'static str = "pucks";
    fn initial_slots(config: &crate::Config) -> usize {
        config.pucks.max(1) as usize
    }
}

impl StreamRecord for TraceEvent {
    const NAME: &'static str = "events";
    fn initial_slots(_: &crate::Config) -> usize {
        64
    }
    const GROWS: bool = true;
}

/// The world's per-tick record streams, declared once: calls `$m!` with the lead stream
/// (every robot; its sample carries the tick's sequence number and the run's final flag) and
/// then its companions, each as `field: Record`. The services, the world's publishers, the
/// recorder's and the live feed's subscribers and the line-up of samples into ticks are
/// generated from this list; a new stream is a record type with its [`StreamRecord`], a line
/// here, what the world writes into it and how the trace codec encodes it.
#[macro_export]
macro_rules! for_each_tick_stream {
    ($m:ident) => {
        $m! {
            lead: robots: $crate::trace::RobotRecord;
            companions: pucks: $crate::trace::PuckRecord, events: $crate::trace::TraceEvent
        }
    };
}

macro_rules! count_companions {
    (lead: $lf:ident: $lr:ty; companions: $($f:ident: $r:ty),*) => {
        /// How many streams come with the lead stream of robots (see [`for_each_tick_stream!`]).
        pub const COMPANIONS: usize = [$(stringify!($f)),*].len();
    };
}
for_each_tick_stream!(count_companions);

/// Trace samples a subscriber may hold before the world must wait for the recorder: as many
/// as fit in about 32 MiB of robot records, between 8 and 512.
pub fn trace_buffer(robots: u32) -> usize {
    let per_sample = robots.max(1) as usize * std::mem::size_of::<RobotRecord>();
    (32 * 1024 * 1024 / per_sample).clamp(8, 512)
}

/// How far (in ticks) the world may run ahead of the recorder's last acknowledgement before
/// it waits: half of [`trace_buffer`], so no sample is ever dropped.
pub fn trace_window(robots: u32) -> u64 {
    trace_buffer(robots) as u64 / 2
}
