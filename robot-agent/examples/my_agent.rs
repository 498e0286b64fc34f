//! An agent binary of one's own: a greedy forager that takes the colour of the pucks it sees
//! when none of its own is in view, on the robot-agent library's lockstep, resume and
//! shutdown. `my_agent --run PREFIX --agent K` drives block K of a run, as `robot-agent` does.
use std::process::ExitCode;
use swarmlab_protocol::{Behaviour as B, Color, RobotCommand, RobotFrame};
use swarmlab_robot_agent::grasp::{closest_of, plan, Reach};
use swarmlab_robot_agent::{cli, Brain, RobotStart};

struct Greedy(Color);

impl Brain for Greedy {
    fn decide(&mut self, f: &RobotFrame) -> RobotCommand {
        self.0 = Color::from_wire(f.color).unwrap_or(self.0);
        if closest_of(f.pucks(), self.0).is_none()
            && closest_of(f.pucks(), self.0.other()).is_some()
        {
            self.0 = self.0.other();
        }
        let mut c = RobotCommand::null(f.tick, f.robot, self.0.to_wire());
        let (turn, speed, behaviour) = match plan(f.pucks(), self.0) {
            _ if f.blocked != 0 => (1.0, 0.0, B::Avoid),
            Some(Reach::Grasp { puck }) => {
                c.grasp = puck;
                (0.0, 0.0, B::Grasp)
            }
            Some(Reach::Approach { turn, speed }) => (turn, speed, B::Approach),
            None => (0.05, 0.25, B::Wander),
        };
        (c.turn, c.speed, c.behaviour) = (turn as f32, speed as f32, behaviour as u8);
        (c.state.color, c.state.valid) = (c.color, 1);
        c
    }
}

fn main() -> ExitCode {
    let color = |s: &RobotStart| s.resume.and_then(|r| Color::from_wire(r.color));
    cli::main_with("my_agent", move |s| Greedy(color(s).unwrap_or(s.initial)))
}
