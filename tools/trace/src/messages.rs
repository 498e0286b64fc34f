//! The JSON messages of a trace, one type per topic, shared by the writer (which serialises
//! them straight from the world's fixed-size records, without building vectors) and the
//! analysis (which deserialises them back). `docs/trace-format.md` documents every field.

use crate::numbers::quantize;
use serde::ser::{SerializeSeq, Serializer};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use swarmlab_services::{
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

/// Serialises a slice as a JSON array of `f(item)`, without collecting it.
pub struct MapSeq<'a, T, F>(pub &'a [T], pub F);

/// A [`MapSeq`] of a closure (this signature is what lets `|r| r.x` infer its argument).
fn col<T, U, F: Fn(&T) -> U>(items: &[T], f: F) -> MapSeq<'_, T, F> {
    MapSeq(items, f)
}

impl<T, U: Serialize, F: Fn(&T) -> U> Serialize for MapSeq<'_, T, F> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for item in self.0 {
            seq.serialize_element(&(self.1)(item))?;
        }
        seq.end()
    }
}

/// A `/robots` message as written: column-oriented (one JSON array per field, element `i`
/// of every array is robot `id[i]`), serialised straight from the records, one column at a
/// time, without building anything.
pub struct RobotsOut<'a> {
    /// Steps done.
    pub tick: u64,
    /// Every robot, in id order.
    pub robots: &'a [RobotRecord],
}

impl Serialize for RobotsOut<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let r = self.robots;
        let mut st = s.serialize_struct("Robots", 1 + ROBOT_COLUMNS.len())?;
        st.serialize_field("tick", &self.tick)?;
        // Same order and values as `RobotJson::from_record` (a unit test holds them equal).
        st.serialize_field("id", &col(r, |r| r.robot))?;
        st.serialize_field("x", &col(r, |r| quantize(r.x, POS_SCALE)))?;
        st.serialize_field("y", &col(r, |r| quantize(r.y, POS_SCALE)))?;
        st.serialize_field("heading", &col(r, |r| quantize(r.heading, ANGLE_SCALE)))?;
        st.serialize_field("odometry", &col(r, |r| quantize(r.odometry, POS_SCALE)))?;
        st.serialize_field("color", &col(r, |r| color_of(r.color)))?;
        st.serialize_field("behaviour", &col(r, |r| Behaviour::from_wire(r.behaviour)))?;
        st.serialize_field("online", &col(r, |r| r.online != 0))?;
        st.serialize_field("blocked", &col(r, |r| r.blocked != 0))?;
        st.serialize_field("foraged", &col(r, |r| r.foraged))?;
        st.serialize_field("changes_to", &col(r, |r| r.changes_to))?;
        st.serialize_field("rejected", &col(r, |r| r.rejected))?;
        st.serialize_field("missed", &col(r, |r| r.missed))?;
        st.serialize_field("shares", &col(r, |r| r.report.shares))?;
        st.serialize_field("scores", &col(r, |r| r.report.scores))?;
        st.serialize_field("thresholds", &col(r, |r| r.report.thresholds))?;
        st.serialize_field("shots", &col(r, |r| r.report.shots))?;
        st.end()
    }
}

/// Why a `/robots` message did not decode. Every variant names the tick when the message
/// got as far as saying it, and the column at fault.
#[derive(Debug, thiserror::Error)]
pub enum RobotsError {
    /// Not a JSON object, or broken JSON outside any column.
    #[error("/robots message{}: not a column-form robots object: {source}", at_tick(.tick))]
    Json {
        /// The message's tick, if it was read before the fault.
        tick: Option<u64>,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// A column (or `tick`) holds something else than an array of its type.
    #[error("/robots message{}: column `{column}`: {source}", at_tick(.tick))]
    BadColumn {
        /// The message's tick, if it was read before the fault.
        tick: Option<u64>,
        /// The column.
        column: &'static str,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// A column (or `tick`) is missing.
    #[error("/robots message{}: column `{column}` is missing", at_tick(.tick))]
    Missing {
        /// The message's tick, if present.
        tick: Option<u64>,
        /// The column.
        column: &'static str,
    },
    /// A column's length differs from the number of robots (the length of `id`).
    #[error(
        "/robots message at tick {tick}: column `{column}` has {len} entries, `id` has {robots}"
    )]
    Ragged {
        /// The message's tick.
        tick: u64,
        /// The column.
        column: &'static str,
        /// Its length.
        len: usize,
        /// The length of `id`.
        robots: usize,
    },
}

fn at_tick(tick: &Option<u64>) -> String {
    tick.map(|t| format!(" at tick {t}")).unwrap_or_default()
}

impl RobotsError {
    /// The column at fault (`tick` for the tick field, `robots` for the rows of the earlier
    /// row form), if the fault is in one.
    pub fn column(&self) -> Option<&'static str> {
        match self {
            RobotsError::Json { .. } => None,
            RobotsError::BadColumn { column, .. }
            | RobotsError::Missing { column, .. }
            | RobotsError::Ragged { column, .. } => Some(column),
        }
    }
}

