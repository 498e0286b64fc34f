//! The swarmlab world: a circular arena where robots forage red and green pucks, as in the
//! paper's foraging experiment. [`World`] is the pure simulation; [`server`] serves it to
//! robot-agent processes over iceoryx2, tick by tick.

pub mod events;
pub mod flags;
pub mod geometry;
pub mod grid;
pub mod sensors;
pub mod server;
pub mod summary;
pub mod trace;
pub mod world;

#[cfg(test)]
mod world_tests;

pub use events::{EventSink, NoEvents, WorldEvent};
pub use summary::summarise;
pub use swarmlab_protocol::Rejection;
pub use world::{Puck, Robot, World, WorldError};
