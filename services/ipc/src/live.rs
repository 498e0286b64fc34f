//! `live`: the services a world publishes for a live viewer (`swarm run --live`), beside the
//! recorder's `trace/*`. They carry the same records as the trace services, but lossy: each
//! subscriber has a short ring of samples that the world overwrites, oldest first, when the
//! viewer falls behind. The world never waits on them and reads no acknowledgement, so a
//! slow or absent viewer never slows the lockstep; a subscriber counts what it lost from the
//! gaps in the samples' sequence numbers.

//!
//! The streams' services themselves are [`crate::TickServices`] of [`crate::StreamKind::Live`].

use crate::{stream_wake_service, Ipc, IpcError, Side, StreamLimits};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::trace::RobotRecord;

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

/// The limits of the `live/*` streams: a full ring loses its oldest sample, so the world
/// never waits on a viewer.
pub(crate) fn live_limits(robots: u32) -> StreamLimits {
    StreamLimits {
        subscribers: LIVE_SUBSCRIBERS,
        nodes: LIVE_SUBSCRIBERS + 1,
        buffer: live_buffer(robots),
        safe_overflow: true,
    }
}

/// The event the world notifies when live samples are waiting (at most every few
/// milliseconds, and after the final sample); the live server listens, and its listener
/// also wakes when the world's process dies.
pub fn live_wake_service(
    node: &Node<Ipc>,
    run: &RunPrefix,
    side: Side,
) -> Result<event::PortFactory<Ipc>, IpcError> {
    // Only the limits' subscriber and node counts apply to an event.
    stream_wake_service(node, run.live_wake(), live_limits(0), side)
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
