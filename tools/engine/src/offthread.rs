//! The in-process recording off the stepping thread: the engine's loop copies each step's
//! records into a batch buffer taken from a small pool and hands a batch of ticks at a time
//! over a bounded channel to a writer thread, which encodes, compresses and writes them with
//! [`TraceWriter`]; the buffer comes back over a second channel, so a tick allocates nothing
//! once the pool is full. Handing over a batch rather than a tick wakes the writer thread
//! once per batch: a wake-up costs the stepping thread more than copying a tick does. The
//! file gets exactly the samples, in the order, the synchronous
//! [`crate::capture::Capture`] would write: nothing is dropped; when the writer falls
//! [`DEPTH`] batches behind, the loop waits for it.

use crate::capture::{input, sample_of};
use std::io::{Seek, Write};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;
use swarmlab_protocol::{RobotRecord, Tick};
use swarmlab_trace::{RecordError, RunEnd, TickSample, TraceStats, TraceWriter};
use swarmlab_world_server::trace::{TickBuffers, TickEnds};
use swarmlab_world_server::{World, WorldEvent};

/// Batches the writer thread may be behind before the loop waits for it.
pub const DEPTH: usize = 4;
/// Most ticks in a batch.
pub const BATCH_TICKS: usize = 16;
/// A batch holds fewer ticks when their robot records pass this many bytes (big swarms).
const BATCH_BYTES: usize = 256 * 1024;

/// Where one tick's records are in its batch: their ends in the batch's buffers.
struct TickSpan {
    seq: u64,
    tick: u64,
    ends: TickEnds,
}

/// Consecutive ticks' records, owned.
#[derive(Default)]
struct Batch {
    ticks: Vec<TickSpan>,
    buffers: TickBuffers,
}

impl Batch {
    fn clear(&mut self) {
        self.ticks.clear();
        self.buffers.clear();
    }

    /// The batch's ticks, in order.
    fn samples(&self) -> impl Iterator<Item = TickSample<'_>> {
        let mut from = TickEnds::default();
        self.ticks.iter().map(move |t| {
            let sample = sample_of(&self.buffers, from, t.ends, t.seq, Tick(t.tick));
            from = t.ends;
            sample
        })
    }
}

/// Ticks per batch for `robots` robots.
fn batch_ticks(robots: usize) -> usize {
    let per_tick = (robots * std::mem::size_of::<RobotRecord>()).max(1);
    (BATCH_BYTES / per_tick).clamp(1, BATCH_TICKS)
}

/// What the writer thread ends with: its writer, and whether every sample was written.
type Written<W> = (TraceWriter<W>, Result<(), RecordError>);

/// A [`TraceWriter`] on its own thread.
pub struct OffThread<W: Write + Seek + Send + 'static> {
    to_writer: Option<SyncSender<Batch>>,
    spare: Receiver<Batch>,
    filling: Batch,
    seq: u64,
    thread: Option<JoinHandle<Written<W>>>,
}

impl<W: Write + Seek + Send + 'static> OffThread<W> {
    /// Starts the writer thread with `writer`.
    pub fn spawn(writer: TraceWriter<W>) -> std::io::Result<OffThread<W>> {
        let (to_writer, batches) = sync_channel::<Batch>(DEPTH);
        let (give_back, spare) = channel::<Batch>();
        let thread = std::thread::Builder::new()
            .name("trace-writer".into())
            .spawn(move || write_all(writer, batches, give_back))?;
        Ok(OffThread {
            to_writer: Some(to_writer),
            spare,
            filling: Batch::default(),
            seq: 0,
            thread: Some(thread),
        })
    }

    /// Adds the world's current state, with `events` (those of the step that led to it),
    /// as the next sample; a full batch goes to the writer thread. Fails when the writer
    /// thread has failed.
    pub fn sample(&mut self, world: &World, events: &[WorldEvent]) -> Result<(), RecordError> {
        let b = &mut self.filling;
        b.buffers.append(&input(world, events));
        b.ticks.push(TickSpan {
            seq: self.seq,
            tick: world.tick(),
            ends: b.buffers.ends(),
        });
        self.seq += 1;
        if b.ticks.len() >= batch_ticks(world.robots().len()) {
            self.hand_over()?;
        }
        Ok(())
    }

    /// Sends the batch being filled (if it holds a tick) to the writer thread.
    fn hand_over(&mut self) -> Result<(), RecordError> {
        if self.filling.ticks.is_empty() {
            return Ok(());
        }
        let mut next = self.spare.try_recv().unwrap_or_default();
        next.clear();
        let full = std::mem::replace(&mut self.filling, next);
        match self.to_writer.as_ref().map(|t| t.send(full)) {
            Some(Ok(())) => Ok(()),
            // The thread is gone: its error comes out of `finish`.
            _ => Err(RecordError::Thread("stopped")),
        }
    }

    /// Waits for the writer thread to write every sample handed over, then finishes the
    /// file with `end`.
    pub fn finish(mut self, end: &RunEnd) -> Result<(TraceStats, W), RecordError> {
        // A failed hand-over means the thread failed: its error comes out of the join.
        let _ = self.hand_over();
        drop(self.to_writer.take());
        let thread = self.thread.take().expect("joined once");
        let (writer, written) = thread.join().map_err(|_| RecordError::Thread("panicked"))?;
        written?;
        writer.finish(end)
    }
}

