//! `summary`: the run summary, the paper's headline figures, and the one fold that makes it
//! from robots' states tick by tick. The world folds its own state as it steps; the analysis
//! folds the `/robots` messages of a trace; both get the same [`RunSummary`], which is what
//! `swarm run --json`, `summary.json` and both reports print.

use crate::energy::{EnergyCounts, EnergySummary, EnergyTerms};
use crate::{Color, Config, Rejection, RobotRecord, Schedule};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A count per colour.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PerColor {
    /// Red.
    pub red: u64,
    /// Green.
    pub green: u64,
}

/// Colour changes, by the colour switched to.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TaskChanges {
    /// Switches to red.
    pub to_red: u64,
    /// Switches to green.
    pub to_green: u64,
}

impl TaskChanges {
    /// Both directions together.
    pub fn total(&self) -> u64 {
        self.to_red + self.to_green
    }
}

/// The share of robots foraging red.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RedShare {
    /// Mean over the ticks of each schedule phase (0 for a phase the run never reached).
    pub per_phase_mean: Vec<f64>,
    /// The puck red share each phase asks for, beside it.
    pub per_phase_target: Vec<f64>,
    /// At the end of the run.
    #[serde(rename = "final")]
    pub final_share: f64,
}

/// One robot's counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSummary {
    /// Robot id.
    pub id: u32,
    /// Red pucks foraged.
    pub foraged_red: u32,
    /// Green pucks foraged.
    pub foraged_green: u32,
    /// Switches to red.
    pub changes_to_red: u32,
    /// Switches to green.
    pub changes_to_green: u32,
    /// Colour at the end.
    pub final_color: Color,
    /// Response thresholds `[θ_red, θ_green]` its controller reported.
    pub thresholds: [f64; 2],
    /// Commands refused.
    pub commands_rejected: u32,
    /// Ticks without a command in time.
    pub commands_missed: u32,
    /// Distance travelled, metres (to the millimetre).
    #[serde(default)]
    pub distance: f64,
    /// Camera shots taken.
    #[serde(default)]
    pub shots: u32,
    /// Energy spent (see [`crate::energy`]).
    #[serde(default)]
    pub energy: f64,
}

/// The processes that ran.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Agents {
    /// Agent processes (0 for the in-process engine).
    pub processes: u32,
}

/// Faults during the run. Robot-ticks without a command are the summary's
/// `commands_missed`, not repeated here.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Faults {
    /// Agent processes killed by fault injection (counted by the launcher; 0 in a trace).
    pub kills: u64,
    /// Agent processes that joined again after their block went offline.
    pub restarts: u64,
    /// Agent blocks the world found dead.
    pub agents_lost: u64,
    /// Commands refused, all reasons (the total of the summary's `commands_rejected`).
    pub commands_rejected: u64,
    /// The launcher's fault injections and restarts, in order.
    #[serde(default)]
    pub log: Vec<FaultLog>,
}

/// One kill, crash or restart, as the launcher saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultLog {
    /// The world's tick when it happened (as last reported by the world's status).
    pub tick: u64,
    /// `kill`, `crash`, `restart`, or `restarts-exhausted` (it crashed with no restart left).
    pub action: String,
    /// The agent block.
    pub agent: u32,
}

/// The summary of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The validated scenario.
    pub config: Config,
    /// `multi-process` or `in-process`.
    pub engine: String,
    /// Ticks stepped.
    pub ticks: u64,
    /// Whether the run was stopped before its last tick.
    pub aborted: bool,
    /// Pucks foraged per colour.
    pub foraged: PerColor,
    /// Colour changes of all robots.
    pub task_changes: TaskChanges,
    /// Share of red robots.
    pub red_robot_share: RedShare,
    /// Per-robot counts, in id order.
    pub robots: Vec<RobotSummary>,
    /// Hex digest of the world state over every tick; `null` for a trace that did not end
    /// normally (the world sends it with its final sample).
    pub state_digest: Option<String>,
    /// The processes that ran.
    pub agents: Agents,
    /// Wall-clock ticks per second of the stepping loop, if known.
    pub ticks_per_second: Option<f64>,
    /// Commands refused, by reason.
    pub commands_rejected: BTreeMap<String, u64>,
    /// Robot-ticks without a command in time (deadline missed or agent offline).
    pub commands_missed: u64,
    /// Faults during the run.
    pub faults: Faults,
    /// The energy account of every robot together.
    #[serde(default)]
    pub energy: EnergySummary,
}

impl RunSummary {
    /// Total colour changes.
    pub fn total_changes(&self) -> u64 {
        self.task_changes.total()
    }

    /// The model's name.
    pub fn model(&self) -> &'static str {
        self.config.model.name()
    }
}

