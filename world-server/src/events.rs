//! What happens in a step, reported through a sink: the world never decides where events
//! go (a trace, a test's vector, nowhere).

use crate::geometry::Vec2;
use swarmlab_protocol::{Color, PuckId, Rejection, RobotId};

/// Something that happened during a step.
#[derive(Debug, Clone, PartialEq)]
pub enum WorldEvent {
    /// A robot grasped a puck; a replacement of the same colour appeared.
    Grasp {
        /// Tick of the step.
        tick: u64,
        /// The robot.
        robot: RobotId,
        /// The puck taken.
        puck: PuckId,
        /// Its colour.
        color: Color,
        /// The replacement puck.
        replacement: PuckId,
        /// Where the replacement appeared.
        replacement_pos: Vec2,
    },
    /// A puck changed colour at a schedule change, becoming a new puck in its place.
    PuckRecolored {
        /// First tick of the new phase.
        tick: u64,
        /// The puck's old id.
        old: PuckId,
        /// Its new id.
        new: PuckId,
        /// Its new colour.
        color: Color,
        /// Where it lies.
        pos: Vec2,
    },
    /// A robot switched the colour it forages.
    ColorChange {
        /// Tick of the step.
        tick: u64,
        /// The robot.
        robot: RobotId,
        /// Old colour.
        from: Color,
        /// New colour.
        to: Color,
    },
    /// The puck schedule entered a new phase; `recolored` pucks changed colour.
    ScheduleChange {
        /// First tick of the new phase.
        tick: u64,
        /// The phase's red share.
        red_share: f64,
        /// Pucks recoloured to reach it.
        recolored: u32,
    },
    /// A command was refused.
    Rejected {
        /// Tick of the step.
        tick: u64,
        /// The robot whose slot held the command.
        robot: RobotId,
        /// Why.
        reason: Rejection,
    },
}

/// Receives the events of a step.
pub trait EventSink {
    /// One event.
    fn event(&mut self, e: WorldEvent);
}

impl EventSink for Vec<WorldEvent> {
    fn event(&mut self, e: WorldEvent) {
        self.push(e);
    }
}

/// Drops every event.
pub struct NoEvents;

impl EventSink for NoEvents {
    fn event(&mut self, _e: WorldEvent) {}
}
