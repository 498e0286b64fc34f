//! One trace's figures, recomputed from its raw messages alone: the same summary `swarm run
//! --json` prints (the counts from the robots' cumulative counters, the red-robot shares
//! tick by tick, rejections from the events), the time series the plots draw, and what the
//! trace itself tells about its health (truncation, gaps, events that disagree with counters).

use super::read::{Gap, Trace};
use super::AnalyzeError;
use crate::recorder::messages::{BehaviourName, EventJson};
use serde::Serialize;
use services::{Color, Config};
use std::collections::BTreeMap;
use std::path::PathBuf;
use world_server::summary::{Agents, Faults, PerColor, RedShare, RobotSummary, TaskChanges};

/// Per-tick series of one run, index `k` = the state after `first_tick + k` steps.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Tick of index 0.
    pub first_tick: u64,
    /// Pucks foraged so far, `[red, green]`.
    pub foraged: Vec<[u32; 2]>,
    /// Colour changes so far, to `[red, green]`.
    pub changes: Vec<[u32; 2]>,
    /// Share of robots foraging red.
    pub red_share: Vec<f64>,
    /// Robots that wandered in the step that led here.
    pub wandering: Vec<u32>,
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
    pub first_tick: u64,
    /// Last tick in the file.
    pub last_tick: u64,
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

/// The summary of one trace: the keys of `swarm run --json`, plus `trace`.
#[derive(Debug, Clone, Serialize)]
pub struct RunAnalysis {
    /// The validated scenario.
    pub config: Config,
    /// `multi-process` or `in-process`.
    pub engine: String,
    /// Ticks stepped (the last tick in the file).
    pub ticks: u64,
    /// Whether the run stopped before its last tick (or the file ends before it).
    pub aborted: bool,
    /// Pucks foraged per colour.
    pub foraged: PerColor,
    /// Colour changes of all robots.
    pub task_changes: TaskChanges,
    /// Share of red robots.
    pub red_robot_share: RedShare,
    /// Per-robot counts.
    pub robots: Vec<RobotSummary>,
    /// The world's state digest, from the `run_end` record (the world sends it in its final
    /// trace sample); `null` in a trace that did not end normally.
    pub state_digest: Option<String>,
    /// The processes that ran.
    pub agents: Agents,
    /// Ticks per second (the engine's, or as the recorder saw samples arrive), if known.
    pub ticks_per_second: Option<f64>,
    /// Commands refused, by reason (from the `rejected` events).
    pub commands_rejected: BTreeMap<String, u64>,
    /// Robot-ticks without a command in time.
    pub commands_missed: u64,
    /// Faults: restarts and losses from agent events; kills are not in traces (0).
    pub faults: Faults,
    /// The trace's own health (named apart from `swarm run --json`'s `trace`, its path).
    pub recording: TraceInfo,
    /// Per-tick series (for plots; not in `summary.json`).
    #[serde(skip)]
    pub series: Series,
}

impl RunAnalysis {
    /// The model's name.
    pub fn model(&self) -> &'static str {
        self.config.model.name()
    }
}

