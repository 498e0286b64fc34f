//! The flags of `swarm run`, as clap reads them: raw, checked only for their types. They
//! become one checked plan in [`crate::command::run_plan`] before anything starts.

use crate::command::run_live::WatchFlags;
use std::path::PathBuf;
use swarmlab_world_server::flags::ScenarioFlags;

/// Flags of `swarm run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// Run the in-process engine (same world and controllers, no IPC) instead of processes.
    #[arg(long)]
    pub in_process: bool,
    /// Print the summary as one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Print no progress bar and no summary table (errors still go to stderr, the exit
    /// code still says how the run ended; with --json the JSON is still printed).
    #[arg(short, long)]
    pub quiet: bool,
    /// Run prefix for the iceoryx2 services [default: a fresh unique one].
    #[arg(long)]
    pub run_prefix: Option<String>,
    /// Trace file (MCAP) [default: runs/<model>-seed<seed>-<YYYYmmdd-HHMMSS>.mcap, UTC].
    #[arg(long, value_name = "PATH", conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Do not record a trace.
    #[arg(long)]
    pub no_record: bool,
    /// Draw the Foxglove scene (`/scene`, `/transforms`: robots, pucks and the arena for
    /// the 3D panel) into the trace: 18.7 instead of 15.5 bytes per robot-tick in the paper's
    /// run. Without it, `swarm replay TRACE --live` draws the scene from the trace's records,
    /// and `--live` always serves it.
    #[arg(long, conflicts_with = "no_record")]
    pub scene: bool,
    /// Seconds the set-up may take: the world's services, every agent and the recorder
    /// joining (given to each process as its --connect-timeout).
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub connect_timeout: f64,
    /// Fault injection: kill a random agent process every TICKS ticks.
    #[arg(long, value_name = "TICKS")]
    pub chaos_kill_every: Option<u64>,
    /// Signal of the chaos kills.
    #[arg(long, default_value = "KILL", value_parser = ["KILL", "TERM"])]
    pub chaos_signal: String,
    /// Start a chaos-killed agent again TICKS ticks after the kill (it resumes its robots).
    #[arg(long, value_name = "TICKS")]
    pub chaos_restart_after: Option<u64>,
    /// Seed of the choice of chaos victims [default: the scenario's seed].
    #[arg(long)]
    pub chaos_seed: Option<u64>,
    /// What to do when an agent dies on its own: never restart it, or restart it on failure
    /// (backoff from 100 ms, doubling, at most 5 times per agent).
    #[arg(long, default_value = "never", value_parser = ["never", "on-failure"])]
    pub restart: String,
    /// Leave agent block K to an agent process the user starts (repeatable); the world waits
    /// for its hello up to --connect-timeout. Such a block is not supervised.
    #[arg(long, value_name = "K")]
    pub external_agent: Vec<u32>,
    /// Start CMD instead of robot-agent for every block (split into words as a shell would),
    /// with `--run P --agent K --connect-timeout S` appended and SWARMLAB_RUN, SWARMLAB_AGENT,
    /// SWARMLAB_ROBOTS and SWARMLAB_CONNECT_TIMEOUT in its environment.
    #[arg(long, value_name = "CMD")]
    pub agent_cmd: Option<String>,
    #[command(flatten)]
    pub watch: WatchFlags,
    #[command(flatten)]
    pub remote: crate::command::run_remote::RemoteArgs,
}
