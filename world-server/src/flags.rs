//! The scenario flags every command that starts a world shares (`world-server`, `swarm run`,
//! `swarm bench`): clap's side of the scenario, which the protocol crate keeps free of. The
//! flags are generated from the protocol's table of scenario keys
//! ([`swarmlab_protocol::for_each_scenario_key`]), one per key, its help text the key's doc.
//! The world-server also takes the whole scenario as one document ([`WorldScenario`]), as
//! `swarm run` hands it over.

use std::path::PathBuf;
use swarmlab_protocol::{Config, Scenario, ScenarioError};

/// Defines [`ScenarioFlags`] and its [`ScenarioFlags::resolve`] from the key table.
macro_rules! define_flags {
    ($(
        $(#[doc = $doc:literal])*
        $key:ident : $ty:ty, flag $flag:ty [$($arg:tt)*],
            of |$c:ident| $of:expr, example $example:expr;
    )*) => {
        /// The scenario flags every command shares (`swarm run`, `world-server`, ...). Each
        /// set flag overrides the scenario file.
        #[derive(Debug, Clone, Default, clap::Args)]
        pub struct ScenarioFlags {
            /// Scenario file (TOML); flags override its fields.
            #[arg(long, value_name = "FILE")]
            pub config: Option<PathBuf>,
            $(
                $(#[doc = $doc])*
                #[arg(long, $($arg)*)]
                pub $key: Option<$flag>,
            )*
        }

        impl ScenarioFlags {
            /// The file (if any) overridden by the flags, validated.
            pub fn resolve(&self) -> Result<Config, ScenarioError> {
                fn raw<F: Clone + Into<T>, T>(flag: &Option<F>) -> Option<T> {
                    flag.clone().map(Into::into)
                }
                let base = match &self.config {
                    Some(path) => Scenario::from_file(path)?,
                    None => Scenario::default(),
                };
                let flags = Scenario {
                    $( $key: raw(&self.$key), )*
                };
                base.overridden_by(&flags).validate()
            }
        }
    };
}

swarmlab_protocol::for_each_scenario_key!(define_flags);

/// The world-server's scenario: the shared [`ScenarioFlags`] (with `--config`), as a user
/// gives them, or the whole scenario as one document, as `swarm run` hands it over
/// (`--scenario-toml`, hidden: see [`document_args`]).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct WorldScenario {
    #[command(flatten)]
    pub flags: ScenarioFlags,
    /// The run's validated scenario as one TOML document (`Config::to_toml`), in place of
    /// --config and the scenario flags.
    #[arg(
        long,
        value_name = "TOML",
        hide = true,
        conflicts_with = "ScenarioFlags"
    )]
    pub scenario_toml: Option<String>,
}

impl WorldScenario {
    /// The document when one is given, else the file (if any) overridden by the flags;
    /// validated.
    pub fn resolve(&self) -> Result<Config, ScenarioError> {
        match &self.scenario_toml {
            Some(text) => Config::from_toml(text),
            None => self.flags.resolve(),
        }
    }
}

/// The world-server arguments that hand it exactly `config`: its TOML document, every key
/// set (so no file is needed and no default of another version applies), as ONE argument.
///
/// On the command line rather than in a file or on standard input: the launcher writes no
/// file of its own (there is no scratch folder to create, guard, race for or leave behind
/// when it is killed), the world's standard input and output are already the launcher's
/// (stdout carries the summary back), and a recorder started again mid-run gets the same
/// text from the launcher's memory with no file that must outlive anything. The document is
/// short (about 600 bytes, far below the kernel's 128 KiB limit on one argument) and holds
/// nothing secret: the trace records the same text.
pub fn document_args(config: &Config) -> [String; 2] {
    ["--scenario-toml".into(), config.to_toml()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, Parser};

    #[derive(Debug, Parser)]
    struct World {
        #[command(flatten)]
        scenario: WorldScenario,
    }

    fn parse(args: &[String]) -> Result<World, clap::Error> {
        World::try_parse_from(std::iter::once("world-server".to_string()).chain(args.to_vec()))
    }

    #[test]
    fn the_document_gives_the_world_every_key() {
        // Every key off its default (the table's examples): the document gives it back whole.
        let config = Scenario::example().validate().unwrap();
        let world = parse(&document_args(&config)).unwrap();
        assert_eq!(world.scenario.resolve().unwrap(), config);
    }

    #[test]
    fn every_key_has_its_flag_and_the_flags_give_it_back() {
        // The example as flags (`--queue-len 5`, ...), each key by its table name.
        let example = Scenario::example();
        let doc = serde_json::to_value(&example).unwrap();
        let mut args = Vec::new();
        for key in Scenario::KEYS {
            args.push(format!("--{}", key.replace('_', "-")));
            args.push(match &doc[*key] {
                serde_json::Value::String(s) => s.clone(),
                v => v.to_string(),
            });
        }
        // The seed's flag takes any u64, which the scenario writes as a string of digits
        // beyond i64.
        let world = parse(&args).unwrap();
        assert_eq!(
            world.scenario.resolve().unwrap(),
            example.validate().unwrap()
        );
        let command = World::command();
        let flags: Vec<&str> = command
            .get_arguments()
            .filter_map(|a| a.get_long())
            .filter(|l| *l != "config" && *l != "scenario-toml" && *l != "help")
            .collect();
        let keys: Vec<String> = Scenario::KEYS.iter().map(|k| k.replace('_', "-")).collect();
        assert_eq!(flags, keys);
    }

    #[test]
    fn the_document_excludes_the_file_and_the_flags() {
        let doc = document_args(&Config::default());
        for extra in [["--robots", "4"], ["--config", "s.toml"]] {
            let mut args = doc.to_vec();
            args.extend(extra.map(String::from));
            let err = parse(&args).unwrap_err();
            assert_eq!(
                err.kind(),
                clap::error::ErrorKind::ArgumentConflict,
                "{err}"
            );
        }
    }

    #[test]
    fn a_bad_document_names_its_field() {
        let world = parse(&["--scenario-toml".into(), "robots = 0\n".into()]).unwrap();
        match world.scenario.resolve() {
            Err(ScenarioError::Field { field, .. }) => assert_eq!(field, "robots"),
            other => panic!("expected a field error, got {other:?}"),
        }
    }
}
