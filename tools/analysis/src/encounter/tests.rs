//! Tests of the encounter replay: the camera geometry, the shots counted per phase and
//! colour, and the theory lines.

use super::*;
use swarmlab_protocol::{Behaviour, Tick};
use swarmlab_trace::messages::{PucksIn, RobotsIn};

fn puck(id: u32, color: Color, x: f32, y: f32) -> PuckJson {
    PuckJson { id, color, x, y }
}

fn robot(id: u32, color: Color, x: f32, y: f32, heading: f32, shots: u32) -> RobotJson {
    RobotJson {
        id,
        x,
        y,
        heading,
        odometry: 0.0,
        color,
        behaviour: Behaviour::Wander,
        online: true,
        blocked: false,
        foraged: [0, 0],
        changes_to: [0, 0],
        rejected: 0,
        missed: 0,
        shares: [0.0; 2],
        scores: [0.0; 2],
        thresholds: [0.5; 2],
        shots,
    }
}

#[test]
fn a_camera_facing_x_sees_the_puck_ahead_not_the_one_to_its_left() {
    let pucks = [
        puck(0, Color::Red, 3.0, 0.0),
        puck(1, Color::Green, 0.0, 3.0),
    ];
    assert_eq!(in_view(0.0, 0.0, 0.0, &pucks), [1, 0]);
    // Turned a quarter left it sees the green one only.
    let left = std::f64::consts::FRAC_PI_2;
    assert_eq!(in_view(0.0, 0.0, left, &pucks), [0, 1]);
    // At the edges: 30° off the heading is in view, 31° is not; 5 m is in range.
    let at = |deg: f64, d: f64| {
        let a = deg.to_radians();
        [puck(
            0,
            Color::Red,
            (d * a.cos()) as f32,
            (d * a.sin()) as f32,
        )]
    };
    assert_eq!(in_view(0.0, 0.0, 0.0, &at(29.9, 4.99)), [1, 0]);
    assert_eq!(in_view(0.0, 0.0, 0.0, &at(-29.9, 4.99)), [1, 0]);
    assert_eq!(in_view(0.0, 0.0, 0.0, &at(31.0, 2.0)), [0, 0]);
    assert_eq!(in_view(0.0, 0.0, 0.0, &at(0.0, 5.01)), [0, 0]);
    // Behind: across the ±π wrap.
    assert_eq!(in_view(0.0, 0.0, 3.1, &at(-179.0, 2.0)), [1, 0]);
}

#[test]
fn at_most_the_closest_twelve_count() {
    let mut pucks: Vec<PuckJson> = (0..12)
        .map(|i| puck(i, Color::Green, 1.0 + i as f32 * 0.1, 0.0))
        .collect();
    pucks.push(puck(99, Color::Red, 4.0, 0.0));
    assert_eq!(in_view(0.0, 0.0, 0.0, &pucks), [0, 12]);
    pucks.pop();
    pucks.push(puck(99, Color::Red, 0.5, 0.0));
    assert_eq!(in_view(0.0, 0.0, 0.0, &pucks), [1, 11]);
}

/// Two robots over three ticks: robot 0 (red, at the origin facing +x) shoots at ticks 0
/// and 2, robot 1 (green, facing +y) at tick 0 only; a red puck at (3, 0) and a green
/// one at (0, 3); at tick 2 the red puck has moved out of view.
fn tiny(model: Model) -> (Trace, Config) {
    let config = swarmlab_protocol::Scenario {
        model: Some(model.name().into()),
        robots: Some(2),
        pucks: Some(2),
        steps: Some(3),
        agents: Some(1),
        schedule: Some("0:0.5".into()),
        ..swarmlab_protocol::Scenario::default()
    }
    .validate()
    .unwrap();
    let up = std::f32::consts::FRAC_PI_2;
    // What a no-queue robot reports after each shot: the colour shares of its pucks.
    let state = |tick, shots: [u32; 2], shares: [[f32; 2]; 2]| RobotsIn {
        tick: Tick(tick),
        robots: vec![
            RobotJson {
                shares: shares[0],
                ..robot(0, Color::Red, 0.0, 0.0, 0.0, shots[0])
            },
            RobotJson {
                shares: shares[1],
                ..robot(1, Color::Green, 0.0, 0.0, up, shots[1])
            },
        ],
    };
    let trace = Trace {
        robots: vec![
            state(0, [0, 0], [[0.0; 2]; 2]),
            state(1, [1, 1], [[1.0, 0.0], [0.0, 1.0]]),
            state(2, [1, 1], [[1.0, 0.0], [0.0, 1.0]]),
            state(3, [2, 1], [[0.0, 0.0], [0.0, 1.0]]),
        ],
        pucks: vec![
            PucksIn {
                tick: Tick(0),
                pucks: vec![
                    puck(0, Color::Red, 3.0, 0.0),
                    puck(1, Color::Green, 0.0, 3.0),
                ],
            },
            PucksIn {
                tick: Tick(2),
                pucks: vec![
                    puck(2, Color::Red, -3.0, 0.0),
                    puck(1, Color::Green, 0.0, 3.0),
                ],
            },
        ],
        ..Trace::default()
    };
    (trace, config)
}

