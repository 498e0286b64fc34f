//! `scenario`: the experiment every process agrees on. A raw [`Scenario`] (TOML file and
//! flags, every field optional) is merged and validated once into a [`Config`]; a bad value
//! fails there, naming its field, before any process starts.

pub use crate::energy::EnergyCoefficients;
pub use crate::models::{AdaptiveParams, Model};
use crate::readings::Readings;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The paper's arena radius in metres (area about 315 m²).
pub const PAPER_ARENA_RADIUS: f64 = 10.01;
/// The paper's puck-colour schedule: 30 % red, then 80 %, then 50 %, 1000 steps each.
pub const PAPER_SCHEDULE: &str = "0:0.3,1000:0.8,2000:0.5";

/// One phase of the puck-colour schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// First tick of the phase.
    pub start: u64,
    /// Share of red pucks in [0, 1] during the phase.
    pub red_share: f64,
}

/// The puck-colour schedule: phases in increasing start order, the first at tick 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Schedule(pub Vec<Phase>);

impl Schedule {
    /// Parses `start:share,start:share,...`, e.g. `0:0.3,1000:0.8,2000:0.5`.
    pub fn parse(s: &str) -> Result<Schedule, String> {
        let mut phases = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (start, share) = part
                .split_once(':')
                .ok_or_else(|| format!("'{part}' is not start:red_share"))?;
            let start = start
                .trim()
                .parse::<u64>()
                .map_err(|_| format!("'{start}' in '{part}' is not a tick number"))?;
            let red_share = share
                .trim()
                .parse::<f64>()
                .map_err(|_| format!("'{share}' in '{part}' is not a share"))?;
            phases.push(Phase { start, red_share });
        }
        Ok(Schedule(phases))
    }

    /// The phases.
    pub fn phases(&self) -> &[Phase] {
        &self.0
    }

    /// Index of the phase that holds `tick`.
    pub fn phase_of(&self, tick: u64) -> usize {
        self.0.iter().rposition(|p| p.start <= tick).unwrap_or(0)
    }

    /// The schedule in its flag form.
    pub fn to_flag(&self) -> String {
        self.0
            .iter()
            .map(|p| format!("{}:{}", p.start, p.red_share))
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// Calls the macro `$then` with the table of scenario keys, the one list of them: per key
/// its doc (the `--help` text of its flag and the doc of its [`Scenario`] field), its name
/// (the TOML key; with dashes, the flag), its type in [`Scenario`], its flag's type and the
/// flag's clap attributes after `long`, how a [`Config`] gives it back (`of`), and a value
/// off its default that still validates beside the others' (`example`, see
/// [`Scenario::example`]). Generated from it: [`Scenario`]'s fields,
/// [`Scenario::overridden_by`], [`Scenario::KEYS`], [`Scenario::example`],
/// [`Config::to_scenario`] (and so the TOML document [`Config::to_toml`] every child
/// process is handed), and in `swarmlab-world-server` the clap `ScenarioFlags` and their
/// `resolve`. A new key takes its line here, its check in [`Scenario::validate`] and its
/// field in [`Config`].
#[macro_export]
macro_rules! for_each_scenario_key {
    ($then:ident) => {
        $then! {
            /// Number of robots [default: 20].
            robots: i64, flag i64 [allow_negative_numbers = true],
                of |c| c.robots as i64, example 6;
            /// Number of pucks [default: 50].
            pucks: i64, flag i64 [allow_negative_numbers = true],
                of |c| c.pucks as i64, example 11;
            /// Number of ticks [default: 3000].
            steps: i64, flag i64 [allow_negative_numbers = true],
                of |c| c.steps as i64, example 60;
            /// Number of agent processes the robots are split over [default: one per robot].
            agents: i64, flag i64 [allow_negative_numbers = true],
                of |c| c.agents as i64, example 3;
            /// Task-allocation model: ratio, history1, history2, noqueue, adaptive [default: history2].
            model: String, flag String [],
                of |c| c.model.name().to_string(), example "adaptive";
            /// Task queue length N [default: 20].
            queue_len: i64, flag i64 [allow_negative_numbers = true],
                of |c| c.queue_len as i64, example 5;
            /// Seed of every random draw, 0..=18446744073709551615 [default: 1].
            seed: $crate::scenario::RawSeed, flag u64 [allow_negative_numbers = true],
                of |c| $crate::scenario::RawSeed::from(c.seed), example u64::MAX;
            /// Puck-colour schedule, start:red_share,... [default: 0:0.3,1000:0.8,2000:0.5].
            schedule: String, flag String [],
                of |c| c.schedule.to_flag(), example "0:0.2,40:0.9";
            /// Per-tick deadline for an agent's commands, in ms [default: 1000].
            deadline_ms: i64, flag i64 [allow_negative_numbers = true],
                of |c| c.deadline_ms as i64, example 20_000;
            /// Arena radius in metres [default: 10.01].
            arena_radius: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.arena_radius, example 7.5;
            /// The ratio model's own colour in its robot history: queue, once, none [default: none].
            ratio_own: String, flag String [value_name = "queue|once|none"],
                of |c| c.readings.ratio_own.name().to_string(), example "queue";
            /// The ratio model's switching function: probabilistic, step [default: step].
            ratio_rule: String, flag String [value_name = "probabilistic|step"],
                of |c| c.readings.ratio_rule.name().to_string(), example "probabilistic";
            /// What one camera shot pushes into a queue: all, closest [default: all].
            shot_push: String, flag String [value_name = "all|closest"],
                of |c| c.readings.shot_push.name().to_string(), example "closest";
            /// How History1/History2 read a queue still filling: zeros, held [default: zeros].
            queue_fill: String, flag String [value_name = "zeros|held"],
                of |c| c.readings.queue_fill.name().to_string(), example "held";
            /// How response thresholds are drawn: uniform, equal [default: uniform].
            thresholds: String, flag String [value_name = "uniform|equal"],
                of |c| c.readings.thresholds.name().to_string(), example "equal";
            /// Adaptive model: the foraged colour's threshold falls by this per shot [default: 0.01].
            xi: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.adaptive.xi, example 0.02;
            /// Adaptive model: the other colour's threshold rises by this per shot [default: 0.001].
            phi: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.adaptive.phi, example 0.002;
            /// Adaptive model: lowest threshold [default: 0.05].
            theta_min: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.adaptive.theta_min, example 0.1;
            /// Adaptive model: highest threshold [default: 0.95].
            theta_max: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.adaptive.theta_max, example 0.9;
            /// Energy per metre travelled [default: 1].
            e_move: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.energy.e_move, example 2.0;
            /// Energy per camera shot [default: 0.1].
            e_shot: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.energy.e_shot, example 0.2;
            /// Energy per puck grasped [default: 1].
            e_grasp: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.energy.e_grasp, example 3.0;
            /// Energy per colour change [default: 10].
            e_switch: f64, flag f64 [allow_negative_numbers = true],
                of |c| c.energy.e_switch, example 20.0;
        }
    };
}

/// Defines [`Scenario`] and what of it follows from the key table (see
/// [`for_each_scenario_key`]).
macro_rules! define_scenario {
    ($(
        $(#[doc = $doc:literal])*
        $key:ident : $ty:ty, flag $flag:ty [$($arg:tt)*],
            of |$c:ident| $of:expr, example $example:expr;
    )*) => {
        /// A scenario as written in a TOML file or given by flags: every field optional
        /// (the fields' docs are their flags' help texts).
        #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct Scenario {
            $( $(#[doc = $doc])* pub $key: Option<$ty>, )*
        }

        impl Scenario {
            /// Every key, in the table's order (the TOML document's and `--help`'s).
            pub const KEYS: &'static [&'static str] = &[$(stringify!($key)),*];

            /// This scenario with every field that `over` sets taken from `over`.
            pub fn overridden_by(self, over: &Scenario) -> Scenario {
                fn or<T: Clone>(over: &Option<T>, base: Option<T>) -> Option<T> {
                    over.clone().or(base)
                }
                Scenario {
                    $( $key: or(&over.$key, self.$key), )*
                }
            }

            /// A scenario with every key set off its default, to values that validate
            /// together into a short run of a few robots: what tests send through every
            /// process to see that each key arrives (a new key is covered by its table line).
            pub fn example() -> Scenario {
                Scenario {
                    $( $key: Some(<$ty>::from($example)), )*
                }
            }
        }

        impl Config {
            /// The scenario that validates back into this config (for handing to another
            /// process): every key set, so no default of another version applies.
            pub fn to_scenario(&self) -> Scenario {
                Scenario {
                    $( $key: Some({
                        let $c = self;
                        $of
                    }), )*
                }
            }
        }
    };
}

for_each_scenario_key!(define_scenario);

/// A seed as a scenario file or a flag gives it, before validation. TOML integers are
/// signed 64-bit, so a seed above `i64::MAX` is written as a string of decimal digits
/// (`seed = "18446744073709551615"`); the string form takes any seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RawSeed {
    /// An integer (negative ones are refused by validation).
    Int(i64),
    /// A string, to be read as decimal digits.
    Text(String),
}

impl From<u64> for RawSeed {
    /// The form that round-trips through TOML: an integer where it fits, else digits.
    fn from(seed: u64) -> RawSeed {
        match i64::try_from(seed) {
            Ok(n) => RawSeed::Int(n),
            Err(_) => RawSeed::Text(seed.to_string()),
        }
    }
}

impl RawSeed {
    /// The seed, or why it is not one.
    pub fn value(&self) -> Result<u64, String> {
        match self {
            RawSeed::Int(n) => u64::try_from(*n)
                .map_err(|_| format!("{n} is negative; a seed is 0..={}", u64::MAX)),
            RawSeed::Text(s) => {
                let t = s.trim();
                if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit()) {
                    return Err(format!("'{s}' is not a string of decimal digits"));
                }
                t.parse::<u64>()
                    .map_err(|_| format!("'{s}' is out of range 0..={}", u64::MAX))
            }
        }
    }
}

