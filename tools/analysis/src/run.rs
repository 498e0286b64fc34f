//! One trace's figures, recomputed from its raw messages alone: the same summary `swarm run
//! --json` prints (the counts from the robots' cumulative counters, the red-robot shares
//! tick by tick, rejections from the events), the time series the plots draw, and what the
//! trace itself tells about its health (truncation, gaps, events that disagree with counters).

use crate::encounter::{self, Encounters};
pub use crate::series::Series;
use crate::AnalyzeError;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use swarmlab_protocol::summary::{fold, red_share, Agents, Faults, PhaseShares, RobotTally};
use swarmlab_protocol::{Behaviour, Color, Config, RunSummary, Tick};
use swarmlab_trace::messages::{EventJson, PuckJson, RobotJson, RobotsIn};
use swarmlab_trace::read::{Gap, Trace};

/// The arena at one tick (the paper's Fig. 1): every robot and every puck.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// The tick.
    pub tick: Tick,
    /// Robots: centre x, y (m), heading (rad), colour.
    pub robots: Vec<(f64, f64, f64, Color)>,
    /// Pucks on the floor: x, y (m), colour.
    pub pucks: Vec<(f64, f64, Color)>,
}

impl Snapshot {
    /// The state at `tick` (the last tick at or before it; the trace's last without one).
    pub fn of(trace: &Trace, tick: Option<Tick>) -> Option<Snapshot> {
        let at = |t: Tick| t <= tick.unwrap_or(Tick(u64::MAX));
        let robots = trace.robots.iter().rev().find(|m| at(m.tick))?;
        let pucks: &[PuckJson] = trace
            .pucks
            .iter()
            .rev()
            .find(|m| m.tick <= robots.tick)
            .map_or(&[], |m| &m.pucks);
        Some(Snapshot {
            tick: robots.tick,
            robots: robots
                .robots
                .iter()
                .map(|r| (r.x as f64, r.y as f64, r.heading as f64, r.color))
                .collect(),
            pucks: pucks
                .iter()
                .map(|p| (p.x as f64, p.y as f64, p.color))
                .collect(),
        })
    }
}

/// Choices of an analysis beyond the trace itself.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Options {
    /// The tick of the arena snapshot (Fig. 1); the trace's last tick when `None`.
    pub snapshot_tick: Option<Tick>,
}

/// What the trace says about itself (beyond `swarm run --json`'s keys).
#[derive(Debug, Clone, Serialize)]
pub struct TraceInfo {
    /// The file.
    pub file: PathBuf,
    /// Its size.
    pub bytes: u64,
    /// Bytes on disk per robot and tick.
    pub bytes_per_robot_tick: f64,
    /// The file ends before its footer; the figures cover what it holds.
    pub truncated: bool,
    /// Where reading stopped, if it stopped early.
    pub damage: Option<String>,
    /// How the recording ended (`final`, `interrupted`, `world_died`), from `run_end`.
    pub ended: Option<String>,
    /// First tick in the file (0 unless the recording was resumed).
    pub first_tick: Tick,
    /// Last tick in the file.
    pub last_tick: Tick,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Sequence gaps (samples lost between the world and the file).
    pub gaps: Vec<Gap>,
    /// Samples the recorder saw lost on its inputs.
    pub input_gaps: Option<u64>,
    /// Messages that did not decode.
    pub undecodable: u64,
    /// Why the first of them did not decode (absent when all did).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decode_error: Option<String>,
    /// The grasp and colour-change events add up to the robots' counters.
    pub events_match_counters: bool,
    /// Robot-ticks spent wandering (the paper's Fig. 6 "wandering count").
    pub wandering_robot_ticks: u64,
    /// Share of the pucks foraged in the first schedule phase that were red.
    pub first_phase_red_foraged_share: Option<f64>,
    /// Where the scenario in the file came from.
    pub scenario_source: Option<String>,
}

/// The summary of one trace: the keys of `swarm run --json` (the same [`RunSummary`]),
/// plus `recording`.
#[derive(Debug, Clone, Serialize)]
pub struct RunAnalysis {
    /// The run's summary, recomputed from the trace: `state_digest` from the `run_end`
    /// record (`null` in a trace that did not end normally), `ticks_per_second` the
    /// engine's or as the recorder saw samples arrive, rejections by reason from the
    /// `rejected` events, restarts and losses from agent events (kills are not in traces).
    #[serde(flatten)]
    pub summary: RunSummary,
    /// The trace's own health (named apart from `swarm run --json`'s `trace`, its path).
    pub recording: TraceInfo,
    /// What the cameras saw, shot by shot, and the share of red among foraged pucks it
    /// predicts, per schedule phase (see [`crate::encounter`]).
    pub encounters: Encounters,
    /// Per-tick series (for plots; not in `summary.json`).
    #[serde(skip)]
    pub series: Series,
    /// The arena at one tick (for Fig. 1; not in `summary.json`).
    #[serde(skip)]
    pub snapshot: Option<Snapshot>,
}