fn write_all<W: Write + Seek>(
    mut writer: TraceWriter<W>,
    batches: Receiver<Batch>,
    give_back: Sender<Batch>,
) -> Written<W> {
    for b in batches {
        for sample in b.samples() {
            if let Err(e) = writer.write_tick(&sample) {
                return (writer, Err(e));
            }
        }
        // The loop may be gone already; then the buffer is dropped.
        let _ = give_back.send(b);
    }
    (writer, Ok(()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::Capture;
    use crate::Engine;
    use std::io::Cursor;
    use swarmlab_protocol::Scenario;
    use swarmlab_trace::{RecorderOptions, TraceMeta};

    fn meta(config: &swarmlab_protocol::Config) -> TraceMeta {
        TraceMeta {
            config: config.clone(),
            scenario_source: "test".into(),
            engine: "in-process".into(),
            resumed: false,
            started_utc: "2026-01-01T00:00:00Z".into(),
        }
    }

    /// The file of a run recorded on the writer thread, and of the same run captured in the
    /// loop.
    fn both(scenario: Scenario) -> (Vec<u8>, Vec<u8>) {
        let config = scenario.validate().unwrap();
        let writer = || {
            TraceWriter::new(
                Cursor::new(Vec::new()),
                &meta(&config),
                RecorderOptions::default(),
            )
            .unwrap()
        };
        let mut engine = Engine::new(&config).unwrap();
        let mut off = OffThread::spawn(writer()).unwrap();
        let s = engine
            .run_observed(None, |_| {}, |w, e| off.sample(w, e))
            .unwrap();
        let end = RunEnd {
            state_digest: s.state_digest,
            ..RunEnd::default()
        };
        let threaded = off.finish(&end).unwrap().1.into_inner();

        let mut engine = Engine::new(&config).unwrap();
        let mut w = writer();
        let mut cap = Capture::new(engine.world());
        let s = engine
            .run_observed(None, |_| {}, |world, e| cap.sample(world, e, &mut w))
            .unwrap();
        let end = RunEnd {
            state_digest: s.state_digest,
            ..RunEnd::default()
        };
        (threaded, w.finish(&end).unwrap().1.into_inner())
    }

    #[test]
    fn batches_write_the_file_the_loop_would_with_a_partial_last_batch() {
        // 123 steps and the first sample: 124 ticks, not a multiple of the batch.
        let (threaded, looped) = both(Scenario {
            steps: Some(123),
            ..Scenario::default()
        });
        assert_eq!(threaded, looped);
    }

    #[test]
    fn a_big_swarm_hands_over_one_tick_at_a_time_and_still_writes_the_same_file() {
        assert_eq!(batch_ticks(20), BATCH_TICKS);
        assert_eq!(batch_ticks(3000), 1);
        let (threaded, looped) = both(Scenario {
            robots: Some(3000),
            arena_radius: Some(40.0),
            steps: Some(5),
            ..Scenario::default()
        });
        assert_eq!(threaded, looped);
    }
}
