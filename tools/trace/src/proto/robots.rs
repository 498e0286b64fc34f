//! `/robots`: the column message of every robot at one tick, its direct encoder from the
//! world's records, and why one did not decode.

use super::*;
use crate::rows::{color_of, RobotJson};
use swarmlab_protocol::RobotRecord;

/// `swarmlab.Robots`: every robot at one tick, column-oriented (element `i` of every
/// repeated field is robot `id[i]`).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Robots {
    /// Steps done.
    #[prost(uint64, tag = "1")]
    pub tick: u64,
    /// Robot ids, ascending.
    #[prost(uint32, repeated, tag = "2")]
    pub id: Vec<u32>,
    /// Centre x, millimetres from the arena centre.
    #[prost(sint32, repeated, tag = "3")]
    pub x_mm: Vec<i32>,
    /// Centre y, millimetres.
    #[prost(sint32, repeated, tag = "4")]
    pub y_mm: Vec<i32>,
    /// Heading, milliradians.
    #[prost(sint32, repeated, tag = "5")]
    pub heading_mrad: Vec<i32>,
    /// Distance travelled so far, millimetres.
    #[prost(sint32, repeated, tag = "6")]
    pub odometry_mm: Vec<i32>,
    /// The colour it forages.
    #[prost(enumeration = "Color", repeated, tag = "7")]
    pub color: Vec<i32>,
    /// The behaviour of the command applied in the step that led here.
    #[prost(enumeration = "Behaviour", repeated, tag = "8")]
    pub behaviour: Vec<i32>,
    /// Its agent process is alive.
    #[prost(bool, repeated, tag = "9")]
    pub online: Vec<bool>,
    /// Its IR ring saw an obstacle.
    #[prost(bool, repeated, tag = "10")]
    pub blocked: Vec<bool>,
    /// Red pucks foraged so far.
    #[prost(uint32, repeated, tag = "11")]
    pub foraged_red: Vec<u32>,
    /// Green pucks foraged so far.
    #[prost(uint32, repeated, tag = "12")]
    pub foraged_green: Vec<u32>,
    /// Colour changes to red so far.
    #[prost(uint32, repeated, tag = "13")]
    pub changes_to_red: Vec<u32>,
    /// Colour changes to green so far.
    #[prost(uint32, repeated, tag = "14")]
    pub changes_to_green: Vec<u32>,
    /// Commands refused so far.
    #[prost(uint32, repeated, tag = "15")]
    pub rejected: Vec<u32>,
    /// Ticks without a command in time so far.
    #[prost(uint32, repeated, tag = "16")]
    pub missed: Vec<u32>,
    /// Stimulus S for red at the latest camera shot.
    #[prost(float, repeated, tag = "17")]
    pub shares_red: Vec<f32>,
    /// Stimulus S for green.
    #[prost(float, repeated, tag = "18")]
    pub shares_green: Vec<f32>,
    /// Score S/θ for red (ratio model: puck share minus robot share).
    #[prost(float, repeated, tag = "19")]
    pub scores_red: Vec<f32>,
    /// Score for green.
    #[prost(float, repeated, tag = "20")]
    pub scores_green: Vec<f32>,
    /// Response threshold θ for red.
    #[prost(float, repeated, tag = "21")]
    pub thresholds_red: Vec<f32>,
    /// Response threshold for green.
    #[prost(float, repeated, tag = "22")]
    pub thresholds_green: Vec<f32>,
    /// Camera shots so far.
    #[prost(uint32, repeated, tag = "23")]
    pub shots: Vec<u32>,
}

/// Applies `$m!` to every column of [`Robots`] with its field name.
macro_rules! for_columns {
    ($m:ident, $($args:tt)*) => {
        $m!($($args)*; id, x_mm, y_mm, heading_mrad, odometry_mm, color, behaviour, online,
            blocked, foraged_red, foraged_green, changes_to_red, changes_to_green, rejected,
            missed, shares_red, shares_green, scores_red, scores_green, thresholds_red,
            thresholds_green, shots)
    };
}

macro_rules! clear_columns {
    ($s:expr; $($c:ident),*) => { $($s.$c.clear();)* };
}

macro_rules! column_lengths {
    ($s:expr; $($c:ident),*) => { [$((stringify!($c), $s.$c.len())),*] };
}

