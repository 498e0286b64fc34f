//! [`TickEncoder`]: a run's messages, tick by tick, with no I/O, on the trace's schedule:
//! `/robots` every tick, `/events` when a step had some (and at the first tick), `/pucks`
//! when they changed (and at the first tick), `/transforms` and `/scene` every
//! `scene_every` ticks of the clock, a keyframe (every entity drawn) at the first tick and
//! every `keyframe_every`, and the last tick drawn at the end. The trace file
//! ([`crate::writer`]) and the live view ([`crate::live`]) both take their bytes from it, so
//! a viewer sees what a file holds.

use crate::proto;
use crate::sample::{RecorderOptions, TickSample, TICK_NS};
use crate::scene::SceneEncoder;
use prost::Message;
use swarmlab_protocol::{PuckRecord, RobotRecord};

/// Index of a topic in [`crate::TOPICS`] (`/robots`, `/pucks`, `/events`, `/scene`,
/// `/transforms`), as [`TickEncoder::encode_tick`] names them.
pub mod slot {
    /// `/robots`.
    pub const ROBOTS: usize = 0;
    /// `/pucks`.
    pub const PUCKS: usize = 1;
    /// `/events`.
    pub const EVENTS: usize = 2;
    /// `/scene`.
    pub const SCENE: usize = 3;
    /// `/transforms`.
    pub const TRANSFORMS: usize = 4;
}

/// Encodes ticks into messages; allocates nothing per tick once the swarm's messages have
/// their size.
pub struct TickEncoder {
    options: RecorderOptions,
    scene: SceneEncoder,
    buf: Vec<u8>,
    events: proto::Events,
    pucks: PuckCache,
    /// The robots of the last tick, to draw it at the end.
    last_robots: Vec<RobotRecord>,
    last_tick: Option<u64>,
    last_scene: Option<u64>,
    scene_pucks_stale: bool,
    /// The next tick encodes as a first tick.
    restart: bool,
}

impl TickEncoder {
    /// An encoder for an arena of `arena_radius` metres with about `robots` robots and
    /// `pucks` pucks, on the schedule of `options`.
    pub fn new(
        arena_radius: f64,
        robots: usize,
        pucks: usize,
        options: RecorderOptions,
    ) -> TickEncoder {
        TickEncoder {
            options,
            scene: SceneEncoder::new(arena_radius),
            buf: Vec::with_capacity(64 * 1024),
            events: proto::Events::default(),
            pucks: PuckCache::with_capacity(pucks),
            last_robots: Vec::with_capacity(robots),
            last_tick: None,
            last_scene: None,
            scene_pucks_stale: false,
            restart: true,
        }
    }

    /// The schedule.
    pub fn options(&self) -> &RecorderOptions {
        &self.options
    }

    /// The next tick is encoded as a first tick: the events message even when empty, the
    /// pucks, and a keyframe of the scene (every entity).
    pub fn restart(&mut self) {
        self.restart = true;
    }

