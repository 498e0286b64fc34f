//! The world's three per-tick record streams (every robot, every puck, the step's events) as
//! publishers: the trace (`trace/*`, lossless, paced by the recorder) and the live view
//! (`live/*`, lossy rings) both publish through [`TickStreams`], one sample per stream per
//! tick, each written in place into its loaned slice.

use crate::events::WorldEvent;
use crate::trace;
use crate::world::World;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::LoanError;
use iceoryx2::prelude::AllocationStrategy;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use swarmlab_ipc::{Ipc, IpcError};
use swarmlab_protocol::{Config, PuckRecord, RobotRecord, TraceEvent, TraceHeader};

/// The three publishers and the samples' sequence number.
pub(super) struct TickStreams {
    robots: Publisher<Ipc, [RobotRecord], TraceHeader>,
    pucks: Publisher<Ipc, [PuckRecord], TraceHeader>,
    events: Publisher<Ipc, [TraceEvent], TraceHeader>,
    /// The sequence number of the next tick's samples (the same on the three streams).
    pub(super) seq: u64,
}

/// The services of the three streams: robots, pucks, events.
pub(super) type Services = (
    PortFactory<Ipc, [RobotRecord], TraceHeader>,
    PortFactory<Ipc, [PuckRecord], TraceHeader>,
    PortFactory<Ipc, [TraceEvent], TraceHeader>,
);

/// The error of a publisher that could not be created on `service`.
fn cannot_publish<S: iceoryx2::service::port_factory::PortFactory, E: std::fmt::Debug>(
    service: &S,
) -> impl FnOnce(E) -> IpcError + '_ {
    move |e| IpcError::new("cannot create publisher on", service.name().as_str(), e)
}

impl TickStreams {
    /// Publishers on the three services of a run of `cfg`.
    pub(super) fn create(services: Services, cfg: &Config) -> Result<TickStreams, IpcError> {
        let (robots, pucks, events) = services;
        Ok(TickStreams {
            robots: robots
                .publisher_builder()
                .initial_max_slice_len(cfg.robots as usize)
                .create()
                .map_err(cannot_publish(&robots))?,
            pucks: pucks
                .publisher_builder()
                .initial_max_slice_len(cfg.pucks.max(1) as usize)
                .create()
                .map_err(cannot_publish(&pucks))?,
            events: events
                .publisher_builder()
                .initial_max_slice_len(64)
                .allocation_strategy(AllocationStrategy::PowerOfTwo)
                .create()
                .map_err(cannot_publish(&events))?,
            seq: 0,
        })
    }

    fn header(&self, world: &World, count: usize) -> TraceHeader {
        TraceHeader {
            seq: self.seq,
            tick: world.tick(),
            count: count as u32,
            ..TraceHeader::default()
        }
    }

    /// Sends every robot's record of `world`'s current tick.
    pub(super) fn send_robots(&self, world: &World) -> Result<(), LoanError> {
        let robots = world.robots();
        let mut sample = self.robots.loan_slice_uninit(robots.len())?;
        *sample.user_header_mut() = self.header(world, robots.len());
        trace::write_robots(sample.payload_mut(), robots);
        // SAFETY: every element was written above.
        let _ = unsafe { sample.assume_init() }.send();
        Ok(())
    }

    /// Sends every puck's record of `world`'s current tick.
    pub(super) fn send_pucks(&self, world: &World) -> Result<(), LoanError> {
        let pucks = world.pucks();
        let mut sample = self.pucks.loan_slice_uninit(pucks.len())?;
        *sample.user_header_mut() = self.header(world, pucks.len());
        trace::write_pucks(sample.payload_mut(), pucks);
        // SAFETY: every element was written above.
        let _ = unsafe { sample.assume_init() }.send();
        Ok(())
    }

    /// Sends the step's events, then the server's own (`pending`).
    pub(super) fn send_events(
        &self,
        world: &World,
        events: &[WorldEvent],
        pending: &[TraceEvent],
    ) -> Result<(), LoanError> {
        let n = events.len() + pending.len();
        let mut sample = self.events.loan_slice_uninit(n)?;
        *sample.user_header_mut() = self.header(world, n);
        trace::write_events(sample.payload_mut(), events, pending.iter().copied());
        // SAFETY: `n` records for `n` slots, all written above.
        let _ = unsafe { sample.assume_init() }.send();
        Ok(())
    }

    /// Sends the empty final sample on the robots' stream: the run is over, with its state
    /// digest. A sample that cannot be loaned is not sent.
    pub(super) fn send_final(&self, world: &World) {
        if let Ok(mut sample) = self.robots.loan_slice_uninit(0) {
            *sample.user_header_mut() = trace::final_header(self.seq, world);
            // SAFETY: an empty slice.
            let _ = unsafe { sample.assume_init() }.send();
        }
    }
}
