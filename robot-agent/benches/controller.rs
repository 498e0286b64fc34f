//! Criterion micro-benchmark of the controller: `Controller::decide_into` for each model on
//! varied synthetic frames (pucks of both colours at changing distances, obstacles now and
//! then, odometry growing so camera shots happen).
//!
//! `cargo bench -p swarmlab-robot-agent`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;
use swarmlab_protocol::{Color, Model, PuckSighting, RobotCommand, RobotFrame, RobotSighting};
use swarmlab_robot_agent::Controller;

/// A fixed cycle of frames; values come from a small integer hash, not a clock.
fn frames(n: u64) -> Vec<RobotFrame> {
    (0..n)
        .map(|t| {
            let h = |k: u64| (t.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k.wrapping_mul(31)) >> 40;
            let mut f = RobotFrame {
                tick: t,
                robot: 3,
                odometry: t as f64 * 0.2,
                ir: [f32::INFINITY; 8],
                color: (t / 500 % 2) as u8,
                ..Default::default()
            };
            let pucks = (h(1) % 6) as usize;
            for i in 0..pucks {
                f.pucks[i] = PuckSighting {
                    id: (t * 10 + i as u64) as u32,
                    distance: 0.3 + i as f32 * 0.8 + (h(2) % 100) as f32 / 200.0,
                    bearing: ((h(3 + i as u64) % 100) as f32 - 50.0) / 100.0,
                    color: (h(9 + i as u64) % 2) as u8,
                    pad: [0; 3],
                };
            }
            f.n_pucks = pucks as u8;
            let robots = (h(20) % 3) as usize;
            for i in 0..robots {
                f.robots[i] = RobotSighting {
                    id: 40 + i as u32,
                    distance: 1.0 + i as f32,
                    bearing: 0.1,
                    color: (h(21 + i as u64) % 2) as u8,
                    pad: [0; 3],
                };
            }
            f.n_robots = robots as u8;
            if h(30) % 8 == 0 {
                f.ir[(h(31) % 8) as usize] = 0.4;
            }
            f
        })
        .collect()
}

fn decide(c: &mut Criterion) {
    let fs = frames(4096);
    let mut g = c.benchmark_group("controller_decide");
    g.measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(fs.len() as u64));
    for &model in Model::ALL {
        let mut ctl = Controller::new(3, 1, model, 20, Color::Red);
        let mut cmd = RobotCommand::default();
        g.bench_function(BenchmarkId::new("frames_4096", model.name()), |b| {
            b.iter(|| {
                for f in &fs {
                    ctl.decide_into(f, &mut cmd);
                    black_box(&cmd);
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, decide);
criterion_main!(benches);
