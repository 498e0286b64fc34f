//! A trace's rows as the analysis works with them: one row type per robot, puck and event,
//! made from the world's records (what [`crate::proto`]'s column messages are encoded from
//! and decode back into; [`crate::messages`] holds the messages of each topic as read).
//! `docs/trace-format.md` documents every field.

use crate::numbers::quantize;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use swarmlab_protocol::{
    Behaviour, Color, PuckRecord, Rejection, RobotRecord, TraceEvent, TraceEventKind,
};

/// Scale of positions and distances in traces: millimetres.
pub const POS_SCALE: f64 = 1000.0;
/// Scale of headings in traces: milliradians.
pub const ANGLE_SCALE: f64 = 1000.0;

/// A colour byte as a name; an invalid byte (never written by the world) reads as green.
pub fn color_of(b: u8) -> Color {
    Color::from_wire(b).unwrap_or(Color::Green)
}

/// One robot of a `/robots` message: column `i` of every array, in the row form the analysis
/// works with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotJson {
    /// Robot id.
    pub id: u32,
    /// Centre x, metres (f32 precision).
    pub x: f32,
    /// Centre y, metres.
    pub y: f32,
    /// Heading, radians.
    pub heading: f32,
    /// Distance travelled so far, metres.
    pub odometry: f32,
    /// The colour it forages.
    pub color: Color,
    /// The behaviour of the command applied in the step that led here.
    pub behaviour: Behaviour,
    /// Whether its agent is alive.
    pub online: bool,
    /// Whether its IR ring saw an obstacle.
    pub blocked: bool,
    /// Pucks foraged so far `[red, green]`.
    pub foraged: [u32; 2],
    /// Colour changes so far to `[red, green]`.
    pub changes_to: [u32; 2],
    /// Commands refused so far.
    pub rejected: u32,
    /// Ticks without a command in time so far.
    pub missed: u32,
    /// The model's stimulus S `[red, green]` at its latest camera shot.
    pub shares: [f32; 2],
    /// The model's scores S/θ `[red, green]` (ratio model: puck share minus robot share).
    pub scores: [f32; 2],
    /// Response thresholds θ `[red, green]`.
    pub thresholds: [f32; 2],
    /// Camera shots taken so far.
    pub shots: u32,
}

impl RobotJson {
    /// The JSON form of a robot record.
    pub fn from_record(r: &RobotRecord) -> RobotJson {
        RobotJson {
            id: r.robot,
            x: quantize(r.x, POS_SCALE),
            y: quantize(r.y, POS_SCALE),
            heading: quantize(r.heading, ANGLE_SCALE),
            odometry: quantize(r.odometry, POS_SCALE),
            color: color_of(r.color),
            behaviour: Behaviour::from_wire(r.behaviour),
            online: r.online != 0,
            blocked: r.blocked != 0,
            foraged: r.foraged,
            changes_to: r.changes_to,
            rejected: r.rejected,
            missed: r.missed,
            shares: r.report.shares,
            scores: r.report.scores,
            thresholds: r.report.thresholds,
            shots: r.report.shots,
        }
    }
}

/// One puck in a `/pucks` message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PuckJson {
    /// Puck id (a replacement or a recoloured puck has a new one).
    pub id: u32,
    /// Its colour.
    pub color: Color,
    /// Position x, metres.
    pub x: f32,
    /// Position y, metres.
    pub y: f32,
}

impl PuckJson {
    /// The JSON form of a puck record.
    pub fn from_record(p: &PuckRecord) -> PuckJson {
        PuckJson {
            id: p.id,
            color: color_of(p.color),
            x: quantize(p.x as f64, POS_SCALE),
            y: quantize(p.y as f64, POS_SCALE),
        }
    }
}

