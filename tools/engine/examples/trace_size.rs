//! Where a trace's bytes and the recorder's CPU time go: runs the paper scenario (seed 1) in
//! process, keeps every tick's records, and writes them with the recorder's writer into
//! memory, 20 times; prints bytes per robot-tick of the file and the writer's CPU time per
//! tick (the best of the 20, thread CPU time, so a busy machine inflates it less than wall
//! time). `--blank KIND` zeroes one kind of field in every record first (`positions`: x, y
//! and heading; `odometry`; `model`: the model's reported values; `behaviour`; `events`;
//! `pucks`: every tick's pucks are the first tick's, so `/pucks` is written once and the
//! scene never draws a puck again), so the difference to a plain run is what that kind
//! costs on disk.
//!
//! `--scene` draws the Foxglove scene into the file (as `swarm record --scene`);
//! `--flush-ticks N`, `--scene-every N` and `--level L` set the recorder options of those
//! names (chunk length in ticks, ticks between scenes, zstd level).
//!
//! `cargo run --release -p swarmlab-engine --example trace_size -- [--scene] [--blank KIND]
//! [--flush-ticks N] [--scene-every N] [--level L]`

use std::io::Cursor;
use swarmlab_engine::capture::{input, sample_of};
use swarmlab_engine::Engine;
use swarmlab_protocol::Scenario;
use swarmlab_trace::{RecorderOptions, RunEnd, TraceMeta, TraceWriter};
use swarmlab_world_server::trace::{TickBuffers, TickEnds};

/// One tick's records.
struct Tick {
    tick: u64,
    /// The tick's records, stream by stream.
    records: TickBuffers,
}

/// This thread's CPU time, seconds.
fn cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = args.iter().any(|a| a == "--scene");
    let blank = args
        .iter()
        .position(|a| a == "--blank")
        .map(|i| args.get(i + 1).cloned().unwrap_or_default());
    let kinds = [
        "positions",
        "odometry",
        "model",
        "behaviour",
        "events",
        "pucks",
    ];
    if let Some(b) = &blank {
        if !kinds.contains(&b.as_str()) {
            eprintln!("trace_size: --blank takes one of {}", kinds.join(", "));
            std::process::exit(2);
        }
    }

    let config = Scenario::default()
        .validate()
        .expect("the default scenario");
    let mut engine = Engine::new(&config).expect("placement");
    let mut ticks: Vec<Tick> = Vec::new();
    let _ = engine.run_observed(
        None,
        |_| {},
        |w, events| {
            let mut records = TickBuffers::default();
            records.append(&input(w, events));
            ticks.push(Tick {
                tick: w.tick(),
                records,
            });
            Ok::<(), ()>(())
        },
    );
    for t in &mut ticks {
        for r in &mut t.records.robots {
            match blank.as_deref() {
                Some("positions") => (r.x, r.y, r.heading) = (0.0, 0.0, 0.0),
                Some("odometry") => r.odometry = 0.0,
                Some("model") => r.report = Default::default(),
                Some("behaviour") => r.behaviour = 0,
                _ => {}
            }
        }
        if blank.as_deref() == Some("events") {
            t.records.events.clear();
        }
    }
    if blank.as_deref() == Some("pucks") {
        let first = ticks
            .first()
            .map(|t| t.records.pucks.clone())
            .unwrap_or_default();
        for t in &mut ticks {
            t.records.pucks.clone_from(&first);
        }
    }

    let meta = TraceMeta {
        config: config.clone(),
        scenario_source: "trace_size".into(),
        engine: "in-process".into(),
        resumed: false,
        started_utc: String::new(),
    };
    let number = |name: &str, default: u64| -> u64 {
        match args.iter().position(|a| a == name) {
            None => default,
            Some(i) => args
                .get(i + 1)
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| {
                    eprintln!("trace_size: {name} takes a whole number");
                    std::process::exit(2);
                }),
        }
    };
    let defaults = RecorderOptions::default();
    let options = RecorderOptions {
        scene,
        flush_ticks: number("--flush-ticks", defaults.flush_ticks),
        scene_every: number("--scene-every", defaults.scene_every),
        compression_level: number("--level", defaults.compression_level.into()) as u32,
        ..defaults
    };
    let (mut best, mut bytes) = (f64::MAX, 0);
    for _ in 0..20 {
        let start = cpu_seconds();
        let mut w = TraceWriter::new(Cursor::new(Vec::new()), &meta, options.clone())
            .expect("a writer in memory");
        for t in &ticks {
            w.write_tick(&sample_of(
                &t.records,
                TickEnds::default(),
                t.records.ends(),
                t.tick,
                swarmlab_protocol::Tick(t.tick),
            ))
            .expect("writing to memory");
        }
        let (_, file) = w.finish(&RunEnd::default()).expect("finishing in memory");
        best = best.min(cpu_seconds() - start);
        bytes = file.into_inner().len();
    }
    let robot_ticks = (ticks.len() * config.robots as usize) as f64;
    println!(
        "scene {}, blank {}: {:.2} bytes per robot-tick, {:.2} µs CPU per tick ({} ticks, {} robots)",
        if scene { "on" } else { "off" },
        blank.as_deref().unwrap_or("nothing"),
        bytes as f64 / robot_ticks,
        best * 1e6 / ticks.len() as f64,
        ticks.len(),
        config.robots
    );
}
