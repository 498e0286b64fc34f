//! Unit tests of the world: placement, sensors, grasps, validation, collisions, schedule,
//! determinism. States are placed by hand and checked against hand-computed values.

use crate::events::WorldEvent;
use crate::geometry::Vec2;
use crate::world::{Puck, Robot, World};
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;
use swarmlab_protocol::consts::{PUCK_WALL_MARGIN, ROBOT_RADIUS};
use swarmlab_protocol::Rejection;
use swarmlab_protocol::{Color, Config, PuckId, RobotCommand, RobotFrame, Scenario};

fn config() -> Config {
    Config::default()
}

fn robot(x: f64, y: f64, heading: f64, color: Color) -> Robot {
    Robot::at(Vec2::new(x, y), heading, color)
}

fn puck(id: u32, x: f64, y: f64, color: Color) -> Puck {
    Puck {
        id,
        pos: Vec2::new(x, y),
        color,
    }
}

fn nulls(world: &World) -> Vec<RobotCommand> {
    world
        .robots()
        .iter()
        .enumerate()
        .map(|(i, r)| RobotCommand::null(world.tick(), i as u32, r.color.to_wire()))
        .collect()
}

fn sense_all(world: &mut World) -> Vec<RobotFrame> {
    (0..world.robots().len())
        .map(|i| {
            let mut f = RobotFrame::default();
            world.sense(i as u32, &mut f);
            f
        })
        .collect()
}

fn step(world: &mut World, cmds: &[RobotCommand]) -> Vec<WorldEvent> {
    sense_all(world);
    let mut ev = Vec::new();
    world.step(cmds, &mut ev);
    ev
}

#[test]
fn placement_follows_the_paper() {
    let w = World::new(&config()).unwrap();
    let r = config().arena_radius;
    assert_eq!(w.robots().len(), 20);
    assert_eq!(w.pucks().len(), 50);
    for (i, a) in w.robots().iter().enumerate() {
        assert!(a.pos.norm() <= r - ROBOT_RADIUS);
        assert_eq!(a.color, if i < 10 { Color::Red } else { Color::Green });
        for b in &w.robots()[i + 1..] {
            assert!((a.pos - b.pos).norm() >= 2.0 * ROBOT_RADIUS);
        }
    }
    for p in w.pucks() {
        assert!(p.pos.norm() <= r - PUCK_WALL_MARGIN);
    }
    let red = w.pucks().iter().filter(|p| p.color == Color::Red).count();
    assert_eq!(red, 15, "30 % of 50 pucks are red at the start");
}

#[test]
fn camera_sees_pucks_and_robots_in_its_cone() {
    let cfg = config();
    let robots = vec![
        robot(0.0, 0.0, 0.0, Color::Red),
        robot(3.0, 1.0, 0.0, Color::Green), // bearing 18.4°: in view
        robot(-3.0, 0.0, 0.0, Color::Red),  // behind
    ];
    let pucks = vec![
        puck(0, 2.0, 0.0, Color::Red),   // dead ahead, 2 m
        puck(1, 2.0, 2.0, Color::Green), // 45°: outside the 60° cone
        puck(2, 6.0, 0.0, Color::Red),   // beyond 5 m
        puck(3, 1.0, 0.5, Color::Green), // 26.6°, 1.118 m: in view, closest
    ];
    let mut w = World::from_parts(&cfg, robots, pucks);
    let mut f = RobotFrame::default();
    w.sense(0, &mut f);
    let seen: Vec<u32> = f.pucks().iter().map(|p| p.id).collect();
    assert_eq!(
        seen,
        vec![3, 0],
        "closest first, only those in the cone and range"
    );
    assert!((f.pucks()[1].distance - 2.0).abs() < 1e-6);
    assert!(f.pucks()[1].bearing.abs() < 1e-6);
    assert!((f.pucks()[0].bearing as f64 - 0.5f64.atan2(1.0)).abs() < 1e-6);
    assert_eq!(f.robots().len(), 1);
    assert_eq!(f.robots()[0].id, 1);
    assert_eq!(f.robots()[0].color, Color::Green.to_wire());
    assert_eq!(f.blocked, 0);
    assert!(f.ir.iter().all(|r| r.is_infinite()));
}

