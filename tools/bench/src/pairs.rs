//! The cost of recording, measured as a ratio in one bench run: alternating unrecorded and
//! recorded runs of the paper scenario (a shared machine slows both alike; every other pair
//! starts with the recorded run), the median of the pairs' ratios.

use super::{median, parse_json, scenario_args, tps_of, RecordFlags, Row, TempFile, PAPER};
use std::process::Command;

/// `pairs` pairs of a `--no-record` and a `--record` run of the paper scenario in `agents`
/// agent processes (0: in-process), unrecorded first in even pairs and recorded first in
/// odd ones; the row's rates are the recorded runs', its `recording_ratio` the median of
/// recorded ÷ unrecorded over the pairs.
pub(super) fn recording_cost_row(
    exe: &std::path::Path,
    agents: u32,
    steps: u64,
    pairs: usize,
    flags: &RecordFlags,
) -> Row {
    let mut row = Row::new("recording-cost", PAPER, agents, true, steps);
    if !(flags.record && flags.no_record) {
        row.skipped = Some("this build's swarm run has no --record PATH / --no-record".into());
        return row;
    }
    let result = (|| -> anyhow::Result<()> {
        let mut recorded = Vec::new();
        for i in 0..pairs {
            let trace = TempFile(std::env::temp_dir().join(format!(
                "swarmlab-bench-pair-{}-{agents}-{i}.mcap",
                std::process::id()
            )));
            // Every other pair runs the recorded run first, so a drift of the machine or
            // a cost of running second falls on both sides alike.
            let (off, on) = if i % 2 == 0 {
                let off = run_once(exe, agents, steps, None)?;
                (off, run_once(exe, agents, steps, Some(&trace.0))?)
            } else {
                let on = run_once(exe, agents, steps, Some(&trace.0))?;
                (run_once(exe, agents, steps, None)?, on)
            };
            if let Ok(m) = std::fs::metadata(&trace.0) {
                let robot_ticks = f64::from(PAPER.0) * (steps + 1) as f64;
                row.trace_bytes_per_robot_tick = Some(m.len() as f64 / robot_ticks);
            }
            row.pair_ratios.push(on / off);
            recorded.push(on);
        }
        row.recording_ratio = median(&row.pair_ratios);
        row.set_rates(recorded);
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

fn run_once(
    exe: &std::path::Path,
    agents: u32,
    steps: u64,
    trace: Option<&std::path::Path>,
) -> anyhow::Result<f64> {
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--json", "--quiet"]);
    if agents == 0 {
        cmd.arg("--in-process");
    } else {
        cmd.args(["--agents", &agents.to_string()]);
    }
    scenario_args(&mut cmd, PAPER, steps);
    match trace {
        Some(p) => cmd.arg("--record").arg(p),
        None => cmd.arg("--no-record"),
    };
    let out = cmd.output()?;
    tps_of(&parse_json(&out, "swarm run")?)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_median_of_pairs() {
        assert_eq!(super::median(&[]), None);
        assert_eq!(super::median(&[0.9, 1.3, 0.7]), Some(0.9));
        assert_eq!(super::median(&[0.9, 1.3, 0.7, 1.0]), Some(0.95));
    }
}
