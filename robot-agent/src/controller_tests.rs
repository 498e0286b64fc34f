//! The controller against hand-worked frames: behaviours, colour decisions, the state it
//! exports every tick and resumes from.

use super::*;

mod resume_tests {
    use super::*;
    use swarmlab_protocol::PuckSighting;

    /// A varied frame sequence: pucks of both colours at changing distances, a robot in
    /// view and obstacles now and then, odometry growing so shots happen.
    fn frames(n: u64) -> Vec<RobotFrame> {
        (0..n)
            .map(|t| {
                let mut f = RobotFrame {
                    tick: t,
                    robot: 3,
                    odometry: t as f64 * 0.3,
                    ir: [f32::INFINITY; 8],
                    color: 2, // not a colour: the controller keeps its own
                    ..Default::default()
                };
                let k = (t * 7 % 5) as usize;
                for i in 0..k {
                    f.pucks[i] = PuckSighting {
                        id: (t * 10 + i as u64) as u32,
                        distance: 0.6 + i as f32 + (t % 3) as f32,
                        bearing: 0.1 * i as f32 - 0.2,
                        color: (t + i as u64).is_multiple_of(3) as u8,
                        pad: [0; 3],
                    };
                }
                f.n_pucks = k as u8;
                // Now and then another robot in view, of either colour.
                if t % 4 == 0 {
                    f.robots[0] = swarmlab_protocol::RobotSighting {
                        id: 9,
                        distance: 2.0,
                        bearing: 0.3,
                        color: (t % 8 == 0) as u8,
                        pad: [0; 3],
                    };
                    f.n_robots = 1;
                }
                if t % 11 == 0 {
                    f.ir[2] = 0.4;
                }
                f
            })
            .collect()
    }

    /// The default readings and one with every key off its default.
    fn readings() -> [Readings; 2] {
        use swarmlab_protocol::readings::{QueueFill, RatioOwn, RatioRule, ShotPush};
        [
            Readings::default(),
            Readings {
                ratio_own: RatioOwn::Queue,
                ratio_rule: RatioRule::Probabilistic,
                shot_push: ShotPush::Closest,
                queue_fill: QueueFill::Held,
                thresholds: Thresholds::Equal,
            },
        ]
    }

    #[test]
    fn a_resumed_controller_continues_exactly() {
        for r in readings() {
            for &model in Model::ALL {
                let fs = frames(300);
                let new = || Controller::with_readings(3, 42, model, 20, &r, Color::Green);
                let mut whole = new();
                let reference: Vec<RobotCommand> = fs.iter().map(|f| whole.decide(f)).collect();
                let mut first = new();
                let mut cmds: Vec<RobotCommand> =
                    fs[..137].iter().map(|f| first.decide(f)).collect();
                let state = cmds.last().unwrap().state;
                assert_eq!(state.valid, 1, "{model}");
                let mut resumed = Controller::resume(3, 42, model, 20, &r, &state).unwrap();
                cmds.extend(fs[137..].iter().map(|f| resumed.decide(f)));
                assert_eq!(cmds, reference, "{model} {r:?}: the resumed run diverges");
            }
        }
    }

    #[test]
    fn every_reading_changes_what_it_should_and_nothing_else() {
        // Off-default readings against the defaults, key by key, on the same frames: a
        // model's commands change only through a key that matters to it.
        use swarmlab_protocol::readings::KEYS;
        let fs = frames(300);
        let off = readings()[1];
        for &model in Model::ALL {
            let run = |r: &Readings| {
                let mut c = Controller::with_readings(3, 42, model, 20, r, Color::Green);
                fs.iter().map(|f| c.decide(f)).collect::<Vec<_>>()
            };
            let reference = run(&Readings::default());
            for key in KEYS {
                let mut r = Readings::default();
                r.set(key, off.get(key).unwrap()).unwrap();
                let same = run(&r) == reference;
                assert_eq!(
                    same,
                    !Readings::matters(key, model),
                    "{model} under {key}={}",
                    off.get(key).unwrap()
                );
            }
        }
    }

    #[test]
    fn the_state_sent_every_tick_is_a_full_export() {
        // The model's part is exported at shots only; every tick's state must still equal
        // an export of the whole controller made from scratch.
        for &model in Model::ALL {
            let mut c = Controller::new(3, 42, model, 20, Color::Green);
            let mut shots = 0;
            for f in frames(300) {
                let cmd = c.decide(&f);
                shots += cmd.shot as u32;
                let mut full = ControllerState::default();
                let valid = c.model.export(&mut full);
                let pos = c.rng.get_word_pos();
                full.rng_word_pos = [pos as u64, (pos >> 64) as u64];
                full.thresholds = c.thresholds;
                full.next_shot_at = c.next_shot_at;
                full.shots = c.shots;
                full.color = c.color.to_wire();
                full.valid = valid as u8;
                assert_eq!(cmd.state, full, "{model}, tick {}", f.tick);
            }
            assert!(shots > 20, "{model}: the script takes shots");
        }
    }