impl std::ops::Deref for RunAnalysis {
    type Target = RunSummary;

    fn deref(&self) -> &RunSummary {
        &self.summary
    }
}

fn tally(r: &RobotJson) -> RobotTally {
    RobotTally {
        id: r.id,
        color: r.color,
        foraged: r.foraged,
        changes_to: r.changes_to,
        thresholds: r.thresholds,
        rejected: r.rejected,
        missed: r.missed,
        odometry: r.odometry as f64,
        shots: r.shots,
    }
}

/// Analyses a trace (the arena snapshot at its last tick).
pub fn analyse(trace: &Trace) -> Result<RunAnalysis, AnalyzeError> {
    analyse_with(trace, Options::default())
}

/// Analyses a trace with `options`.
pub fn analyse_with(trace: &Trace, options: Options) -> Result<RunAnalysis, AnalyzeError> {
    let config = trace.config()?;
    let (first, last) = end_messages(trace)?;
    let (series, shares, wandering_total) = tick_series(trace, &config, first);
    let mut summary = fold(&config, last.tick.0, last.robots.iter().map(tally), &shares);
    let events = EventCounts::of(trace, first.tick, &mut summary.faults);
    let events_match = events.match_counters(&series, &summary);
    let first_phase_share = first_phase_share(&config, &series);
    note_engine(&mut summary, trace, &config, events.rejected);
    let encounters = encounter::measure(trace, &config, &series);
    let mut recording = trace_info(trace, &config, first, last);
    recording.events_match_counters = events_match;
    recording.wandering_robot_ticks = wandering_total;
    recording.first_phase_red_foraged_share = first_phase_share;
    Ok(RunAnalysis {
        summary,
        recording,
        encounters,
        series,
        snapshot: Snapshot::of(trace, options.snapshot_tick),
    })
}

/// The first and the last `/robots` message of `trace`, or why it has none.
fn end_messages(trace: &Trace) -> Result<(&RobotsIn, &RobotsIn), AnalyzeError> {
    match (trace.robots.first(), trace.robots.last()) {
        (Some(f), Some(l)) => Ok((f, l)),
        _ => Err(match &trace.decode_error {
            Some(first) => AnalyzeError::Undecodable {
                path: trace.path.clone(),
                first: first.clone(),
            },
            None => AnalyzeError::NoTicks(trace.path.clone()),
        }),
    }
}

/// The series tick by tick from the first `/robots` message on (the swarm's foraged and
/// change counters, its red share, the robots wandering), the red shares per schedule
/// phase, and the robot-ticks spent wandering after tick 0.
fn tick_series(trace: &Trace, config: &Config, first: &RobotsIn) -> (Series, PhaseShares, u64) {
    let mut series = Series {
        first_tick: first.tick.0,
        ..Series::default()
    };
    let mut shares = PhaseShares::new(&config.schedule);
    let mut wandering_total = 0u64;
    for m in &trace.robots {
        let mut foraged = [0u32; 2];
        let mut changes = [0u32; 2];
        let mut wander = 0u32;
        for r in &m.robots {
            foraged[0] += r.foraged[0];
            foraged[1] += r.foraged[1];
            changes[0] += r.changes_to[0];
            changes[1] += r.changes_to[1];
            wander += (r.behaviour == Behaviour::Wander) as u32;
        }
        // As the world counts: the state after step t-1 -> t, in the phase of tick t-1.
        let share = red_share(m.robots.iter().map(|r| r.color));
        shares.add(&config.schedule, m.tick.0, share);
        if m.tick > Tick(0) {
            wandering_total += wander as u64;
        }
        series.foraged.push(foraged);
        series.changes.push(changes);
        series.red_share.push(share);
        series.wandering.push(wander);
    }
    (series, shares, wandering_total)
}

/// What the `/events` messages count: rejections by reason, and the grasps and colour
/// changes per colour after the first tick (its step is already in its counters).
struct EventCounts {
    /// Commands rejected, by reason.
    rejected: BTreeMap<String, u64>,
    /// Grasps of red, green pucks.
    grasps: [u64; 2],
    /// Colour changes to red, green.
    switches: [u64; 2],
}

