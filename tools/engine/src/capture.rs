//! In-process capture: after each step of the in-process engine, the world's state and the
//! step's events become the same fixed-size records the world-server publishes (through
//! `swarmlab_world_server::trace`), so both engines record the same trace. Buffers are allocated once.

use std::io::{Seek, Write};
use swarmlab_protocol::{PuckRecord, RobotRecord, Tick, TraceEvent};
use swarmlab_trace::{RecordError, TickSample, TraceWriter};
use swarmlab_world_server::{World, WorldEvent};

/// Reused record buffers and the sample counter.
pub struct Capture {
    robots: Vec<RobotRecord>,
    pucks: Vec<PuckRecord>,
    events: Vec<TraceEvent>,
    seq: u64,
}

impl Capture {
    /// Buffers sized for `world`.
    pub fn new(world: &World) -> Capture {
        Capture {
            robots: vec![RobotRecord::default(); world.robots().len()],
            pucks: Vec::with_capacity(world.pucks().len()),
            events: Vec::with_capacity(64),
            seq: 0,
        }
    }

    /// Writes the world's current state as the next trace sample, with `events` (the
    /// events of the step that led to it).
    pub fn sample<W: Write + Seek>(
        &mut self,
        world: &World,
        events: &[WorldEvent],
        out: &mut TraceWriter<W>,
    ) -> Result<(), RecordError> {
        self.robots.clear();
        self.pucks.clear();
        self.events.clear();
        swarmlab_world_server::trace::append_tick(
            world,
            events,
            &mut self.robots,
            &mut self.pucks,
            &mut self.events,
        );
        out.write_tick(&TickSample {
            seq: self.seq,
            tick: Tick(world.tick()),
            robots: &self.robots,
            pucks: Some(&self.pucks),
            events: Some(&self.events),
        })?;
        self.seq += 1;
        Ok(())
    }
}
