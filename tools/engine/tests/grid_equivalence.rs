//! The grid searches against the brute-force reference: on random states, on hand-made
//! edge cases (targets exactly at the camera's range and cone edge, distance ties, crowded
//! views, robots outside the arena) and over whole runs with the real controllers and with
//! random, partly invalid commands, every frame, every state and the digest must be
//! bit-identical.

use rand::{Rng, SeedableRng};
use std::f64::consts::PI;
use swarmlab_protocol::consts::{CAMERA_FOV, CAMERA_RANGE, ROBOT_RADIUS};
use swarmlab_protocol::{Color, Config, PuckId, RobotCommand, RobotFrame, Scenario};
use swarmlab_robot_agent::Controller;
use swarmlab_world_server::geometry::Vec2;
use swarmlab_world_server::{Puck, Robot, World, WorldEvent};

type Rng8 = rand_chacha::ChaCha8Rng;

/// Every field of a frame, floats as bits.
fn frame_bits(f: &RobotFrame) -> Vec<u64> {
    let mut v = vec![
        f.tick,
        f.odometry.to_bits(),
        f.robot as u64,
        f.color as u64,
        f.n_pucks as u64,
        f.n_robots as u64,
        f.blocked as u64,
    ];
    v.extend(f.ir.iter().map(|r| r.to_bits() as u64));
    for p in &f.pucks {
        v.extend([
            p.id as u64,
            p.distance.to_bits() as u64,
            p.bearing.to_bits() as u64,
            p.color as u64,
        ]);
    }
    for r in &f.robots {
        v.extend([
            r.id as u64,
            r.distance.to_bits() as u64,
            r.bearing.to_bits() as u64,
            r.color as u64,
        ]);
    }
    v
}

fn robot_bits(r: &Robot) -> Vec<u64> {
    vec![
        r.pos.x.to_bits(),
        r.pos.y.to_bits(),
        r.heading.to_bits(),
        r.color as u64,
        r.online as u64,
        r.odometry.to_bits(),
        r.blocked as u64,
        r.foraged[0] as u64,
        r.foraged[1] as u64,
        r.changes_to[0] as u64,
        r.changes_to[1] as u64,
        r.rejected as u64,
        r.missed as u64,
        r.behaviour as u64,
    ]
}

fn puck_bits(p: &Puck) -> [u64; 4] {
    [
        p.id as u64,
        p.pos.x.to_bits(),
        p.pos.y.to_bits(),
        p.color as u64,
    ]
}

/// Senses every robot both ways and requires identical frames (and `blocked` flags).
fn assert_same_frames(w: &mut World, what: &str) -> Vec<RobotFrame> {
    assert!(
        w.uses_grid(),
        "{what}: the world under test must use the grid"
    );
    let mut frames = Vec::with_capacity(w.robots().len());
    for i in 0..w.robots().len() as u32 {
        let mut fast = RobotFrame::default();
        let mut slow = RobotFrame::default();
        w.sense_brute(i, &mut slow);
        let blocked_slow = w.robots()[i as usize].blocked;
        w.sense(i, &mut fast);
        assert_eq!(
            frame_bits(&fast),
            frame_bits(&slow),
            "{what}: robot {i}: grid frame {fast:?}\nbrute frame {slow:?}"
        );
        assert_eq!(w.robots()[i as usize].blocked, blocked_slow);
        frames.push(fast);
    }
    frames
}

fn config(robots: usize, radius: f64) -> Config {
    Scenario {
        robots: Some(robots as i64),
        arena_radius: Some(radius),
        ..Scenario::default()
    }
    .validate()
    .unwrap()
}

fn random_state(rng: &mut Rng8, robots: usize, pucks: usize, radius: f64) -> World {
    let r = (0..robots)
        .map(|_| {
            let p = Vec2::new(
                rng.random_range(-radius..radius),
                rng.random_range(-radius..radius),
            );
            let c = if rng.random_bool(0.5) {
                Color::Red
            } else {
                Color::Green
            };
            Robot::at(p, rng.random_range(-PI..PI), c)
        })
        .collect();
    let p = (0..pucks)
        .map(|k| Puck {
            id: 1000 + 3 * k as u32,
            pos: Vec2::new(
                rng.random_range(-radius..radius),
                rng.random_range(-radius..radius),
            ),
            color: if rng.random_bool(0.3) {
                Color::Red
            } else {
                Color::Green
            },
        })
        .collect();
    World::from_parts(&config(robots, radius.max(5.0)), r, p)
}