    /// Encodes tick `s`, calling `emit(slot, log_time_ns, bytes)` for each message, in the
    /// order of a trace file; a topic whose `wanted` entry (by [`slot`]) is false is neither
    /// encoded nor emitted. A tick not after the last one is ignored. An error of `emit`
    /// ends the tick and is returned.
    pub fn encode_tick<E>(
        &mut self,
        s: &TickSample<'_>,
        wanted: [bool; 5],
        mut emit: impl FnMut(usize, u64, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        let tick = s.tick.0;
        if self.last_tick.is_some_and(|last| tick <= last) {
            return Ok(());
        }
        self.last_tick = Some(tick);
        let first = std::mem::take(&mut self.restart);
        let t = tick.saturating_mul(TICK_NS);
        if wanted[slot::ROBOTS] {
            proto::encode_robots(tick, s.robots, &mut self.buf);
            emit(slot::ROBOTS, t, &self.buf)?;
        }
        // Most steps have no events: a message only when there are some (and at the first
        // tick, so every file has the topic), which saves a message and its index entry per
        // tick.
        if let Some(events) = s.events.filter(|e| first || !e.is_empty()) {
            if wanted[slot::EVENTS] {
                self.events.tick = tick;
                self.events.events.clear();
                self.events
                    .events
                    .extend(events.iter().map(proto::Event::from_record));
                self.buf.clear();
                self.events.encode_raw(&mut self.buf);
                emit(slot::EVENTS, t, &self.buf)?;
            }
        }
        let changed = match s.pucks {
            Some(p) => self.pucks.update(p) || first,
            None => false,
        };
        if changed && wanted[slot::PUCKS] {
            self.pucks.message_into(tick, &mut self.buf);
            emit(slot::PUCKS, t, &self.buf)?;
        }
        self.scene_pucks_stale |= changed;
        self.last_robots.clear();
        self.last_robots.extend_from_slice(s.robots);
        let every = |n: u64| n > 0 && tick.is_multiple_of(n);
        let keyframe = first || every(self.options.keyframe_every);
        if keyframe || every(self.options.scene_every) {
            let (transforms, scene) = (wanted[slot::TRANSFORMS], wanted[slot::SCENE]);
            self.draw(tick, keyframe, transforms, scene, &mut emit)?;
        }
        Ok(())
    }

    /// [`TickEncoder::encode_tick`] for an `emit` that cannot fail (the live view, a replay's
    /// drawing).
    pub fn encode_tick_to(
        &mut self,
        s: &TickSample<'_>,
        wanted: [bool; 5],
        mut emit: impl FnMut(usize, u64, &[u8]),
    ) {
        infallible(self.encode_tick(s, wanted, |slot, t, bytes| {
            emit(slot, t, bytes);
            Ok(())
        }));
    }

    /// [`TickEncoder::encode_last`] for an `emit` that cannot fail.
    pub fn encode_last_to(&mut self, mut emit: impl FnMut(usize, u64, &[u8])) {
        infallible(self.encode_last(|slot, t, bytes| {
            emit(slot, t, bytes);
            Ok(())
        }));
    }

    /// Draws the last tick encoded if it had no scene yet (so the final state is always on
    /// screen), or the puck slots that changed since its scene.
    pub fn encode_last<E>(
        &mut self,
        mut emit: impl FnMut(usize, u64, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        let Some(last) = self.last_tick else {
            return Ok(());
        };
        let drawn = self.last_scene == Some(last);
        if !drawn || self.scene_pucks_stale {
            self.draw(last, false, !drawn, true, &mut emit)?;
        }
        Ok(())
    }

    /// `/transforms` (when `transforms`) and `/scene` (when `scene`) at `tick`, from the
    /// last robots and pucks encoded.
    fn draw<E>(
        &mut self,
        tick: u64,
        keyframe: bool,
        transforms: bool,
        scene: bool,
        emit: &mut impl FnMut(usize, u64, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        let t = tick.saturating_mul(TICK_NS);
        if transforms {
            self.scene
                .transforms_into(t, &self.last_robots, &mut self.buf);
            emit(slot::TRANSFORMS, t, &self.buf)?;
        }
        if !scene {
            // What the scene last drew is now unknown: a viewer that subscribes restarts it.
            return Ok(());
        }
        // Only the puck slots that changed are drawn (every one at a keyframe).
        let pucks_due = keyframe || self.scene_pucks_stale;
        let entities = self.scene.scene_into(
            t,
            &self.last_robots,
            pucks_due.then_some(self.pucks.records()),
            keyframe,
            keyframe,
            &mut self.buf,
        );
        if entities > 0 {
            emit(slot::SCENE, t, &self.buf)?;
        }
        self.last_scene = Some(tick);
        self.scene_pucks_stale = false;
        Ok(())
    }
}

/// The result of an encoding whose `emit` cannot fail.
fn infallible(r: Result<(), std::convert::Infallible>) {
    match r {
        Ok(()) => {}
        Err(e) => match e {},
    }
}

/// The pucks last written and their `/pucks` message: a message is written only when the
/// set changed.
#[derive(Debug, Default)]
pub struct PuckCache {
    records: Vec<PuckRecord>,
    /// Each slot's puck as encoded in `Pucks.pucks` (key, length and message): a change
    /// encodes only the slots whose puck changed (a grasp changes one of them).
    encoded: Vec<Vec<u8>>,
}

/// Whether two puck records hold the same bits (so encode alike).
fn same_bits(a: &PuckRecord, b: &PuckRecord) -> bool {
    (a.id, a.color, a.pad, a.x.to_bits(), a.y.to_bits())
        == (b.id, b.color, b.pad, b.x.to_bits(), b.y.to_bits())
}

impl PuckCache {
    /// An empty cache for about `pucks` pucks.
    pub fn with_capacity(pucks: usize) -> PuckCache {
        PuckCache {
            records: Vec::with_capacity(pucks),
            encoded: Vec::with_capacity(pucks),
        }
    }

    /// Takes `pucks` as the current set; whether it differs from the last one. One pass:
    /// each slot is compared once (by its bits, which is what its encoding depends on), and
    /// only a slot that changed is encoded and stored again.
    pub fn update(&mut self, pucks: &[PuckRecord]) -> bool {
        let resized = self.records.len() != pucks.len();
        if resized {
            self.records.clear();
            self.records.resize(pucks.len(), PuckRecord::default());
            self.encoded.resize_with(pucks.len(), Vec::new);
        }
        let mut changed = resized;
        for ((old, p), bytes) in self.records.iter_mut().zip(pucks).zip(&mut self.encoded) {
            if !resized && same_bits(old, p) {
                continue;
            }
            changed = true;
            *old = *p;
            bytes.clear();
            prost::encoding::message::encode(2, &proto::Puck::from_record(p), bytes);
        }
        changed
    }

    /// The pucks of the last update.
    pub fn records(&self) -> &[PuckRecord] {
        &self.records
    }

    /// The `/pucks` message of the last update at `tick`, into `buf` (the bytes prost
    /// writes for the whole [`proto::Pucks`]).
    pub fn message_into(&mut self, tick: u64, buf: &mut Vec<u8>) {
        buf.clear();
        if tick != 0 {
            prost::encoding::uint64::encode(1, &tick, buf);
        }
        for bytes in &self.encoded {
            buf.extend_from_slice(bytes);
        }
    }
}
