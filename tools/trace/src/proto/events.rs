//! `/events`: the events of one step, each flat with its kind.

use super::*;
use crate::rows::{color_of, rejection_name, EventJson};
use std::borrow::Cow;
use swarmlab_protocol::{TraceEvent, TraceEventKind};

/// `swarmlab.Event.Kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum EventKind {
    /// An event kind this recorder does not know (`code` holds its kind byte).
    Unknown = 0,
    /// `robot` took `puck`; `replacement` appeared at (`x_mm`, `y_mm`).
    Grasp = 1,
    /// `robot` switched `from` → `to`.
    ColorChange = 2,
    /// A schedule phase began (`red_share`, `recolored`).
    ScheduleChange = 3,
    /// Puck `old` became puck `new` of `color` at (`x_mm`, `y_mm`).
    PuckRecolored = 4,
    /// `robot`'s command was refused for `reason`.
    Rejected = 5,
    /// Agent `agent` (robots `first_robot..=last_robot`) connected.
    AgentJoined = 6,
    /// Agent `agent` went away.
    AgentLeft = 7,
    /// Agent `agent` missed the tick's deadline.
    DeadlineMissed = 8,
}

/// `swarmlab.Event`: one event, flat: `kind` says which of the other fields apply (the rest
/// are left at their defaults and not written).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Event {
    /// What happened.
    #[prost(enumeration = "EventKind", tag = "1")]
    pub kind: i32,
    /// The robot (grasp, color_change, rejected).
    #[prost(uint32, tag = "2")]
    pub robot: u32,
    /// The puck taken (grasp).
    #[prost(uint32, tag = "3")]
    pub puck: u32,
    /// The puck's colour (grasp, puck_recolored).
    #[prost(enumeration = "Color", tag = "4")]
    pub color: i32,
    /// The new puck of the same colour (grasp).
    #[prost(uint32, tag = "5")]
    pub replacement: u32,
    /// Where the new puck is, x millimetres (grasp, puck_recolored).
    #[prost(sint32, tag = "6")]
    pub x_mm: i32,
    /// y millimetres.
    #[prost(sint32, tag = "7")]
    pub y_mm: i32,
    /// Old colour (color_change).
    #[prost(enumeration = "Color", tag = "8")]
    pub from: i32,
    /// New colour (color_change).
    #[prost(enumeration = "Color", tag = "9")]
    pub to: i32,
    /// The phase's red share of pucks (schedule_change).
    #[prost(float, tag = "10")]
    pub red_share: f32,
    /// Pucks recoloured (schedule_change).
    #[prost(uint32, tag = "11")]
    pub recolored: u32,
    /// Old puck id (puck_recolored).
    #[prost(uint32, tag = "12")]
    pub old: u32,
    /// New puck id (puck_recolored).
    #[prost(uint32, tag = "13")]
    pub new: u32,
    /// Why the command was refused (rejected): `puck_too_far`, ...
    #[prost(string, tag = "14")]
    pub reason: String,
    /// Agent block index (agent_joined, agent_left, deadline_missed).
    #[prost(uint32, tag = "15")]
    pub agent: u32,
    /// First robot of the block.
    #[prost(uint32, tag = "16")]
    pub first_robot: u32,
    /// Last robot of the block.
    #[prost(uint32, tag = "17")]
    pub last_robot: u32,
    /// The kind byte of an unknown event.
    #[prost(uint32, tag = "18")]
    pub code: u32,
}

impl Event {
    /// The message of a trace event.
    pub fn from_record(e: &TraceEvent) -> Event {
        let mut m = Event::default();
        let block = |m: &mut Event, kind: EventKind| {
            m.kind = kind as i32;
            m.agent = e.a;
            m.first_robot = e.robot;
            m.last_robot = e.b;
        };
        match TraceEventKind::from_wire(e.kind) {
            Some(TraceEventKind::Grasp) => {
                m.kind = EventKind::Grasp as i32;
                m.robot = e.robot;
                m.puck = e.a;
                m.color = color_of(e.color) as i32;
                m.replacement = e.b;
                m.x_mm = thousandths(e.x as f64);
                m.y_mm = thousandths(e.y as f64);
            }
            Some(TraceEventKind::ColorChange) => {
                m.kind = EventKind::ColorChange as i32;
                m.robot = e.robot;
                m.from = color_of(e.a as u8) as i32;
                m.to = color_of(e.color) as i32;
            }
            Some(TraceEventKind::ScheduleChange) => {
                m.kind = EventKind::ScheduleChange as i32;
                m.red_share = e.value;
                m.recolored = e.a;
            }
            Some(TraceEventKind::PuckRecolored) => {
                m.kind = EventKind::PuckRecolored as i32;
                m.old = e.a;
                m.new = e.b;
                m.color = color_of(e.color) as i32;
                m.x_mm = thousandths(e.x as f64);
                m.y_mm = thousandths(e.y as f64);
            }
            Some(TraceEventKind::Rejected) => {
                m.kind = EventKind::Rejected as i32;
                m.robot = e.robot;
                m.reason = rejection_name(e.a).to_string();
            }
            Some(TraceEventKind::AgentJoined) => block(&mut m, EventKind::AgentJoined),
            Some(TraceEventKind::AgentLeft) => block(&mut m, EventKind::AgentLeft),
            Some(TraceEventKind::DeadlineMissed) => block(&mut m, EventKind::DeadlineMissed),
            None => {
                m.kind = EventKind::Unknown as i32;
                m.code = e.kind as u32;
            }
        }
        m
    }

    /// The row form.
    pub fn row(&self) -> EventJson {
        let (x, y) = (
            from_thousandths(self.x_mm as i64),
            from_thousandths(self.y_mm as i64),
        );
        match EventKind::try_from(self.kind).unwrap_or(EventKind::Unknown) {
            EventKind::Grasp => EventJson::Grasp {
                robot: self.robot,
                puck: self.puck,
                color: color_from(self.color),
                replacement: self.replacement,
                x,
                y,
            },
            EventKind::ColorChange => EventJson::ColorChange {
                robot: self.robot,
                from: color_from(self.from),
                to: color_from(self.to),
            },
            EventKind::ScheduleChange => EventJson::ScheduleChange {
                red_share: self.red_share,
                recolored: self.recolored,
            },
            EventKind::PuckRecolored => EventJson::PuckRecolored {
                old: self.old,
                new: self.new,
                color: color_from(self.color),
                x,
                y,
            },
            EventKind::Rejected => EventJson::Rejected {
                robot: self.robot,
                reason: Cow::Owned(self.reason.clone()),
            },
            EventKind::AgentJoined => EventJson::AgentJoined {
                agent: self.agent,
                first_robot: self.first_robot,
                last_robot: self.last_robot,
            },
            EventKind::AgentLeft => EventJson::AgentLeft {
                agent: self.agent,
                first_robot: self.first_robot,
                last_robot: self.last_robot,
            },
            EventKind::DeadlineMissed => EventJson::DeadlineMissed {
                agent: self.agent,
                first_robot: self.first_robot,
                last_robot: self.last_robot,
            },
            EventKind::Unknown => EventJson::Unknown { code: self.code },
        }
    }
}

/// `swarmlab.Events`: the events of the step that led to `tick`, in order.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Events {
    /// The state's tick.
    #[prost(uint64, tag = "1")]
    pub tick: u64,
    /// The events.
    #[prost(message, repeated, tag = "2")]
    pub events: Vec<Event>,
}
