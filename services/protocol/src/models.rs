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
            /// History1 with thresholds that learn and forget (Theraulaz et al. 1998).
            Adaptive, "adaptive", adaptive::Adaptive;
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

/// The adaptive model's parameters (Theraulaz, Bonabeau and Deneubourg 1998): at every
/// camera shot, the threshold of the colour the robot foraged falls by `xi`, the other's
/// rises by `phi`, each clamped to `[theta_min, theta_max]`. Scenario keys `xi`, `phi`,
/// `theta_min`, `theta_max`; other models ignore them.
///
/// The defaults scale the original's (ξ = 10, φ = 1 on thresholds in [1, 1000]: a step of
/// 1 % of the range to learn, 0.1 % to forget) to this model's thresholds in (0, 1), with
/// the clamp keeping a threshold away from 0 (where S/θ grows without bound) and from 1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptiveParams {
    /// Learning: the foraged colour's threshold falls by this per shot (default 0.01).
    #[serde(default = "AdaptiveParams::default_xi")]
    pub xi: f64,
    /// Forgetting: the other colour's threshold rises by this per shot (default 0.001).
    #[serde(default = "AdaptiveParams::default_phi")]
    pub phi: f64,
    /// Lowest threshold (default 0.05).
    #[serde(default = "AdaptiveParams::default_theta_min")]
    pub theta_min: f64,
    /// Highest threshold (default 0.95).
    #[serde(default = "AdaptiveParams::default_theta_max")]
    pub theta_max: f64,
}

impl AdaptiveParams {
    /// Default ξ.
    pub const XI: f64 = 0.01;
    /// Default φ.
    pub const PHI: f64 = 0.001;
    /// Default θ_min.
    pub const THETA_MIN: f64 = 0.05;
    /// Default θ_max.
    pub const THETA_MAX: f64 = 0.95;

    fn default_xi() -> f64 {
        Self::XI
    }
    fn default_phi() -> f64 {
        Self::PHI
    }
    fn default_theta_min() -> f64 {
        Self::THETA_MIN
    }
    fn default_theta_max() -> f64 {
        Self::THETA_MAX
    }

    /// The parameters as [`crate::RunInfo`] carries them: `[xi, phi, theta_min, theta_max]`.
    pub fn to_wire(self) -> [f64; 4] {
        [self.xi, self.phi, self.theta_min, self.theta_max]
    }

    /// Parameters from their [`AdaptiveParams::to_wire`] form.
    pub fn from_wire(w: [f64; 4]) -> AdaptiveParams {
        AdaptiveParams {
            xi: w[0],
            phi: w[1],
            theta_min: w[2],
            theta_max: w[3],
        }
    }

    /// Checks the values: finite, rates in [0, 1], 0 ≤ θ_min ≤ θ_max ≤ 1; the name of the
    /// key that is wrong and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (key, v) in [("xi", self.xi), ("phi", self.phi)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err((key, format!("{v} is not a rate in 0..=1 per shot")));
            }
        }
        for (key, v) in [("theta_min", self.theta_min), ("theta_max", self.theta_max)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err((key, format!("{v} is not a threshold in 0..=1")));
            }
        }
        if self.theta_min > self.theta_max {
            return Err((
                "theta_min",
                format!("{} is above theta_max {}", self.theta_min, self.theta_max),
            ));
        }
        Ok(())
    }
}

impl Default for AdaptiveParams {
    fn default() -> Self {
        AdaptiveParams {
            xi: Self::XI,
            phi: Self::PHI,
            theta_min: Self::THETA_MIN,
            theta_max: Self::THETA_MAX,
        }
    }
}