/// One event in an `/events` message, tagged by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventJson {
    /// `robot` grasped `puck` of `color`; puck `replacement` appeared at (`x`, `y`).
    Grasp {
        /// The robot.
        robot: u32,
        /// The puck taken.
        puck: u32,
        /// Its colour.
        color: Color,
        /// The new puck of the same colour.
        replacement: u32,
        /// Where the replacement appeared, x.
        x: f32,
        /// Where the replacement appeared, y.
        y: f32,
    },
    /// `robot` switched from colour `from` to `to`.
    ColorChange {
        /// The robot.
        robot: u32,
        /// Old colour.
        from: Color,
        /// New colour.
        to: Color,
    },
    /// A schedule phase began with red share `red_share`; `recolored` pucks changed colour.
    ScheduleChange {
        /// The phase's red share of pucks.
        red_share: f32,
        /// Pucks recoloured.
        recolored: u32,
    },
    /// Puck `old` at (`x`, `y`) became puck `new` of `color`.
    PuckRecolored {
        /// Old id.
        old: u32,
        /// New id.
        new: u32,
        /// New colour.
        color: Color,
        /// Position x.
        x: f32,
        /// Position y.
        y: f32,
    },
    /// `robot`'s command was refused for `reason`.
    Rejected {
        /// The robot.
        robot: u32,
        /// The reason, as summaries name it (`puck_too_far`, ...).
        reason: Cow<'static, str>,
    },
    /// Agent process `agent` (robots `first_robot..=last_robot`) connected.
    AgentJoined {
        /// Block index.
        agent: u32,
        /// First robot of the block.
        first_robot: u32,
        /// Last robot of the block.
        last_robot: u32,
    },
    /// Agent process `agent` is gone; its robots are offline.
    AgentLeft {
        /// Block index.
        agent: u32,
        /// First robot of the block.
        first_robot: u32,
        /// Last robot of the block.
        last_robot: u32,
    },
    /// Agent process `agent` missed the tick's deadline.
    DeadlineMissed {
        /// Block index.
        agent: u32,
        /// First robot of the block.
        first_robot: u32,
        /// Last robot of the block.
        last_robot: u32,
    },
    /// An event kind this recorder does not know (`code` is its kind byte).
    Unknown {
        /// The kind byte.
        code: u32,
    },
}

/// The name of a rejection code, or `unknown`.
pub fn rejection_name(code: u32) -> &'static str {
    Rejection::from_code(code).map_or("unknown", Rejection::name)
}

impl EventJson {
    /// The JSON form of a trace event.
    pub fn from_record(e: &TraceEvent) -> EventJson {
        let block = |f: fn(u32, u32, u32) -> EventJson| f(e.a, e.robot, e.b);
        match TraceEventKind::from_wire(e.kind) {
            Some(TraceEventKind::Grasp) => EventJson::Grasp {
                robot: e.robot,
                puck: e.a,
                color: color_of(e.color),
                replacement: e.b,
                x: quantize(e.x as f64, POS_SCALE),
                y: quantize(e.y as f64, POS_SCALE),
            },
            Some(TraceEventKind::ColorChange) => EventJson::ColorChange {
                robot: e.robot,
                from: color_of(e.a as u8),
                to: color_of(e.color),
            },
            Some(TraceEventKind::ScheduleChange) => EventJson::ScheduleChange {
                red_share: e.value,
                recolored: e.a,
            },
            Some(TraceEventKind::PuckRecolored) => EventJson::PuckRecolored {
                old: e.a,
                new: e.b,
                color: color_of(e.color),
                x: quantize(e.x as f64, POS_SCALE),
                y: quantize(e.y as f64, POS_SCALE),
            },
            Some(TraceEventKind::Rejected) => EventJson::Rejected {
                robot: e.robot,
                reason: Cow::Borrowed(rejection_name(e.a)),
            },
            Some(TraceEventKind::AgentJoined) => {
                block(|agent, first_robot, last_robot| EventJson::AgentJoined {
                    agent,
                    first_robot,
                    last_robot,
                })
            }
            Some(TraceEventKind::AgentLeft) => {
                block(|agent, first_robot, last_robot| EventJson::AgentLeft {
                    agent,
                    first_robot,
                    last_robot,
                })
            }
            Some(TraceEventKind::DeadlineMissed) => {
                block(|agent, first_robot, last_robot| EventJson::DeadlineMissed {
                    agent,
                    first_robot,
                    last_robot,
                })
            }
            None => EventJson::Unknown {
                code: e.kind as u32,
            },
        }
    }
}
