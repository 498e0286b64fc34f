//! `frame`: what the world tells one robot each tick (its sensors), one slice per agent
//! process. Written in place into the loaned sample by the world.

use crate::consts::{CAMERA_MAX_PUCKS, CAMERA_MAX_ROBOTS, IR_SENSORS};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// `flags` bit: the run is over; the agent answers nothing and exits.
pub const FRAME_FINAL: u32 = 1;
/// `flags` bit: the world spins while it waits this tick (its lockstep, recorder included,
/// fits the cores), so the agent may spin too while it waits for the next frame; without
/// it the agent blocks at once (see `swarmlab_ipc::spin`).
pub const FRAME_SPIN: u32 = 2;

/// Header of one agent's frame sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::FrameHeader")]
pub struct FrameHeader {
    /// The tick these frames describe (the state before the tick's step).
    pub tick: u64,
    /// Bit set of `FRAME_*` flags.
    pub flags: u32,
    /// Number of robot frames in the slice.
    pub robots: u32,
}

/// A puck seen by the camera.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::PuckSighting")]
pub struct PuckSighting {
    /// The puck's id, to name it in a grasp.
    pub id: u32,
    /// Centre-to-centre distance in metres.
    pub distance: f32,
    /// Bearing relative to the robot's heading in radians, positive to the left.
    pub bearing: f32,
    /// Colour byte (see [`crate::Color::from_wire`]).
    pub color: u8,
    /// Padding, always zero.
    pub pad: [u8; 3],
}

/// Another robot seen by the camera.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::RobotSighting")]
pub struct RobotSighting {
    /// The other robot's id.
    pub id: u32,
    /// Centre-to-centre distance in metres.
    pub distance: f32,
    /// Bearing relative to the robot's heading in radians, positive to the left.
    pub bearing: f32,
    /// The colour the other robot currently forages.
    pub color: u8,
    /// Padding, always zero.
    pub pad: [u8; 3],
}

/// One robot's sensor frame for one tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::RobotFrame")]
pub struct RobotFrame {
    /// The tick this frame describes.
    pub tick: u64,
    /// Distance the robot has travelled since the start, in metres (forward or back).
    pub odometry: f64,
    /// The robot's id.
    pub robot: u32,
    /// The colour the world has on record for this robot.
    pub color: u8,
    /// Number of valid entries in `pucks`.
    pub n_pucks: u8,
    /// Number of valid entries in `robots`.
    pub n_robots: u8,
    /// 1 when some IR sensor sees an obstacle this tick (the world then refuses a grasp).
    pub blocked: u8,
    /// IR readings, sensor 0 rightmost to 7 leftmost: distance from the rim to the nearest
    /// obstacle in metres, or infinity when nothing is within range.
    pub ir: [f32; IR_SENSORS],
    /// Pucks in view, closest first.
    pub pucks: [PuckSighting; CAMERA_MAX_PUCKS],
    /// Robots in view, closest first.
    pub robots: [RobotSighting; CAMERA_MAX_ROBOTS],
}

impl RobotFrame {
    /// The pucks in view, closest first.
    pub fn pucks(&self) -> &[PuckSighting] {
        &self.pucks[..(self.n_pucks as usize).min(CAMERA_MAX_PUCKS)]
    }

    /// The robots in view, closest first.
    pub fn robots(&self) -> &[RobotSighting] {
        &self.robots[..(self.n_robots as usize).min(CAMERA_MAX_ROBOTS)]
    }

    /// Whether IR sensor `k` sees an obstacle.
    pub fn ir_hit(&self, k: usize) -> bool {
        self.ir[k].is_finite()
    }
}