    #[test]
    fn long_queues_are_not_resumable() {
        let mut c = Controller::new(0, 1, Model::History2, 100, Color::Red);
        let cmd = c.decide(&RobotFrame {
            ir: [f32::INFINITY; 8],
            ..Default::default()
        });
        assert_eq!(cmd.state.valid, 0);
        assert!(
            Controller::resume(0, 1, Model::History2, 100, &Readings::default(), &cmd.state)
                .is_none()
        );
    }
}

mod tests {
    use super::*;
    use crate::avoidance::AVOID_NOISE_SD;
    use crate::wander::WANDER_TURN_SD;
    use rand_distr::StandardNormal;
    use std::f64::consts::FRAC_PI_4;
    use swarmlab_protocol::{PuckSighting, RobotSighting};

    const R: Color = Color::Red;
    const G: Color = Color::Green;

    fn frame(color: Color) -> RobotFrame {
        RobotFrame {
            ir: [f32::INFINITY; 8],
            color: color.to_wire(),
            ..Default::default()
        }
    }

    /// Adds a puck sighting; call closest first.
    fn with_puck(mut f: RobotFrame, id: u32, distance: f32, bearing: f32, c: Color) -> RobotFrame {
        f.pucks[f.n_pucks as usize] = PuckSighting {
            id,
            distance,
            bearing,
            color: c.to_wire(),
            pad: [0; 3],
        };
        f.n_pucks += 1;
        f
    }

    fn with_robot(mut f: RobotFrame, c: Color) -> RobotFrame {
        let i = f.n_robots as usize;
        f.robots[i] = RobotSighting {
            id: 50 + i as u32,
            distance: 1.0 + i as f32,
            bearing: 0.0,
            color: c.to_wire(),
            pad: [0; 3],
        };
        f.n_robots += 1;
        f
    }

    fn with_ir(mut f: RobotFrame, sensors: &[usize]) -> RobotFrame {
        for &k in sensors {
            f.ir[k] = 0.4;
        }
        f
    }

    /// A controller and a copy of its stream, advanced past the threshold draw.
    fn with_replay(robot: u32, seed: u64, model: Model, initial: Color) -> (Controller, SimRng) {
        let c = Controller::new(robot, seed, model, 20, initial);
        let mut replay = robot_stream(seed, robot);
        let _: u32 = replay.random();
        (c, replay)
    }

    #[test]
    fn thresholds_are_open_unit_and_sum_to_one() {
        for robot in 0..200 {
            let c = Controller::new(robot, 7, Model::History2, 20, R);
            let [r, g] = c.thresholds();
            assert!(r > 0.0 && r < 1.0 && g > 0.0 && g < 1.0, "{r} {g}");
            assert!((r + g - 1.0).abs() < 1e-15);
        }
        // Hand-computed from the stream: θ_red = (u + 0.5) / 2^32.
        let u: u32 = robot_stream(7, 3).random();
        let c = Controller::new(3, 7, Model::Ratio, 20, R);
        assert_eq!(c.thresholds()[0], (u as f64 + 0.5) / 4_294_967_296.0);
    }

    #[test]
    fn equal_thresholds_are_one_half_and_keep_the_stream() {
        let equal = Readings {
            thresholds: Thresholds::Equal,
            ..Readings::default()
        };
        let c = Controller::with_readings(3, 7, Model::History1, 20, &equal, R);
        assert_eq!(c.thresholds(), [0.5, 0.5]);
        let u = Controller::new(3, 7, Model::History1, 20, R);
        assert_eq!(
            c.rng.get_word_pos(),
            u.rng.get_word_pos(),
            "the draw is taken"
        );
    }

    #[test]
    fn thresholds_depend_on_seed_and_robot_not_model() {
        let t = |robot, seed, model| Controller::new(robot, seed, model, 20, R).thresholds();
        for &m in Model::ALL {
            assert_eq!(t(4, 1, m), t(4, 1, Model::History1));
        }
        assert_ne!(t(4, 1, Model::History1), t(5, 1, Model::History1));
        assert_ne!(t(4, 1, Model::History1), t(4, 2, Model::History1));
    }

