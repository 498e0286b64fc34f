//! Criterion micro-benchmarks of the world: one robot's sensor frame (grid and brute-force
//! reference) and one `World::step`, at the paper's scale and at 2,000 and 10,000 robots
//! (the paper's density: 2.5 pucks per robot, radius 10.01 × √(robots / 20)).
//!
//! `cargo bench -p swarmlab-engine`; the figures `swarm bench` reports come from whole runs.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use std::time::{Duration, Instant};
use swarmlab_protocol::{Config, RobotCommand, RobotFrame, Scenario};
use swarmlab_robot_agent::Controller;
use swarmlab_world_server::{NoEvents, World};

fn scenario(robots: u32) -> Config {
    Scenario {
        robots: Some(robots as i64),
        pucks: Some((robots as f64 * 2.5).round() as i64),
        arena_radius: Some(10.01 * (robots as f64 / 20.0).sqrt()),
        steps: Some(100_000_000),
        schedule: Some("0:0.3".into()),
        ..Scenario::default()
    }
    .validate()
    .expect("a valid scenario")
}

/// A world, its controllers, and buffers, run for `warm` ticks so robots and pucks are
/// spread as in a run rather than as placed.
struct Sim {
    world: World,
    controllers: Vec<Controller>,
    frames: Vec<RobotFrame>,
    commands: Vec<RobotCommand>,
}

impl Sim {
    fn new(robots: u32, warm: u64) -> Sim {
        let cfg = scenario(robots);
        let mut sim = Sim {
            world: World::new(&cfg).expect("placement"),
            controllers: (0..robots)
                .map(|id| Controller::of_config(&cfg, id))
                .collect(),
            frames: vec![RobotFrame::default(); robots as usize],
            commands: vec![RobotCommand::default(); robots as usize],
        };
        for _ in 0..warm {
            sim.decide();
            sim.world.step(&sim.commands, &mut NoEvents);
        }
        sim
    }

    fn decide(&mut self) {
        for (i, (f, (c, cmd))) in self
            .frames
            .iter_mut()
            .zip(self.controllers.iter_mut().zip(self.commands.iter_mut()))
            .enumerate()
        {
            self.world.sense(i as u32, f);
            c.decide_into(f, cmd);
        }
    }
}

fn sense(c: &mut Criterion) {
    let mut g = c.benchmark_group("sense_all_robots");
    g.measurement_time(Duration::from_secs(3));
    for robots in [20u32, 2_000, 10_000] {
        let mut sim = Sim::new(robots, 50);
        let mut frame = RobotFrame::default();
        g.throughput(Throughput::Elements(robots as u64));
        g.bench_with_input(BenchmarkId::new("grid", robots), &robots, |b, &n| {
            b.iter(|| {
                for i in 0..n {
                    sim.world.sense(i, &mut frame);
                    black_box(&frame);
                }
            })
        });
        let mut frames = vec![RobotFrame::default(); robots as usize];
        g.bench_with_input(BenchmarkId::new("grid_order", robots), &robots, |b, _| {
            b.iter(|| {
                sim.world.sense_all(&mut frames);
                black_box(&frames);
            })
        });
        if robots <= 2_000 {
            g.bench_with_input(BenchmarkId::new("brute_force", robots), &robots, |b, &n| {
                b.iter(|| {
                    for i in 0..n {
                        sim.world.sense_brute(i, &mut frame);
                        black_box(&frame);
                    }
                })
            });
        }
    }
    g.finish();
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("world_step");
    g.measurement_time(Duration::from_secs(3));
    for robots in [20u32, 2_000, 10_000] {
        let mut sim = Sim::new(robots, 50);
        g.throughput(Throughput::Elements(robots as u64));
        // Only the step is timed; sensing and deciding prepare each tick's commands.
        g.bench_function(BenchmarkId::new("grid", robots), |b| {
            b.iter_custom(|iters| {
                let mut spent = Duration::ZERO;
                for _ in 0..iters {
                    sim.decide();
                    let t = Instant::now();
                    sim.world.step(&sim.commands, &mut NoEvents);
                    spent += t.elapsed();
                }
                spent
            })
        });
    }
    g.finish();
}

fn tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("tick_sense_decide_step");
    g.measurement_time(Duration::from_secs(3));
    for robots in [20u32, 2_000, 10_000] {
        let mut sim = Sim::new(robots, 50);
        g.throughput(Throughput::Elements(robots as u64));
        g.bench_function(BenchmarkId::new("grid", robots), |b| {
            b.iter(|| {
                sim.decide();
                sim.world.step(&sim.commands, &mut NoEvents);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, sense, step, tick);
criterion_main!(benches);