#[test]
fn ir_sees_robots_and_the_wall_by_side() {
    let cfg = config();
    // A robot 0.8 m to the left: rim-to-rim gap 0.5 m, seen by the leftmost sensor.
    let robots = vec![
        robot(0.0, 0.0, 0.0, Color::Red),
        robot(0.0, 0.8, 0.0, Color::Red),
    ];
    let mut w = World::from_parts(&cfg, robots, vec![]);
    let mut f = RobotFrame::default();
    w.sense(0, &mut f);
    assert!((f.ir[7] - 0.5).abs() < 1e-6, "{:?}", f.ir);
    assert!(
        f.ir[..4].iter().all(|r| r.is_infinite()),
        "right side clear: {:?}",
        f.ir
    );
    assert_eq!(f.blocked, 1);

    // Facing the wall from 0.5 m away (centre at R - 0.65): the front sensors see it.
    let r = cfg.arena_radius;
    let mut w = World::from_parts(&cfg, vec![robot(r - 0.65, 0.0, 0.0, Color::Red)], vec![]);
    w.sense(0, &mut f);
    assert!(f.ir[3] > 0.49 && f.ir[3] < 0.52, "{:?}", f.ir);
    assert!(f.ir[4] > 0.49 && f.ir[4] < 0.52, "{:?}", f.ir);
    assert!(
        f.ir_hit(1) && f.ir_hit(6),
        "the oblique rays reach the wall too: {:?}",
        f.ir
    );
    assert!(
        !f.ir_hit(0) && !f.ir_hit(7),
        "the side rays run along it: {:?}",
        f.ir
    );

    // Back to the wall: nothing ahead within 1 m.
    let mut w = World::from_parts(&cfg, vec![robot(r - 0.65, 0.0, PI, Color::Red)], vec![]);
    w.sense(0, &mut f);
    assert_eq!(f.blocked, 0, "{:?}", f.ir);
}

fn grasp(world: &World, robot: u32, puck: u32) -> Vec<RobotCommand> {
    let mut c = nulls(world);
    c[robot as usize].grasp = puck;
    c
}

#[test]
fn a_grasp_within_reach_forages_and_replaces_the_puck() {
    let cfg = config();
    let mut w = World::from_parts(
        &cfg,
        vec![robot(0.0, 0.0, 0.0, Color::Red)],
        vec![
            puck(7, 0.3, 0.0, Color::Red),
            puck(8, 3.0, 3.0, Color::Green),
        ],
    );
    let cmds = grasp(&w, 0, 7);
    let ev = step(&mut w, &cmds);
    assert_eq!(w.robots()[0].foraged, [1, 0]);
    assert_eq!(w.pucks().len(), 2);
    assert!(
        w.pucks().iter().all(|p| p.id != 7),
        "the grasped puck is gone"
    );
    let new = w.pucks().iter().find(|p| p.id != 8).unwrap();
    assert_eq!(
        new.color,
        Color::Red,
        "replaced by a puck of the same colour"
    );
    assert!(new.pos.norm() <= cfg.arena_radius - PUCK_WALL_MARGIN);
    assert!(matches!(
        ev[0],
        WorldEvent::Grasp {
            puck: PuckId(7),
            color: Color::Red,
            ..
        }
    ));
}

fn rejection_of(world: &mut World, cmds: &[RobotCommand]) -> Option<Rejection> {
    step(world, cmds).into_iter().find_map(|e| match e {
        WorldEvent::Rejected { reason, .. } => Some(reason),
        _ => None,
    })
}

#[test]
fn grasps_that_break_the_rules_are_rejected() {
    let cfg = config();
    let base = || {
        World::from_parts(
            &cfg,
            vec![robot(0.0, 0.0, 0.0, Color::Red)],
            vec![
                puck(1, 0.6, 0.0, Color::Red),
                puck(2, 0.2, 0.1, Color::Green),
                puck(3, 0.0, 0.3, Color::Red),
            ],
        )
    };
    let mut w = base();
    let c = grasp(&w, 0, 1);
    assert_eq!(rejection_of(&mut w, &c), Some(Rejection::PuckTooFar));
    let mut w = base();
    let c = grasp(&w, 0, 2);
    assert_eq!(rejection_of(&mut w, &c), Some(Rejection::PuckWrongColor));
    let mut w = base();
    let c = grasp(&w, 0, 99);
    assert_eq!(rejection_of(&mut w, &c), Some(Rejection::NoSuchPuck));
    assert_eq!(w.robots()[0].foraged, [0, 0]);
    assert_eq!(w.robots()[0].rejected, 1);

    // Another robot within IR range: the robot is avoiding, a grasp is refused.
    let mut w = World::from_parts(
        &cfg,
        vec![
            robot(0.0, 0.0, 0.0, Color::Red),
            robot(0.0, -0.9, 0.0, Color::Red),
        ],
        vec![puck(3, 0.3, 0.0, Color::Red)],
    );
    let c = grasp(&w, 0, 3);
    assert_eq!(
        rejection_of(&mut w, &c),
        Some(Rejection::GraspWhileAvoiding)
    );
}

