//! The trace file: opened (the launcher's claimed file, or a new one) with its writer and
//! metadata, and finished with the run's end record and a sync to disk.

use crate::{Ending, Recorded, RecorderError, Recording};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use swarmlab_protocol::Config;
use swarmlab_trace::{file, RecordError, RecorderOptions, RunEnd, TraceMeta, TraceWriter};

/// The writer of a trace file.
pub(crate) type Writer = TraceWriter<BufWriter<File>>;

/// An I/O error of `what` on `path`.
fn io(what: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> RecorderError {
    let path = path.to_path_buf();
    move |source| RecorderError::Io { what, path, source }
}

/// A writer's error on the trace `path`.
pub(crate) fn write_error(path: &Path) -> impl FnOnce(RecordError) -> RecorderError + '_ {
    move |source| RecorderError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Opens the trace file (`opts.out`, or the default path for `config`: as it is when the
/// launcher claimed it, else made unique) and starts the trace in it with its metadata.
/// Returns the file's path and the writer.
pub(crate) fn open(
    opts: &Recording,
    config: Config,
    source: String,
) -> Result<(PathBuf, Writer), RecorderError> {
    let target = match &opts.out {
        Some(p) => p.clone(),
        None => file::default_path(Path::new("runs"), &config),
    };
    let (path, out) = if opts.claimed {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(&target)
            .map_err(io("opening", &target))?;
        (target, BufWriter::with_capacity(256 * 1024, f))
    } else {
        file::create_unique(&target).map_err(io("creating", &target))?
    };
    let meta = TraceMeta {
        config,
        scenario_source: source,
        engine: "multi-process".into(),
        resumed: opts.resume,
        started_utc: file::now_utc(),
    };
    let options = RecorderOptions {
        scene: opts.scene,
        ..RecorderOptions::default()
    };
    let writer = TraceWriter::new(out, &meta, options).map_err(write_error(&path))?;
    Ok((path, writer))
}

/// Writes the `run_end` record (how the pump ended, the world's digest, the tick rate and
/// the input gaps), closes the trace and syncs the file to disk.
pub(crate) fn finish(
    writer: Writer,
    path: PathBuf,
    ending: Ending,
    digest: Option<String>,
    tps: Option<f64>,
    gaps: u64,
) -> Result<Recorded, RecorderError> {
    let stats = writer.stats();
    let end = RunEnd {
        reason: ending.reason().into(),
        state_digest: digest,
        ticks_per_second: tps,
        input_gaps: gaps,
    };
    let (_, out) = writer.finish(&end).map_err(write_error(&path))?;
    finish_file(out).map_err(io("closing", &path))?;
    Ok(Recorded {
        path,
        ending,
        ticks: stats
            .first_tick
            .zip(stats.last_tick)
            .map(|(a, b)| (a.0, b.0)),
        gaps,
    })
}

/// Flushes the file's buffer and syncs it to disk.
fn finish_file(out: BufWriter<File>) -> std::io::Result<()> {
    let f = out.into_inner().map_err(|e| e.into_error())?;
    f.sync_all()
}
