//! The swarmlab protocol: the contract between the world-server, the robot-agents and the
//! recorder, with no transport and no I/O.
//!
//! Everything that crosses a process boundary is defined here: the fixed-size `#[repr(C)]`
//! message types written in place into shared-memory samples ([`frame`], [`command`],
//! [`info`], [`state`]), the service names built from a run prefix ([`names`]), how robots
//! are split over agent processes ([`layout`]), the scenario every process agrees on
//! ([`scenario`]), the task-allocation models and their readings ([`models`], [`readings`]),
//! the seeded random streams ([`seed`]), what the world publishes for the recorder
//! ([`trace`]), why a command is refused ([`rejection`]) and the run summary with the one fold
//! that computes it, for the world and the analysis alike ([`summary`]). The transports that
//! carry these bytes are crates of their own: `swarmlab-ipc` (iceoryx2 shared memory) and
//! `swarmlab-remote` (Zenoh, to other machines).
#![warn(missing_docs)]

pub mod color;
pub mod command;
pub mod energy;
pub mod frame;
pub mod ids;
pub mod info;
pub mod layout;
pub mod models;
pub mod names;
pub mod readings;
pub mod rejection;
pub mod scenario;
pub mod seed;
pub mod state;
pub mod summary;
pub mod trace;

pub use color::Color;
pub use command::{Behaviour, CommandHeader, ModelReport, RobotCommand};
pub use frame::{FrameHeader, PuckSighting, RobotFrame, RobotSighting};
pub use ids::{PuckId, RobotId, Tick};
pub use info::{RunInfo, RunState, WorldStatus};
pub use readings::Readings;
pub use rejection::Rejection;
pub use scenario::{Config, Model, RawSeed, Scenario, ScenarioError, Schedule};
pub use state::{ControllerState, ResumeHeader};
pub use summary::RunSummary;
pub use trace::{PuckRecord, RecorderAck, RobotRecord, TraceEvent, TraceEventKind, TraceHeader};

/// Physical constants of the paper's robots and arena, shared by world and agents.
pub mod consts {
    /// Robot body radius in metres (0.30 m diameter).
    pub const ROBOT_RADIUS: f64 = 0.15;
    /// Largest forward or backward travel per step, in metres.
    pub const MAX_SPEED: f64 = 0.25;
    /// Camera field of view, full angle, in radians (60°).
    pub const CAMERA_FOV: f64 = std::f64::consts::PI / 3.0;
    /// Camera range in metres, from the robot's centre.
    pub const CAMERA_RANGE: f64 = 5.0;
    /// Number of IR proximity sensors, spread evenly over the front 180°.
    pub const IR_SENSORS: usize = 8;
    /// IR range in metres, measured from the robot's rim.
    pub const IR_RANGE: f64 = 1.0;
    /// A grasp succeeds only for a puck closer than this, centre to centre, in metres.
    pub const GRASP_DISTANCE: f64 = 0.5;
    /// Pucks are placed at least this far inside the wall, in metres.
    pub const PUCK_WALL_MARGIN: f64 = 1.0;
    /// Travel between two camera shots that feed the task queue, in metres.
    pub const SHOT_DISTANCE: f64 = 2.0;
    /// Most pucks one camera frame reports (the closest ones).
    pub const CAMERA_MAX_PUCKS: usize = 12;
    /// Most robots one camera frame reports (the closest ones).
    pub const CAMERA_MAX_ROBOTS: usize = 8;

    /// Bearing of IR sensor `k` relative to the heading, in radians; sensor 0 is the
    /// rightmost (−78.75°), sensor 7 the leftmost (+78.75°).
    pub fn ir_bearing(k: usize) -> f64 {
        let sector = std::f64::consts::PI / IR_SENSORS as f64;
        -std::f64::consts::FRAC_PI_2 + sector * (k as f64 + 0.5)
    }
}
