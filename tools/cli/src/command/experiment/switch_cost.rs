//! `swarm experiment --sweep switch-cost`: the protocol's runs of every model once, then the
//! energy account of each at every swept cost of a colour change (the cost changes no
//! trajectory), as `switch-cost.md`, `switch-cost.json` and the figure.

use super::relative_to;
use crate::command::Usage;
use anyhow::Context;
use std::fmt::Write as _;
use std::path::Path;
use swarmlab_analysis::switch_cost::{crossovers, switch_cost_points, DEFAULT_COSTS};
use swarmlab_analysis::{plot, RunAnalysis};
use swarmlab_protocol::Model;

/// The costs of `--switch-costs` (the default when `None`): finite, 0 or more, increasing.
pub(crate) fn parse_costs(s: Option<&str>) -> Result<Vec<f64>, Usage> {
    let Some(s) = s else {
        return Ok(DEFAULT_COSTS.to_vec());
    };
    let mut costs = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let v: f64 = part
            .parse()
            .map_err(|_| Usage(format!("--switch-costs: '{part}' is not a number")))?;
        if !(v.is_finite() && v >= 0.0) {
            return Err(Usage(format!(
                "--switch-costs: {part} is not a cost of 0 or more"
            )));
        }
        if costs.last().is_some_and(|&l| v <= l) {
            return Err(Usage(format!(
                "--switch-costs: {part} does not come after {}",
                costs.last().unwrap()
            )));
        }
        costs.push(v);
    }
    if costs.is_empty() {
        return Err(Usage("--switch-costs names no cost".into()));
    }
    Ok(costs)
}

/// The table, the figure and the generated Markdown of the sweep.
pub(crate) fn report(
    runs: &[RunAnalysis],
    costs: &[f64],
    note: &str,
    out: &Path,
    doc_dir: &Path,
) -> anyhow::Result<String> {
    let points = switch_cost_points(runs, costs);
    let models: Vec<Model> = {
        let mut m: Vec<Model> = Vec::new();
        for p in &points {
            if !m.contains(&p.model) {
                m.push(p.model);
            }
        }
        m
    };
    let mut table = String::from("| e_switch |");
    for m in &models {
        let _ = write!(table, " {m} |");
    }
    table.push_str("\n|---:|");
    table.push_str(&"---:|".repeat(models.len()));
    table.push('\n');
    for &e in costs {
        let _ = write!(table, "| {e} |");
        for m in &models {
            match points.iter().find(|p| p.model == *m && p.e_switch == e) {
                Some(p) => {
                    let _ = write!(table, " {:.4} |", p.pucks_per_energy);
                }
                None => table.push_str(" – |"),
            }
        }
        table.push('\n');
    }
    let mut verdict = String::new();
    if models.contains(&Model::Ratio) {
        let _ = writeln!(
            verdict,
            "\nFrom which swept cost each model forages more pucks per unit of energy than the \
             ratio model, at that cost and every higher one (means over seeds):\n"
        );
        for (m, from) in crossovers(&points, Model::Ratio) {
            let _ = writeln!(
                verdict,
                "- {m}: {}",
                from.map_or("at none of the swept costs".into(), |e| format!(
                    "e_switch ≥ {e}"
                ))
            );
        }
    }
    let md = format!(
        "Pucks foraged per unit of energy (mean ± 95 % CI over seeds), the energy account's \
         other coefficients at the runs' values; each run is simulated once and accounted at \
         every cost.\n\n{table}{verdict}"
    );
    std::fs::write(out.join("switch-cost.md"), &md)
        .with_context(|| format!("writing {}", out.join("switch-cost.md").display()))?;
    std::fs::write(
        out.join("switch-cost.json"),
        serde_json::to_string_pretty(&points).unwrap_or_default() + "\n",
    )
    .with_context(|| format!("writing {}", out.join("switch-cost.json").display()))?;
    let figures = plot::switch_cost_figure(runs, costs, out)?;
    let mut generated = format!("## Switching cost: pucks per energy\n\n{note}\n\n{md}\n");
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let _ = writeln!(
            generated,
            "![switching-cost sweep]({})\n",
            relative_to(doc_dir, f)
        );
    }
    Ok(generated)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn costs_parse_and_bad_ones_are_named() {
        assert_eq!(parse_costs(None).unwrap(), DEFAULT_COSTS.to_vec());
        assert_eq!(parse_costs(Some("0, 5,50")).unwrap(), vec![0.0, 5.0, 50.0]);
        assert!(parse_costs(Some("5,1"))
            .unwrap_err()
            .0
            .contains("does not come after"));
        assert!(parse_costs(Some("-1")).unwrap_err().0.contains("-1"));
        assert!(parse_costs(Some("x")).unwrap_err().0.contains("'x'"));
        assert!(parse_costs(Some("")).is_err());
    }
}
