//! What happens in a step, reported through a sink: the world never decides where events
//! go (a trace, a test's vector, nowhere).

use crate::geometry::Vec2;
use services::{Color, PuckId, RobotId};

/// Why a command was refused. The robot then gets a null command for the tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rejection {
    /// The command is for another tick.
    WrongTick,
    /// The command names another robot than its slot.
    WrongRobot,
    /// Turn or speed is NaN or infinite.
    NotFinite,
    /// Speed outside [−0.25, 0.25] m per step.
    SpeedOutOfRange,
    /// Turn outside [−π, π].
    TurnOutOfRange,
    /// The colour byte is neither red nor green.
    UnknownColor,
    /// No puck with that id near the robot.
    NoSuchPuck,
    /// The puck is 0.5 m away or more.
    PuckTooFar,
    /// The puck is not of the robot's colour.
    PuckWrongColor,
    /// The robot's IR sensors see an obstacle this tick: it is avoiding, not grasping.
    GraspWhileAvoiding,
}

impl Rejection {
    /// Every reason, in a fixed order (for per-reason counters).
    pub const ALL: [Rejection; 10] = [
        Rejection::WrongTick,
        Rejection::WrongRobot,
        Rejection::NotFinite,
        Rejection::SpeedOutOfRange,
        Rejection::TurnOutOfRange,
        Rejection::UnknownColor,
        Rejection::NoSuchPuck,
        Rejection::PuckTooFar,
        Rejection::PuckWrongColor,
        Rejection::GraspWhileAvoiding,
    ];

    /// Snake-case name, as in summaries and traces.
    pub fn name(self) -> &'static str {
        match self {
            Rejection::WrongTick => "wrong_tick",
            Rejection::WrongRobot => "wrong_robot",
            Rejection::NotFinite => "not_finite",
            Rejection::SpeedOutOfRange => "speed_out_of_range",
            Rejection::TurnOutOfRange => "turn_out_of_range",
            Rejection::UnknownColor => "unknown_color",
            Rejection::NoSuchPuck => "no_such_puck",
            Rejection::PuckTooFar => "puck_too_far",
            Rejection::PuckWrongColor => "puck_wrong_color",
            Rejection::GraspWhileAvoiding => "grasp_while_avoiding",
        }
    }
}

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