#[test]
fn a_puck_taken_earlier_in_the_step_is_gone() {
    let cfg = config();
    let mut w = World::from_parts(
        &cfg,
        vec![
            robot(0.0, 0.0, 0.0, Color::Red),
            robot(0.0, 2.3, 0.0, Color::Red),
        ],
        vec![puck(5, 0.0, 0.4, Color::Red)],
    );
    let mut c = grasp(&w, 0, 5);
    c[1].grasp = 5;
    assert_eq!(rejection_of(&mut w, &c), Some(Rejection::NoSuchPuck));
    assert_eq!(w.robots()[0].foraged, [1, 0]);
    assert_eq!(w.robots()[1].foraged, [0, 0]);
}

#[test]
fn malformed_commands_are_rejected_and_the_robot_stays() {
    let cfg = config();
    type Breaker = fn(&mut RobotCommand);
    let cases: [(Breaker, Rejection); 6] = [
        (|c| c.turn = f32::NAN, Rejection::NotFinite),
        (|c| c.speed = f32::INFINITY, Rejection::NotFinite),
        (|c| c.speed = 0.3, Rejection::SpeedOutOfRange),
        (|c| c.turn = 4.0, Rejection::TurnOutOfRange),
        (|c| c.color = 7, Rejection::UnknownColor),
        (|c| c.tick = 5, Rejection::WrongTick),
    ];
    for (break_it, reason) in cases {
        let mut w = World::from_parts(&cfg, vec![robot(0.0, 0.0, 0.0, Color::Red)], vec![]);
        let mut c = nulls(&w);
        c[0].speed = 0.2;
        break_it(&mut c[0]);
        assert_eq!(rejection_of(&mut w, &c), Some(reason));
        assert_eq!(
            w.robots()[0].pos,
            Vec2::zeros(),
            "{reason:?}: a rejected command is null"
        );
        assert_eq!(w.robots()[0].color, Color::Red);
    }
    let mut w = World::from_parts(&cfg, vec![robot(0.0, 0.0, 0.0, Color::Red)], vec![]);
    let mut c = nulls(&w);
    c[0].robot = 3;
    assert_eq!(rejection_of(&mut w, &c), Some(Rejection::WrongRobot));
}

#[test]
fn motion_turns_then_moves_and_counts_odometry() {
    let cfg = config();
    let mut w = World::from_parts(&cfg, vec![robot(0.0, 0.0, 0.0, Color::Red)], vec![]);
    let mut c = nulls(&w);
    c[0].turn = (PI / 2.0) as f32;
    c[0].speed = 0.25;
    step(&mut w, &c);
    let r = &w.robots()[0];
    assert!((r.heading - PI / 2.0).abs() < 1e-6);
    assert!(r.pos.x.abs() < 1e-6 && (r.pos.y - 0.25).abs() < 1e-6);
    assert!((r.odometry - 0.25).abs() < 1e-6);
    let mut c = nulls(&w);
    c[0].speed = -0.25;
    step(&mut w, &c);
    assert!(
        w.robots()[0].pos.norm() < 1e-6,
        "backwards returns to the start"
    );
    assert!((w.robots()[0].odometry - 0.5).abs() < 1e-6);
}

