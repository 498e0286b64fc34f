//! `readings`: the choices the paper leaves open, each a named scenario key with a documented
//! default. The paper fixes the arena, the sensors, eq. (1)–(3) and the protocol; it does not
//! say what exactly one camera shot stores, how a queue that is still filling is read, how the
//! thresholds are drawn beyond "random, summing to 1", nor anything of the ratio model but its
//! citation (Jones and Mataric 2003). Each such choice is one enum here, carried in the
//! scenario (TOML key and flag), in [`crate::RunInfo`] (one byte each) and in every trace's
//! scenario metadata.

use crate::Model;
use serde::{Deserialize, Serialize};

/// Declares a reading: an enum of named values with its key, its values' names (as TOML and
/// flags spell them), a wire byte and a parser whose error lists the values.
macro_rules! reading {
    (
        $(#[$doc:meta])*
        $name:ident, $key:literal, default $default:ident,
        { $($(#[$vdoc:meta])* $variant:ident = $text:literal),+ $(,)? }
    ) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "lowercase")]
        pub enum $name {
            $($(#[$vdoc])* $variant),+
        }

        impl $name {
            /// The scenario key (with dashes, the flag).
            pub const KEY: &'static str = $key;
            /// Every value, in wire order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The value's name as files and flags spell it.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }

            /// Parses a value's name.
            pub fn parse(s: &str) -> Result<$name, String> {
                let s = s.trim();
                Self::ALL.iter().copied().find(|v| v.name() == s).ok_or_else(|| {
                    let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                    format!("'{s}' is not one of {}", names.join(", "))
                })
            }

            /// The value's byte in [`crate::RunInfo`].
            pub fn to_wire(self) -> u8 {
                self as u8
            }

            /// Decodes a byte of [`crate::RunInfo`].
            pub fn from_wire(b: u8) -> Option<$name> {
                Self::ALL.get(b as usize).copied()
            }
        }

        impl Default for $name {
            fn default() -> Self {
                $name::$default
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

reading! {
    /// The ratio model's robot history and the robot's own colour in it.
    RatioOwn, "ratio_own", default None, {
        /// The robot pushes its own colour into its robot queue at every shot, after the
        /// robots in view (so about half the queue is its own colour).
        Queue = "queue",
        /// The robot counts itself as one more robot of its colour, not stored: the robot
        /// share is over the queue plus one.
        Once = "once",
        /// The robot share is over the robots seen only; with none seen yet the model does
        /// nothing.
        None = "none",
    }
}

reading! {
    /// Jones and Mataric's two switching functions for the ratio model.
    RatioRule, "ratio_rule", default Step, {
        /// Switch to the other colour with probability (its puck share − its robot share),
        /// when positive; one uniform draw, taken only then.
        Probabilistic = "probabilistic",
        /// Switch whenever the other colour's puck share exceeds its robot share; no draw.
        Step = "step",
    }
}

reading! {
    /// What one camera shot pushes into a task queue (and the ratio model's robot queue).
    ShotPush, "shot_push", default All, {
        /// Every puck in view (and, for the ratio model, every robot in view), farthest first.
        All = "all",
        /// Only the closest puck in view (and the closest robot); nothing when none is in view.
        Closest = "closest",
    }
}

reading! {
    /// How History1 and History2 read a queue that is not yet full.
    QueueFill, "queue_fill", default Zeros, {
        /// As eq. (2) and (3) are written: shares over the capacity N, and History2's average
        /// over N estimates; entries and shots not yet taken count as zero.
        Zeros = "zeros",
        /// Over what the queue holds, and History2's average over the shots taken (at most N).
        Held = "held",
    }
}

reading! {
    /// How a robot's response thresholds θ are drawn.
    Thresholds, "thresholds", default Uniform, {
        /// θ_red uniform in (0, 1), θ_green = 1 − θ_red, fixed per robot.
        Uniform = "uniform",
        /// θ_red = θ_green = 0.5 for every robot: eq. (1) reduces to the larger share, no
        /// robot is predisposed (the ablation of the thresholds' role). The draw is still
        /// taken, so every later draw of the robot is the same as under `uniform`.
        Equal = "equal",
    }
}

/// Every open reading of a run, one value each.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Readings {
    /// See [`RatioOwn`].
    pub ratio_own: RatioOwn,
    /// See [`RatioRule`].
    pub ratio_rule: RatioRule,
    /// See [`ShotPush`].
    pub shot_push: ShotPush,
    /// See [`QueueFill`].
    pub queue_fill: QueueFill,
    /// See [`Thresholds`].
    pub thresholds: Thresholds,
}

/// What every run did before these keys existed (traces without them were recorded so):
/// the ratio model pushed its own colour at every shot, everything else as the defaults.
pub const BEFORE_KEYS: Readings = Readings {
    ratio_own: RatioOwn::Queue,
    ratio_rule: RatioRule::Probabilistic,
    shot_push: ShotPush::All,
    queue_fill: QueueFill::Zeros,
    thresholds: Thresholds::Uniform,
};

/// The keys of [`Readings`], in the order tables list them.
pub const KEYS: [&str; 5] = [
    RatioOwn::KEY,
    RatioRule::KEY,
    ShotPush::KEY,
    QueueFill::KEY,
    Thresholds::KEY,
];

impl Readings {
    /// Whether the reading `key` changes what `model` does or reports (the ratio model
    /// ignores thresholds but reports them, so `thresholds` matters to every model).
    pub fn matters(key: &str, model: Model) -> bool {
        match key {
            "ratio_own" | "ratio_rule" => model == Model::Ratio,
            "shot_push" | "thresholds" => true,
            "queue_fill" => matches!(model, Model::History1 | Model::History2 | Model::Adaptive),
            _ => false,
        }
    }

    /// These readings with every key that does not matter to `model` at its default: two
    /// runs of `model` whose normalised readings agree are the same run, bit for bit.
    pub fn normalized_for(self, model: Model) -> Readings {
        let d = Readings::default();
        let keep = |key| Readings::matters(key, model);
        Readings {
            ratio_own: if keep(RatioOwn::KEY) {
                self.ratio_own
            } else {
                d.ratio_own
            },
            ratio_rule: if keep(RatioRule::KEY) {
                self.ratio_rule
            } else {
                d.ratio_rule
            },
            shot_push: if keep(ShotPush::KEY) {
                self.shot_push
            } else {
                d.shot_push
            },
            queue_fill: if keep(QueueFill::KEY) {
                self.queue_fill
            } else {
                d.queue_fill
            },
            thresholds: if keep(Thresholds::KEY) {
                self.thresholds
            } else {
                d.thresholds
            },
        }
    }

    /// The value of `key` by name.
    pub fn get(&self, key: &str) -> Option<&'static str> {
        Some(match key {
            "ratio_own" => self.ratio_own.name(),
            "ratio_rule" => self.ratio_rule.name(),
            "shot_push" => self.shot_push.name(),
            "queue_fill" => self.queue_fill.name(),
            "thresholds" => self.thresholds.name(),
            _ => return None,
        })
    }

    /// Sets `key` to the value named `value`; the error names what is wrong.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "ratio_own" => self.ratio_own = RatioOwn::parse(value)?,
            "ratio_rule" => self.ratio_rule = RatioRule::parse(value)?,
            "shot_push" => self.shot_push = ShotPush::parse(value)?,
            "queue_fill" => self.queue_fill = QueueFill::parse(value)?,
            "thresholds" => self.thresholds = Thresholds::parse(value)?,
            _ => {
                return Err(format!(
                    "'{key}' is not a reading (one of {})",
                    KEYS.join(", ")
                ))
            }
        }
        Ok(())
    }

    /// `key=value` for every key, comma-separated (for labels and logs).
    pub fn describe(&self) -> String {
        KEYS.iter()
            .map(|k| format!("{k}={}", self.get(k).unwrap_or("?")))
            .collect::<Vec<_>>()
            .join(",")
    }

    /// The five wire bytes of [`crate::RunInfo`], in [`KEYS`] order.
    pub fn to_wire(self) -> [u8; 5] {
        [
            self.ratio_own.to_wire(),
            self.ratio_rule.to_wire(),
            self.shot_push.to_wire(),
            self.queue_fill.to_wire(),
            self.thresholds.to_wire(),
        ]
    }

    /// Decodes the wire bytes; the error names the first unknown key.
    pub fn from_wire(b: [u8; 5]) -> Result<Readings, &'static str> {
        Ok(Readings {
            ratio_own: RatioOwn::from_wire(b[0]).ok_or(RatioOwn::KEY)?,
            ratio_rule: RatioRule::from_wire(b[1]).ok_or(RatioRule::KEY)?,
            shot_push: ShotPush::from_wire(b[2]).ok_or(ShotPush::KEY)?,
            queue_fill: QueueFill::from_wire(b[3]).ok_or(QueueFill::KEY)?,
            thresholds: Thresholds::from_wire(b[4]).ok_or(Thresholds::KEY)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_wire_bytes_round_trip() {
        for &v in RatioOwn::ALL {
            assert_eq!(RatioOwn::parse(v.name()), Ok(v));
            assert_eq!(RatioOwn::from_wire(v.to_wire()), Some(v));
        }
        for &v in ShotPush::ALL {
            assert_eq!(ShotPush::parse(v.name()), Ok(v));
        }
        let r = Readings {
            ratio_own: RatioOwn::None,
            ratio_rule: RatioRule::Step,
            shot_push: ShotPush::Closest,
            queue_fill: QueueFill::Held,
            thresholds: Thresholds::Equal,
        };
        assert_eq!(Readings::from_wire(r.to_wire()), Ok(r));
        assert_eq!(Readings::from_wire([0, 9, 0, 0, 0]), Err("ratio_rule"));
        let err = RatioRule::parse("fuzzy").unwrap_err();
        assert!(err.contains("probabilistic, step"), "{err}");
    }

    #[test]
    fn set_and_get_by_key() {
        let mut r = Readings::default();
        r.set("shot_push", "closest").unwrap();
        assert_eq!(r.get("shot_push"), Some("closest"));
        assert!(r
            .set("shot_pushes", "all")
            .unwrap_err()
            .contains("not a reading"));
        assert!(r
            .set("ratio_own", "twice")
            .unwrap_err()
            .contains("queue, once, none"));
    }

    #[test]
    fn a_model_is_normalised_to_the_keys_it_reads() {
        let r = Readings {
            ratio_own: RatioOwn::None,
            ratio_rule: RatioRule::Step,
            shot_push: ShotPush::Closest,
            queue_fill: QueueFill::Held,
            thresholds: Thresholds::Equal,
        };
        let d = Readings::default();
        let h2 = r.normalized_for(Model::History2);
        assert_eq!((h2.ratio_own, h2.ratio_rule), (d.ratio_own, d.ratio_rule));
        assert_eq!(
            (h2.shot_push, h2.queue_fill, h2.thresholds),
            (r.shot_push, r.queue_fill, r.thresholds)
        );
        let ratio = r.normalized_for(Model::Ratio);
        assert_eq!(ratio.queue_fill, d.queue_fill);
        assert_eq!(ratio.thresholds, Thresholds::Equal);
        assert_eq!(
            (ratio.ratio_own, ratio.ratio_rule, ratio.shot_push),
            (r.ratio_own, r.ratio_rule, r.shot_push)
        );
        let nq = r.normalized_for(Model::NoQueue);
        assert_eq!(nq.queue_fill, d.queue_fill);
        assert_eq!(nq.thresholds, Thresholds::Equal);
    }
}
