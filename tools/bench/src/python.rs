//! The Python agents' rows of `swarm bench`: the paper scenario through `swarm run
//! --agent-cmd`, in 1 and 2 agent processes, no recording, beside the Rust agents' `runtime`
//! rows: `python-agent` runs the wander-and-forage example (`PYTHON examples/python/wander.py`,
//! from the current folder), `python-package` the package with a controller that does
//! nothing (`PYTHON -m swarmlab`: the package's own cost). Each agent runs with `--stats` and
//! reports the package's own time per tick (receiving the frames, the views, loaning,
//! filling and sending the commands, waking the world; not the controller's code), which the
//! row keeps as the mean over agents and repetitions.

use super::{parse_json, procs, scenario_args, tps_of, Row, PAPER};
use std::process::Command;
use std::time::Duration;

/// The Python interpreter unless `swarm bench --python` names another.
pub const DEFAULT_PYTHON: &str = "python3";

/// The rows' kinds and the agent command of each, after the interpreter.
pub const ROWS: [(&str, &str); 2] = [
    ("python-agent", "examples/python/wander.py"),
    ("python-package", "-m swarmlab"),
];

/// Agent process counts of the Python rows.
pub const AGENTS: [u32; 2] = [1, 2];

/// The package times per tick that the agents printed on standard error (`swarmlab agent:
/// N ticks, package overhead X us per tick, of which waking the world Y us`): (X, Y) each.
pub fn package_us(stderr: &str) -> Vec<(f64, f64)> {
    let num = |s: &str| s.trim().parse::<f64>().ok();
    stderr
        .lines()
        .filter_map(|l| {
            let rest = l.split_once("package overhead ")?.1;
            let (x, rest) = rest.split_once(" us per tick, of which waking the world ")?;
            Some((num(x)?, num(rest.strip_suffix(" us")?)?))
        })
        .collect()
}

/// One Python row of kind `kind`: `agents` processes of `cmd`, `steps` ticks, `reps` times.
pub fn row(
    exe: &std::path::Path,
    kind: &str,
    cmd: &str,
    agents: u32,
    steps: u64,
    reps: usize,
) -> Row {
    let mut row = Row::new(kind, PAPER, agents, false, steps);
    row.agent_cmd = Some(cmd.to_string());
    let result = (|| -> anyhow::Result<()> {
        let mut tps = Vec::new();
        let mut package = Vec::new();
        for _ in 0..reps {
            let mut c = Command::new(exe);
            c.args([
                "run",
                "--json",
                "--no-record",
                "--agents",
                &agents.to_string(),
            ])
            .args(["--agent-cmd", &format!("{cmd} --stats")]);
            scenario_args(&mut c, PAPER, steps);
            let timeout = Duration::from_secs(120 + steps / 10);
            let (out, peaks) = procs::run_sampled(
                c,
                "swarm run",
                1 + agents as usize,
                Duration::from_millis(100),
                timeout,
            )?;
            let v = parse_json(&out, "swarm run --agent-cmd")?;
            if v["commands_missed"].as_u64() != Some(0) {
                anyhow::bail!(
                    "the Python agents missed deadlines: {}",
                    v["commands_missed"]
                );
            }
            tps.push(tps_of(&v)?);
            package.extend(package_us(&String::from_utf8_lossy(&out.stderr)));
            let world = peaks.max("world-server");
            row.peak_rss_world_bytes = row.peak_rss_world_bytes.max(world);
            let agent = peaks.max_prefixed("python");
            row.peak_rss_agent_bytes = row.peak_rss_agent_bytes.max(agent);
        }
        if !package.is_empty() {
            let n = package.len() as f64;
            row.python_package_us_per_tick = Some(package.iter().map(|p| p.0).sum::<f64>() / n);
            row.python_waking_us_per_tick = Some(package.iter().map(|p| p.1).sum::<f64>() / n);
        }
        row.set_rates(tps);
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!(
            "{e:#} (is the swarmlab package installed for this python (swarm bench --python), and examples/python/ in the current folder? see README, Python agents)"
        ));
    }
    row
}

#[cfg(test)]
mod tests {
    #[test]
    fn package_times_are_read_from_every_agent() {
        let err = "swarmlab agent: 1000 ticks, package overhead 31.5 us per tick, of which \
                   waking the world 20.5 us\nother\nswarmlab agent: 1000 ticks, package \
                   overhead 28.5 us per tick, of which waking the world 19 us\n";
        assert_eq!(super::package_us(err), vec![(31.5, 20.5), (28.5, 19.0)]);
    }
}
