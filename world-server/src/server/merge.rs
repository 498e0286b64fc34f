//! Command merging, as pure code (no IPC types): copies a block's received commands into the
//! world's command array, keeping each robot's controller state from its last well-formed
//! command, and gives robots without a command this tick a null command (they stand still).

use crate::world::World;
use std::ops::Range;
use swarmlab_protocol::RobotCommand;

/// Copies block `block`'s commands for `tick` out of the agent's sample into `commands`. A
/// well-formed command (its own robot and tick) is copied whole, with the controller state;
/// any other keeps the state of the robot's last well-formed one (the world refuses the
/// command itself when it steps). Robots the sample is short of stand still.
pub(super) fn take_commands(
    world: &World,
    block: &Range<u32>,
    got: &[RobotCommand],
    commands: &mut [RobotCommand],
    tick: u64,
) {
    let slots = &mut commands[block.start as usize..block.end as usize];
    let n = got.len().min(slots.len());
    for (i, (slot, cmd)) in (block.start..).zip(slots.iter_mut().zip(&got[..n])) {
        if cmd.robot == i && cmd.tick == tick {
            *slot = *cmd;
        } else {
            set_motion(slot, cmd);
        }
    }
    for (i, slot) in (block.start + n as u32..).zip(&mut slots[n..]) {
        let color = world.robots()[i as usize].color.to_wire();
        set_motion(slot, &RobotCommand::null(tick, i, color));
    }
}

/// Gives every robot of `block` the null command of `tick` (it stands still, keeping its
/// colour), keeping each robot's controller state: the block sent no command this tick.
pub(super) fn stand_still(
    world: &World,
    block: &Range<u32>,
    commands: &mut [RobotCommand],
    tick: u64,
) {
    take_commands(world, block, &[], commands, tick);
}

