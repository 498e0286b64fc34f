//! The rows of `swarm bench` measured by running `swarm run` and `swarm bench-probe`
//! children: the runtime (shared memory or Zenoh), the in-process engine, the IPC floors and
//! the idle CPU; and the helpers the other rows share (the scenario's flags, a child's JSON
//! line, the median, a temporary trace).

use crate::{floor, procs, Row, PAPER};
use anyhow::{bail, Context};
use std::process::Command;
use std::time::{Duration, Instant};

/// Whether this build's `swarm run` knows `--record PATH` and `--no-record`.
#[derive(Debug, Clone, Copy)]
pub struct RecordFlags {
    pub(crate) record: bool,
    pub(crate) no_record: bool,
}

pub(crate) fn record_support(exe: &std::path::Path) -> RecordFlags {
    let help = Command::new(exe)
        .args(["run", "--help"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    RecordFlags {
        record: help.contains("--record"),
        no_record: help.contains("--no-record"),
    }
}

pub(crate) fn scenario_args(cmd: &mut Command, s: (u32, u32, f64), steps: u64) {
    cmd.args(["--robots", &s.0.to_string()])
        .args(["--pucks", &s.1.to_string()])
        .args(["--arena-radius", &format!("{:.4}", s.2)])
        .args(["--steps", &steps.to_string()]);
}

pub(crate) fn parse_json(
    out: &std::process::Output,
    what: &str,
) -> anyhow::Result<serde_json::Value> {
    if !out.status.success() {
        bail!(
            "{what} exited with {}: {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .with_context(|| format!("{what} printed no JSON"))?;
    serde_json::from_str(line).with_context(|| format!("parsing {what}'s JSON"))
}

pub(crate) fn tps_of(v: &serde_json::Value) -> anyhow::Result<f64> {
    v["ticks_per_second"]
        .as_f64()
        .context("the summary has no ticks_per_second")
}

/// The median of `xs`, `None` when it is empty.
pub(crate) fn median(xs: &[f64]) -> Option<f64> {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => None,
        n if n % 2 == 1 => Some(v[n / 2]),
        n => Some((v[n / 2 - 1] + v[n / 2]) / 2.0),
    }
}

/// A temporary trace path, removed on drop.
pub(crate) struct TempFile(pub(crate) std::path::PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

pub(crate) fn runtime_row(
    exe: &std::path::Path,
    s: (u32, u32, f64),
    agents: u32,
    record: bool,
    steps: u64,
    reps: usize,
    flags: &RecordFlags,
) -> Row {
    runtime_row_over(exe, "runtime", &[], s, agents, record, steps, reps, flags)
}

/// A runtime row whose `swarm run` gets `extra` flags (`--transport zenoh`), as `kind`.
#[allow(clippy::too_many_arguments)] // runtime_row's, and the row's kind and flags
pub(crate) fn runtime_row_over(
    exe: &std::path::Path,
    kind: &str,
    extra: &[&str],
    s: (u32, u32, f64),
    agents: u32,
    record: bool,
    steps: u64,
    reps: usize,
    flags: &RecordFlags,
) -> Row {
    let mut row = Row::new(kind, s, agents, record, steps);
    if record && !flags.record {
        row.skipped = Some("this build's swarm run has no --record PATH".into());
        return row;
    }
    let result = (|| -> anyhow::Result<()> {
        let mut tps = Vec::new();
        for rep in 0..reps {
            let mut cmd = Command::new(exe);
            cmd.args(["run", "--json", "--agents", &agents.to_string()]);
            cmd.args(extra);
            scenario_args(&mut cmd, s, steps);
            let trace = TempFile(
                std::env::temp_dir()
                    .join(format!("swarmlab-bench-{}-{rep}.mcap", std::process::id())),
            );
            if record {
                cmd.arg("--record").arg(&trace.0);
            } else if flags.no_record {
                cmd.arg("--no-record");
            }
            let expect = 1 + agents as usize + record as usize;
            let timeout = Duration::from_secs(120 + steps / 10);
            let (out, peaks) = procs::run_sampled(
                cmd,
                "swarm run",
                expect,
                Duration::from_millis(100),
                timeout,
            )?;
            let v = parse_json(&out, "swarm run")?;
            tps.push(tps_of(&v)?);
            let world = peaks.max("world-server");
            let agent = peaks.max("robot-agent");
            let total = world.unwrap_or(0) + peaks.sum("robot-agent");
            row.peak_rss_bytes = row.peak_rss_bytes.max(Some(total));
            row.peak_rss_world_bytes = row.peak_rss_world_bytes.max(world);
            row.peak_rss_agent_bytes = row.peak_rss_agent_bytes.max(agent);
            row.world_shm_mapped_bytes = row.world_shm_mapped_bytes.max(Some(peaks.world_shm.0));
            row.world_shm_resident_bytes =
                row.world_shm_resident_bytes.max(Some(peaks.world_shm.1));
            if record {
                row.peak_rss_recorder_bytes = row.peak_rss_recorder_bytes.max(peaks.max("swarm"));
                let bytes = std::fs::metadata(&trace.0)
                    .with_context(|| format!("the trace {}", trace.0.display()))?
                    .len();
                let ticks = v["ticks"].as_f64().unwrap_or(steps as f64).max(1.0);
                row.trace_bytes_per_robot_tick = Some(bytes as f64 / (ticks * s.0 as f64));
            }
        }
        row.set_rates(tps);
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

pub(crate) fn inprocess_row(
    exe: &std::path::Path,
    s: (u32, u32, f64),
    steps: u64,
    reps: usize,
) -> Row {
    let mut row = Row::new("inprocess", s, 0, false, steps);
    let result = (|| -> anyhow::Result<()> {
        let mut tps = Vec::new();
        for _ in 0..reps {
            let mut cmd = Command::new(exe);
            cmd.args(["bench-probe", "inprocess"]);
            scenario_args(&mut cmd, s, steps);
            let (out, _) = procs::run_sampled(
                cmd,
                "bench-probe inprocess",
                0,
                Duration::from_secs(3600),
                Duration::from_secs(600),
            )?;
            let v = parse_json(&out, "bench-probe inprocess")?;
            tps.push(tps_of(&v)?);
            let rss = v["peak_rss_bytes"].as_u64();
            row.peak_rss_bytes = row.peak_rss_bytes.max(rss);
            row.peak_rss_world_bytes = row.peak_rss_world_bytes.max(rss);
        }
        row.set_rates(tps);
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

pub(crate) fn floor_row(
    exe: &std::path::Path,
    transport: floor::Transport,
    robots: u32,
    agents: u32,
    ticks: u64,
    reps: usize,
) -> Row {
    let kind = match transport {
        floor::Transport::Iceoryx2 => "floor-iceoryx2",
        floor::Transport::Iceoryx2Batched => "floor-iceoryx2-batched",
        floor::Transport::Uds => "floor-uds",
        floor::Transport::Zenoh => "floor-zenoh",
    };
    let mut row = Row::new(kind, (robots, 0, 0.0), agents, false, ticks);
    let result = (|| -> anyhow::Result<()> {
        let mut tps = Vec::new();
        for _ in 0..reps {
            let mut cmd = Command::new(exe);
            cmd.args(["bench-probe", "floor", "--transport"])
                .arg(match transport {
                    floor::Transport::Iceoryx2 => "iceoryx2",
                    floor::Transport::Iceoryx2Batched => "iceoryx2-batched",
                    floor::Transport::Uds => "uds",
                    floor::Transport::Zenoh => "zenoh",
                })
                .args(["--robots", &robots.to_string()])
                .args(["--agents", &agents.to_string()])
                .args(["--ticks", &ticks.to_string()]);
            let (out, _) = procs::run_sampled(
                cmd,
                "bench-probe floor",
                0,
                Duration::from_secs(3600),
                Duration::from_secs(120),
            )?;
            let v = parse_json(&out, "bench-probe floor")?;
            tps.push(tps_of(&v)?);
            let leader = v["leader_rss_bytes"].as_u64().unwrap_or(0);
            let agent = v["agent_rss_bytes"].as_u64().unwrap_or(0);
            row.peak_rss_bytes = row.peak_rss_bytes.max(Some(leader + agent * agents as u64));
            row.peak_rss_world_bytes = row.peak_rss_world_bytes.max(Some(leader));
            row.peak_rss_agent_bytes = row.peak_rss_agent_bytes.max(Some(agent));
        }
        row.set_rates(tps);
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}

/// Cores the world uses while one agent of a two-agent run is stopped (SIGSTOP) and the
/// world waits for it under a long deadline; the agent is continued and the run stopped.
pub(crate) fn idle_row(exe: &std::path::Path, flags: &RecordFlags) -> Row {
    let mut row = Row::new("idle-cpu", PAPER, 2, false, 0);
    let result = (|| -> anyhow::Result<()> {
        let mut cmd = Command::new(exe);
        cmd.args(["run", "--json", "--agents", "2", "--deadline-ms", "60000"]);
        scenario_args(&mut cmd, PAPER, 10_000_000);
        if flags.no_record {
            cmd.arg("--no-record");
        }
        cmd.stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        let mut kids = swarmlab_proc::Children::default();
        let i = kids.spawn("swarm run", cmd)?;
        let root = kids.get(i).pid();
        // Wait until the world and both agents are up and ticking.
        let until = Instant::now() + Duration::from_secs(20);
        let (world, agents) = loop {
            let pids = swarmlab_proc::procfs::descendants(root);
            let named = |n: &str| {
                pids.iter()
                    .copied()
                    .filter(|&p| swarmlab_proc::procfs::comm(p).as_deref() == Some(n))
                    .collect::<Vec<_>>()
            };
            let (w, a) = (named("world-server"), named("robot-agent"));
            if w.len() == 1
                && a.len() == 2
                && swarmlab_proc::procfs::cpu_seconds(w[0]).unwrap_or(0.0) > 0.05
            {
                break (w[0], a);
            }
            if Instant::now() >= until {
                bail!("the run did not start ticking within 20 s");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        // SAFETY: kill(2) on a process of our own run.
        unsafe { libc::kill(agents[0] as i32, libc::SIGSTOP) };
        let settle = Duration::from_millis(300);
        std::thread::sleep(settle);
        let window = Duration::from_secs(1);
        let w0 = swarmlab_proc::procfs::cpu_seconds(world).unwrap_or(0.0);
        let a0 = swarmlab_proc::procfs::cpu_seconds(agents[1]).unwrap_or(0.0);
        let t0 = Instant::now();
        std::thread::sleep(window);
        let w1 = swarmlab_proc::procfs::cpu_seconds(world).unwrap_or(0.0);
        let a1 = swarmlab_proc::procfs::cpu_seconds(agents[1]).unwrap_or(0.0);
        let dt = t0.elapsed().as_secs_f64();
        // SAFETY: as above.
        unsafe { libc::kill(agents[0] as i32, libc::SIGCONT) };
        row.world_cores = Some((w1 - w0) / dt);
        row.agent_cores = Some((a1 - a0) / dt);
        kids.get(i).signal(libc::SIGINT);
        kids.wait_all(Duration::from_secs(10));
        Ok(())
    })();
    if let Err(e) = result {
        row.skipped = Some(format!("{e:#}"));
    }
    row
}