impl Robots {
    /// Refills this message from the world's records (the columns keep their capacity).
    pub fn fill(&mut self, tick: u64, robots: &[RobotRecord]) {
        self.tick = tick;
        for_columns!(clear_columns, self);
        for r in robots {
            self.id.push(r.robot);
            self.x_mm.push(thousandths(r.x));
            self.y_mm.push(thousandths(r.y));
            self.heading_mrad.push(round_i32(r.heading * MRAD));
            self.odometry_mm.push(thousandths(r.odometry));
            self.color.push(color_of(r.color) as i32);
            self.behaviour
                .push(WireBehaviour::from_wire(r.behaviour) as i32);
            self.online.push(r.online != 0);
            self.blocked.push(r.blocked != 0);
            self.foraged_red.push(r.foraged[0]);
            self.foraged_green.push(r.foraged[1]);
            self.changes_to_red.push(r.changes_to[0]);
            self.changes_to_green.push(r.changes_to[1]);
            self.rejected.push(r.rejected);
            self.missed.push(r.missed);
            self.shares_red.push(r.report.shares[0]);
            self.shares_green.push(r.report.shares[1]);
            self.scores_red.push(r.report.scores[0]);
            self.scores_green.push(r.report.scores[1]);
            self.thresholds_red.push(r.report.thresholds[0]);
            self.thresholds_green.push(r.report.thresholds[1]);
            self.shots.push(r.report.shots);
        }
    }

