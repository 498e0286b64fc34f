//! The in-process recording off the stepping thread: the engine's loop copies each step's
//! records into a buffer taken from a small pool and hands it over a bounded channel to a
//! writer thread, which encodes, compresses and writes it with [`TraceWriter`]; the buffer
//! comes back over a second channel, so a tick allocates nothing once the pool is full. The
//! file gets exactly the samples, in the order, the synchronous [`crate::capture::Capture`]
//! would write: nothing is dropped; when the writer falls [`DEPTH`] ticks behind, the loop
//! waits for it.

use std::io::{Seek, Write};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;
use swarmlab_services::{PuckRecord, RobotRecord, TraceEvent};
use swarmlab_trace::{RecordError, RunEnd, TickSample, TraceStats, TraceWriter};
use swarmlab_world_server::{World, WorldEvent};

/// Ticks the writer thread may be behind before the loop waits for it.
pub const DEPTH: usize = 64;

/// One tick's records, owned.
#[derive(Default)]
struct Sample {
    seq: u64,
    tick: u64,
    robots: Vec<RobotRecord>,
    pucks: Vec<PuckRecord>,
    events: Vec<TraceEvent>,
}

/// What the writer thread ends with: its writer, and whether every sample was written.
type Written<W> = (TraceWriter<W>, Result<(), RecordError>);

/// A [`TraceWriter`] on its own thread.
pub struct OffThread<W: Write + Seek + Send + 'static> {
    to_writer: Option<SyncSender<Sample>>,
    spare: Receiver<Sample>,
    seq: u64,
    thread: Option<JoinHandle<Written<W>>>,
}

impl<W: Write + Seek + Send + 'static> OffThread<W> {
    /// Starts the writer thread with `writer`.
    pub fn spawn(writer: TraceWriter<W>) -> std::io::Result<OffThread<W>> {
        let (to_writer, samples) = sync_channel::<Sample>(DEPTH);
        let (give_back, spare) = channel::<Sample>();
        let thread = std::thread::Builder::new()
            .name("trace-writer".into())
            .spawn(move || write_all(writer, samples, give_back))?;
        Ok(OffThread {
            to_writer: Some(to_writer),
            spare,
            seq: 0,
            thread: Some(thread),
        })
    }

    /// Hands the world's current state, with `events` (those of the step that led to it),
    /// to the writer thread as the next sample. Fails when the writer thread has failed.
    pub fn sample(&mut self, world: &World, events: &[WorldEvent]) -> Result<(), RecordError> {
        let mut s = self.spare.try_recv().unwrap_or_default();
        s.seq = self.seq;
        s.tick = world.tick();
        s.robots
            .resize(world.robots().len(), RobotRecord::default());
        for (i, (slot, r)) in s.robots.iter_mut().zip(world.robots()).enumerate() {
            swarmlab_world_server::trace::write_robot(i as u32, r, slot);
        }
        s.pucks.clear();
        s.pucks.extend(world.pucks().iter().map(|p| {
            let mut rec = PuckRecord::default();
            swarmlab_world_server::trace::write_puck(p, &mut rec);
            rec
        }));
        s.events.clear();
        s.events.extend(
            events
                .iter()
                .map(swarmlab_world_server::trace::event_record),
        );
        self.seq += 1;
        let sent = self.to_writer.as_ref().map(|t| t.send(s));
        match sent {
            Some(Ok(())) => Ok(()),
            // The thread is gone: its error comes out of `finish`.
            _ => Err(RecordError::Thread("stopped")),
        }
    }

    /// Waits for the writer thread to write every sample handed over, then finishes the
    /// file with `end`.
    pub fn finish(mut self, end: &RunEnd) -> Result<(TraceStats, W), RecordError> {
        drop(self.to_writer.take());
        let thread = self.thread.take().expect("joined once");
        let (writer, written) = thread.join().map_err(|_| RecordError::Thread("panicked"))?;
        written?;
        writer.finish(end)
    }
}

fn write_all<W: Write + Seek>(
    mut writer: TraceWriter<W>,
    samples: Receiver<Sample>,
    give_back: Sender<Sample>,
) -> Written<W> {
    for s in samples {
        let written = writer.write_tick(&TickSample {
            seq: s.seq,
            tick: s.tick,
            robots: &s.robots,
            pucks: Some(&s.pucks),
            events: Some(&s.events),
        });
        if let Err(e) = written {
            return (writer, Err(e));
        }
        // The loop may be gone already; then the buffer is dropped.
        let _ = give_back.send(s);
    }
    (writer, Ok(()))
}