/// What the summary needs of one robot at one tick: the cumulative counters every robot
/// record carries, whether it comes from the world's memory or from a trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotTally {
    /// Robot id.
    pub id: u32,
    /// The colour it forages.
    pub color: Color,
    /// Pucks foraged so far `[red, green]`.
    pub foraged: [u32; 2],
    /// Colour changes so far to `[red, green]`.
    pub changes_to: [u32; 2],
    /// Response thresholds θ `[red, green]`.
    pub thresholds: [f32; 2],
    /// Commands refused so far.
    pub rejected: u32,
    /// Ticks without a command in time so far.
    pub missed: u32,
    /// Distance travelled so far, metres.
    pub odometry: f64,
    /// Camera shots taken so far.
    pub shots: u32,
}

impl From<&RobotRecord> for RobotTally {
    fn from(r: &RobotRecord) -> RobotTally {
        RobotTally {
            id: r.robot,
            color: Color::from_wire(r.color).unwrap_or(Color::Green),
            foraged: r.foraged,
            changes_to: r.changes_to,
            thresholds: r.report.thresholds,
            rejected: r.rejected,
            missed: r.missed,
            odometry: r.odometry,
            shots: r.report.shots,
        }
    }
}

/// Share of `robots` foraging red (0 for none).
pub fn red_share(robots: impl IntoIterator<Item = Color>) -> f64 {
    let (mut red, mut all) = (0usize, 0usize);
    for c in robots {
        red += (c == Color::Red) as usize;
        all += 1;
    }
    red as f64 / all.max(1) as f64
}

/// The mean share of red robots per schedule phase, folded tick by tick: the state after
/// the step from tick `t − 1` to `t` counts in the phase of tick `t − 1`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhaseShares {
    /// Per phase: sum over its ticks of the share of red robots.
    sum: Vec<f64>,
    /// Per phase: ticks counted.
    ticks: Vec<u64>,
}

impl PhaseShares {
    /// Nothing counted yet, one slot per phase of `schedule`.
    pub fn new(schedule: &Schedule) -> PhaseShares {
        let n = schedule.phases().len();
        PhaseShares {
            sum: vec![0.0; n],
            ticks: vec![0; n],
        }
    }

    /// Counts `share`, the red share of the state after `tick` steps (`tick = 0`, the
    /// initial state, is not counted).
    pub fn add(&mut self, schedule: &Schedule, tick: u64, share: f64) {
        if tick >= 1 {
            let phase = schedule.phase_of(tick - 1);
            self.sum[phase] += share;
            self.ticks[phase] += 1;
        }
    }

    /// Ticks counted per phase.
    pub fn ticks(&self) -> &[u64] {
        &self.ticks
    }

    /// The mean per phase; 0 for a phase with no tick counted.
    pub fn means(&self) -> Vec<f64> {
        self.sum
            .iter()
            .zip(&self.ticks)
            .map(|(s, &n)| if n == 0 { 0.0 } else { s / n as f64 })
            .collect()
    }
}

/// Counts per rejection reason (indexed by [`Rejection::code`]) as the summary's map,
/// reasons that never happened left out.
pub fn rejections_by_name(counts: &[u64; Rejection::ALL.len()]) -> BTreeMap<String, u64> {
    Rejection::ALL
        .iter()
        .zip(counts)
        .filter(|(_, &n)| n > 0)
        .map(|(r, &n)| (r.name().to_string(), n))
        .collect()
}