impl EventCounts {
    /// Counts the events of `trace` whose first tick is `first`; the agents restarted and
    /// lost go to `faults`.
    fn of(trace: &Trace, first: Tick, faults: &mut Faults) -> Self {
        let mut rejected: BTreeMap<String, u64> = BTreeMap::new();
        let mut grasps = [0u64; 2];
        let mut switches = [0u64; 2];
        for m in &trace.events {
            for e in &m.events {
                match e {
                    EventJson::Rejected { reason, .. } => {
                        *rejected.entry(reason.to_string()).or_default() += 1
                    }
                    // The first message's step is already in its counters (the base).
                    EventJson::Grasp { color, .. } if m.tick > first => grasps[color.index()] += 1,
                    EventJson::ColorChange { to, .. } if m.tick > first => {
                        switches[to.index()] += 1
                    }
                    EventJson::AgentJoined { .. } if m.tick > first => faults.restarts += 1,
                    EventJson::AgentLeft { .. } => faults.agents_lost += 1,
                    _ => {}
                }
            }
        }
        EventCounts {
            rejected,
            grasps,
            switches,
        }
    }

    /// Whether the events added to the first tick's counters give the summary's counts.
    fn match_counters(&self, series: &Series, summary: &RunSummary) -> bool {
        let (grasps, switches) = (self.grasps, self.switches);
        let base = (&series.foraged[0], &series.changes[0]);
        let (foraged, changes) = (summary.foraged, summary.task_changes);
        grasps[0] + base.0[0] as u64 == foraged.red
            && grasps[1] + base.0[1] as u64 == foraged.green
            && switches[0] + base.1[0] as u64 == changes.to_red
            && switches[1] + base.1[1] as u64 == changes.to_green
    }
}

/// The red share of the pucks foraged by the end of the first schedule phase (or of the
/// run), when the series starts at tick 0 and some were foraged.
fn first_phase_share(config: &Config, series: &Series) -> Option<f64> {
    config
        .schedule
        .phases()
        .get(1)
        .map(|p| p.start)
        .or(Some(config.steps))
        .and_then(|end| {
            let k = end.checked_sub(series.first_tick)? as usize;
            let f = series.foraged.get(k.min(series.foraged.len() - 1))?;
            let total = f[0] + f[1];
            (total > 0 && series.first_tick == 0).then(|| f[0] as f64 / total as f64)
        })
}

/// Fills in what the trace's metadata says of the run's engine and its end (agent
/// processes, state digest, speed), and the commands `rejected`.
fn note_engine(
    summary: &mut RunSummary,
    trace: &Trace,
    config: &Config,
    rejected: BTreeMap<String, u64>,
) {
    let end = trace.run_end.as_ref();
    let engine = trace
        .scenario
        .get("engine")
        .cloned()
        .unwrap_or_else(|| "multi-process".into());
    let processes = if engine == "in-process" {
        0
    } else {
        config.agents
    };
    summary.engine = engine;
    summary.state_digest = end.and_then(|e| e.get("state_digest").cloned());
    summary.agents = Agents { processes };
    summary.ticks_per_second = end.and_then(|e| e.get("ticks_per_second")?.parse().ok());
    summary.commands_rejected = rejected;
}

/// What `trace` says of itself, from its first to its last `/robots` message (the checks
/// against the counters, the wandering and the first phase's share left at their defaults).
fn trace_info(trace: &Trace, config: &Config, first: &RobotsIn, last: &RobotsIn) -> TraceInfo {
    let ticks_written = trace.robots.len() as f64 * config.robots as f64;
    let end = trace.run_end.as_ref();
    TraceInfo {
        file: trace.path.clone(),
        bytes: trace.bytes,
        bytes_per_robot_tick: if ticks_written > 0.0 {
            trace.bytes as f64 / ticks_written
        } else {
            0.0
        },
        truncated: trace.truncated,
        damage: trace.damage.clone(),
        ended: end.and_then(|e| e.get("reason").cloned()),
        first_tick: first.tick,
        last_tick: last.tick,
        messages: trace.messages.clone(),
        gaps: trace.gaps.clone(),
        input_gaps: end.and_then(|e| e.get("input_gaps")?.parse().ok()),
        undecodable: trace.undecodable,
        decode_error: trace.decode_error.clone(),
        events_match_counters: false,
        wandering_robot_ticks: 0,
        first_phase_red_foraged_share: None,
        scenario_source: trace.scenario.get("scenario_source").cloned(),
    }
}