/// Analyses a trace.
pub fn analyse(trace: &Trace) -> Result<RunAnalysis, AnalyzeError> {
    let config = trace.config()?;
    let (first, last) = match (trace.robots.first(), trace.robots.last()) {
        (Some(f), Some(l)) => (f, l),
        _ => {
            return Err(match &trace.decode_error {
                Some(first) => AnalyzeError::Undecodable {
                    path: trace.path.clone(),
                    first: first.clone(),
                },
                None => AnalyzeError::NoTicks(trace.path.clone()),
            })
        }
    };
    let phases = config.schedule.phases();
    let mut series = Series {
        first_tick: first.tick,
        ..Series::default()
    };
    let mut share_sum = vec![0.0f64; phases.len()];
    let mut share_ticks = vec![0u64; phases.len()];
    let mut wandering_total = 0u64;
    for m in &trace.robots {
        let mut foraged = [0u32; 2];
        let mut changes = [0u32; 2];
        let mut red = 0usize;
        let mut wander = 0u32;
        for r in &m.robots {
            foraged[0] += r.foraged[0];
            foraged[1] += r.foraged[1];
            changes[0] += r.changes_to[0];
            changes[1] += r.changes_to[1];
            red += (r.color == Color::Red) as usize;
            wander += (r.behaviour == BehaviourName::Wander) as u32;
        }
        // As the world counts: the state after step t-1 -> t, in the phase of tick t-1.
        let share = red as f64 / m.robots.len().max(1) as f64;
        if m.tick >= 1 {
            let phase = config.schedule.phase_of(m.tick - 1);
            share_sum[phase] += share;
            share_ticks[phase] += 1;
        }
        if m.tick > 0 {
            wandering_total += wander as u64;
        }
        series.foraged.push(foraged);
        series.changes.push(changes);
        series.red_share.push(share);
        series.wandering.push(wander);
    }
    let mut robots = Vec::with_capacity(last.robots.len());
    let mut foraged = PerColor::default();
    let mut changes = TaskChanges::default();
    for r in &last.robots {
        foraged.red += r.foraged[0] as u64;
        foraged.green += r.foraged[1] as u64;
        changes.to_red += r.changes_to[0] as u64;
        changes.to_green += r.changes_to[1] as u64;
        robots.push(RobotSummary {
            id: r.id,
            foraged_red: r.foraged[0],
            foraged_green: r.foraged[1],
            changes_to_red: r.changes_to[0],
            changes_to_green: r.changes_to[1],
            final_color: r.color,
            thresholds: r.thresholds.map(f64::from),
            commands_rejected: r.rejected,
            commands_missed: r.missed,
        });
    }
    let mut rejected: BTreeMap<String, u64> = BTreeMap::new();
    let mut grasps = [0u64; 2];
    let mut switches = [0u64; 2];
    let mut faults = Faults::default();
    for m in &trace.events {
        for e in &m.events {
            match e {
                EventJson::Rejected { reason, .. } => {
                    *rejected.entry(reason.to_string()).or_default() += 1
                }
                // The first message's step is already in its counters (the base).
                EventJson::Grasp { color, .. } if m.tick > first.tick => grasps[color.index()] += 1,
                EventJson::ColorChange { to, .. } if m.tick > first.tick => {
                    switches[to.index()] += 1
                }
                EventJson::AgentJoined { .. } if m.tick > first.tick => faults.restarts += 1,
                EventJson::AgentLeft { .. } => faults.agents_lost += 1,
                _ => {}
            }
        }
    }
    let base = (&series.foraged[0], &series.changes[0]);
    let events_match = grasps[0] + base.0[0] as u64 == foraged.red
        && grasps[1] + base.0[1] as u64 == foraged.green
        && switches[0] + base.1[0] as u64 == changes.to_red
        && switches[1] + base.1[1] as u64 == changes.to_green;
    let commands_missed = last.robots.iter().map(|r| r.missed as u64).sum();
    faults.ticks_missed = commands_missed;
    faults.commands_rejected = last.robots.iter().map(|r| r.rejected as u64).sum();
    let first_phase_share = phases
        .get(1)
        .map(|p| p.start)
        .or(Some(config.steps))
        .and_then(|end| {
            let k = end.checked_sub(series.first_tick)? as usize;
            let f = series.foraged.get(k.min(series.foraged.len() - 1))?;
            let total = f[0] + f[1];
            (total > 0 && series.first_tick == 0).then(|| f[0] as f64 / total as f64)
        });
    let ticks_written = trace.robots.len() as f64 * config.robots as f64;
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
    let aborted = last.tick < config.steps;
    Ok(RunAnalysis {
        engine,
        ticks: last.tick,
        aborted,
        foraged,
        task_changes: changes,
        red_robot_share: RedShare {
            per_phase_mean: share_sum
                .iter()
                .zip(&share_ticks)
                .map(|(s, &k)| if k == 0 { 0.0 } else { s / k as f64 })
                .collect(),
            per_phase_target: phases.iter().map(|p| p.red_share).collect(),
            final_share: *series.red_share.last().unwrap_or(&0.0),
        },
        robots,
        state_digest: end.and_then(|e| e.get("state_digest").cloned()),
        agents: Agents { processes },
        ticks_per_second: end.and_then(|e| e.get("ticks_per_second")?.parse().ok()),
        commands_rejected: rejected,
        commands_missed,
        faults,
        recording: TraceInfo {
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
            events_match_counters: events_match,
            wandering_robot_ticks: wandering_total,
            first_phase_red_foraged_share: first_phase_share,
            scenario_source: trace.scenario.get("scenario_source").cloned(),
        },
        config,
        series,
    })
}
