//! `command`: what an agent tells the world for one robot each tick, one slice per agent
//! process, plus the model internals the recorder keeps to explain a colour switch.

use crate::state::ControllerState;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// `CommandHeader::flags` bit: not commands but an agent's hello after it connected.
pub const COMMAND_HELLO: u32 = 1;

/// Header of one agent's command sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::CommandHeader")]
pub struct CommandHeader {
    /// The tick the commands answer.
    pub tick: u64,
    /// The agent's block index (see [`crate::layout`]).
    pub agent: u32,
    /// Bit set of `COMMAND_*` flags.
    pub flags: u32,
}

/// The behaviour a controller chose for a tick, in priority order. Traces spell it in
/// lower case (its [`Behaviour::name`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Behaviour {
    /// Turning away from an obstacle seen by the IR sensors.
    Avoid = 0,
    /// Grasping a puck of its colour within reach.
    Grasp = 1,
    /// Heading for the closest visible puck of its colour.
    Approach = 2,
    /// Random walk.
    Wander = 3,
    /// No command: offline, missed deadline or rejected command.
    Idle = 4,
}

impl Behaviour {
    /// Decodes a behaviour byte; unknown values read as `Idle`.
    pub fn from_wire(b: u8) -> Behaviour {
        match b {
            0 => Behaviour::Avoid,
            1 => Behaviour::Grasp,
            2 => Behaviour::Approach,
            3 => Behaviour::Wander,
            _ => Behaviour::Idle,
        }
    }

    /// Lower-case name, as in traces.
    pub fn name(self) -> &'static str {
        match self {
            Behaviour::Avoid => "avoid",
            Behaviour::Grasp => "grasp",
            Behaviour::Approach => "approach",
            Behaviour::Wander => "wander",
            Behaviour::Idle => "idle",
        }
    }
}

/// The task-allocation model's internals at the robot's latest camera shot.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::ModelReport")]
pub struct ModelReport {
    /// Estimated stimulus S per colour `[red, green]` (eq. 2 or 3; puck share for `ratio`).
    pub shares: [f32; 2],
    /// Score per colour: S/θ (eq. 1); for `ratio`, puck share minus robot share.
    pub scores: [f32; 2],
    /// Response thresholds θ `[red, green]`.
    pub thresholds: [f32; 2],
    /// Number of camera shots taken so far.
    pub shots: u32,
}

/// One robot's command for one tick.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::RobotCommand")]
pub struct RobotCommand {
    /// The tick this command is for; any other tick is rejected.
    pub tick: u64,
    /// The robot commanded.
    pub robot: u32,
    /// Id of the puck to grasp, or [`crate::PuckId::NONE`].
    pub grasp: u32,
    /// Rotation on the spot before moving, radians in [−π, π], positive to the left.
    pub turn: f32,
    /// Travel along the new heading in metres, in [−0.25, 0.25].
    pub speed: f32,
    /// The colour the robot forages from this tick on (colour byte).
    pub color: u8,
    /// The [`Behaviour`] chosen, as a byte.
    pub behaviour: u8,
    /// 1 when this tick's frame triggered a camera shot into the task queue.
    pub shot: u8,
    /// Padding, always zero.
    pub pad: u8,
    /// The model's internals, for the record.
    pub report: ModelReport,
    /// The controller's whole state after deciding this command, for resuming it.
    pub state: ControllerState,
}

impl RobotCommand {
    /// The command that leaves a robot where it is, keeping `color`.
    pub fn null(tick: u64, robot: u32, color: u8) -> RobotCommand {
        RobotCommand {
            tick,
            robot,
            grasp: crate::PuckId::NONE,
            turn: 0.0,
            speed: 0.0,
            color,
            behaviour: Behaviour::Idle as u8,
            shot: 0,
            pad: 0,
            report: ModelReport::default(),
            state: ControllerState::default(),
        }
    }
}

impl Default for RobotCommand {
    fn default() -> Self {
        RobotCommand::null(0, 0, 0)
    }
}