    fn script() -> Vec<RobotFrame> {
        let mut frames = Vec::new();
        for tick in 0..40u64 {
            let mut f = frame(if tick < 20 { G } else { R });
            f.tick = tick;
            f.robot = 2;
            f.odometry = tick as f64 * 0.3;
            if tick % 7 == 3 {
                f = with_ir(f, &[1]);
            }
            if tick % 5 == 0 {
                f = with_ir(f, &[6]);
            }
            if tick % 3 == 0 {
                f = with_puck(f, tick as u32, 0.4 + 0.1 * (tick % 9) as f32, 0.2, R);
                f = with_puck(f, 1000 + tick as u32, 2.0, -0.3, G);
                f = with_robot(f, G);
            }
            frames.push(f);
        }
        frames
    }

    /// Every field of a command, floats as bits.
    type Bits = (u64, u32, u32, u32, u32, u8, u8, u8, [u32; 6], u32);

    fn bits(c: &RobotCommand) -> Bits {
        let r = c.report;
        (
            c.tick,
            c.robot,
            c.grasp,
            c.turn.to_bits(),
            c.speed.to_bits(),
            c.color,
            c.behaviour,
            c.shot,
            [
                r.shares[0].to_bits(),
                r.shares[1].to_bits(),
                r.scores[0].to_bits(),
                r.scores[1].to_bits(),
                r.thresholds[0].to_bits(),
                r.thresholds[1].to_bits(),
            ],
            r.shots,
        )
    }

    fn run(robot: u32, seed: u64, model: Model) -> Vec<Bits> {
        let mut c = Controller::new(robot, seed, model, 4, G);
        script().iter().map(|f| bits(&c.decide(f))).collect()
    }

    #[test]
    fn same_seed_same_commands() {
        for &m in Model::ALL {
            let a = run(2, 9, m);
            assert_eq!(a, run(2, 9, m), "{m}");
            // The script exercises every behaviour.
            for b in [
                Behaviour::Avoid,
                Behaviour::Grasp,
                Behaviour::Approach,
                Behaviour::Wander,
            ] {
                assert!(a.iter().any(|x| x.6 == b as u8), "{m} never {}", b.name());
            }
        }
    }

    #[test]
    fn different_robot_different_stream() {
        assert_ne!(run(2, 9, Model::History2), run(3, 9, Model::History2));
        assert_ne!(run(2, 9, Model::History2), run(2, 10, Model::History2));
    }

    #[test]
    fn decide_into_writes_every_field() {
        let mut c = Controller::new(1, 1, Model::History1, 4, R);
        let mut twin = c.clone();
        let mut f = frame(R);
        f.tick = 42;
        f.robot = 1;
        let mut out = RobotCommand {
            tick: 9,
            robot: 9,
            grasp: 9,
            turn: 9.0,
            speed: 9.0,
            color: 9,
            behaviour: 9,
            shot: 9,
            pad: 9,
            report: ModelReport {
                shares: [9.0; 2],
                scores: [9.0; 2],
                thresholds: [9.0; 2],
                shots: 9,
            },
            state: ControllerState {
                shots: 9,
                valid: 9,
                ..ControllerState::default()
            },
        };
        c.decide_into(&f, &mut out);
        assert_eq!((out.tick, out.robot, out.grasp), (42, 1, PuckId::NONE));
        assert_eq!((out.color, out.behaviour, out.shot, out.pad), (0, 3, 1, 0));
        assert_eq!(out.speed, 0.25);
        assert!(out.turn.abs() < 1.5);
        assert_eq!(out.report.shares, [0.0, 0.0]);
        assert_eq!(out.report.scores, [0.0, 0.0]);
        assert_eq!(out.report.thresholds, c.thresholds().map(|x| x as f32));
        assert_eq!(out.report.shots, 1);
        // `decide` is `decide_into` on a fresh command.
        assert_eq!(twin.decide(&f), out);
    }

    #[test]
    fn world_colour_is_authoritative_unless_invalid() {
        let mut c = Controller::new(0, 1, Model::History1, 4, R);
        let out = c.decide(&frame(G));
        assert_eq!((out.color, c.color()), (1, G));
        let mut f = frame(R);
        f.color = 200;
        f.odometry = 0.5; // no shot
        let out = c.decide(&f);
        assert_eq!((out.color, c.color()), (1, G));
    }

