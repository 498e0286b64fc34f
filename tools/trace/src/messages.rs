//! A trace's messages as the analysis works with them: the messages of each topic as read,
//! decoded from [`crate::proto`]'s column messages into the rows of [`crate::rows`] (one
//! per robot, puck and event; re-exported here). `docs/trace-format.md` documents every
//! field.

pub use crate::proto::RobotsError;
pub use crate::rows::{
    color_of, rejection_name, EventJson, PuckJson, RobotJson, ANGLE_SCALE, POS_SCALE,
};
use swarmlab_protocol::Tick;

/// A `/robots` message as read, turned back into rows (one per robot, in column order).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotsIn {
    /// Steps done.
    pub tick: Tick,
    /// Every robot, in id order.
    pub robots: Vec<RobotJson>,
}

impl RobotsIn {
    /// Decodes a `/robots` message (its protobuf bytes). Columns of different lengths are an
    /// error naming the column.
    pub fn decode(data: &[u8]) -> Result<RobotsIn, RobotsError> {
        let m = <crate::proto::Robots as prost::Message>::decode(data)?;
        Ok(RobotsIn {
            tick: Tick(m.tick),
            robots: m.rows()?,
        })
    }
}

/// A `/pucks` message as read.
#[derive(Debug, Clone, PartialEq)]
pub struct PucksIn {
    /// Steps done.
    pub tick: Tick,
    /// Every puck on the floor.
    pub pucks: Vec<PuckJson>,
}

impl PucksIn {
    /// Decodes a `/pucks` message.
    pub fn decode(data: &[u8]) -> Result<PucksIn, prost::DecodeError> {
        let m = <crate::proto::Pucks as prost::Message>::decode(data)?;
        Ok(PucksIn {
            tick: Tick(m.tick),
            pucks: m.pucks.iter().map(crate::proto::Puck::row).collect(),
        })
    }
}

/// An `/events` message as read.
#[derive(Debug, Clone, PartialEq)]
pub struct EventsIn {
    /// The state's tick.
    pub tick: Tick,
    /// The events of the step that led to it.
    pub events: Vec<EventJson>,
}

impl EventsIn {
    /// Decodes an `/events` message.
    pub fn decode(data: &[u8]) -> Result<EventsIn, prost::DecodeError> {
        let m = <crate::proto::Events as prost::Message>::decode(data)?;
        Ok(EventsIn {
            tick: Tick(m.tick),
            events: m.events.iter().map(crate::proto::Event::row).collect(),
        })
    }
}
