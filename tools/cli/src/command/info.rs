//! `swarm info TRACE... [--json]`: what a trace holds, in the manner of `mcap info` and
//! `ros2 bag info`: the file (size, bytes per robot-tick, complete or truncated), the format
//! and what made it, the scenario, the ticks and the simulated time they span, every topic
//! with its schema, encodings and message count, and the `run_end` record. Only the file is
//! read; a file that is not a trace, or a trace of another format version, is refused by
//! name.

use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use swarmlab_analysis::{read_trace, Trace};
use swarmlab_trace::read::ChannelInfo;
use swarmlab_trace::TICK_NS;

/// Flags of `swarm info`.
#[derive(Debug, Clone, clap::Args)]
pub struct InfoArgs {
    /// Trace files (MCAP) written by `swarm run` or `swarm record`.
    #[arg(required = true, value_name = "TRACE")]
    pub files: Vec<PathBuf>,
    /// Print each trace as one JSON object on a line of its own.
    #[arg(long)]
    pub json: bool,
}

/// One topic of a trace.
#[derive(Debug, Clone, Serialize)]
pub struct TopicInfo {
    /// The topic.
    pub topic: String,
    /// Schema, schema encoding and message encoding.
    #[serde(flatten)]
    pub channel: ChannelInfo,
    /// Messages on it.
    pub messages: u64,
    /// Bytes of message data on it, before compression.
    pub message_bytes: u64,
    /// Those bytes per robot and tick.
    pub message_bytes_per_robot_tick: f64,
}

/// What `swarm info` says about one trace.
#[derive(Debug, Clone, Serialize)]
pub struct Info {
    /// The file.
    pub file: PathBuf,
    /// Its size in bytes.
    pub bytes: u64,
    /// Bytes on disk per robot and tick.
    pub bytes_per_robot_tick: f64,
    /// The file ends before its footer (or is damaged): read up to its last whole chunk.
    pub truncated: bool,
    /// Where reading stopped, when it stopped early.
    pub damage: Option<String>,
    /// The trace format version.
    pub format: u32,
    /// The `recording` record: `started_utc`, `swarmlab_version`, `swarmlab_commit`.
    pub recording: BTreeMap<String, String>,
    /// The scenario, key by key (without its TOML copy).
    pub scenario: BTreeMap<String, String>,
    /// First tick of `/robots`.
    pub first_tick: Option<u64>,
    /// Last tick of `/robots`.
    pub last_tick: Option<u64>,
    /// Ticks held (`/robots` messages).
    pub ticks: u64,
    /// Simulated seconds from the first tick to the last.
    pub simulated_seconds: f64,
    /// Every topic, by name.
    pub topics: Vec<TopicInfo>,
    /// The `run_end` record (`None`: the file did not end normally).
    pub run_end: Option<BTreeMap<String, String>>,
}

impl Info {
    /// The info of a trace as read.
    pub fn of(trace: &Trace) -> Info {
        let first_tick = trace.robots.first().map(|m| m.tick.0);
        let last_tick = trace.robots.last().map(|m| m.tick.0);
        let ticks = trace.robots.len() as u64;
        let robots: u64 = trace
            .scenario
            .get("robots")
            .and_then(|r| r.parse().ok())
            .unwrap_or(0);
        let robot_ticks = (robots * ticks) as f64;
        let per_robot_tick = |bytes: u64| {
            if robot_ticks > 0.0 {
                bytes as f64 / robot_ticks
            } else {
                0.0
            }
        };
        let mut scenario = trace.scenario.clone();
        scenario.remove("scenario_toml");
        Info {
            file: trace.path.clone(),
            bytes: trace.bytes,
            bytes_per_robot_tick: per_robot_tick(trace.bytes),
            truncated: trace.truncated,
            damage: trace.damage.clone(),
            format: trace.format,
            recording: trace.recording.clone().unwrap_or_default(),
            scenario,
            first_tick,
            last_tick,
            ticks,
            simulated_seconds: match (first_tick, last_tick) {
                (Some(a), Some(b)) => (b - a) as f64 * TICK_NS as f64 / 1e9,
                _ => 0.0,
            },
            topics: trace
                .channels
                .iter()
                .map(|(topic, channel)| {
                    let bytes = trace.message_bytes.get(topic).copied().unwrap_or(0);
                    TopicInfo {
                        topic: topic.clone(),
                        channel: channel.clone(),
                        messages: trace.messages.get(topic).copied().unwrap_or(0),
                        message_bytes: bytes,
                        message_bytes_per_robot_tick: per_robot_tick(bytes),
                    }
                })
                .collect(),
            run_end: trace.run_end.clone(),
        }
    }

