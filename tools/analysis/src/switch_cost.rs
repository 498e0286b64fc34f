//! The switching-cost sweep (`swarm experiment --sweep switch-cost`): pucks foraged per unit
//! of energy as the cost of a colour change `e_switch` grows. The cost does not change a
//! run's trajectory (it is an account, not a behaviour), so each run is simulated once and
//! its energy account recomputed at every cost from its robots' counters, with the run's
//! other coefficients.

use crate::run::RunAnalysis;
use crate::MeanCi;
use swarmlab_protocol::energy::{EnergyCoefficients, EnergyCounts};
use swarmlab_protocol::Model;

/// The switching costs swept by default: from free to the cost of a 100 m detour.
pub const DEFAULT_COSTS: [f64; 9] = [0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0];

/// A run's pucks foraged per unit of energy had a colour change cost `e_switch` (`None`
/// when the run spent nothing).
pub fn pucks_per_energy_at(run: &RunAnalysis, e_switch: f64) -> Option<f64> {
    let k = EnergyCoefficients {
        e_switch,
        ..run.config.energy
    };
    let total: f64 = run
        .robots
        .iter()
        .map(|r| {
            k.account(&EnergyCounts {
                distance_mm: EnergyCounts::millimetres(r.distance),
                shots: r.shots as u64,
                grasps: (r.foraged_red + r.foraged_green) as u64,
                switches: (r.changes_to_red + r.changes_to_green) as u64,
            })
            .total()
        })
        .sum();
    (total > 0.0).then(|| (run.foraged.red + run.foraged.green) as f64 / total)
}

/// One model's runs at one switching cost.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SwitchCostPoint {
    /// The model.
    pub model: Model,
    /// The cost of a colour change.
    pub e_switch: f64,
    /// Pucks foraged per unit of energy over the model's runs.
    pub pucks_per_energy: MeanCi,
    /// The values of the runs, in seed order.
    pub runs: Vec<f64>,
}

/// Every model's point at every cost, models in registry order, costs as given.
pub fn switch_cost_points(runs: &[RunAnalysis], costs: &[f64]) -> Vec<SwitchCostPoint> {
    let mut out = Vec::new();
    for &m in Model::ALL {
        let mut rs: Vec<&RunAnalysis> = runs.iter().filter(|r| r.config.model == m).collect();
        if rs.is_empty() {
            continue;
        }
        rs.sort_by_key(|r| r.config.seed);
        for &e in costs {
            let v: Vec<f64> = rs
                .iter()
                .filter_map(|r| pucks_per_energy_at(r, e))
                .collect();
            out.push(SwitchCostPoint {
                model: m,
                e_switch: e,
                pucks_per_energy: MeanCi::of(v.iter().copied()),
                runs: v,
            });
        }
    }
    out
}

/// For each model but `baseline`, the lowest swept cost from which its mean pucks per
/// energy stays above `baseline`'s at every higher cost swept (`None`: it never does).
pub fn crossovers(points: &[SwitchCostPoint], baseline: Model) -> Vec<(Model, Option<f64>)> {
    let base: Vec<&SwitchCostPoint> = points.iter().filter(|p| p.model == baseline).collect();
    let mut models: Vec<Model> = Vec::new();
    for p in points {
        if p.model != baseline && !models.contains(&p.model) {
            models.push(p.model);
        }
    }
    models
        .into_iter()
        .map(|m| {
            let mine: Vec<&SwitchCostPoint> = points.iter().filter(|p| p.model == m).collect();
            let above: Vec<(f64, bool)> = mine
                .iter()
                .filter_map(|p| {
                    let b = base.iter().find(|b| b.e_switch == p.e_switch)?;
                    Some((
                        p.e_switch,
                        p.pucks_per_energy.mean > b.pucks_per_energy.mean,
                    ))
                })
                .collect();
            let from = above.iter().rposition(|&(_, a)| !a).map_or(0, |i| i + 1);
            (m, above.get(from).map(|&(e, _)| e))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(model: Model, e: f64, mean: f64) -> SwitchCostPoint {
        SwitchCostPoint {
            model,
            e_switch: e,
            pucks_per_energy: MeanCi::of([mean]),
            runs: vec![mean],
        }
    }

    #[test]
    fn the_crossover_is_where_a_model_stays_above_the_baseline() {
        let pts = vec![
            point(Model::Ratio, 0.0, 3.0),
            point(Model::Ratio, 10.0, 2.0),
            point(Model::Ratio, 20.0, 1.0),
            point(Model::History2, 0.0, 2.5),
            point(Model::History2, 10.0, 2.1),
            point(Model::History2, 20.0, 1.8),
            point(Model::NoQueue, 0.0, 2.0),
            point(Model::NoQueue, 10.0, 1.0),
            point(Model::NoQueue, 20.0, 0.5),
            point(Model::History1, 0.0, 3.5),
            point(Model::History1, 10.0, 1.5),
            point(Model::History1, 20.0, 1.2),
        ];
        let c = crossovers(&pts, Model::Ratio);
        assert_eq!(
            c,
            vec![
                (Model::History2, Some(10.0)),
                (Model::NoQueue, None),
                (Model::History1, Some(20.0)),
            ]
        );
    }
}
