//! Criterion micro-benchmark of the recorder core: encoding one tick of the paper's run (20
//! robots, 50 pucks) into MCAP, compression included. Each iteration writes the same chunk's
//! worth of consecutive ticks of a real run (the recorder's default `flush_ticks`, 300:
//! ticks 1000..1300 of seed 1, as the in-process engine records them: `/robots` every tick,
//! `/pucks` and `/events` when they changed, `/scene` and `/transforms` every 10 ticks and a
//! keyframe every 100) and closes the chunk, so a zstd frame and a chunk's indexes are made
//! once per iteration as they are once per chunk in a recording; the time per tick is the
//! iteration's time / the ticks (criterion prints ticks per second as the throughput).
//!
//! `cargo bench -p swarmlab-engine --bench record`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::io::{Seek, SeekFrom, Write};
use swarmlab_engine::capture::{input, sample_of};
use swarmlab_engine::Engine;
use swarmlab_protocol::Scenario;
use swarmlab_trace::{RecorderOptions, TraceMeta, TraceWriter};
use swarmlab_world_server::trace::{TickBuffers, TickEnds};

/// A sink that keeps nothing: the bench measures encoding and compression, not a disk.
#[derive(Default)]
struct Discard {
    pos: u64,
    len: u64,
}

impl Write for Discard {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.pos += b.len() as u64;
        self.len = self.len.max(self.pos);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Discard {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = match to {
            SeekFrom::Start(p) => p,
            SeekFrom::End(d) => self.len.saturating_add_signed(d),
            SeekFrom::Current(d) => self.pos.saturating_add_signed(d),
        };
        Ok(self.pos)
    }
}

/// One tick's records.
struct Tick {
    tick: u64,
    /// The tick's records, stream by stream.
    records: TickBuffers,
}

fn ticks(from: u64, n: u64) -> Vec<Tick> {
    let config = Scenario::default()
        .validate()
        .expect("the default scenario");
    let mut engine = Engine::new(&config).expect("placement");
    let mut out = Vec::new();
    let _ = engine.run_observed(
        None,
        |_| {},
        |w, events| {
            if w.tick() >= from && w.tick() < from + n {
                let mut records = TickBuffers::default();
                records.append(&input(w, events));
                out.push(Tick {
                    tick: w.tick(),
                    records,
                });
            }
            Ok::<(), ()>(())
        },
    );
    out
}

fn encode(c: &mut Criterion) {
    let config = Scenario::default()
        .validate()
        .expect("the default scenario");
    let meta = TraceMeta {
        config,
        scenario_source: "bench".into(),
        engine: "in-process".into(),
        resumed: false,
        started_utc: String::new(),
    };
    let chunk = RecorderOptions::default().flush_ticks;
    let ticks = ticks(1000, chunk);
    let mut group = c.benchmark_group("record");
    group.throughput(Throughput::Elements(ticks.len() as u64));
    for (name, options) in [
        (
            format!("{chunk} ticks at 20 robots, zstd included, with /scene and /transforms"),
            RecorderOptions {
                scene: true,
                ..RecorderOptions::default()
            },
        ),
        (
            format!("{chunk} ticks at 20 robots, zstd included (the default: no scene)"),
            RecorderOptions::default(),
        ),
    ] {
        let mut writer = TraceWriter::new(Discard::default(), &meta, options).expect("writer");
        let mut offset = 0;
        group.bench_function(&name, |b| {
            b.iter(|| {
                // Ticks must rise: each iteration writes the same records a run later.
                for t in &ticks {
                    writer
                        .write_tick(&sample_of(
                            &t.records,
                            TickEnds::default(),
                            t.records.ends(),
                            offset + t.tick,
                            swarmlab_protocol::Tick(offset + t.tick),
                        ))
                        .expect("write");
                }
                writer.flush().expect("flush");
                offset += chunk;
            })
        });
    }
    group.finish();
}

criterion_group!(benches, encode);
criterion_main!(benches);
