//! What recording costs the in-process engine: alternating unrecorded and recorded runs of
//! the paper scenario (seed 1), the recorded ones written on the writer thread to a file as
//! `swarm run --in-process --record` does; prints each pair's ticks per second and ratio and
//! the median ratio (a busy machine slows both runs of a pair alike), and the stepping
//! thread's own CPU time per tick in each (what recording costs that thread, whatever else
//! runs on the machine).
//!
//! `cargo run --release -p swarmlab-engine --example record_rate -- [--steps N] [--pairs P]`

use std::io::BufWriter;
use swarmlab_engine::offthread::OffThread;
use swarmlab_engine::Engine;
use swarmlab_protocol::{Config, Scenario};
use swarmlab_trace::{RecorderOptions, RunEnd, TraceMeta, TraceWriter};

fn flag(args: &[String], name: &str, default: u64) -> u64 {
    match args.iter().position(|a| a == name) {
        None => default,
        Some(i) => match args.get(i + 1).and_then(|v| v.parse().ok()) {
            Some(v) if v > 0 => v,
            _ => {
                eprintln!("record_rate: {name} takes a positive whole number");
                std::process::exit(2);
            }
        },
    }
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

/// Ticks per second and the stepping thread's CPU µs per tick of one run.
struct Rate {
    tps: f64,
    cpu_us: f64,
}

fn unrecorded(config: &Config) -> Rate {
    let mut engine = Engine::new(config).expect("placement");
    let cpu = cpu_seconds();
    let s = engine
        .run_observed(None, |_| {}, |_, _| Ok::<(), ()>(()))
        .expect("no observer error");
    Rate {
        tps: s.ticks_per_second.unwrap_or(0.0),
        cpu_us: (cpu_seconds() - cpu) * 1e6 / config.steps as f64,
    }
}

fn recorded(config: &Config, path: &std::path::Path) -> Rate {
    let meta = TraceMeta {
        config: config.clone(),
        scenario_source: "engine".into(),
        engine: "in-process".into(),
        resumed: false,
        started_utc: "2026-01-01T00:00:00Z".into(),
    };
    let file = std::fs::File::create(path).expect("a file in the temporary folder");
    let writer = TraceWriter::new(BufWriter::new(file), &meta, RecorderOptions::default())
        .expect("the trace's header");
    let mut off = OffThread::spawn(writer).expect("the writer thread");
    let mut engine = Engine::new(config).expect("placement");
    let cpu = cpu_seconds();
    let s = engine
        .run_observed(None, |_| {}, |w, e| off.sample(w, e))
        .expect("the trace is written");
    let cpu_us = (cpu_seconds() - cpu) * 1e6 / config.steps as f64;
    off.finish(&RunEnd::default())
        .expect("the trace is finished");
    Rate {
        tps: s.ticks_per_second.unwrap_or(0.0),
        cpu_us,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps = flag(&args, "--steps", 30_000);
    let pairs = flag(&args, "--pairs", 5);
    let config = Scenario {
        steps: Some(steps as i64),
        ..Scenario::default()
    }
    .validate()
    .expect("the default scenario");
    let path = std::env::temp_dir().join(format!("record_rate-{}.mcap", std::process::id()));
    let mut ratios = Vec::new();
    for pair in 1..=pairs {
        let off = unrecorded(&config);
        let on = recorded(&config, &path);
        ratios.push(on.tps / off.tps);
        println!(
            "pair {pair}: unrecorded {:.0} ticks/s ({:.2} µs CPU/tick), recorded {:.0} ticks/s \
             ({:.2} µs CPU/tick), ratio {:.3}",
            off.tps,
            off.cpu_us,
            on.tps,
            on.cpu_us,
            on.tps / off.tps
        );
    }
    let _ = std::fs::remove_file(&path);
    ratios.sort_by(f64::total_cmp);
    println!(
        "median recorded / unrecorded over {pairs} pairs: {:.3}",
        ratios[ratios.len() / 2]
    );
}