    /// Every column's name and length, in tag order.
    pub fn column_lengths(&self) -> [(&'static str, usize); 22] {
        for_columns!(column_lengths, self)
    }

    /// The number of robots, when every column has one entry per robot; a column whose
    /// length differs from `id`'s is an error naming it.
    pub fn robots(&self) -> Result<usize, RobotsError> {
        let robots = self.id.len();
        for (column, len) in self.column_lengths() {
            if len != robots {
                return Err(RobotsError::Ragged {
                    tick: self.tick,
                    column,
                    len,
                    robots,
                });
            }
        }
        Ok(robots)
    }

    /// The rows of this message, one per robot; a column whose length differs from `id`'s
    /// is an error naming it (a protobuf reader cannot tell an empty column from a missing
    /// one, so both read as ragged).
    pub fn rows(&self) -> Result<Vec<RobotJson>, RobotsError> {
        let robots = self.robots()?;
        Ok((0..robots)
            .map(|i| RobotJson {
                id: self.id[i],
                x: from_thousandths(self.x_mm[i] as i64),
                y: from_thousandths(self.y_mm[i] as i64),
                heading: from_thousandths(self.heading_mrad[i] as i64),
                odometry: from_thousandths(self.odometry_mm[i] as i64),
                color: color_from(self.color[i]),
                behaviour: behaviour_from(self.behaviour[i]),
                online: self.online[i],
                blocked: self.blocked[i],
                foraged: [self.foraged_red[i], self.foraged_green[i]],
                changes_to: [self.changes_to_red[i], self.changes_to_green[i]],
                rejected: self.rejected[i],
                missed: self.missed[i],
                shares: [self.shares_red[i], self.shares_green[i]],
                scores: [self.scores_red[i], self.scores_green[i]],
                thresholds: [self.thresholds_red[i], self.thresholds_green[i]],
                shots: self.shots[i],
            })
            .collect())
    }
}

/// Appends `v` as a protobuf varint (what `prost::encoding::encode_varint` writes).
#[inline(always)]
fn put_varint(mut v: u64, buf: &mut Vec<u8>) {
    while v >= 0x80 {
        buf.push(v as u8 | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

/// Encodes the `/robots` message of `tick` straight from the world's records into `buf`
/// (cleared first): the same bytes as [`Robots::fill`] then `encode_raw` give (a unit test
/// holds them equal), in one pass over the records per column, written in place, without
/// the message's 22 columns in between, and without allocating once `buf` has grown to a
/// message's size.
pub fn encode_robots(tick: u64, robots: &[RobotRecord], buf: &mut Vec<u8>) {
    use prost::encoding::{encode_key, WireType};
    buf.clear();
    if tick != 0 {
        encode_key(1, WireType::Varint, buf);
        put_varint(tick, buf);
    }
    if robots.is_empty() {
        return;
    }
    // A packed column: key, byte length, values. The values are written after a one-byte
    // length, which a column of 128 bytes or more widens in place.
    let open = |tag: u32, buf: &mut Vec<u8>| -> usize {
        encode_key(tag, WireType::LengthDelimited, buf);
        // Room for the widest column (10 bytes a value) and the next column's key.
        buf.reserve(robots.len() * 10 + 4);
        buf.push(0);
        buf.len()
    };
    let close = |from: usize, buf: &mut Vec<u8>| {
        let len = buf.len() - from;
        if len < 0x80 {
            buf[from - 1] = len as u8;
        } else {
            // The wider length moves the column up (in the room `open` reserved).
            let (mut prefix, mut n, mut v) = ([0u8; 10], 0, len as u64);
            while v >= 0x80 {
                prefix[n] = v as u8 | 0x80;
                v >>= 7;
                n += 1;
            }
            prefix[n] = v as u8;
            buf.splice(from - 1..from, prefix[..=n].iter().copied());
        }
    };
    let zigzag = |v: i32| ((v << 1) ^ (v >> 31)) as u32 as u64;
    // A column's values go into the room `open` reserved, with no capacity check per byte.
    macro_rules! varints {
        ($tag:expr, |$r:ident| $v:expr) => {{
            let from = open($tag, buf);
            let room = buf.spare_capacity_mut();
            let mut n = 0;
            for $r in robots {
                let mut v: u64 = $v;
                while v >= 0x80 {
                    room[n].write(v as u8 | 0x80);
                    v >>= 7;
                    n += 1;
                }
                room[n].write(v as u8);
                n += 1;
            }
            let len = buf.len() + n;
            // SAFETY: the `n` bytes after the length were written just above, within the
            // capacity (`room` is that spare capacity, and indexing it is checked).
            unsafe { buf.set_len(len) };
            close(from, buf);
        }};
    }
    macro_rules! fixed {
        ($tag:expr, |$r:ident| $v:expr) => {{
            let from = open($tag, buf);
            let room = buf.spare_capacity_mut();
            for (i, $r) in robots.iter().enumerate() {
                for (k, b) in f32::to_le_bytes($v).into_iter().enumerate() {
                    room[4 * i + k].write(b);
                }
            }
            let len = buf.len() + 4 * robots.len();
            // SAFETY: the 4 bytes of every robot after the length were written just above,
            // within the capacity (`room` is that spare capacity, and indexing it is checked).
            unsafe { buf.set_len(len) };
            close(from, buf);
        }};
    }
    varints!(2, |r| r.robot as u64);
    varints!(3, |r| zigzag(thousandths(r.x)));
    varints!(4, |r| zigzag(thousandths(r.y)));
    varints!(5, |r| zigzag(round_i32(r.heading * MRAD)));
    varints!(6, |r| zigzag(thousandths(r.odometry)));
    varints!(7, |r| color_of(r.color) as i32 as u64);
    varints!(8, |r| WireBehaviour::from_wire(r.behaviour) as i32 as u64);
    varints!(9, |r| (r.online != 0) as u64);
    varints!(10, |r| (r.blocked != 0) as u64);
    varints!(11, |r| r.foraged[0] as u64);
    varints!(12, |r| r.foraged[1] as u64);
    varints!(13, |r| r.changes_to[0] as u64);
    varints!(14, |r| r.changes_to[1] as u64);
    varints!(15, |r| r.rejected as u64);
    varints!(16, |r| r.missed as u64);
    fixed!(17, |r| r.report.shares[0]);
    fixed!(18, |r| r.report.shares[1]);
    fixed!(19, |r| r.report.scores[0]);
    fixed!(20, |r| r.report.scores[1]);
    fixed!(21, |r| r.report.thresholds[0]);
    fixed!(22, |r| r.report.thresholds[1]);
    varints!(23, |r| r.report.shots as u64);
}

/// Why a `/robots` message did not decode: the topic, the tick when known and the column
/// at fault.
#[derive(Debug, thiserror::Error)]
pub enum RobotsError {
    /// Not a protobuf `swarmlab.Robots`.
    #[error("/robots message: not a swarmlab.Robots protobuf message: {0}")]
    Decode(#[from] prost::DecodeError),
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

impl RobotsError {
    /// The column at fault, if the fault is in one.
    pub fn column(&self) -> Option<&'static str> {
        match self {
            RobotsError::Decode(_) => None,
            RobotsError::Ragged { column, .. } => Some(column),
        }
    }
}