    #[test]
    fn shots_at_odometry_zero_then_every_two_metres() {
        let mut c = Controller::new(0, 1, Model::History1, 4, R);
        let expect = [
            (0.0, 1, 1),
            (1.0, 0, 1),
            (1.999, 0, 1),
            (2.0, 1, 2),
            (3.9, 0, 2),
            (4.5, 1, 3),
            (6.4, 0, 3),
            (6.5, 1, 4),
        ];
        for (odometry, shot, shots) in expect {
            let mut f = frame(R);
            f.odometry = odometry;
            let out = c.decide(&f);
            assert_eq!(out.shot, shot, "at {odometry}");
            assert_eq!((out.report.shots, c.report().shots), (shots, shots));
        }
        assert_eq!(
            Controller::new(0, 1, Model::History1, 4, R).report().shots,
            0
        );
    }

    #[test]
    fn shot_feeds_the_model_and_switches_colour() {
        // θ = [θ_red, θ_green]; a queue of N = 4 holding only green flips a red robot.
        let mut c = Controller::new(0, 1, Model::History1, 4, R);
        let mut f = frame(R);
        for id in 0..4 {
            f = with_puck(f, id, 1.0 + id as f32, 0.0, G);
        }
        let out = c.decide(&f);
        assert_eq!((out.color, c.color()), (G.to_wire(), G));
        assert_eq!(out.report.shares, [0.0, 1.0]);
        assert_eq!(out.report.scores, [0.0, (1.0 / c.thresholds()[1]) as f32]);
        // The same pucks without a shot (odometry short of 2 m) leave the colour alone.
        let mut c = Controller::new(0, 1, Model::History1, 4, R);
        let mut quiet = frame(R);
        quiet.odometry = 0.0;
        c.decide(&quiet);
        let mut f2 = f;
        f2.odometry = 1.0;
        assert_eq!(c.decide(&f2).color, R.to_wire());
    }

    #[test]
    fn avoidance_turns_away_on_the_spot() {
        let four_sd = 4.0 * AVOID_NOISE_SD;
        for robot in 0..50 {
            for (sensors, base) in [
                (&[5usize][..], -FRAC_PI_4),
                (&[7][..], -FRAC_PI_4),
                (&[2][..], FRAC_PI_4),
                (&[0, 3][..], FRAC_PI_4),
            ] {
                let mut c = Controller::new(robot, 3, Model::History1, 4, R);
                let out = c.decide(&with_ir(frame(R), sensors));
                assert_eq!(out.behaviour, Behaviour::Avoid as u8);
                assert_eq!((out.speed, out.grasp), (0.0, PuckId::NONE));
                assert!(out.turn.signum() as f64 == base.signum());
                assert!((out.turn as f64 - base).abs() < four_sd, "{}", out.turn);
            }
            let mut c = Controller::new(robot, 3, Model::History1, 4, R);
            let out = c.decide(&with_ir(frame(R), &[3, 4]));
            assert_eq!((out.behaviour, out.speed), (Behaviour::Avoid as u8, 0.0));
            let t = out.turn as f64;
            assert!((-PI..=PI).contains(&t));
            assert!(t.abs() > PI - four_sd, "{t}");
        }
    }

    #[test]
    fn avoidance_turn_is_the_replayed_draw() {
        let (mut c, mut replay) = with_replay(6, 21, Model::History2, G);
        let out = c.decide(&with_ir(frame(G), &[4]));
        let z: f64 = replay.sample(StandardNormal);
        assert_eq!(out.turn, (-FRAC_PI_4 + AVOID_NOISE_SD * z) as f32);
        // Turning round: π + noise, wrapped into [−π, π].
        let (mut c, mut replay) = with_replay(6, 21, Model::History2, G);
        let out = c.decide(&with_ir(frame(G), &[0, 7]));
        let z: f64 = replay.sample(StandardNormal);
        let expected = if z > 0.0 {
            PI + AVOID_NOISE_SD * z - TAU
        } else {
            PI + AVOID_NOISE_SD * z
        };
        assert!((out.turn as f64 - expected).abs() < 1e-6);
    }

    #[test]
    fn grasps_under_half_a_metre_but_not_while_avoiding() {
        let f = with_puck(frame(R), 17, 0.45, 0.3, R);
        let mut c = Controller::new(0, 1, Model::History1, 4, R);
        let out = c.decide(&f);
        assert_eq!(out.behaviour, Behaviour::Grasp as u8);
        assert_eq!((out.grasp, out.turn, out.speed), (17, 0.0, 0.0));
        let mut c = Controller::new(0, 1, Model::History1, 4, R);
        let out = c.decide(&with_ir(f, &[6]));
        assert_eq!(out.behaviour, Behaviour::Avoid as u8);
        assert_eq!(out.grasp, PuckId::NONE);
        // A puck of the other colour within reach is not grasped.
        let mut c = Controller::new(0, 1, Model::History1, 4, G);
        c.next_shot_at = 2.0; // no shot this tick, so no colour change
        let mut g = f;
        g.color = G.to_wire();
        assert_ne!(c.decide(&g).behaviour, Behaviour::Grasp as u8);
    }