#[test]
fn robots_stop_at_contact_and_at_the_wall() {
    let cfg = config();
    let mut w = World::from_parts(
        &cfg,
        vec![
            robot(0.0, 0.0, 0.0, Color::Red),
            robot(0.4, 0.0, 0.0, Color::Red),
        ],
        vec![],
    );
    let mut c = nulls(&w);
    c[0].speed = 0.25;
    step(&mut w, &c);
    let gap = (w.robots()[1].pos - w.robots()[0].pos).norm();
    assert!(
        (gap - 2.0 * ROBOT_RADIUS).abs() < 1e-6,
        "stopped at contact: {gap}"
    );

    let r = cfg.arena_radius;
    let mut w = World::from_parts(&cfg, vec![robot(r - 0.2, 0.0, 0.0, Color::Red)], vec![]);
    let mut c = nulls(&w);
    c[0].speed = 0.25;
    step(&mut w, &c);
    let d = w.robots()[0].pos.norm();
    assert!(d <= r - ROBOT_RADIUS && d > r - ROBOT_RADIUS - 1e-6, "{d}");
}

#[test]
fn random_motion_never_overlaps_or_leaves_the_arena() {
    let cfg = Scenario {
        robots: Some(60),
        arena_radius: Some(5.0),
        steps: Some(10_000),
        schedule: Some("0:0.5".into()),
        ..Scenario::default()
    }
    .validate()
    .unwrap();
    let mut w = World::new(&cfg).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for _ in 0..400 {
        let mut c = nulls(&w);
        for cmd in c.iter_mut() {
            cmd.turn = rng.random_range(-3.0..3.0);
            cmd.speed = rng.random_range(-0.25..0.25);
        }
        step(&mut w, &c);
        let rs = w.robots();
        for (i, a) in rs.iter().enumerate() {
            assert!(a.pos.norm() <= cfg.arena_radius - ROBOT_RADIUS + 1e-9);
            for b in &rs[i + 1..] {
                assert!((a.pos - b.pos).norm() >= 2.0 * ROBOT_RADIUS - 1e-6);
            }
        }
    }
}

#[test]
fn colour_changes_are_counted() {
    let cfg = config();
    let mut w = World::from_parts(&cfg, vec![robot(0.0, 0.0, 0.0, Color::Red)], vec![]);
    let mut c = nulls(&w);
    c[0].color = Color::Green.to_wire();
    let ev = step(&mut w, &c);
    assert_eq!(w.robots()[0].changes_to, [0, 1]);
    assert!(matches!(
        ev[0],
        WorldEvent::ColorChange {
            from: Color::Red,
            to: Color::Green,
            ..
        }
    ));
    let c = nulls(&w);
    step(&mut w, &c);
    assert_eq!(
        w.robots()[0].changes_to,
        [0, 1],
        "keeping the colour is no change"
    );
}

#[test]
fn schedule_changes_bring_pucks_to_the_new_ratio_at_once() {
    let cfg = Scenario {
        steps: Some(30),
        schedule: Some("0:0.3,10:0.8,20:0.5".into()),
        ..Scenario::default()
    }
    .validate()
    .unwrap();
    let mut w = World::new(&cfg).unwrap();
    let red = |w: &World| w.pucks().iter().filter(|p| p.color == Color::Red).count();
    let mut changes = Vec::new();
    while !w.finished() {
        let c = nulls(&w);
        for e in step(&mut w, &c) {
            if let WorldEvent::ScheduleChange {
                tick, recolored, ..
            } = e
            {
                changes.push((tick, recolored, red(&w)));
            }
        }
        let expect = match w.tick() {
            0..=9 => 15,
            10..=19 => 40,
            _ => 25,
        };
        assert_eq!(red(&w), expect, "after tick {}", w.tick());
    }
    assert_eq!(changes, vec![(10, 25, 40), (20, 15, 25)]);
    assert_eq!(w.pucks().len(), 50);
    let s = w.stats();
    assert_eq!(s.red_shares.ticks(), &[10, 10, 10]);
}

#[test]
fn same_seed_same_digest_other_seed_other_digest() {
    let run = |seed: u64| {
        let cfg = Scenario {
            seed: Some(seed.into()),
            steps: Some(50),
            ..Scenario::default()
        }
        .validate()
        .unwrap();
        let mut w = World::new(&cfg).unwrap();
        while !w.finished() {
            let mut c = nulls(&w);
            for cmd in c.iter_mut() {
                cmd.speed = 0.25;
                cmd.turn = 0.1;
            }
            step(&mut w, &c);
        }
        w.digest_hex()
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2));
}
