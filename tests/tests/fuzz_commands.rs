//! Fuzzing the world's command validation: any bytes an agent may put into a command slot
//! (NaN, infinities, huge or negative values, unknown colours and behaviours, grasps of
//! random ids, other ticks and robots) are refused or applied, never a panic, and the
//! world's invariants hold afterwards. `PROPTEST_CASES=100000 cargo test -p swarm-tests
//! --release --test fuzz_commands` runs it long.

use proptest::prelude::*;
use swarmlab_protocol::consts::ROBOT_RADIUS;
use swarmlab_protocol::{Config, ModelReport, RobotCommand, Scenario};
use swarmlab_world_server::{World, WorldEvent};

fn config() -> Config {
    Scenario {
        robots: Some(12),
        pucks: Some(30),
        arena_radius: Some(4.0),
        steps: Some(1_000_000),
        schedule: Some("0:0.5,5:0.2,10:0.9".into()),
        ..Scenario::default()
    }
    .validate()
    .unwrap()
}

/// Floats an adversarial agent might send.
fn wild_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(-0.0f32),
        -4.0f32..4.0,
        any::<f32>(),
    ]
}

fn command() -> impl Strategy<Value = RobotCommand> {
    (
        prop_oneof![Just(0u64), any::<u64>()],
        prop_oneof![0u32..12, any::<u32>()],
        prop_oneof![Just(u32::MAX), 0u32..64, any::<u32>()],
        wild_f32(),
        wild_f32(),
        any::<u8>(),
        any::<u8>(),
        any::<u8>(),
    )
        .prop_map(
            |(tick, robot, grasp, turn, speed, color, behaviour, shot)| RobotCommand {
                tick,
                robot,
                grasp,
                turn,
                speed,
                color: color % 4,
                behaviour,
                shot,
                pad: 0,
                report: ModelReport::default(),
                state: Default::default(),
            },
        )
}

proptest! {
    #[test]
    fn any_command_is_refused_or_applied_never_a_panic(
        rounds in prop::collection::vec(prop::collection::vec(command(), 12), 1..12),
        honest in any::<u16>(),
    ) {
        let cfg = config();
        let mut world = World::new(&cfg).unwrap();
        let mut frame = swarmlab_protocol::RobotFrame::default();
        for round in rounds {
            let tick = world.tick();
            let mut cmds = round;
            for (i, c) in cmds.iter_mut().enumerate() {
                // Some slots carry a well-formed command, so both paths are exercised.
                if honest >> (i % 16) & 1 == 1 {
                    c.tick = tick;
                    c.robot = i as u32;
                    c.color %= 2;
                    c.turn = if c.turn.is_finite() { c.turn.clamp(-3.0, 3.0) } else { 0.0 };
                    c.speed = if c.speed.is_finite() { c.speed.clamp(-0.25, 0.25) } else { 0.0 };
                }
            }
            for i in 0..cfg.robots {
                world.sense(i, &mut frame);
            }
            let mut events: Vec<WorldEvent> = Vec::new();
            world.step(&cmds, &mut events);
            let rejected = events.iter().filter(|e| matches!(e, WorldEvent::Rejected { .. })).count();
            let refusals: u32 = world.robots().iter().map(|r| r.rejected).sum();
            prop_assert!(refusals as usize >= rejected);
            let rs = world.robots();
            for (i, a) in rs.iter().enumerate() {
                prop_assert!(a.pos.x.is_finite() && a.pos.y.is_finite() && a.heading.is_finite());
                prop_assert!(a.pos.norm() <= cfg.arena_radius - ROBOT_RADIUS + 1e-9);
                for b in &rs[i + 1..] {
                    prop_assert!((a.pos - b.pos).norm() >= 2.0 * ROBOT_RADIUS - 1e-6);
                }
            }
            prop_assert_eq!(world.pucks().len(), 30);
        }
    }
}