    /// The text form.
    pub fn text(&self) -> String {
        let mut out = String::new();
        let mut line = |k: &str, v: String| out.push_str(&format!("{k:<12}{v}\n"));
        line("file:", self.file.display().to_string());
        line(
            "size:",
            format!(
                "{} bytes ({:.1} bytes per robot-tick)",
                self.bytes, self.bytes_per_robot_tick
            ),
        );
        line(
            "state:",
            match (&self.damage, self.truncated) {
                (Some(d), _) => format!("truncated: {d}"),
                (None, true) => "truncated (no footer): read up to its last whole chunk".into(),
                (None, false) => "complete".into(),
            },
        );
        let r = |k: &str| self.recording.get(k).map_or("unknown", String::as_str);
        line(
            "recorded:",
            format!(
                "{} by swarmlab {} (commit {}), trace format {}",
                r("started_utc"),
                r("swarmlab_version"),
                r("swarmlab_commit"),
                self.format
            ),
        );
        let s = |k: &str| self.scenario.get(k).map_or("?", String::as_str);
        line(
            "scenario:",
            format!(
                "{} robots, {} pucks, {} steps, model {} (N = {}), seed {}, schedule {}, {} agents, {}",
                s("robots"),
                s("pucks"),
                s("steps"),
                s("model"),
                s("queue_len"),
                s("seed"),
                s("schedule"),
                s("agents"),
                s("engine"),
            ),
        );
        line(
            "ticks:",
            match (self.first_tick, self.last_tick) {
                (Some(a), Some(b)) => format!(
                    "{a}..={b} ({} ticks, {:.2} s simulated)",
                    self.ticks, self.simulated_seconds
                ),
                _ => "none".into(),
            },
        );
        line(
            "run_end:",
            match &self.run_end {
                Some(m) => m
                    .iter()
                    .map(|(k, v)| match v.parse::<f64>() {
                        // Rates rounded: the record keeps every digit.
                        Ok(r) if k == "ticks_per_second" => format!("{k}={r:.0}"),
                        _ => format!("{k}={v}"),
                    })
                    .collect::<Vec<_>>()
                    .join(" "),
                None => "none (the recording did not end normally)".into(),
            },
        );
        out.push_str("topics:     messages, their bytes per robot-tick before compression\n");
        for t in &self.topics {
            out.push_str(&format!(
                "  {:<12} {:>7} msgs {:>6.1} B  {:<26} {} / {}\n",
                t.topic,
                t.messages,
                t.message_bytes_per_robot_tick,
                t.channel.schema,
                t.channel.schema_encoding,
                t.channel.message_encoding
            ));
        }
        out
    }
}

/// Runs `swarm info`: prints every trace it can read; the files it cannot, with why.
pub fn run(args: &InfoArgs) -> Vec<String> {
    let mut failed = Vec::new();
    for (i, f) in args.files.iter().enumerate() {
        match info_of(f) {
            Ok(info) if args.json => match serde_json::to_string(&info) {
                Ok(j) => println!("{j}"),
                Err(e) => failed.push(format!("{}: {e}", f.display())),
            },
            Ok(info) => {
                if i > 0 {
                    println!();
                }
                print!("{}", info.text());
            }
            Err(e) => failed.push(e),
        }
    }
    failed
}

/// The info of the trace at `path`, or why it cannot be read.
pub fn info_of(path: &Path) -> Result<Info, String> {
    let trace = read_trace(path).map_err(|e| e.to_string())?;
    // A file without a valid scenario record is not a swarmlab trace.
    trace.config().map_err(|e| e.to_string())?;
    Ok(Info::of(&trace))
}