impl Serialize for RawSeed {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            RawSeed::Int(n) => s.serialize_i64(*n),
            RawSeed::Text(t) => s.serialize_str(t),
        }
    }
}

impl<'de> Deserialize<'de> for RawSeed {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<RawSeed, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = RawSeed;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("an integer 0..=9223372036854775807 or a string of decimal digits")
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<RawSeed, E> {
                Ok(RawSeed::Int(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<RawSeed, E> {
                Ok(RawSeed::from(v))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<RawSeed, E> {
                Ok(RawSeed::Text(v.to_string()))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// Why a scenario was refused.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// A field has a value out of range or of the wrong form.
    #[error("scenario field `{field}`: {message}")]
    Field {
        /// The field's name, as in the TOML file and (with dashes) the flag.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// The scenario file could not be read.
    #[error("cannot read scenario file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A scenario document handed over as text (`world-server --scenario-toml`) is not
    /// valid TOML for a scenario.
    #[error("scenario document: {message}")]
    Document {
        /// The parser's message, which names the key and line.
        message: String,
    },
    /// The scenario file is not valid TOML for a scenario (unknown key, wrong type, ...).
    #[error("scenario file {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, which names the key and line.
        message: String,
    },
}

fn field(field: &'static str, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Field {
        field,
        message: message.into(),
    }
}

impl Scenario {
    /// Reads a TOML scenario file; unknown keys are an error.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Scenario::from_toml(&text).map_err(|message| ScenarioError::Parse {
            path: path.to_path_buf(),
            message,
        })
    }

    /// Parses a TOML scenario.
    pub fn from_toml(text: &str) -> Result<Scenario, String> {
        toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())
    }

