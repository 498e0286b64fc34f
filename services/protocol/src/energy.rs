//! `energy`: the energy account the paper's discussion proposes ("if there needs extra costs
//! for task switching"): per robot, `e_move × distance + e_shot × shots + e_grasp × grasps +
//! e_switch × colour changes`, from the counters every robot record carries, so the world and
//! a trace's analysis (through the one fold of [`crate::summary`]) account alike. Distance is
//! counted in whole millimetres, the precision of the trace, so both sides sum the same
//! numbers. A grasp is a puck grasped (which is a puck foraged: it is replaced at once).

use serde::{Deserialize, Serialize};

/// The coefficients, scenario keys `e_move`, `e_shot`, `e_grasp`, `e_switch`, in units of
/// the energy of one metre of travel. The defaults: a camera shot (taken every 2 m) costs a
/// tenth of a metre, a grasp a metre, and a colour change ten metres, as much as the detour
/// a robot makes to fetch a puck of its new colour, about what a task switch costs the
/// robots of the switching-cost literature; `swarm experiment --sweep switch-cost` varies
/// `e_switch`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnergyCoefficients {
    /// Per metre travelled (default 1).
    #[serde(default = "EnergyCoefficients::default_move")]
    pub e_move: f64,
    /// Per camera shot (default 0.1).
    #[serde(default = "EnergyCoefficients::default_shot")]
    pub e_shot: f64,
    /// Per puck grasped (default 1).
    #[serde(default = "EnergyCoefficients::default_grasp")]
    pub e_grasp: f64,
    /// Per colour change (default 10).
    #[serde(default = "EnergyCoefficients::default_switch")]
    pub e_switch: f64,
}

impl EnergyCoefficients {
    /// Default `e_move`.
    pub const MOVE: f64 = 1.0;
    /// Default `e_shot`.
    pub const SHOT: f64 = 0.1;
    /// Default `e_grasp`.
    pub const GRASP: f64 = 1.0;
    /// Default `e_switch`.
    pub const SWITCH: f64 = 10.0;

    fn default_move() -> f64 {
        Self::MOVE
    }
    fn default_shot() -> f64 {
        Self::SHOT
    }
    fn default_grasp() -> f64 {
        Self::GRASP
    }
    fn default_switch() -> f64 {
        Self::SWITCH
    }

    /// Checks the values (finite, not negative); the key that is wrong and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (key, v) in [
            ("e_move", self.e_move),
            ("e_shot", self.e_shot),
            ("e_grasp", self.e_grasp),
            ("e_switch", self.e_switch),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((key, format!("{v} is not a cost of 0 or more")));
            }
        }
        Ok(())
    }

    /// One robot's account from its counters.
    pub fn account(&self, c: &EnergyCounts) -> EnergyTerms {
        EnergyTerms {
            moving: self.e_move * c.distance_mm as f64 / 1000.0,
            shots: self.e_shot * c.shots as f64,
            grasps: self.e_grasp * c.grasps as f64,
            switches: self.e_switch * c.switches as f64,
        }
    }
}

impl Default for EnergyCoefficients {
    fn default() -> Self {
        EnergyCoefficients {
            e_move: Self::MOVE,
            e_shot: Self::SHOT,
            e_grasp: Self::GRASP,
            e_switch: Self::SWITCH,
        }
    }
}

/// What the account counts of one robot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EnergyCounts {
    /// Distance travelled, whole millimetres.
    pub distance_mm: u64,
    /// Camera shots.
    pub shots: u64,
    /// Pucks grasped.
    pub grasps: u64,
    /// Colour changes.
    pub switches: u64,
}

impl EnergyCounts {
    /// A distance in metres as the account counts it: rounded to whole millimetres (a
    /// negative or non-finite odometry counts as 0).
    pub fn millimetres(metres: f64) -> u64 {
        if metres.is_finite() && metres > 0.0 {
            (metres * 1000.0).round() as u64
        } else {
            0
        }
    }
}

/// Energy by term.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyTerms {
    /// `e_move × distance`.
    pub moving: f64,
    /// `e_shot × shots`.
    pub shots: f64,
    /// `e_grasp × grasps`.
    pub grasps: f64,
    /// `e_switch × colour changes`.
    pub switches: f64,
}

impl EnergyTerms {
    /// The four terms together.
    pub fn total(&self) -> f64 {
        self.moving + self.shots + self.grasps + self.switches
    }

    /// Term by term sums.
    pub fn add(&mut self, o: &EnergyTerms) {
        self.moving += o.moving;
        self.shots += o.shots;
        self.grasps += o.grasps;
        self.switches += o.switches;
    }
}

/// The swarm's account in a run summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergySummary {
    /// Energy of every robot together.
    pub total: f64,
    /// By term, every robot together.
    pub terms: EnergyTerms,
    /// Pucks foraged per unit of energy (`null` when nothing was spent).
    pub pucks_per_energy: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_account_by_hand() {
        let k = EnergyCoefficients {
            e_move: 2.0,
            e_shot: 0.5,
            e_grasp: 3.0,
            e_switch: 7.0,
        };
        let c = EnergyCounts {
            distance_mm: EnergyCounts::millimetres(12.3456),
            shots: 6,
            grasps: 2,
            switches: 3,
        };
        assert_eq!(c.distance_mm, 12346);
        let t = k.account(&c);
        // 2 × 12.346 + 0.5 × 6 + 3 × 2 + 7 × 3 = 24.692 + 3 + 6 + 21.
        assert!((t.moving - 24.692).abs() < 1e-12);
        assert_eq!((t.shots, t.grasps, t.switches), (3.0, 6.0, 21.0));
        assert!((t.total() - 54.692).abs() < 1e-12);
    }

    #[test]
    fn bad_coefficients_are_named() {
        let mut k = EnergyCoefficients::default();
        assert!(k.check().is_ok());
        k.e_switch = -1.0;
        assert_eq!(k.check().unwrap_err().0, "e_switch");
        k.e_switch = 1.0;
        k.e_move = f64::NAN;
        assert_eq!(k.check().unwrap_err().0, "e_move");
        assert_eq!(EnergyCounts::millimetres(-3.0), 0);
    }
}
