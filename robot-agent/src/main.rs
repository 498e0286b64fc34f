//! `robot-agent`: drives one block of a run's robots from its own process, with the paper's
//! controllers.

use std::process::ExitCode;
use swarmlab_robot_agent::{cli, Controller};

fn main() -> ExitCode {
    cli::main_with("robot-agent", Controller::start)
}
