//! The protobuf messages of swarmlab's own topics (`/robots`, `/pucks`, `/events`), as
//! prost structs whose fields and tags are exactly those of the descriptors embedded in every
//! trace ([`crate::schema`]; a unit test decodes these structs' bytes with a reflection
//! reader built from those descriptors alone). Positions and distances are integers of
//! millimetres and headings of milliradians, and the field names say so (`x_mm`,
//! `heading_mrad`); the model internals are f32 as the agents report them.
//!
//! The writer encodes `/robots` straight from the world's records ([`encode_robots`], the
//! recorder's largest message, every tick) and fills one reused message for the other
//! topics (no allocation once the columns have grown to the swarm's size); the reader
//! decodes them and turns them back into the rows of [`crate::rows`].
//!
//! One file per group of messages: `robots` (`/robots`, its direct encoder and its decode
//! error), `pucks` (`/pucks`) and `events` (`/events`); their types are re-exported here,
//! so `proto::Robots` and the others keep their paths.

use crate::numbers::round_i32;
use swarmlab_protocol::{Behaviour as WireBehaviour, Color as WireColor};

mod events;
mod pucks;
mod robots;

pub use events::*;
pub use pucks::*;
pub use robots::*;

/// Scale of positions and distances: millimetres per metre.
const MM: f64 = 1000.0;
/// Scale of headings: milliradians per radian.
const MRAD: f64 = 1000.0;

/// `v` metres (or radians) as a whole number of thousandths, saturating.
#[inline]
pub fn thousandths(v: f64) -> i32 {
    round_i32(v * MM)
}

/// A whole number of thousandths back as the f32 the earlier traces held (the same value as
/// `numbers::quantize(v, 1000.0)` of the original).
#[inline]
pub fn from_thousandths(k: i64) -> f32 {
    (k as f64 / MM) as f32
}

/// `swarmlab.Color`: the wire byte of [`WireColor`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum Color {
    /// Red pucks.
    Red = 0,
    /// Green pucks.
    Green = 1,
}

/// `swarmlab.Behaviour`: the wire byte of [`WireBehaviour`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum Behaviour {
    /// Turning away from an obstacle.
    Avoid = 0,
    /// Grasping a puck.
    Grasp = 1,
    /// Heading for a puck.
    Approach = 2,
    /// Random walk.
    Wander = 3,
    /// No command.
    Idle = 4,
}

/// The wire colour of a `swarmlab.Color` value (anything but red reads as green).
pub fn color_from(v: i32) -> WireColor {
    if v == Color::Red as i32 {
        WireColor::Red
    } else {
        WireColor::Green
    }
}

fn behaviour_from(v: i32) -> WireBehaviour {
    u8::try_from(v).map_or(WireBehaviour::Idle, WireBehaviour::from_wire)
}