/// Copies every field of `cmd` but the controller state into `slot` (no copy of the state:
/// it is most of a command).
fn set_motion(slot: &mut RobotCommand, cmd: &RobotCommand) {
    let &RobotCommand {
        tick,
        robot,
        grasp,
        turn,
        speed,
        color,
        behaviour,
        shot,
        pad,
        report,
        state: _,
    } = cmd;
    slot.tick = tick;
    slot.robot = robot;
    slot.grasp = grasp;
    slot.turn = turn;
    slot.speed = speed;
    slot.color = color;
    slot.behaviour = behaviour;
    slot.shot = shot;
    slot.pad = pad;
    slot.report = report;
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmlab_protocol::{Behaviour, Config, PuckId};

    fn with_state(tick: u64, robot: u32, marker: u32) -> RobotCommand {
        let mut c = RobotCommand::null(tick, robot, 0);
        c.speed = 0.1;
        c.state.shots = marker;
        c.state.valid = 1;
        c
    }

    /// The null command `world` gives robot `id` at `tick`.
    fn null_of(world: &World, tick: u64, id: u32) -> RobotCommand {
        RobotCommand::null(tick, id, world.robots()[id as usize].color.to_wire())
    }

    #[test]
    fn commands_keep_the_state_of_the_last_well_formed_one() {
        let world = World::new(&Config::default()).unwrap();
        let block = 2..6;
        let mut commands = vec![RobotCommand::default(); 8];
        let first: Vec<_> = block.clone().map(|i| with_state(7, i, 100 + i)).collect();
        take_commands(&world, &block, &first, &mut commands, 7);
        assert_eq!(commands[2..6], first[..]);

        // Tick 8: robot 2 well formed, robot 3 names the wrong robot, robot 4 the wrong
        // tick, robot 5 is missing from a short sample.
        let second = [
            with_state(8, 2, 900),
            with_state(8, 2, 901),
            with_state(3, 4, 902),
        ];
        take_commands(&world, &block, &second, &mut commands, 8);
        let shots: Vec<u32> = commands[2..6].iter().map(|c| c.state.shots).collect();
        assert_eq!(shots, [900, 103, 104, 105]);
        // The malformed commands themselves are kept for the world to refuse...
        assert_eq!((commands[3].robot, commands[3].tick), (2, 8));
        assert_eq!((commands[4].robot, commands[4].tick), (4, 3));
        // ...and the missing robot stands still.
        assert_eq!((commands[5].robot, commands[5].tick), (5, 8));
        assert_eq!(commands[5].speed, 0.0);
        assert_eq!(commands[5].behaviour, Behaviour::Idle as u8);
        // Robots outside the block are untouched.
        assert_eq!(commands[0], RobotCommand::default());
        assert_eq!(commands[6], RobotCommand::default());
    }

    #[test]
    fn a_malformed_command_moves_the_robot_but_keeps_the_previous_state() {
        let world = World::new(&Config::default()).unwrap();
        let block = 0..1;
        let mut commands = vec![RobotCommand::default(); 2];
        take_commands(&world, &block, &[with_state(4, 0, 40)], &mut commands, 4);
        let kept = commands[0].state;

        // Tick 5: the command is for tick 5 but names robot 1.
        let mut bad = with_state(5, 1, 50);
        bad.speed = 0.2;
        bad.turn = 0.5;
        bad.grasp = 3;
        take_commands(&world, &block, &[bad], &mut commands, 5);
        assert_eq!(commands[0].state, kept);
        assert_eq!(commands[0].state.shots, 40);
        // Every other field is the malformed command's, for the world to refuse.
        let mut expected = bad;
        expected.state = kept;
        assert_eq!(commands[0], expected);
        assert_eq!(commands[1], RobotCommand::default());
    }

    #[test]
    fn a_missing_robot_gets_a_null_command_and_keeps_its_state() {
        let world = World::new(&Config::default()).unwrap();
        let block = 1..4;
        let mut commands = vec![RobotCommand::default(); 5];
        let first: Vec<_> = block.clone().map(|i| with_state(2, i, 10 + i)).collect();
        take_commands(&world, &block, &first, &mut commands, 2);

        // Tick 3: an empty sample, so every robot of the block is missing.
        take_commands(&world, &block, &[], &mut commands, 3);
        for (id, c) in (1..4).zip(&commands[1..4]) {
            let mut expected = null_of(&world, 3, id);
            expected.state = first[id as usize - 1].state;
            assert_eq!(*c, expected);
            assert_eq!(c.grasp, PuckId::NONE);
        }
        assert_eq!(commands[0], RobotCommand::default());
        assert_eq!(commands[4], RobotCommand::default());
    }

    #[test]
    fn extra_commands_beyond_the_block_are_ignored() {
        let world = World::new(&Config::default()).unwrap();
        let block = 0..2;
        let mut commands = vec![RobotCommand::default(); 3];
        let got = [
            with_state(1, 0, 7),
            with_state(1, 1, 8),
            with_state(1, 2, 9),
        ];
        take_commands(&world, &block, &got, &mut commands, 1);
        assert_eq!(commands[..2], got[..2]);
        assert_eq!(commands[2], RobotCommand::default());
    }

    #[test]
    fn a_block_that_sent_nothing_stands_still_with_its_states_kept() {
        let world = World::new(&Config::default()).unwrap();
        let mut commands: Vec<_> = (0..4).map(|i| with_state(6, i, 60 + i)).collect();
        let before = commands.clone();
        stand_still(&world, &(1..3), &mut commands, 7);
        for id in 1..3 {
            let mut expected = null_of(&world, 7, id);
            expected.state = before[id as usize].state;
            assert_eq!(commands[id as usize], expected);
        }
        // Robots of other blocks are untouched.
        assert_eq!(commands[0], before[0]);
        assert_eq!(commands[3], before[3]);
    }

    #[test]
    fn stand_still_is_what_a_short_sample_gives_the_missing_robots() {
        let world = World::new(&Config::default()).unwrap();
        let block = 0..4;
        let start: Vec<_> = block.clone().map(|i| with_state(1, i, i)).collect();
        let mut short = start.clone();
        take_commands(&world, &block, &[], &mut short, 2);
        let mut still = start;
        stand_still(&world, &block, &mut still, 2);
        assert_eq!(short, still);
    }
}
