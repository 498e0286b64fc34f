//! The recorder: attaches to a running world over iceoryx2 and writes its trace to an MCAP
//! file. The world is paced by this recorder's acknowledgements, so nothing is lost; the
//! file is finished on the world's final sample, on a stop (SIGINT/SIGTERM), and when the
//! world dies.
//!
//! The loop waits on the world's `trace/wake` event (with a timeout that bounds a lost
//! wake-up), drains the three trace subscribers, lines their samples up into ticks
//! (`swarmlab_trace::assemble`, through [`lineup`]), writes them and acknowledges how far it has written. The world
//! wakes the recorder every half window and whenever it waits on it.
//!
//! This crate is the process side of the trace: what it encodes and how it writes a file is
//! `swarmlab_trace`'s, which has no transport of its own.

//!
//! The files: what a recording is told and hands back (`options`), attaching to the world
//! and checking it is the run (`attach`), the ports on its trace services (`ports`), the
//! loop (`pump`), the trace file's opening and finishing (`trace_file`).

mod attach;
pub mod lineup;
mod options;
mod ports;
mod pump;
mod trace_file;

pub use options::{Ending, Recorded, RecorderError, Recording};
use std::sync::atomic::AtomicBool;
use std::time::Instant;
use swarmlab_ipc as ipc;
use swarmlab_protocol::trace::ACK_HELLO;

/// Records the run `opts.run` until it ends, `stop` is set (a signal), or the world dies.
pub fn record(opts: &Recording, stop: &AtomicBool) -> Result<Recorded, RecorderError> {
    let run = &opts.run;
    let until = Instant::now() + opts.connect_timeout;
    let node = ipc::node(&run.node("recorder"))?;
    let mut info = attach::InfoWatch::open(&node, run, until, stop)?;
    let (config, source) = attach::scenario(opts, &node, &mut info, until, stop)?;
    let mut ports = ports::open_ports(&node, run, &config, until, stop)?;
    // The services just opened are the world's whose run information is checked here: one
    // world per prefix holds them, and it publishes that information before them.
    attach::check_run(&node, run, &config, opts.nonce, &mut info, until, stop)?;
    drop(info);
    let first_tick = if opts.resume {
        attach::current_tick(&node, run, stop).unwrap_or(0)
    } else {
        0
    };
    let (path, mut writer) = trace_file::open(opts, config, source)?;
    (opts.started)(&path);
    ports.ack(first_tick, ACK_HELLO, true);
    let mut digest = None;
    let (ending, gaps, tps) = pump::pump(
        &node,
        &mut ports,
        &mut writer,
        first_tick,
        stop,
        &mut digest,
    )
    .map_err(trace_file::write_error(&path))?;
    let recorded = trace_file::finish(writer, path, ending, digest, tps, gaps)?;
    // The world waits (bounded) for this before it exits.
    ports.ack(u64::MAX, 0, true);
    Ok(recorded)
}
