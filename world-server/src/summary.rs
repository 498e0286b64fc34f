//! The world's run summary: its robots' counters and the phase shares it folded while
//! stepping, through the protocol's one fold ([`swarmlab_protocol::summary`]), so every
//! engine and the trace analysis report the same way.

use crate::world::World;
use swarmlab_protocol::summary::{fold, rejections_by_name, Agents, RobotTally};
use swarmlab_protocol::RunSummary;

/// Summarises `world` as it stands: `engine` is `multi-process` or `in-process`,
/// `processes` the agent processes that ran (0 in-process).
pub fn summarise(world: &World, engine: &str, processes: u32, ticks_per_second: f64) -> RunSummary {
    let stats = world.stats();
    let tallies = world.robots().iter().enumerate().map(|(i, r)| RobotTally {
        id: i as u32,
        color: r.color,
        foraged: r.foraged,
        changes_to: r.changes_to,
        thresholds: r.report.thresholds,
        rejected: r.rejected,
        missed: r.missed,
        odometry: r.odometry,
        shots: r.report.shots,
    });
    let mut s = fold(world.config(), world.tick(), tallies, &stats.red_shares);
    s.engine = engine.to_string();
    s.state_digest = Some(world.digest_hex());
    s.agents = Agents { processes };
    s.ticks_per_second = Some(ticks_per_second);
    s.commands_rejected = rejections_by_name(&stats.rejections);
    s
}
