//! The scenario flags every command that starts a world shares (`world-server`, `swarm run`,
//! `swarm bench`): clap's side of the scenario, which the protocol crate keeps free of.

use std::path::PathBuf;
use swarmlab_protocol::{Config, Scenario, ScenarioError};

/// The scenario flags every command shares (`swarm run`, `world-server`, ...). Each set
/// flag overrides the scenario file.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ScenarioFlags {
    /// Scenario file (TOML); flags override its fields.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Number of robots [default: 20].
    #[arg(long, allow_negative_numbers = true)]
    pub robots: Option<i64>,
    /// Number of pucks [default: 50].
    #[arg(long, allow_negative_numbers = true)]
    pub pucks: Option<i64>,
    /// Number of ticks [default: 3000].
    #[arg(long, allow_negative_numbers = true)]
    pub steps: Option<i64>,
    /// Number of agent processes the robots are split over [default: one per robot].
    #[arg(long, allow_negative_numbers = true)]
    pub agents: Option<i64>,
    /// Task-allocation model: ratio, history1, history2, noqueue, adaptive [default: history2].
    #[arg(long)]
    pub model: Option<String>,
    /// Task queue length N [default: 20].
    #[arg(long, allow_negative_numbers = true)]
    pub queue_len: Option<i64>,
    /// Seed of every random draw, 0..=18446744073709551615 [default: 1].
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Puck-colour schedule, start:red_share,... [default: 0:0.3,1000:0.8,2000:0.5].
    #[arg(long)]
    pub schedule: Option<String>,
    /// Per-tick deadline for an agent's commands, in ms [default: 1000].
    #[arg(long, allow_negative_numbers = true)]
    pub deadline_ms: Option<i64>,
    /// Arena radius in metres [default: 10.01].
    #[arg(long, allow_negative_numbers = true)]
    pub arena_radius: Option<f64>,
    /// The ratio model's own colour in its robot history: queue, once, none [default: none].
    #[arg(long, value_name = "queue|once|none")]
    pub ratio_own: Option<String>,
    /// The ratio model's switching function: probabilistic, step [default: step].
    #[arg(long, value_name = "probabilistic|step")]
    pub ratio_rule: Option<String>,
    /// What one camera shot pushes into a queue: all, closest [default: all].
    #[arg(long, value_name = "all|closest")]
    pub shot_push: Option<String>,
    /// How History1/History2 read a queue still filling: zeros, held [default: zeros].
    #[arg(long, value_name = "zeros|held")]
    pub queue_fill: Option<String>,
    /// How response thresholds are drawn: uniform, equal [default: uniform].
    #[arg(long, value_name = "uniform|equal")]
    pub thresholds: Option<String>,
    /// Adaptive model: the foraged colour's threshold falls by this per shot [default: 0.01].
    #[arg(long, allow_negative_numbers = true)]
    pub xi: Option<f64>,
    /// Adaptive model: the other colour's threshold rises by this per shot [default: 0.001].
    #[arg(long, allow_negative_numbers = true)]
    pub phi: Option<f64>,
    /// Adaptive model: lowest threshold [default: 0.05].
    #[arg(long, allow_negative_numbers = true)]
    pub theta_min: Option<f64>,
    /// Adaptive model: highest threshold [default: 0.95].
    #[arg(long, allow_negative_numbers = true)]
    pub theta_max: Option<f64>,
    /// Energy per metre travelled [default: 1].
    #[arg(long, allow_negative_numbers = true)]
    pub e_move: Option<f64>,
    /// Energy per camera shot [default: 0.1].
    #[arg(long, allow_negative_numbers = true)]
    pub e_shot: Option<f64>,
    /// Energy per puck grasped [default: 1].
    #[arg(long, allow_negative_numbers = true)]
    pub e_grasp: Option<f64>,
    /// Energy per colour change [default: 10].
    #[arg(long, allow_negative_numbers = true)]
    pub e_switch: Option<f64>,
}

impl ScenarioFlags {
    /// The file (if any) overridden by the flags, validated.
    pub fn resolve(&self) -> Result<Config, ScenarioError> {
        let base = match &self.config {
            Some(path) => Scenario::from_file(path)?,
            None => Scenario::default(),
        };
        let flags = Scenario {
            robots: self.robots,
            pucks: self.pucks,
            steps: self.steps,
            agents: self.agents,
            model: self.model.clone(),
            queue_len: self.queue_len,
            seed: self.seed.map(swarmlab_protocol::RawSeed::from),
            schedule: self.schedule.clone(),
            deadline_ms: self.deadline_ms,
            arena_radius: self.arena_radius,
            ratio_own: self.ratio_own.clone(),
            ratio_rule: self.ratio_rule.clone(),
            shot_push: self.shot_push.clone(),
            queue_fill: self.queue_fill.clone(),
            thresholds: self.thresholds.clone(),
            xi: self.xi,
            phi: self.phi,
            theta_min: self.theta_min,
            theta_max: self.theta_max,
            e_move: self.e_move,
            e_shot: self.e_shot,
            e_grasp: self.e_grasp,
            e_switch: self.e_switch,
        };
        base.overridden_by(&flags).validate()
    }
}