/// Declares the columns of `/robots` once, for the reader: the raw columns, the visitor
/// that fills them (noting the column it is in, so an error can name it) and the check
/// that turns them into rows. The names are [`RobotJson`]'s fields; `count` is the column
/// whose length is the number of robots.
macro_rules! robot_columns {
    (count: $count:ident; $($col:ident: $ty:ty),* $(,)?) => {
        /// The columns of a `/robots` message, in the order written after `tick`.
        pub const ROBOT_COLUMNS: &[&str] = &[$(stringify!($col)),*];

        #[allow(non_camel_case_types)]
        enum Field {
            tick,
            $($col,)*
            robots,
            other,
        }

        impl<'de> Deserialize<'de> for Field {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Field, D::Error> {
                struct V;
                impl serde::de::Visitor<'_> for V {
                    type Value = Field;
                    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                        f.write_str("a column name")
                    }
                    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Field, E> {
                        Ok(match v {
                            "tick" => Field::tick,
                            $(stringify!($col) => Field::$col,)*
                            "robots" => Field::robots,
                            _ => Field::other,
                        })
                    }
                }
                d.deserialize_identifier(V)
            }
        }

        #[derive(Default)]
        struct RawColumns {
            tick: Option<u64>,
            $($col: Option<Vec<$ty>>,)*
            /// The row form of traces written before the column form.
            rows: Option<Vec<RobotJson>>,
        }

        impl<'de> serde::de::Visitor<'de> for ColumnsVisitor<'_> {
            type Value = RawColumns;

            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a /robots object of columns")
            }

            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<RawColumns, A::Error> {
                let mut raw = RawColumns::default();
                while let Some(field) = map.next_key::<Field>()? {
                    match field {
                        Field::tick => {
                            self.at.set(Some("tick"));
                            let t = map.next_value()?;
                            self.tick.set(Some(t));
                            raw.tick = Some(t);
                        }
                        $(Field::$col => {
                            self.at.set(Some(stringify!($col)));
                            raw.$col = Some(map.next_value()?);
                        })*
                        Field::robots => {
                            self.at.set(Some("robots"));
                            raw.rows = Some(map.next_value()?);
                        }
                        Field::other => {
                            self.at.set(None);
                            map.next_value::<serde::de::IgnoredAny>()?;
                        }
                    }
                    self.at.set(None);
                }
                Ok(raw)
            }
        }

        impl RawColumns {
            fn into_rows(self) -> Result<RobotsIn, RobotsError> {
                let tick = self.tick.ok_or(RobotsError::Missing {
                    tick: None,
                    column: "tick",
                })?;
                if let (Some(robots), None) = (self.rows, &self.$count) {
                    return Ok(RobotsIn { tick, robots });
                }
                $(let $col = self.$col.ok_or(RobotsError::Missing {
                    tick: Some(tick),
                    column: stringify!($col),
                })?;)*
                let robots = $count.len();
                $(if $col.len() != robots {
                    return Err(RobotsError::Ragged {
                        tick,
                        column: stringify!($col),
                        len: $col.len(),
                        robots,
                    });
                })*
                let robots = (0..robots)
                    .map(|i| RobotJson { $($col: $col[i],)* })
                    .collect();
                Ok(RobotsIn { tick, robots })
            }
        }
    };
}

robot_columns! {
    count: id;
    id: u32,
    x: f32,
    y: f32,
    heading: f32,
    odometry: f32,
    color: Color,
    behaviour: Behaviour,
    online: bool,
    blocked: bool,
    foraged: [u32; 2],
    changes_to: [u32; 2],
    rejected: u32,
    missed: u32,
    shares: [f32; 2],
    scores: [f32; 2],
    thresholds: [f32; 2],
    shots: u32,
}

/// Fills [`RawColumns`], noting where it is in `at` and the tick once read.
struct ColumnsVisitor<'c> {
    at: &'c std::cell::Cell<Option<&'static str>>,
    tick: &'c std::cell::Cell<Option<u64>>,
}

/// A `/robots` message as read, turned back into rows (one per robot, in column order).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotsIn {
    /// Steps done.
    pub tick: u64,
    /// Every robot, in id order.
    pub robots: Vec<RobotJson>,
}

impl RobotsIn {
    /// Decodes a `/robots` message (its JSON bytes). Columns of different lengths, a
    /// missing column or one of the wrong type are errors naming the column. The row form
    /// of earlier traces (`"robots": [{"id": 0, ...}, ...]`) is read too.
    pub fn from_json(data: &[u8]) -> Result<RobotsIn, RobotsError> {
        let at = std::cell::Cell::new(None);
        let tick = std::cell::Cell::new(None);
        let mut de = serde_json::Deserializer::from_slice(data);
        let parsed = serde::Deserializer::deserialize_map(
            &mut de,
            ColumnsVisitor {
                at: &at,
                tick: &tick,
            },
        )
        .and_then(|raw| de.end().map(|()| raw));
        let raw = parsed.map_err(|source| match at.get() {
            Some(column) => RobotsError::BadColumn {
                tick: tick.get(),
                column,
                source,
            },
            None => RobotsError::Json {
                tick: tick.get(),
                source,
            },
        })?;
        raw.into_rows()
    }
}

/// A `/pucks` message as written.
#[derive(Serialize)]
#[serde(bound = "")]
pub struct PucksOut<'a, F: Fn(&PuckRecord) -> PuckJson> {
    /// Steps done.
    pub tick: u64,
    /// Every puck on the floor.
    pub pucks: MapSeq<'a, PuckRecord, F>,
}

/// A `/pucks` message as read.
#[derive(Debug, Clone, Deserialize)]
pub struct PucksIn {
    /// Steps done.
    pub tick: u64,
    /// Every puck on the floor.
    pub pucks: Vec<PuckJson>,
}

/// An `/events` message as written.
#[derive(Serialize)]
#[serde(bound = "")]
pub struct EventsOut<'a, F: Fn(&TraceEvent) -> EventJson> {
    /// The step's tick + 1 (the state these events led to).
    pub tick: u64,
    /// The step's events, in the order they happened.
    pub events: MapSeq<'a, TraceEvent, F>,
}

/// An `/events` message as read.
#[derive(Debug, Clone, Deserialize)]
pub struct EventsIn {
    /// The state's tick.
    pub tick: u64,
    /// The events of the step that led to it.
    pub events: Vec<EventJson>,
}
