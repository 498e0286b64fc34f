//! `runtime-zenoh-netns` rows (`swarm bench --netns`): the paper scenario with the world in
//! one network namespace and its K agents in another, over Zenoh across the veth pair that
//! joins them ([`swarmlab_proc::netns`]), as two machines on one. In the world's namespace
//! `swarm run --remote-agents 0,..,K-1 --zenoh-listen` starts the world and waits; in the
//! agents' namespace the bench starts the K `robot-agent --zenoh-connect`s. Each repetition
//! is one of a pair, after the same run on the loopback (`swarm run --transport zenoh`), and
//! the note gives the median of netns ÷ loopback over the pairs: a shared machine slows
//! both runs of a pair alike, while rows measured minutes apart may meet different loads.
//! The pair is made
//! once for the rows and deleted when they are done, on every exit path (its drop; a
//! Ctrl-C stops the bench between repetitions and so drops it too). Needs root: without it
//! the rows say why and are skipped.

use super::{median, parse_json, procs, scenario_args, tps_of, Row, PAPER};
use anyhow::Context;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use swarmlab_proc::netns::Pair;
use swarmlab_proc::Children;
use swarmlab_protocol::names::RunPrefix;

/// The kind of the rows.
pub const KIND: &str = "runtime-zenoh-netns";
/// The first port the world listens on in its namespace (nothing else listens there); each
/// repetition takes the next, so none waits for the last one's socket to close.
const FIRST_PORT: u16 = 7447;

/// The rows for each agent count of `agents` (`steps` ticks, `reps` repetitions), measured
/// while `stop` is not set.
pub fn rows(
    exe: &std::path::Path,
    agents: &[u32],
    steps: u64,
    reps: usize,
    stop: &AtomicBool,
    mut row: impl FnMut(Row),
) {
    let pair = Pair::make("b");
    let mut port = FIRST_PORT;
    for &k in agents {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let mut r = Row::new(KIND, PAPER, k, false, steps);
        match &pair {
            Err(why) => {
                r.skipped = Some(format!(
                    "needs root to make a pair of network namespaces ({why}); run `swarm bench --netns` as root"
                ));
            }
            Ok(pair) => {
                if let Err(e) = measure(exe, pair, &mut r, &mut port, reps, stop) {
                    r.skipped = Some(format!("{e:#}"));
                }
            }
        }
        row(r);
    }
}

fn measure(
    exe: &std::path::Path,
    pair: &Pair,
    row: &mut Row,
    port: &mut u16,
    reps: usize,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    let agent_bin = swarmlab_proc::find_binary("robot-agent")?;
    let cwd = std::env::current_dir().context("the current folder")?;
    let (k, steps) = (row.agents, row.steps);
    let mut tps = Vec::new();
    for _ in 0..reps {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        // The pair's loopback half: the same run with every agent over Zenoh on the loopback.
        let mut lo = Command::new(exe);
        lo.args(["run", "--json", "--no-record", "-q", "--transport", "zenoh"])
            .args(["--agents", &k.to_string()]);
        scenario_args(&mut lo, PAPER, steps);
        let (out, _) = procs::run_sampled(
            lo,
            "swarm run (loopback)",
            0,
            Duration::from_secs(3600),
            Duration::from_secs(120 + steps / 10),
        )?;
        let loopback = tps_of(&parse_json(&out, "swarm run (loopback)")?)?;

        let run = RunPrefix::unique("bench-ns");
        let endpoint = pair.world_endpoint(*port);
        *port += 1;
        let blocks: Vec<String> = (0..k).map(|b| b.to_string()).collect();
        let mut world = pair.in_world(exe, &cwd);
        world
            .args(["run", "--json", "--no-record", "-q"])
            .args(["--run-prefix", &run.to_string()])
            .args(["--agents", &k.to_string()])
            .args(["--remote-agents", &blocks.join(",")])
            .args(["--zenoh-listen", &endpoint, "--zenoh-allow-remote"]);
        scenario_args(&mut world, PAPER, steps);
        // The agents first: each tries again until the world listens.
        let mut kids = Children::default();
        for b in 0..k {
            let mut a: Command = pair.in_agents(&agent_bin, &cwd);
            a.args(["--run", &run.to_string(), "--agent", &b.to_string()])
                .args(["--zenoh-connect", &endpoint, "--connect-timeout", "60"])
                .stdout(Stdio::null())
                .stderr(Stdio::null());
            kids.spawn("robot-agent", a)?;
        }
        // The world, swarm run and the K agents are all this process's descendants.
        let (out, peaks) = procs::run_sampled_under(
            world,
            "swarm run (world's namespace)",
            2 + k as usize,
            Duration::from_millis(100),
            Duration::from_secs(120 + steps / 10),
            Some(std::process::id()),
        )?;
        kids.wait_all(Duration::from_secs(10));
        let v = parse_json(&out, "swarm run")?;
        let t = tps_of(&v)?;
        tps.push(t);
        row.pair_ratios.push(t / loopback);
        let world = peaks.max("world-server");
        let total = world.unwrap_or(0) + peaks.sum("robot-agent");
        row.peak_rss_bytes = row.peak_rss_bytes.max(Some(total));
        row.peak_rss_world_bytes = row.peak_rss_world_bytes.max(world);
        row.peak_rss_agent_bytes = row.peak_rss_agent_bytes.max(peaks.max("robot-agent"));
    }
    row.set_rates(tps);
    row.netns_ratio = median(&row.pair_ratios);
    Ok(())
}