#[test]
fn grid_frames_equal_brute_force_frames_on_random_states() {
    let mut rng = Rng8::seed_from_u64(11);
    for (robots, pucks, radius) in [
        (20, 50, 10.01),
        (200, 500, 31.65),
        (300, 40, 8.0),   // crowded: more than 8 robots in view
        (50, 1500, 12.0), // more than 12 pucks in view
        (5, 3, 2.0),      // smaller than one cell
    ] {
        for _ in 0..3 {
            let mut w = random_state(&mut rng, robots, pucks, radius);
            assert_same_frames(
                &mut w,
                &format!("{robots} robots, {pucks} pucks, r {radius}"),
            );
        }
    }
}

#[test]
fn targets_on_the_edges_of_range_and_cone_are_seen_alike() {
    let half = CAMERA_FOV / 2.0;
    let mut robots = vec![Robot::at(Vec2::new(0.3, -0.2), 0.0, Color::Red)];
    let mut pucks = Vec::new();
    let mut id = 0u32;
    let mut add = |pucks: &mut Vec<Puck>, p: Vec2| {
        pucks.push(Puck {
            id,
            pos: p,
            color: Color::Green,
        });
        id += 1;
    };
    let o = robots[0].pos;
    for a in [-half, half, 0.0, half + 1e-12, -half - 1e-12, half - 1e-12] {
        for d in [
            CAMERA_RANGE,
            CAMERA_RANGE - 1e-12,
            CAMERA_RANGE + 1e-12,
            2.5,
        ] {
            add(&mut pucks, o + Vec2::new(d * a.cos(), d * a.sin()));
        }
    }
    // Ties: the same distance on both sides of the heading (mirror images).
    for d in [1.0, 2.0, 3.0] {
        add(
            &mut pucks,
            o + Vec2::new(d * 0.3f64.cos(), d * 0.3f64.sin()),
        );
        add(
            &mut pucks,
            o + Vec2::new(d * 0.3f64.cos(), -d * 0.3f64.sin()),
        );
    }
    // Robots at the camera's edge, at IR reach, and at the grid's cell borders.
    for (x, y) in [
        (CAMERA_RANGE, 0.0),
        (1.3, 0.0),
        (0.0, 1.3),
        (0.0, -1.3),
        (-1.3, 0.0),
        (2.0, 2.0 * half.tan()),
        (2.5 - 0.3, 0.2),
        (2.5 - 0.3, -0.2),
    ] {
        robots.push(Robot::at(o + Vec2::new(x, y), PI / 2.0, Color::Green));
    }
    // A robot outside the arena, beyond the grid.
    robots.push(Robot::at(Vec2::new(30.0, 0.0), PI, Color::Red));
    let mut w = World::from_parts(&config(robots.len(), 10.01), robots, pucks);
    let frames = assert_same_frames(&mut w, "edges");
    assert!(frames[0].n_pucks >= 10, "the edge cases are in view");
    for heading in [0.0, half, PI / 2.0, PI, -PI / 2.0, 1.0, -2.5] {
        let mut moved: Vec<Robot> = w.robots().to_vec();
        moved[0].heading = heading;
        let mut w2 = World::from_parts(w.config(), moved, w.pucks().to_vec());
        assert_same_frames(&mut w2, &format!("edges, heading {heading}"));
    }
}

