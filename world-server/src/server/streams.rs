//! The world's per-tick record streams (`for_each_tick_stream!`: every robot, every puck, the
//! step's events) as publishers: the trace (`trace/*`, lossless, paced by the recorder) and
//! the live view (`live/*`, lossy rings) both publish through [`TickStreams`], one sample per
//! stream per tick, each written in place into its loaned slice by the stream's
//! [`TickRecords`].

use crate::trace::{self, TickInput, TickRecords};
use crate::world::World;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::LoanError;
use iceoryx2::prelude::AllocationStrategy;
use iceoryx2::service::port_factory::PortFactory as _;
use swarmlab_ipc::{Ipc, IpcError, TickService, TickServices};
use swarmlab_protocol::trace::StreamRecord;
use swarmlab_protocol::{Config, TraceHeader};

type StreamPub<R> = Publisher<Ipc, [R], TraceHeader>;

/// The publishers of every stream and the samples' sequence number.
pub(super) struct TickStreams {
    publishers: Publishers,
    /// The sequence number of the next tick's samples (the same on every stream).
    pub(super) seq: u64,
}

/// A publisher on one stream's service, sized by its record's [`StreamRecord`].
fn publisher<R: StreamRecord>(
    service: &TickService<R>,
    cfg: &Config,
) -> Result<StreamPub<R>, IpcError> {
    let builder = service
        .publisher_builder()
        .initial_max_slice_len(R::initial_slots(cfg));
    let builder = if R::GROWS {
        builder.allocation_strategy(AllocationStrategy::PowerOfTwo)
    } else {
        builder
    };
    builder
        .create()
        .map_err(|e| IpcError::new("cannot create publisher on", service.name().as_str(), e))
}

/// Loans one stream's sample, writes this tick's records into it in place and sends it.
fn send<R: TickRecords>(
    publisher: &StreamPub<R>,
    header: TraceHeader,
    input: &TickInput<'_>,
) -> Result<(), LoanError> {
    let n = R::count(input);
    let mut sample = publisher.loan_slice_uninit(n)?;
    *sample.user_header_mut() = TraceHeader {
        count: n as u32,
        ..header
    };
    R::write(sample.payload_mut(), input);
    // SAFETY: `n` records for `n` slots, all written by `R::write` (the unsafe trait
    // `TickRecords` promises it).
    let _ = unsafe { sample.assume_init() }.send();
    Ok(())
}

macro_rules! publishers {
    (lead: $lf:ident: $lr:ty; companions: $($f:ident: $r:ty),*) => {
        /// One publisher per stream.
        struct Publishers {
            $lf: StreamPub<$lr>,
            $($f: StreamPub<$r>,)*
        }

        impl Publishers {
            fn create(services: &TickServices, cfg: &Config) -> Result<Publishers, IpcError> {
                Ok(Publishers {
                    $lf: publisher(&services.$lf, cfg)?,
                    $($f: publisher(&services.$f, cfg)?,)*
                })
            }

            /// Sends every stream's sample, the lead stream's first; a stream whose sample
            /// cannot be loaned is skipped, and the first such stream is named.
            fn send(
                &self,
                header: TraceHeader,
                input: &TickInput<'_>,
            ) -> Result<(), (&'static str, LoanError)> {
                let mut first = send(&self.$lf, header, input)
                    .map_err(|e| (<$lr as StreamRecord>::NAME, e));
                $(
                    let sent = send(&self.$f, header, input)
                        .map_err(|e| (<$r as StreamRecord>::NAME, e));
                    first = first.and(sent);
                )*
                first
            }

            /// The lead stream's publisher: its empty sample ends the run.
            fn lead(&self) -> &StreamPub<$lr> {
                &self.$lf
            }
        }
    };
}
swarmlab_protocol::for_each_tick_stream!(publishers);

impl TickStreams {
    /// Publishers on every stream's service of a run of `cfg`.
    pub(super) fn create(services: TickServices, cfg: &Config) -> Result<TickStreams, IpcError> {
        Ok(TickStreams {
            publishers: Publishers::create(&services, cfg)?,
            seq: 0,
        })
    }

    /// Sends every stream's sample of `input.world`'s current tick. A sample that cannot be
    /// loaned is not sent; the first stream that failed is named (the others are still sent).
    pub(super) fn send_tick(&self, input: &TickInput<'_>) -> Result<(), (&'static str, LoanError)> {
        let header = TraceHeader {
            seq: self.seq,
            tick: input.world.tick(),
            ..TraceHeader::default()
        };
        self.publishers.send(header, input)
    }

    /// Sends the empty final sample on the lead stream: the run is over, with its state
    /// digest. A sample that cannot be loaned is not sent.
    pub(super) fn send_final(&self, world: &World) {
        if let Ok(mut sample) = self.publishers.lead().loan_slice_uninit(0) {
            *sample.user_header_mut() = trace::final_header(self.seq, world);
            // SAFETY: an empty slice.
            let _ = unsafe { sample.assume_init() }.send();
        }
    }
}
