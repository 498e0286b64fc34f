//! `models`: the model registry, the one list of task-allocation models. Each line names a
//! model's variant of [`Model`], its name in flags and files, and the type in the
//! `swarmlab-robot-agent` crate's `models` module that implements it. The protocol's
//! [`Model`] (its name, its byte in [`crate::RunInfo`]) and the agent's dispatch are both
//! generated from this list, so adding a model takes its own file and one line here (see
//! `docs/extending.md`). A model's wire byte is its position in the list: append, never
//! reorder.

/// Calls the macro `$then` with the model registry: one `Variant, "name", path::Type;` line
/// per model, each with its doc comment, in wire-byte order. The type path is resolved where
/// `$then` expands (in the robot agent's `models` module); the protocol ignores it.
#[macro_export]
macro_rules! for_each_model {
    ($then:ident) => {
        $then! {
            /// Jones and Mataric (2003): compare observed puck and robot colour shares.
            Ratio, "ratio", ratio::Ratio;
            /// Eq. (2): share of each colour among the last N observations; eq. (1) S/θ.
            History1, "history1", history::History1;
            /// Eq. (3): the average of the last N History1 estimates.
            History2, "history2", history::History2;
            /// History1 on the current camera shot alone.
            NoQueue, "noqueue", history::NoQueue;
        }
    };
}

/// Defines [`Model`] from the registry.
macro_rules! define_model {
    ($( $(#[$doc:meta])* $variant:ident, $name:literal, $path:path; )*) => {
        /// The task-allocation model a robot uses to pick its colour (see [`for_each_model`]).
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
        )]
        #[serde(rename_all = "lowercase")]
        pub enum Model {
            $( $(#[$doc])* $variant, )*
        }

        impl Model {
            /// Every registered model, in wire-byte order (the order tables list them).
            pub const ALL: &'static [Model] = &[$(Model::$variant),*];

            /// The model's name as flags and files spell it.
            pub fn name(self) -> &'static str {
                match self {
                    $(Model::$variant => $name,)*
                }
            }
        }
    };
}

for_each_model!(define_model);

impl Model {
    /// The paper's four models, in the order its tables list them (the default of `swarm
    /// experiment --models`).
    pub const PAPER: [Model; 4] = [
        Model::Ratio,
        Model::History1,
        Model::History2,
        Model::NoQueue,
    ];

    /// Parses a model name.
    pub fn parse(s: &str) -> Option<Model> {
        Model::ALL.iter().copied().find(|m| m.name() == s.trim())
    }

    /// The registered names, comma-separated, for messages.
    pub fn names() -> String {
        Model::ALL
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The model's byte in [`crate::RunInfo`]: its position in the registry.
    pub fn to_wire(self) -> u8 {
        self as u8
    }

    /// Decodes a model byte.
    pub fn from_wire(b: u8) -> Option<Model> {
        Model::ALL.get(b as usize).copied()
    }
}

impl std::fmt::Display for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_wire_bytes_round_trip() {
        for (i, &m) in Model::ALL.iter().enumerate() {
            assert_eq!(m.to_wire() as usize, i);
            assert_eq!(Model::from_wire(m.to_wire()), Some(m));
            assert_eq!(Model::parse(m.name()), Some(m));
        }
        assert_eq!(Model::from_wire(Model::ALL.len() as u8), None);
        assert_eq!(Model::parse("nosuch"), None);
    }

    #[test]
    fn the_paper_models_keep_their_wire_bytes() {
        // Traces and run information written before the registry read these bytes.
        let bytes: Vec<u8> = Model::PAPER.iter().map(|m| m.to_wire()).collect();
        assert_eq!(bytes, [0, 1, 2, 3]);
    }
}
