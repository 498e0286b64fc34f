//! `live`: the services a world publishes for a live viewer (`swarm run --live`), beside the
//! recorder's `trace/*`. They carry the same records as the trace services, but lossy: each
//! subscriber has a short ring of samples that the world overwrites, oldest first, when the
//! viewer falls behind. The world never waits on them and reads no acknowledgement, so a
//! slow or absent viewer never slows the lockstep; a subscriber counts what it lost from the
//! gaps in the samples' sequence numbers.

use crate::ipc::{finish, service_name, Ipc, IpcError, Side, EVENT_NOTIFIER_DEAD};
use crate::names::RunPrefix;
use crate::trace::{PuckRecord, RobotRecord, TraceEvent, TraceHeader};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

/// Event id the world notifies when live samples are waiting.
pub const EVENT_LIVE: iceoryx2::port::event_id::EventId = iceoryx2::port::event_id::EventId::new(0);

/// Subscribers a live service admits: the live viewer server, and one observer (a test).
pub const LIVE_SUBSCRIBERS: usize = 2;

/// Samples a live subscriber's ring holds: about 4 MiB of robot records, between 2 and 16.
/// A viewer needs the latest state, not a backlog.
pub fn live_buffer(robots: u32) -> usize {
    let per_sample = robots.max(1) as usize * std::mem::size_of::<RobotRecord>();
    (4 * 1024 * 1024 / per_sample).clamp(2, 16)
}

macro_rules! live_service {
    ($(#[$doc:meta])* $fn:ident, $name:ident, $record:ty) => {
        $(#[$doc])*
        pub fn $fn(
            node: &Node<Ipc>,
            run: &RunPrefix,
            robots: u32,
            side: Side,
        ) -> Result<publish_subscribe::PortFactory<Ipc, [$record], TraceHeader>, IpcError> {
            let name = run.$name();
            let b = node
                .service_builder(&service_name(&name)?)
                .publish_subscribe::<[$record]>()
                .user_header::<TraceHeader>()
                .max_publishers(1)
                .max_subscribers(LIVE_SUBSCRIBERS)
                .max_nodes(LIVE_SUBSCRIBERS + 1)
                .subscriber_max_buffer_size(live_buffer(robots))
                .history_size(0)
                // A full ring loses its oldest sample: the world never waits on a viewer.
                .enable_safe_overflow(true);
            finish!(b, side, name)
        }
    };
}

live_service!(
    /// Robot records after each step, for a live viewer.
    live_robots_service,
    live_robots,
    RobotRecord
);
live_service!(
    /// Puck records after each step, for a live viewer.
    live_pucks_service,
    live_pucks,
    PuckRecord
);
live_service!(
    /// The events of each step (a slice that may be empty), for a live viewer.
    live_events_service,
    live_events,
    TraceEvent
);

/// The event the world notifies when live samples are waiting (at most every few
/// milliseconds, and after the final sample); the live server listens, and its listener
/// also wakes when the world's process dies.
pub fn live_wake_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    let name = run.live_wake();
    let b = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(1)
        .max_listeners(LIVE_SUBSCRIBERS)
        .max_nodes(LIVE_SUBSCRIBERS + 1)
        .event_id_max_value(EVENT_NOTIFIER_DEAD.as_value())
        .notifier_dead_event(EVENT_NOTIFIER_DEAD)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event();
    finish!(b, side, name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ring_is_short_and_never_empty() {
        assert_eq!(live_buffer(20), 16);
        assert_eq!(live_buffer(1_000_000), 2);
        assert!((2..=16).contains(&live_buffer(5000)));
    }
}
