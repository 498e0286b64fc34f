//! Typed identifiers, so robot, puck and tick numbers are never mixed up.

use serde::{Deserialize, Serialize};

/// A robot's index, `0..robots`; also its position in per-robot arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct RobotId(pub u32);

/// A puck's identity. A grasped puck's replacement gets a fresh id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct PuckId(pub u32);

/// A simulation step number, starting at 0 (the default). It serialises as its number, and
/// the `#[repr(C)]` messages carry it as a plain `u64`; the trace codec's and the analysis's
/// public types carry it typed.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub struct Tick(pub u64);

impl RobotId {
    /// The robot's index into per-robot arrays.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl PuckId {
    /// The value that means "no puck" in a command's grasp field.
    pub const NONE: u32 = u32::MAX;
}

impl std::fmt::Display for RobotId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "robot {}", self.0)
    }
}

impl std::fmt::Display for PuckId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "puck {}", self.0)
    }
}
