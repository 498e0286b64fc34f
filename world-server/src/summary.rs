//! The run summary: the paper's headline figures, as `swarm run` prints them and `--json`
//! emits them. Computed from the world alone, so every engine reports the same way.

use crate::events::Rejection;
use crate::world::World;
use serde::{Deserialize, Serialize};
use services::Config;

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

/// The share of robots foraging red.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RedShare {
    /// Mean over the ticks of each schedule phase.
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
    pub final_color: services::Color,
    /// Response thresholds `[θ_red, θ_green]` its controller reported.
    pub thresholds: [f64; 2],
    /// Commands refused.
    pub commands_rejected: u32,
    /// Ticks without a command in time.
    pub commands_missed: u32,
}

/// The processes that ran.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Agents {
    /// Agent processes (0 for the in-process engine).
    pub processes: u32,
}

/// Faults during the run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Faults {
    /// Agent processes killed by fault injection (counted by the launcher).
    pub kills: u64,
    /// Agent processes that joined again after their block went offline.
    pub restarts: u64,
    /// Agent blocks the world found dead.
    pub agents_lost: u64,
    /// Robot-ticks without a command from the robot's agent (deadline missed or offline).
    pub ticks_missed: u64,
    /// Commands refused, all reasons.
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
    /// `kill`, `crash` or `restart`.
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
    /// Hex digest of the world state over every tick.
    pub state_digest: String,
    /// The processes that ran.
    pub agents: Agents,
    /// Wall-clock ticks per second of the stepping loop.
    pub ticks_per_second: f64,
    /// Commands refused, by reason.
    pub commands_rejected: std::collections::BTreeMap<String, u64>,
    /// Robot-ticks without a command in time.
    pub commands_missed: u64,
    /// Faults during the run.
    pub faults: Faults,
}

impl RunSummary {
    /// Summarises `world` as it stands.
    pub fn of(world: &World, engine: &str, processes: u32, ticks_per_second: f64) -> RunSummary {
        let stats = world.stats();
        let mut foraged = PerColor::default();
        let mut changes = TaskChanges::default();
        let robots = world
            .robots()
            .iter()
            .enumerate()
            .map(|(i, r)| {
                foraged.red += r.foraged[0] as u64;
                foraged.green += r.foraged[1] as u64;
                changes.to_red += r.changes_to[0] as u64;
                changes.to_green += r.changes_to[1] as u64;
                RobotSummary {
                    id: i as u32,
                    foraged_red: r.foraged[0],
                    foraged_green: r.foraged[1],
                    changes_to_red: r.changes_to[0],
                    changes_to_green: r.changes_to[1],
                    final_color: r.color,
                    thresholds: r.report.thresholds.map(f64::from),
                    commands_rejected: r.rejected,
                    commands_missed: r.missed,
                }
            })
            .collect();
        let per_phase_mean = stats
            .red_share_sum
            .iter()
            .zip(&stats.phase_ticks)
            .map(|(s, &n)| if n == 0 { 0.0 } else { s / n as f64 })
            .collect();
        let commands_rejected = Rejection::ALL
            .iter()
            .zip(stats.rejections.iter())
            .filter(|(_, &n)| n > 0)
            .map(|(r, &n)| (r.name().to_string(), n))
            .collect();
        RunSummary {
            config: world.config().clone(),
            engine: engine.to_string(),
            ticks: world.tick(),
            aborted: !world.finished(),
            foraged,
            task_changes: changes,
            red_robot_share: RedShare {
                per_phase_mean,
                per_phase_target: world
                    .schedule()
                    .phases()
                    .iter()
                    .map(|p| p.red_share)
                    .collect(),
                final_share: world.red_robot_share(),
            },
            robots,
            state_digest: world.digest_hex(),
            agents: Agents { processes },
            ticks_per_second,
            faults: Faults {
                ticks_missed: world.robots().iter().map(|r| r.missed as u64).sum(),
                commands_rejected: stats.rejections.iter().sum(),
                ..Faults::default()
            },
            commands_rejected,
            commands_missed: world.robots().iter().map(|r| r.missed as u64).sum(),
        }
    }

    /// Total colour changes.
    pub fn total_changes(&self) -> u64 {
        self.task_changes.to_red + self.task_changes.to_green
    }
}
