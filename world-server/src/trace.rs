//! The world's side of the trace: the fixed-size records the recorder receives, written
//! from the world's state and events. Used by the server (into loaned samples) and by the
//! in-process engine (into its own buffers), so both record the same thing.

use crate::events::WorldEvent;
use crate::world::{Puck, Robot, World};
use std::mem::MaybeUninit;
use swarmlab_protocol::trace::{StreamRecord, TRACE_FINAL};
use swarmlab_protocol::{PuckRecord, RobotRecord, TraceEvent, TraceEventKind, TraceHeader};

/// What one tick gives the per-tick streams: the world after the step, the step's events and
/// the server's own (agents joining, leaving, missing).
#[derive(Clone, Copy)]
pub struct TickInput<'a> {
    /// The world after the step.
    pub world: &'a World,
    /// The step's events.
    pub events: &'a [WorldEvent],
    /// The server's own events, after the step's.
    pub pending: &'a [TraceEvent],
}

/// How the world fills one per-tick stream's sample (one impl per stream of
/// `for_each_tick_stream!`).
///
/// # Safety
///
/// [`TickRecords::write`] must initialise every one of the [`TickRecords::count`] slots it
/// is given: the world sends the loaned sample, and [`append`] grows its vector, on that
/// promise.
pub unsafe trait TickRecords: StreamRecord {
    /// Records this tick's sample holds.
    fn count(input: &TickInput<'_>) -> usize;
    /// Writes them into a loaned slice of [`TickRecords::count`] slots.
    fn write(slots: &mut [MaybeUninit<Self>], input: &TickInput<'_>);
}

// SAFETY: `write_robots` writes one record per robot, and there are `count` robots.
unsafe impl TickRecords for RobotRecord {
    fn count(input: &TickInput<'_>) -> usize {
        input.world.robots().len()
    }
    fn write(slots: &mut [MaybeUninit<Self>], input: &TickInput<'_>) {
        write_robots(slots, input.world.robots());
    }
}

// SAFETY: `write_pucks` writes one record per puck, and there are `count` pucks.
unsafe impl TickRecords for PuckRecord {
    fn count(input: &TickInput<'_>) -> usize {
        input.world.pucks().len()
    }
    fn write(slots: &mut [MaybeUninit<Self>], input: &TickInput<'_>) {
        write_pucks(slots, input.world.pucks());
    }
}

// SAFETY: `write_events` writes the step's events then the pending ones, `count` in all.
unsafe impl TickRecords for TraceEvent {
    fn count(input: &TickInput<'_>) -> usize {
        input.events.len() + input.pending.len()
    }
    fn write(slots: &mut [MaybeUninit<Self>], input: &TickInput<'_>) {
        write_events(slots, input.events, input.pending.iter().copied());
    }
}

/// Writes robot `id`'s record.
pub fn write_robot(id: u32, r: &Robot, out: &mut RobotRecord) {
    *out = RobotRecord {
        x: r.pos.x,
        y: r.pos.y,
        heading: r.heading,
        odometry: r.odometry,
        robot: id,
        color: r.color.to_wire(),
        behaviour: r.behaviour as u8,
        online: r.online as u8,
        blocked: r.blocked as u8,
        foraged: r.foraged,
        changes_to: r.changes_to,
        rejected: r.rejected,
        missed: r.missed,
        report: r.report,
    };
}

/// Writes a puck's record.
pub fn write_puck(p: &Puck, out: &mut PuckRecord) {
    *out = PuckRecord {
        id: p.id,
        color: p.color.to_wire(),
        pad: [0; 3],
        x: p.pos.x as f32,
        y: p.pos.y as f32,
    };
}

/// The fixed-size form of a world event.
pub fn event_record(e: &WorldEvent) -> TraceEvent {
    let blank = TraceEvent::default();
    match *e {
        WorldEvent::Grasp {
            robot,
            puck,
            color,
            replacement,
            replacement_pos,
            ..
        } => TraceEvent {
            kind: TraceEventKind::Grasp as u8,
            color: color.to_wire(),
            robot: robot.0,
            a: puck.0,
            b: replacement.0,
            x: replacement_pos.x as f32,
            y: replacement_pos.y as f32,
            ..blank
        },
        WorldEvent::ColorChange {
            robot, from, to, ..
        } => TraceEvent {
            kind: TraceEventKind::ColorChange as u8,
            color: to.to_wire(),
            robot: robot.0,
            a: from.to_wire() as u32,
            ..blank
        },
        WorldEvent::ScheduleChange {
            red_share,
            recolored,
            ..
        } => TraceEvent {
            kind: TraceEventKind::ScheduleChange as u8,
            a: recolored,
            value: red_share as f32,
            ..blank
        },
        WorldEvent::PuckRecolored {
            old,
            new,
            color,
            pos,
            ..
        } => TraceEvent {
            kind: TraceEventKind::PuckRecolored as u8,
            color: color.to_wire(),
            a: old.0,
            b: new.0,
            x: pos.x as f32,
            y: pos.y as f32,
            ..blank
        },
        WorldEvent::Rejected { robot, reason, .. } => TraceEvent {
            kind: TraceEventKind::Rejected as u8,
            robot: robot.0,
            a: reason.code(),
            ..blank
        },
    }
}

/// Writes every robot's record into a loaned slice of as many slots (robot `i` is id `i`).
pub fn write_robots(slots: &mut [MaybeUninit<RobotRecord>], robots: &[Robot]) {
    for (i, (slot, r)) in slots.iter_mut().zip(robots).enumerate() {
        write_robot(i as u32, r, slot.write(RobotRecord::default()));
    }
}

/// Writes every puck's record into a loaned slice of as many slots.
pub fn write_pucks(slots: &mut [MaybeUninit<PuckRecord>], pucks: &[Puck]) {
    for (slot, p) in slots.iter_mut().zip(pucks) {
        write_puck(p, slot.write(PuckRecord::default()));
    }
}

/// Writes a step's events, then the server's own (`pending`), into a loaned slice of as
/// many slots.
pub fn write_events(
    slots: &mut [MaybeUninit<TraceEvent>],
    events: &[WorldEvent],
    pending: impl Iterator<Item = TraceEvent>,
) {
    let records = events.iter().map(event_record).chain(pending);
    for (slot, e) in slots.iter_mut().zip(records) {
        slot.write(e);
    }
}

/// Appends this tick's records of stream `R` to `out`, as the world writes them into a loaned
/// sample (no allocation once `out` has grown to a tick's size).
pub fn append<R: TickRecords>(out: &mut Vec<R>, input: &TickInput<'_>) {
    let n = R::count(input);
    out.reserve(n);
    let len = out.len();
    R::write(&mut out.spare_capacity_mut()[..n], input);
    // SAFETY: `R::write` initialises all `n` slots it is given (the contract of the unsafe
    // trait `TickRecords`), and `reserve` made room for them.
    unsafe { out.set_len(len + n) };
}

macro_rules! tick_buffers {
    (lead: $lf:ident: $lr:ty; companions: $($f:ident: $r:ty),*) => {
        /// Owned records of every per-tick stream, one vector per stream of
        /// `for_each_tick_stream!`: the in-process engine's side of what the world publishes.
        #[derive(Debug, Default)]
        pub struct TickBuffers {
            /// The lead stream's records.
            pub $lf: Vec<$lr>,
            $(
                #[doc = concat!("The `", stringify!($f), "` stream's records.")]
                pub $f: Vec<$r>,
            )*
        }

        /// Where the buffers end: one length per stream.
        #[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
        pub struct TickEnds {
            /// The lead stream's.
            pub $lf: usize,
            $(
                #[doc = concat!("The `", stringify!($f), "` stream's.")]
                pub $f: usize,
            )*
        }

        impl TickBuffers {
            /// Appends this tick's records of every stream.
            pub fn append(&mut self, input: &TickInput<'_>) {
                append(&mut self.$lf, input);
                $(append(&mut self.$f, input);)*
            }

            /// Empties every buffer, keeping its room.
            pub fn clear(&mut self) {
                self.$lf.clear();
                $(self.$f.clear();)*
            }

            /// Where every buffer ends now.
            pub fn ends(&self) -> TickEnds {
                TickEnds {
                    $lf: self.$lf.len(),
                    $($f: self.$f.len(),)*
                }
            }
        }
    };
}
swarmlab_protocol::for_each_tick_stream!(tick_buffers);

/// The header of the empty sample that ends a run: the final flag and the state digest.
pub fn final_header(seq: u64, world: &World) -> TraceHeader {
    let mut digest = [0u8; 64];
    let hex = world.digest_hex();
    let n = hex.len().min(64);
    digest[..n].copy_from_slice(&hex.as_bytes()[..n]);
    TraceHeader {
        seq,
        tick: world.tick(),
        flags: TRACE_FINAL,
        count: 0,
        digest,
    }
}