    /// This scenario with every reading it leaves unset taken from `readings` (for a scenario
    /// written before a reading's key existed: see [`crate::readings::BEFORE_KEYS`]).
    pub fn with_unset_readings(mut self, readings: &Readings) -> Scenario {
        let fill = |v: &mut Option<String>, name: &str| {
            v.get_or_insert_with(|| name.to_string());
        };
        fill(&mut self.ratio_own, readings.ratio_own.name());
        fill(&mut self.ratio_rule, readings.ratio_rule.name());
        fill(&mut self.shot_push, readings.shot_push.name());
        fill(&mut self.queue_fill, readings.queue_fill.name());
        fill(&mut self.thresholds, readings.thresholds.name());
        self
    }
}

/// A validated scenario: the configuration the world, the agents and the engine take.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Number of robots.
    pub robots: u32,
    /// Number of pucks.
    pub pucks: u32,
    /// Number of ticks.
    pub steps: u64,
    /// Number of agent processes (blocks of robots).
    pub agents: u32,
    /// Task-allocation model.
    pub model: Model,
    /// Task queue length N.
    pub queue_len: u32,
    /// The seed.
    pub seed: u64,
    /// Puck-colour schedule.
    pub schedule: Schedule,
    /// Per-tick deadline for an agent's commands, in ms.
    pub deadline_ms: u32,
    /// Arena radius in metres.
    pub arena_radius: f64,
    /// The readings of what the paper leaves open (serialised as top-level keys).
    #[serde(flatten)]
    pub readings: Readings,
    /// The adaptive model's parameters (top-level keys `xi`, `phi`, `theta_min`,
    /// `theta_max`; defaults when a trace written before them lacks them).
    #[serde(flatten)]
    pub adaptive: AdaptiveParams,
    /// The energy account's coefficients (top-level keys `e_move`, `e_shot`, `e_grasp`,
    /// `e_switch`; defaults when a trace written before them lacks them).
    #[serde(flatten)]
    pub energy: EnergyCoefficients,
}

impl Default for Config {
    fn default() -> Self {
        Scenario::default()
            .validate()
            .expect("the default scenario is valid")
    }
}

impl Config {
    /// The scenario as a TOML document: every key set (see [`Config::to_scenario`]). It is
    /// what the launcher hands the world-server and the recorder, and what the trace's
    /// scenario record holds; [`Config::from_toml`] reads it back into this config.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.to_scenario()).expect("a scenario always serialises")
    }

    /// Reads a scenario document (as [`Config::to_toml`] writes it, or any scenario TOML):
    /// parsed and checked as a scenario file is, defaults filled in.
    pub fn from_toml(text: &str) -> Result<Config, ScenarioError> {
        Scenario::from_toml(text)
            .map_err(|message| ScenarioError::Document { message })?
            .validate()
    }
}

#[path = "scenario_check.rs"]
mod check;

#[cfg(test)]
#[path = "scenario_tests.rs"]
mod tests;