/// Two worlds from one state, one searching through the grid and one scanning; both get
/// the same commands each tick (from `command`), and must stay identical.
fn lockstep(
    mut fast: World,
    ticks: u64,
    mut command: impl FnMut(&World, &[RobotFrame], &mut [RobotCommand]),
) -> (World, u64) {
    let mut slow = World::from_parts(fast.config(), fast.robots().to_vec(), fast.pucks().to_vec());
    fast = World::from_parts(fast.config(), fast.robots().to_vec(), fast.pucks().to_vec());
    slow.set_brute_force(true);
    assert!(!slow.uses_grid());
    let n = fast.robots().len();
    let mut commands = vec![RobotCommand::default(); n];
    let mut grasps = 0u64;
    for t in 0..ticks {
        let frames = assert_same_frames(&mut fast, &format!("tick {t}"));
        for i in 0..n as u32 {
            let mut f = RobotFrame::default();
            slow.sense(i, &mut f);
            assert_eq!(frame_bits(&f), frame_bits(&frames[i as usize]));
        }
        command(&fast, &frames, &mut commands);
        let (mut ev_fast, mut ev_slow) = (Vec::new(), Vec::new());
        fast.step(&commands, &mut ev_fast);
        slow.step(&commands, &mut ev_slow);
        assert_eq!(ev_fast, ev_slow, "tick {t}: events differ");
        grasps += ev_fast
            .iter()
            .filter(|e| matches!(e, WorldEvent::Grasp { .. }))
            .count() as u64;
        for (a, b) in fast.robots().iter().zip(slow.robots()) {
            assert_eq!(robot_bits(a), robot_bits(b), "tick {t}");
        }
        for (a, b) in fast.pucks().iter().zip(slow.pucks()) {
            assert_eq!(puck_bits(a), puck_bits(b), "tick {t}");
        }
        assert_eq!(fast.stats(), slow.stats());
    }
    assert_eq!(fast.digest_hex(), slow.digest_hex());
    (fast, grasps)
}

fn with_controllers(cfg: &Config) -> impl FnMut(&World, &[RobotFrame], &mut [RobotCommand]) {
    let mut ctl: Vec<Controller> = (0..cfg.robots)
        .map(|id| Controller::of_config(cfg, id))
        .collect();
    move |_, frames, out| {
        for ((c, f), o) in ctl.iter_mut().zip(frames).zip(out.iter_mut()) {
            c.decide_into(f, o);
        }
    }
}

#[test]
fn whole_runs_with_the_controllers_stay_identical() {
    for (robots, pucks, radius, ticks, schedule) in [
        (20, 50, 10.01, 700, "0:0.3,200:0.8,450:0.5"),
        // crowded: mostly avoiding, many contacts
        (100, 60, 5.0, 300, "0:0.5,100:0.1,200:0.9"),
        (400, 1000, 44.8, 150, "0:0.3,75:0.8"),
    ] {
        for model in ["ratio", "history2"] {
            let cfg = Scenario {
                robots: Some(robots),
                pucks: Some(pucks),
                arena_radius: Some(radius),
                steps: Some(ticks),
                schedule: Some(schedule.into()),
                model: Some(model.into()),
                seed: Some((robots as u64).into()),
                ..Scenario::default()
            }
            .validate()
            .unwrap();
            let (w, grasps) = lockstep(
                World::new(&cfg).unwrap(),
                ticks as u64,
                with_controllers(&cfg),
            );
            assert!(
                grasps > 0 || robots == 100,
                "{robots} robots, {model}: the run grasped pucks"
            );
            assert_eq!(w.tick(), ticks as u64);
        }
    }
}

#[test]
fn random_and_invalid_commands_stay_identical() {
    let cfg = Scenario {
        robots: Some(80),
        pucks: Some(400),
        arena_radius: Some(8.0),
        steps: Some(400),
        schedule: Some("0:0.5,100:0.2,250:0.7".into()),
        ..Scenario::default()
    }
    .validate()
    .unwrap();
    let mut rng = Rng8::seed_from_u64(5);
    let (w, grasps) = lockstep(World::new(&cfg).unwrap(), 400, |w, frames, out| {
        for (i, (f, o)) in frames.iter().zip(out.iter_mut()).enumerate() {
            let mut c = RobotCommand::null(w.tick(), i as u32, w.robots()[i].color.to_wire());
            c.speed = rng.random_range(-0.25f32..=0.25);
            c.turn = rng.random_range(-3.0f32..3.0);
            c.grasp = match rng.random_range(0..6) {
                // the closest puck in view, whatever its colour or distance
                0..=2 => f.pucks().first().map_or(PuckId::NONE, |p| p.id),
                // some puck anywhere, likely far
                3 => w.pucks()[rng.random_range(0..w.pucks().len())].id,
                // an id that never existed
                4 => 1_000_000 + rng.random_range(0..10),
                _ => PuckId::NONE,
            };
            if rng.random_bool(0.1) {
                c.color = 1 - c.color;
            }
            if rng.random_bool(0.02) {
                c.speed = 0.3; // out of range: rejected
            }
            *o = c;
        }
    });
    assert!(grasps > 0);
    let rejected: u64 = w.stats().rejections.iter().sum();
    assert!(
        rejected > 100,
        "the commands were partly invalid: {rejected}"
    );
}