    #[test]
    fn grasp_uses_the_colour_decided_this_tick() {
        // N = 1: a green robot whose shot sees one red puck at 0.3 m turns red and grasps it.
        let mut c = Controller::new(0, 1, Model::History1, 1, G);
        let out = c.decide(&with_puck(frame(G), 5, 0.3, 0.0, R));
        assert_eq!(out.color, R.to_wire());
        assert_eq!((out.behaviour, out.grasp), (Behaviour::Grasp as u8, 5));
    }

    #[test]
    fn approaches_the_closest_puck_of_its_colour() {
        let mut f = frame(R);
        f.odometry = 0.5; // no shot
        let f = with_puck(f, 1, 0.3, 1.0, G);
        let f = with_puck(f, 2, 1.5, -0.4, R);
        let f = with_puck(f, 3, 2.5, 0.6, R);
        let mut c = Controller::new(0, 1, Model::History1, 4, R);
        c.next_shot_at = 2.0;
        let out = c.decide(&f);
        assert_eq!(out.behaviour, Behaviour::Approach as u8);
        assert_eq!(out.turn, -0.4);
        // clamp(1.5 − 0.25, 0, 0.25) = 0.25.
        assert_eq!((out.speed, out.grasp), (0.25, PuckId::NONE));
    }

    #[test]
    fn wanders_at_full_speed_with_the_replayed_turn() {
        let (mut c, mut replay) = with_replay(8, 5, Model::History1, R);
        // No shot this tick, so the green puck cannot turn the robot green; with only a puck of
        // the other colour in view the robot wanders.
        c.next_shot_at = 2.0;
        let out = c.decide(&with_puck(frame(R), 1, 1.0, 0.2, G));
        let z: f64 = replay.sample(StandardNormal);
        assert_eq!(out.behaviour, Behaviour::Wander as u8);
        assert_eq!(out.speed, 0.25);
        assert_eq!(out.turn, (WANDER_TURN_SD * z) as f32);
        assert_eq!(out.grasp, PuckId::NONE);
    }

    #[test]
    fn ratio_switch_frequency_over_fresh_controllers() {
        // Under the probabilistic rule with the own colour pushed: p_red = 3/4 (R G R R),
        // r_red = 1/4 (R G G seen + own G): switch with probability 1/2.
        use swarmlab_protocol::readings::{RatioOwn, RatioRule};
        let reading = Readings {
            ratio_own: RatioOwn::Queue,
            ratio_rule: RatioRule::Probabilistic,
            ..Readings::default()
        };
        let mut f = frame(G);
        for (i, c) in [R, G, R, R].into_iter().enumerate() {
            f = with_puck(f, i as u32, 1.0 + i as f32, 0.0, c);
        }
        let f = with_robot(with_robot(with_robot(f, R), G), G);
        let trials = 4000;
        let switched = (0..trials)
            .filter(|&robot| {
                let mut c = Controller::with_readings(robot, 77, Model::Ratio, 20, &reading, G);
                let out = c.decide(&f);
                assert_eq!(out.report.scores, [0.5, -0.5]);
                assert_eq!(out.report.shares, [0.75, 0.25]);
                out.color == R.to_wire()
            })
            .count();
        let freq = switched as f64 / trials as f64;
        assert!((0.45..=0.55).contains(&freq), "switch frequency {freq}");
    }

    #[test]
    fn angles_wrap_into_the_half_open_circle() {
        assert_eq!(wrap_angle(0.5), 0.5);
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_angle(-PI - 0.1) - (PI - 0.1)).abs() < 1e-12);
        assert!((wrap_angle(5.0 * TAU + 1.0) - 1.0).abs() < 1e-9);
        assert_eq!(wrap_angle(f64::NAN), 0.0);
        assert!((TURN_LIMIT as f64) <= PI && (TURN_LIMIT as f64) > PI - 1e-6);
    }

    #[test]
    fn bad_queue_lengths_are_clamped() {
        let mut c = Controller::new(0, 1, Model::History1, 0, R);
        let out = c.decide(&with_puck(frame(R), 1, 2.0, 0.0, G));
        // N = 1: S = [0, 1].
        assert_eq!(out.report.shares, [0.0, 1.0]);
    }
}