#[test]
fn shots_replayed_from_a_tiny_trace() {
    let (trace, config) = tiny(Model::History2);
    let series = Series {
        first_tick: 0,
        foraged: vec![[0, 0], [1, 0], [1, 1], [1, 3]],
        ..Series::default()
    };
    let e = measure(&trace, &config, &series);
    assert_eq!(e.phases.len(), 1);
    let p = &e.phases[0];
    // Robot 0: tick 0 sees the red puck, tick 2 nothing; robot 1 sees the green one.
    assert_eq!(p.red_robots.shots, 2);
    assert_eq!(p.red_robots.sees, [0.5, 0.0]);
    assert_eq!(p.red_robots.pucks_in_view, [0.5, 0.0]);
    assert_eq!(p.green_robots.shots, 1);
    assert_eq!(p.green_robots.sees, [0.0, 1.0]);
    assert_eq!(p.all.shots, 3);
    assert_eq!(p.all.sees, [1.0 / 3.0, 1.0 / 3.0]);
    assert_eq!(p.sees_own, [0.5, 1.0]);
    assert_eq!(p.red_robot_share, 0.5);
    assert_eq!(p.red_shot_share, 2.0 / 3.0);
    assert_eq!(p.foraged, [1, 3]);
    assert_eq!(p.foraged_red_share, Some(0.25));
    assert_eq!(p.paper, 0.5);
    // Equal rates of seeing either colour, half the robots red: one half.
    assert_eq!(p.encounter, 0.5);
    // Own colour: 0.5 / (0.5 + 1.0).
    assert!((p.own - 1.0 / 3.0).abs() < 1e-12);
    assert_eq!(p.pucks_on_floor, [1.0, 1.0]);
    assert!((p.poisson_lambda[0] - CAMERA_AREA / e.puck_area).abs() < 1e-12);
    assert_eq!(p.fitted_exponent, None, "p = ½ fits no exponent");
    assert_eq!(e.replay_check, None, "checked for no-queue traces only");
}

#[test]
fn a_no_queue_trace_checks_the_replay_against_the_reports() {
    let (mut trace, config) = tiny(Model::NoQueue);
    let series = Series::default();
    let e = measure(&trace, &config, &series);
    assert_eq!(
        e.replay_check,
        Some(ReplayCheck {
            shots: 3,
            matching: 3
        })
    );
    // A robot that reported something else than its shot shows.
    trace.robots[3].robots[0].shares = [0.5, 0.5];
    let e = measure(&trace, &config, &series);
    assert_eq!(e.replay_check.map(|c| c.matching), Some(2));
}

#[test]
fn the_theories_by_hand() {
    assert!((paper_theory(0.3) - 0.09 / 0.58).abs() < 1e-12);
    assert!((red_share_of_foraged(0.3, [0.3, 0.7]) - paper_theory(0.3)).abs() < 1e-12);
    assert!((red_share_of_foraged(0.5, [0.2, 0.6]) - 0.25).abs() < 1e-12);
    assert!((fitted_exponent(0.3, paper_theory(0.3)).unwrap() - 2.0).abs() < 1e-9);
    assert!((fitted_exponent(0.3, 0.3).unwrap() - 1.0).abs() < 1e-9);
    assert_eq!(fitted_exponent(0.5, 0.3), None);
}