#[test]
fn duplicate_puck_ids_fall_back_to_scanning() {
    let robots = vec![Robot::at(Vec2::new(0.0, 0.0), 0.0, Color::Red)];
    let p = |x: f64| Puck {
        id: 7,
        pos: Vec2::new(x, 0.0),
        color: Color::Red,
    };
    let w = World::from_parts(&config(1, 10.01), robots, vec![p(1.0), p(2.0)]);
    assert!(!w.uses_grid());
}

#[test]
fn robots_never_overlap_through_the_grid() {
    // Robots pushed together at full speed; the grid's collision search must see every
    // neighbour that moved earlier in the same step.
    let cfg = config(150, 5.0);
    let mut w = World::new(&cfg).unwrap();
    let mut rng = Rng8::seed_from_u64(3);
    let mut f = RobotFrame::default();
    for _ in 0..300 {
        let cmds: Vec<RobotCommand> = (0..150)
            .map(|i| {
                w.sense(i, &mut f);
                let r = &w.robots()[i as usize];
                let mut c = RobotCommand::null(w.tick(), i, r.color.to_wire());
                c.speed = 0.25;
                // head for the centre, with noise
                let to_centre = (-r.pos.y).atan2(-r.pos.x) - r.heading;
                c.turn = (swarmlab_world_server::geometry::wrap_angle(to_centre)
                    + rng.random_range(-0.5..0.5)) as f32;
                c
            })
            .collect();
        w.step(&cmds, &mut swarmlab_world_server::NoEvents);
        let rs = w.robots();
        for (i, a) in rs.iter().enumerate() {
            for b in &rs[i + 1..] {
                assert!((a.pos - b.pos).norm() >= 2.0 * ROBOT_RADIUS - 1e-6);
            }
        }
    }
}

#[test]
fn a_robot_that_moved_earlier_in_the_step_still_blocks_across_a_cell_border() {
    // Robot 0 moves first, 0.25 m towards robot 1; robot 1 then moves towards it and must
    // stop at contact with where robot 0 is now, although the grid files robot 0 where it
    // started, maybe in a cell beyond robot 1's reach. Shifting the pair over a whole cell
    // puts that start across a cell border for some shifts, whatever the grid's layout.
    for k in 0..60 {
        let x = -1.0 + 0.05 * k as f64;
        let robots = vec![
            Robot::at(Vec2::new(x + 0.71, 0.0), PI, Color::Red),
            Robot::at(Vec2::new(x, 0.0), 0.0, Color::Red),
        ];
        let mut w = World::from_parts(&config(2, 10.01), robots, vec![]);
        let mut slow = World::from_parts(w.config(), w.robots().to_vec(), vec![]);
        slow.set_brute_force(true);
        let cmds: Vec<RobotCommand> = (0..2)
            .map(|i| {
                let mut c = RobotCommand::null(0, i, Color::Red.to_wire());
                c.speed = 0.25;
                c
            })
            .collect();
        w.step(&cmds, &mut swarmlab_world_server::NoEvents);
        slow.step(&cmds, &mut swarmlab_world_server::NoEvents);
        let gap = (w.robots()[0].pos - w.robots()[1].pos).norm();
        assert!(
            gap >= 2.0 * ROBOT_RADIUS - 1e-6,
            "shift {x}: overlap, {gap}"
        );
        assert_eq!(w.robots()[1].pos, slow.robots()[1].pos, "shift {x}");
    }
}

#[test]
fn frames_sensed_in_grid_order_equal_frames_sensed_one_by_one() {
    let mut rng = Rng8::seed_from_u64(21);
    let mut w = random_state(&mut rng, 300, 700, 25.0);
    let one_by_one = assert_same_frames(&mut w, "one by one");
    let mut all = vec![RobotFrame::default(); 300];
    w.sense_all(&mut all);
    for (a, b) in all.iter().zip(&one_by_one) {
        assert_eq!(frame_bits(a), frame_bits(b));
    }
    let mut block = vec![RobotFrame::default(); 75];
    w.sense_range(150..225, &mut block);
    for (a, b) in block.iter().zip(&one_by_one[150..225]) {
        assert_eq!(frame_bits(a), frame_bits(b));
    }
}
