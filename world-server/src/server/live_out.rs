//! What the world does for a person watching: [`LivePorts`] publishes each tick's records
//! on the lossy `live/*` services for a live viewer (`swarm run --live`), and [`Pacer`]
//! holds the world to simulated time (`--realtime`). Neither reads anything back from a
//! viewer: the live services overwrite a viewer's oldest sample when it falls behind, so the
//! lockstep never waits on one.

use super::streams::TickStreams;
use crate::events::WorldEvent;
use crate::trace::TickInput;
use crate::world::World;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::Node;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use swarmlab_ipc::live;
use swarmlab_ipc::{Ipc, IpcError, Side, StreamKind, TickServices};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{Config, TraceEvent};

/// Simulated ticks per simulated second: a tick is 10 ms of simulated time (the trace's
/// `tick_ns`).
pub const SIM_TICKS_PER_SECOND: f64 = 100.0;

/// The live viewer wakes at most this often: a notification is a system call on the
/// world's critical path, and a viewer draws at tens of frames per second.
const WAKE_EVERY: Duration = Duration::from_millis(5);

/// How the world serves a person watching.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Watch {
    /// Publish every tick on the `live/*` services (for `swarm run --live`).
    pub live: bool,
    /// Pace the world to simulated time times this factor (100 × factor ticks per second);
    /// `None`: as fast as it goes.
    pub realtime: Option<f64>,
}

/// Parses a `--realtime` factor: a positive, finite number (1 = simulated time, 100 ticks
/// per second; 0.5 half as fast; 10 ten times as fast).
pub fn parse_realtime(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 && f * SIM_TICKS_PER_SECOND <= 1e9 => Ok(f),
        Ok(_) => Err(format!(
            "'{s}' is not a usable speed-up: give a positive factor of simulated time \
             (1 = 100 ticks per second, 0.5 = half as fast)"
        )),
        Err(_) => Err(format!(
            "'{s}' is not a number: give a factor of simulated time, e.g. 1 or 0.5"
        )),
    }
}

/// The live publishers: one sample per service per tick, never waited on.
pub(super) struct LivePorts {
    streams: TickStreams,
    wake: Notifier<Ipc>,
    last_wake: Instant,
}

impl LivePorts {
    pub(super) fn open(
        node: &Node<Ipc>,
        run: &RunPrefix,
        cfg: &Config,
    ) -> Result<LivePorts, IpcError> {
        let streams = TickStreams::create(
            TickServices::new(node, run, StreamKind::Live, cfg.robots, Side::Create)?,
            cfg,
        )?;
        let wake = live::live_wake_service(node, run, Side::Create)?
            .notifier_builder()
            .default_event_id(live::EVENT_LIVE)
            .create()
            .map_err(|e| IpcError::new("cannot create notifier on", &run.live_wake(), e))?;
        Ok(LivePorts {
            streams,
            wake,
            last_wake: Instant::now(),
        })
    }

    /// Publishes live sample `world.tick()`: every robot, every puck, the step's events and
    /// the server's own (`pending`, agents joining or leaving; left for the recorder's
    /// sample). A sample that cannot be loaned is skipped: the viewer sees a gap.
    pub(super) fn publish(&mut self, world: &World, events: &[WorldEvent], pending: &[TraceEvent]) {
        let _ = self.streams.send_tick(&TickInput {
            world,
            events,
            pending,
        });
        self.streams.seq += 1;
        if self.last_wake.elapsed() >= WAKE_EVERY {
            self.last_wake = Instant::now();
            let _ = self.wake.notify();
        }
    }

    /// Tells the viewer the run is over: an empty final sample with the state digest.
    pub(super) fn finish(&mut self, world: &World) {
        self.streams.send_final(world);
        let _ = self.wake.notify();
    }
}

/// Holds the world to `rate` ticks per wall-clock second. A world that falls behind (a
/// stalled agent, a slow machine) is not made to catch up in a burst: the schedule starts
/// again from the late tick.
pub(super) struct Pacer {
    rate: f64,
    /// When tick `base_tick` was due.
    base: Option<(Instant, u64)>,
}

/// Longest single sleep of the pacer, so a stop is seen soon.
const PACE_SLICE: Duration = Duration::from_millis(50);

impl Pacer {
    /// A pacer for `factor` times simulated time.
    pub(super) fn new(factor: f64) -> Pacer {
        Pacer {
            rate: SIM_TICKS_PER_SECOND * factor,
            base: None,
        }
    }

    /// Waits until tick `tick` is due, or `stop` is set.
    pub(super) fn wait(&mut self, tick: u64, stop: &AtomicBool) {
        let now = Instant::now();
        let (base, base_tick) = *self.base.get_or_insert((now, tick));
        let offset = Duration::from_secs_f64(tick.saturating_sub(base_tick) as f64 / self.rate);
        let due = base + offset;
        if now > due + Duration::from_secs_f64(1.0 / self.rate) {
            self.base = Some((now, tick));
            return;
        }
        while !stop.load(Ordering::Relaxed) {
            let left = due.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return;
            }
            std::thread::sleep(left.min(PACE_SLICE));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pacer_holds_the_rate_and_does_not_burst() {
        let stop = AtomicBool::new(false);
        // 10,000 ticks per second: 20 ticks take at least 1.9 ms.
        let mut p = Pacer::new(100.0);
        let t0 = Instant::now();
        for t in 0..20 {
            p.wait(t, &stop);
        }
        assert!(t0.elapsed() >= Duration::from_micros(1900));
        // Far behind: the schedule restarts at the late tick instead of racing.
        std::thread::sleep(Duration::from_millis(5));
        p.wait(20, &stop);
        let (_, base_tick) = p.base.unwrap();
        assert_eq!(base_tick, 20);
    }

    #[test]
    fn realtime_factors_are_checked() {
        assert_eq!(parse_realtime("0.5"), Ok(0.5));
        assert_eq!(parse_realtime("2"), Ok(2.0));
        for bad in ["0", "-1", "nan", "inf", "fast", ""] {
            assert!(parse_realtime(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_stop_ends_the_wait() {
        let stop = AtomicBool::new(true);
        let mut p = Pacer::new(0.0001);
        p.wait(0, &stop);
        let t0 = Instant::now();
        p.wait(1000, &stop);
        assert!(t0.elapsed() < Duration::from_secs(5));
    }
}
