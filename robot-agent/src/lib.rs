//! The swarmlab robot controller: the behaviours of the paper's robots (obstacle avoidance,
//! grasping, approach, wandering) and the task-allocation models that decide their colour,
//! combined into one deterministic [`Controller`] per robot.
//!
//! Nothing here does I/O, reads a clock or allocates per tick: a [`Controller`] turns one
//! [`swarmlab_protocol::RobotFrame`] into one [`swarmlab_protocol::RobotCommand`], drawing every random number
//! from the robot's own seeded stream ([`swarmlab_protocol::seed::robot_stream`]).

pub mod agent;
pub mod avoidance;
pub mod cli;
pub mod controller;
pub mod grasp;
pub mod link;
mod local;
pub mod models;
pub mod remote;
pub mod wander;

pub use agent::{Brain, RobotStart};
pub use controller::Controller;
