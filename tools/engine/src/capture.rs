//! In-process capture: after each step of the in-process engine, the world's state and the
//! step's events become the same fixed-size records the world-server publishes (through
//! `swarmlab_world_server::trace`, stream by stream of `for_each_tick_stream!`), so both
//! engines record the same trace. Buffers are allocated once.

use std::io::{Seek, Write};
use swarmlab_protocol::Tick;
use swarmlab_trace::{RecordError, TickSample, TraceWriter};
use swarmlab_world_server::trace::{TickBuffers, TickEnds, TickInput};
use swarmlab_world_server::{World, WorldEvent};

macro_rules! sample_of {
    (lead: $lf:ident: $lr:ty; companions: $($f:ident: $r:ty),*) => {
        /// The sample of the records of `buffers` from `from` to `to`, every stream whole.
        pub fn sample_of(
            buffers: &TickBuffers,
            from: TickEnds,
            to: TickEnds,
            seq: u64,
            tick: Tick,
        ) -> TickSample<'_> {
            TickSample {
                seq,
                tick,
                $lf: &buffers.$lf[from.$lf..to.$lf],
                $($f: Some(&buffers.$f[from.$f..to.$f]),)*
            }
        }
    };
}
swarmlab_protocol::for_each_tick_stream!(sample_of);

/// The input of one in-process tick: the world and its step's events (the in-process engine
/// has no server events of its own).
pub fn input<'a>(world: &'a World, events: &'a [WorldEvent]) -> TickInput<'a> {
    TickInput {
        world,
        events,
        pending: &[],
    }
}

/// Reused record buffers and the sample counter.
pub struct Capture {
    buffers: TickBuffers,
    seq: u64,
}

impl Capture {
    /// Buffers sized for `world`.
    pub fn new(world: &World) -> Capture {
        let mut buffers = TickBuffers::default();
        buffers.robots.reserve(world.robots().len());
        buffers.pucks.reserve(world.pucks().len());
        buffers.events.reserve(64);
        Capture { buffers, seq: 0 }
    }

    /// Writes the world's current state as the next trace sample, with `events` (the
    /// events of the step that led to it).
    pub fn sample<W: Write + Seek>(
        &mut self,
        world: &World,
        events: &[WorldEvent],
        out: &mut TraceWriter<W>,
    ) -> Result<(), RecordError> {
        let b = &mut self.buffers;
        b.clear();
        b.append(&input(world, events));
        out.write_tick(&sample_of(
            b,
            TickEnds::default(),
            b.ends(),
            self.seq,
            Tick(world.tick()),
        ))?;
        self.seq += 1;
        Ok(())
    }
}
