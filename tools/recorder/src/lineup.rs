//! The world's three per-tick trace streams (`/robots`, `/pucks`, `/events`) as subscribers,
//! lined up into whole ticks: [`TickLineUp`] holds at most one sample of each stream, takes
//! the next ones as they come and hands each whole tick to its caller, following the
//! `swarmlab_trace::assemble` plan. The recorder (`trace/*`, paced by its acknowledgements) and the
//! live feed (`live/*`, lossy rings) both read the world this way.

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::sample::Sample;
use swarmlab_ipc::Ipc;
use swarmlab_protocol::trace::TRACE_FINAL;
use swarmlab_protocol::{PuckRecord, RobotRecord, Tick, TraceEvent, TraceHeader};
use swarmlab_trace::assemble::{Action, Assembler, Head};
use swarmlab_trace::TickSample;

/// A subscriber to one of the world's trace streams.
pub type StreamSub<T> = Subscriber<Ipc, [T], TraceHeader>;
type StreamSample<T> = Sample<Ipc, [T], TraceHeader>;

/// What one [`TickLineUp::round`] did.
#[derive(Debug, Clone, Copy)]
pub enum Round {
    /// The world's final sample came: the run is over (its header, with the digest).
    Final(TraceHeader),
    /// A whole tick was handed over (its robot sample's sequence number and tick).
    Tick(Head),
    /// Samples were dropped or skipped; call again at once.
    Moved,
    /// A robot sample waits for its companions.
    Waiting,
    /// Nothing is held: wait for the world.
    Empty,
}

/// The three subscribers, the samples held and the assembly's state.
pub struct TickLineUp {
    robots: StreamSub<RobotRecord>,
    pucks: StreamSub<PuckRecord>,
    events: StreamSub<TraceEvent>,
    held_robots: Option<StreamSample<RobotRecord>>,
    held_pucks: Option<StreamSample<PuckRecord>>,
    held_events: Option<StreamSample<TraceEvent>>,
    assembly: Assembler,
}

fn head(h: &TraceHeader) -> Head {
    Head {
        seq: h.seq,
        tick: h.tick,
    }
}

impl TickLineUp {
    /// Lines up the samples of these subscribers, from the first whole tick they give.
    pub fn new(
        robots: StreamSub<RobotRecord>,
        pucks: StreamSub<PuckRecord>,
        events: StreamSub<TraceEvent>,
    ) -> TickLineUp {
        TickLineUp {
            robots,
            pucks,
            events,
            held_robots: None,
            held_pucks: None,
            held_events: None,
            assembly: Assembler::new(),
        }
    }

    /// Takes the next sample of every stream not held, and does what the assembly says with
    /// what is held: a whole tick is given to `tick` (and its samples released once it
    /// returns); `world_gone`: no more samples will come, so a tick is not held back for a
    /// companion that will never arrive. An error of `tick` is returned as is, with the
    /// tick's samples still held.
    pub fn round<E>(
        &mut self,
        world_gone: bool,
        tick: impl FnOnce(&TickSample<'_>) -> Result<(), E>,
    ) -> Result<Round, E> {
        if self.held_robots.is_none() {
            self.held_robots = self.robots.receive().ok().flatten();
        }
        if self.held_pucks.is_none() {
            self.held_pucks = self.pucks.receive().ok().flatten();
        }
        if self.held_events.is_none() {
            self.held_events = self.events.receive().ok().flatten();
        }
        let Some(r) = &self.held_robots else {
            return Ok(Round::Empty);
        };
        let h = *r.user_header();
        let plan = self.assembly.plan(
            head(&h),
            h.flags & TRACE_FINAL != 0,
            self.held_pucks.as_ref().map(|p| head(p.user_header())),
            self.held_events.as_ref().map(|e| head(e.user_header())),
            world_gone,
        );
        let mut moved = false;
        if plan.drop_pucks {
            self.held_pucks = None;
            moved = true;
        }
        if plan.drop_events {
            self.held_events = None;
            moved = true;
        }
        match plan.action {
            Action::Final => Ok(Round::Final(h)),
            Action::Wait if moved => Ok(Round::Moved),
            Action::Wait => Ok(Round::Waiting),
            Action::SkipRobots => {
                self.held_robots = None;
                Ok(Round::Moved)
            }
            Action::Write {
                pucks: with_pucks,
                events: with_events,
            } => {
                tick(&TickSample {
                    seq: h.seq,
                    tick: Tick(h.tick),
                    robots: r.payload(),
                    pucks: self
                        .held_pucks
                        .as_ref()
                        .filter(|_| with_pucks)
                        .map(|p| p.payload()),
                    events: self
                        .held_events
                        .as_ref()
                        .filter(|_| with_events)
                        .map(|e| e.payload()),
                })?;
                if with_pucks {
                    self.held_pucks = None;
                }
                if with_events {
                    self.held_events = None;
                }
                self.held_robots = None;
                Ok(Round::Tick(head(&h)))
            }
        }
    }

    /// Releases every sample held and every sample waiting, unread (a live feed nobody
    /// watches). Whether the world's final sample was among them, and whether there was any.
    pub fn discard(&mut self) -> (bool, bool) {
        let mut final_seen = self
            .held_robots
            .as_ref()
            .is_some_and(|s| s.user_header().flags & TRACE_FINAL != 0);
        let mut any = self.held_robots.take().is_some()
            | self.held_pucks.take().is_some()
            | self.held_events.take().is_some();
        while let Ok(Some(s)) = self.robots.receive() {
            any = true;
            final_seen |= s.user_header().flags & TRACE_FINAL != 0;
        }
        while let Ok(Some(_)) = self.pucks.receive() {
            any = true;
        }
        while let Ok(Some(_)) = self.events.receive() {
            any = true;
        }
        (final_seen, any)
    }

    /// The last tick handed over, if any.
    pub fn written_to(&self) -> Option<u64> {
        self.assembly.written_to()
    }

    /// Sequence gaps seen on the three streams.
    pub fn gaps(&self) -> u64 {
        self.assembly.gaps()
    }
}
