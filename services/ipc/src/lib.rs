//! The iceoryx2 transport: the set-up both sides of every shared-memory service share. The
//! world creates each service, agents and observers open it; both go through these functions
//! so the limits (nodes, publishers, buffers, event ids) always agree. The defaults that bite
//! are set explicitly: a service admits 20 nodes by default, and every listener wait walks all
//! event ids up to `event_id_max_value`.
//!
//! [`node`] owns this user's iceoryx2 folder, configuration and node creation (bounded in
//! time, private to the user), [`services`] the one builder per service with its limits,
//! [`peers`] what a port tells of the processes behind it; [`live`] the lossy services of a
//! live viewer, [`watch`] one peer process's end, [`spin`] the brief busy wait before a
//! blocking one. The messages themselves are `swarmlab_protocol`'s.
#![warn(missing_docs)]

pub mod live;
pub mod node;
pub mod peers;
pub mod services;
pub mod spin;
pub mod watch;

pub use node::*;
pub use peers::*;
pub use services::*;

use iceoryx2::port::event_id::EventId;
use iceoryx2::prelude::*;
use std::fmt::Debug;

/// The iceoryx2 service flavour every process uses: shared memory between processes.
pub type Ipc = ipc::Service;
/// [`Ipc`] with ports that may move to, and be shared with, other threads.
pub type IpcThreadSafe = ipc_threadsafe::Service;

/// Event id an agent notifies after publishing commands.
pub const EVENT_COMMANDS: EventId = EventId::new(0);
/// Event id the world notifies after publishing frames.
pub const EVENT_FRAMES: EventId = EventId::new(0);
/// Event id the world notifies when trace samples wait for the recorder.
pub const EVENT_TRACE: EventId = EventId::new(0);
/// Event id iceoryx2 sends when a dead notifier's resources are cleaned up.
pub const EVENT_NOTIFIER_DEAD: EventId = EventId::new(1);

/// Observers (recorder, progress bars, tests) a service admits beyond the run's own processes.
pub const OBSERVERS: usize = 8;

/// An iceoryx2 operation failed; names the operation and the service.
#[derive(Debug, thiserror::Error)]
#[error("{what} '{service}': {detail}")]
pub struct IpcError {
    /// What was attempted.
    pub what: &'static str,
    /// The service or node name.
    pub service: String,
    /// The iceoryx2 error.
    pub detail: String,
}

impl IpcError {
    /// Builds the error from any iceoryx2 error.
    pub fn new(what: &'static str, service: &str, e: impl Debug) -> IpcError {
        IpcError {
            what,
            service: service.to_string(),
            detail: format!("{e:?}"),
        }
    }
}

/// Whether this side creates a service (the world) or opens one that exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Create it; fails if it exists.
    Create,
    /// Open it; fails if it does not exist (yet).
    Open,
}
