//! The world's per-tick streams (`for_each_tick_stream!`: `/robots`, `/pucks`, `/events`) as
//! subscribers, lined up into whole ticks: [`TickLineUp`] holds at most one sample of each
//! stream, takes the next ones as they come and hands each whole tick to its caller,
//! following the `swarmlab_trace::assemble` plan. The recorder (`trace/*`, paced by its
//! acknowledgements) and the live feed (`live/*`, lossy rings) both read the world this way.
//! The subscribers, the samples held and the hand-over are generated from the stream list.

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::sample::Sample;
use swarmlab_ipc::{Ipc, IpcError, StreamKind, TickService, TickServices};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::trace::{StreamRecord, TRACE_FINAL};
use swarmlab_protocol::{Tick, TraceHeader};
use swarmlab_trace::assemble::{Action, Assembler, Head};
use swarmlab_trace::TickSample;

/// A subscriber to one of the world's per-tick streams.
pub type StreamSub<T> = Subscriber<Ipc, [T], TraceHeader>;
type StreamSample<T> = Sample<Ipc, [T], TraceHeader>;

/// What one [`TickLineUp::round`] did.
#[derive(Debug, Clone, Copy)]
pub enum Round {
    /// The world's final sample came: the run is over (its header, with the digest).
    Final(TraceHeader),
    /// A whole tick was handed over (its lead sample's sequence number and tick).
    Tick(Head),
    /// Samples were dropped or skipped; call again at once.
    Moved,
    /// A lead sample waits for its companions.
    Waiting,
    /// Nothing is held: wait for the world.
    Empty,
}

/// A subscriber on one stream's service, holding `buffer` samples (the service's own
/// default when `None`).
fn subscribe<R: StreamRecord>(
    service: &TickService<R>,
    run: &RunPrefix,
    kind: StreamKind,
    buffer: Option<usize>,
) -> Result<StreamSub<R>, IpcError> {
    let builder = service.subscriber_builder();
    let builder = match buffer {
        Some(n) => builder.buffer_size(n),
        None => builder,
    };
    builder
        .create()
        .map_err(|e| IpcError::new("cannot subscribe to", &kind.service_name(run, R::NAME), e))
}

macro_rules! line_up {
    (lead: $lf:ident: $lr:ty; companions: $($f:ident: $r:ty),*) => {
        /// One subscriber per stream.
        struct Subscribers {
            $lf: StreamSub<$lr>,
            $($f: StreamSub<$r>,)*
        }

        /// One sample held per stream.
        #[derive(Default)]
        struct Held {
            $lf: Option<StreamSample<$lr>>,
            $($f: Option<StreamSample<$r>>,)*
        }

        /// The subscribers, the samples held and the assembly's state.
        pub struct TickLineUp {
            subs: Subscribers,
            held: Held,
            assembly: Assembler,
        }

        impl TickLineUp {
            /// Subscribes to every stream's service of `kind` (`buffer`: samples each
            /// subscriber holds) and lines their samples up from the first whole tick.
            pub fn subscribe(
                services: &TickServices,
                run: &RunPrefix,
                kind: StreamKind,
                buffer: Option<usize>,
            ) -> Result<TickLineUp, IpcError> {
                Ok(TickLineUp {
                    subs: Subscribers {
                        $lf: subscribe(&services.$lf, run, kind, buffer)?,
                        $($f: subscribe(&services.$f, run, kind, buffer)?,)*
                    },
                    held: Held::default(),
                    assembly: Assembler::new(),
                })
            }

            /// Takes the next sample of every stream not held, and does what the assembly
            /// says with what is held: a whole tick is given to `tick` (and its samples
            /// released once it returns); `world_gone`: no more samples will come, so a
            /// tick is not held back for a companion that will never arrive. An error of
            /// `tick` is returned as is, with the tick's samples still held.
            pub fn round<E>(
                &mut self,
                world_gone: bool,
                tick: impl FnOnce(&TickSample<'_>) -> Result<(), E>,
            ) -> Result<Round, E> {
                let (subs, held) = (&self.subs, &mut self.held);
                if held.$lf.is_none() {
                    held.$lf = subs.$lf.receive().ok().flatten();
                }
                $(
                    if held.$f.is_none() {
                        held.$f = subs.$f.receive().ok().flatten();
                    }
                )*
                let Some(lead) = &held.$lf else {
                    return Ok(Round::Empty);
                };
                let h = *lead.user_header();
                let plan = self.assembly.plan(
                    head(&h),
                    h.flags & TRACE_FINAL != 0,
                    [$(held.$f.as_ref().map(|s| head(s.user_header()))),*],
                    world_gone,
                );
                let mut moved = false;
                {
                    let [$($f),*] = plan.drop;
                    $(
                        if $f {
                            held.$f = None;
                            moved = true;
                        }
                    )*
                }
                match plan.action {
                    Action::Final => Ok(Round::Final(h)),
                    Action::Wait if moved => Ok(Round::Moved),
                    Action::Wait => Ok(Round::Waiting),
                    Action::SkipLead => {
                        held.$lf = None;
                        Ok(Round::Moved)
                    }
                    Action::Write { with } => {
                        let [$($f),*] = with;
                        tick(&TickSample {
                            seq: h.seq,
                            tick: Tick(h.tick),
                            $lf: lead.payload(),
                            $($f: held.$f.as_ref().filter(|_| $f).map(|s| s.payload()),)*
                        })?;
                        $(
                            if $f {
                                held.$f = None;
                            }
                        )*
                        held.$lf = None;
                        Ok(Round::Tick(head(&h)))
                    }
                }
            }

            /// Releases every sample held and every sample waiting, unread (a live feed
            /// nobody watches). Whether the world's final sample was among them, and
            /// whether there was any.
            pub fn discard(&mut self) -> (bool, bool) {
                let (subs, held) = (&self.subs, &mut self.held);
                let mut final_seen = held
                    .$lf
                    .as_ref()
                    .is_some_and(|s| s.user_header().flags & TRACE_FINAL != 0);
                let mut any = held.$lf.take().is_some();
                $(any |= held.$f.take().is_some();)*
                while let Ok(Some(s)) = subs.$lf.receive() {
                    any = true;
                    final_seen |= s.user_header().flags & TRACE_FINAL != 0;
                }
                $(
                    while let Ok(Some(_)) = subs.$f.receive() {
                        any = true;
                    }
                )*
                (final_seen, any)
            }
        }
    };
}
swarmlab_protocol::for_each_tick_stream!(line_up);

fn head(h: &TraceHeader) -> Head {
    Head {
        seq: h.seq,
        tick: h.tick,
    }
}

impl TickLineUp {
    /// The last tick handed over, if any.
    pub fn written_to(&self) -> Option<u64> {
        self.assembly.written_to()
    }

    /// Sequence gaps seen on every stream together.
    pub fn gaps(&self) -> u64 {
        self.assembly.gaps()
    }
}
