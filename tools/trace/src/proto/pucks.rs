//! `/pucks`: the pucks on the floor at one tick.

use super::*;
use crate::rows::{color_of, PuckJson};
use swarmlab_protocol::PuckRecord;

/// `swarmlab.Puck`: one puck on the floor.
#[derive(Clone, Copy, PartialEq, prost::Message)]
pub struct Puck {
    /// Puck id (a replacement or a recoloured puck has a new one).
    #[prost(uint32, tag = "1")]
    pub id: u32,
    /// Its colour.
    #[prost(enumeration = "Color", tag = "2")]
    pub color: i32,
    /// Position x, millimetres.
    #[prost(sint32, tag = "3")]
    pub x_mm: i32,
    /// Position y, millimetres.
    #[prost(sint32, tag = "4")]
    pub y_mm: i32,
}

impl Puck {
    /// The message of a puck record.
    pub fn from_record(p: &PuckRecord) -> Puck {
        Puck {
            id: p.id,
            color: color_of(p.color) as i32,
            x_mm: thousandths(p.x as f64),
            y_mm: thousandths(p.y as f64),
        }
    }

    /// The row form.
    pub fn row(&self) -> PuckJson {
        PuckJson {
            id: self.id,
            color: color_from(self.color),
            x: from_thousandths(self.x_mm as i64),
            y: from_thousandths(self.y_mm as i64),
        }
    }
}

/// `swarmlab.Pucks`: every puck on the floor at one tick.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Pucks {
    /// Steps done.
    #[prost(uint64, tag = "1")]
    pub tick: u64,
    /// Every puck.
    #[prost(message, repeated, tag = "2")]
    pub pucks: Vec<Puck>,
}