/// The summary of a run from its scenario, the robots' final states and the phase shares
/// folded over its ticks. What only the caller knows (engine, processes, digest, speed,
/// rejections by reason, faults beyond the counters) is left at its default for the caller
/// to fill in; `aborted` compares the last tick with the scenario's steps.
pub fn fold(
    config: &Config,
    tick: u64,
    last: impl IntoIterator<Item = RobotTally>,
    shares: &PhaseShares,
) -> RunSummary {
    let mut foraged = PerColor::default();
    let mut changes = TaskChanges::default();
    let mut robots = Vec::with_capacity(config.robots as usize);
    let (mut missed, mut rejected) = (0u64, 0u64);
    let mut energy = EnergyTerms::default();
    for r in last {
        let counts = EnergyCounts {
            distance_mm: EnergyCounts::millimetres(r.odometry),
            shots: r.shots as u64,
            grasps: r.foraged[0] as u64 + r.foraged[1] as u64,
            switches: r.changes_to[0] as u64 + r.changes_to[1] as u64,
        };
        let terms = config.energy.account(&counts);
        energy.add(&terms);
        foraged.red += r.foraged[0] as u64;
        foraged.green += r.foraged[1] as u64;
        changes.to_red += r.changes_to[0] as u64;
        changes.to_green += r.changes_to[1] as u64;
        missed += r.missed as u64;
        rejected += r.rejected as u64;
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
            distance: counts.distance_mm as f64 / 1000.0,
            shots: r.shots,
            energy: terms.total(),
        });
    }
    let total = energy.total();
    let energy = EnergySummary {
        total,
        terms: energy,
        pucks_per_energy: (total > 0.0).then(|| (foraged.red + foraged.green) as f64 / total),
    };
    RunSummary {
        config: config.clone(),
        engine: String::new(),
        ticks: tick,
        aborted: tick < config.steps,
        foraged,
        task_changes: changes,
        red_robot_share: RedShare {
            per_phase_mean: shares.means(),
            per_phase_target: config
                .schedule
                .phases()
                .iter()
                .map(|p| p.red_share)
                .collect(),
            final_share: red_share(robots.iter().map(|r| r.final_color)),
        },
        robots,
        state_digest: None,
        agents: Agents::default(),
        ticks_per_second: None,
        commands_rejected: BTreeMap::new(),
        commands_missed: missed,
        faults: Faults {
            commands_rejected: rejected,
            ..Faults::default()
        },
        energy,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;

    fn config() -> Config {
        Scenario {
            robots: Some(2),
            pucks: Some(2),
            steps: Some(4),
            agents: Some(1),
            schedule: Some("0:0.5,2:1".into()),
            ..Scenario::default()
        }
        .validate()
        .unwrap()
    }

    fn tally(id: u32, color: Color, foraged: [u32; 2], changes_to: [u32; 2]) -> RobotTally {
        RobotTally {
            id,
            color,
            foraged,
            changes_to,
            thresholds: [0.25, 0.75],
            rejected: id,
            missed: 2 * id,
            odometry: 1.5 + id as f64,
            shots: 3,
        }
    }

    #[test]
    fn a_tick_counts_in_the_phase_of_the_step_that_led_to_it() {
        let c = config();
        let mut s = PhaseShares::new(&c.schedule);
        for (tick, share) in [(0, 0.9), (1, 0.0), (2, 0.5), (3, 1.0), (4, 0.5)] {
            s.add(&c.schedule, tick, share);
        }
        // Ticks 1 and 2 come from steps 0 and 1 (phase 1); 3 and 4 from steps 2 and 3.
        assert_eq!(s.ticks(), &[2, 2]);
        assert_eq!(s.means(), vec![0.25, 0.75]);
    }

    #[test]
    fn a_phase_never_reached_reads_zero() {
        let c = config();
        let mut s = PhaseShares::new(&c.schedule);
        s.add(&c.schedule, 1, 1.0);
        assert_eq!(s.means(), vec![1.0, 0.0]);
    }

    #[test]
    fn the_fold_adds_up_the_final_counters() {
        let c = config();
        let mut s = PhaseShares::new(&c.schedule);
        s.add(&c.schedule, 1, 0.5);
        let sum = fold(
            &c,
            3,
            [
                tally(0, Color::Red, [3, 1], [1, 0]),
                tally(1, Color::Green, [0, 2], [2, 3]),
            ],
            &s,
        );
        assert_eq!(sum.foraged, PerColor { red: 3, green: 3 });
        assert_eq!(
            sum.task_changes,
            TaskChanges {
                to_red: 3,
                to_green: 3
            }
        );
        assert_eq!(sum.total_changes(), 6);
        assert_eq!(sum.red_robot_share.final_share, 0.5);
        assert_eq!(sum.red_robot_share.per_phase_target, vec![0.5, 1.0]);
        assert_eq!(sum.commands_missed, 2);
        assert_eq!(sum.faults.commands_rejected, 1);
        assert_eq!(sum.robots[1].thresholds, [0.25, 0.75]);
        // Energy, default coefficients (1 per m, 0.1 per shot, 1 per grasp, 10 per change):
        // robot 0: 1.5 + 0.3 + 4 + 10 = 15.8; robot 1: 2.5 + 0.3 + 2 + 50 = 54.8.
        assert!((sum.robots[0].energy - 15.8).abs() < 1e-9);
        assert!((sum.robots[1].energy - 54.8).abs() < 1e-9);
        assert_eq!(sum.robots[1].distance, 2.5);
        assert!((sum.energy.total - 70.6).abs() < 1e-9);
        assert!((sum.energy.terms.switches - 60.0).abs() < 1e-9);
        assert!((sum.energy.pucks_per_energy.unwrap() - 6.0 / 70.6).abs() < 1e-12);
        assert!(sum.aborted, "3 of 4 ticks");
    }

    #[test]
    fn rejections_by_name_leaves_out_reasons_that_never_happened() {
        let mut counts = [0u64; Rejection::ALL.len()];
        counts[Rejection::PuckTooFar.code() as usize] = 4;
        let m = rejections_by_name(&counts);
        assert_eq!(m.len(), 1);
        assert_eq!(m["puck_too_far"], 4);
    }
}
