//! The comparison with the paper, as Markdown.

use super::*;
use swarmlab_analysis::report::pct_ci as pct;
use swarmlab_analysis::{report, MeanCi, ModelSummary, RunAnalysis};

/// Paper values quoted in the comparison (task changes relative to the ratio model).
pub(crate) const PAPER_RELATIVE: [(Model, &str, &str); 3] = [
    (Model::History1, "65.2 %", "63.5 %"),
    (Model::History2, "22.3 %", "22.3 %"),
    (Model::NoQueue, "many times more", "many times more"),
];

pub(crate) fn rel(a: &MeanCi, b: &MeanCi) -> String {
    if b.mean <= 0.0 {
        return "–".into();
    }
    let r = a.mean / b.mean;
    let ra = if a.mean > 0.0 { a.ci95 / a.mean } else { 0.0 };
    let rb = b.ci95 / b.mean;
    format!(
        "{:.1} ± {:.1} %",
        r * 100.0,
        r * (ra * ra + rb * rb).sqrt() * 100.0
    )
}

/// The comparison with the paper, as Markdown: the note, then one section each for the task
/// changes, the pucks foraged, the red-robot share per phase, the first phase's foraged red
/// share and the encounter rates.
pub fn comparison_markdown(models: &[ModelSummary], runs: &[RunAnalysis], note: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "{note}\n");
    task_changes_section(&mut md, models);
    foraged_section(&mut md, models);
    red_share_section(&mut md, models, runs);
    first_phase_section(&mut md, models, runs);
    encounters_section(&mut md, models);
    md
}

/// The task changes of each model relative to the ratio model's, beside the paper's.
fn task_changes_section(md: &mut String, models: &[ModelSummary]) {
    let ratio = models.iter().find(|m| m.model == Model::Ratio);
    let _ = writeln!(
        md,
        "### Task changes relative to the ratio model\n\n| model | runs | changes to red | changes to green | ours, red | ours, green | paper, red | paper, green |\n|---|---:|---:|---:|---:|---:|---:|---:|"
    );
    for m in models {
        let (ours_r, ours_g) = match ratio {
            Some(r) => (
                rel(&m.changes_to_red, &r.changes_to_red),
                rel(&m.changes_to_green, &r.changes_to_green),
            ),
            None => ("–".into(), "–".into()),
        };
        let (pr, pg) = paper_relative(m.model);
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {:.1} | {} | {} | {} | {} |",
            m.model, m.runs, m.changes_to_red, m.changes_to_green, ours_r, ours_g, pr, pg
        );
    }
}

/// The paper's task changes of `model` relative to the ratio model's (red, green).
fn paper_relative(model: Model) -> (&'static str, &'static str) {
    PAPER_RELATIVE
        .iter()
        .find(|p| p.0 == model)
        .map(|p| (p.1, p.2))
        .unwrap_or(if model == Model::Ratio {
            ("100 %", "100 %")
        } else {
            ("– (not in the paper)", "–")
        })
}

/// The pucks each model foraged, by colour and in all.
fn foraged_section(md: &mut String, models: &[ModelSummary]) {
    let _ = writeln!(
        md,
        "\n### Pucks foraged (paper: \"foraged steadily with the similar rate in all methods\")\n\n| model | red | green | total |\n|---|---:|---:|---:|"
    );
    for m in models {
        let total = MeanCi {
            mean: m.foraged_red.mean + m.foraged_green.mean,
            ..MeanCi::default()
        };
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.1} | {:.1} |",
            m.model, m.foraged_red, m.foraged_green, total.mean
        );
    }
}

/// Each model's red-robot share per schedule phase and its error, with a pair of columns
/// for every phase of the first run.
fn red_share_section(md: &mut String, models: &[ModelSummary], runs: &[RunAnalysis]) {
    let targets: Vec<f64> = runs
        .first()
        .map(|r| r.red_robot_share.per_phase_target.clone())
        .unwrap_or_default();
    let _ = write!(
        md,
        "\n### Red-robot share per phase: mean share and mean |share − puck share|\n\n| model |"
    );
    for t in &targets {
        let _ = write!(md, " share ({:.0} % red pucks) | error |", t * 100.0);
    }
    let _ = write!(md, "\n|---|");
    for _ in &targets {
        let _ = write!(md, "---:|---:|");
    }
    let _ = writeln!(md);
    for m in models {
        let _ = write!(md, "| {} |", m.model);
        for (s, e) in m
            .red_share_per_phase
            .iter()
            .zip(&m.red_share_error_per_phase)
        {
            let _ = write!(md, " {} | {} |", pct(s), pct(e));
        }
        let _ = writeln!(md);
    }
}

/// The share of red among the pucks foraged in the first phase, beside the theory's
/// p²/(p²+q²) for the first run's schedule; nothing without a run.
fn first_phase_section(md: &mut String, models: &[ModelSummary], runs: &[RunAnalysis]) {
    let Some(p) = runs
        .first()
        .map(|r| r.config.schedule.phases()[0].red_share)
    else {
        return;
    };
    let theory = p * p / (p * p + (1.0 - p) * (1.0 - p));
    let _ = writeln!(
        md,
        "\n### Red among the pucks foraged in the first phase ({:.0} % red; theory p²/(p²+q²) = {:.1} %)\n\n| model | ours |\n|---|---:|",
        p * 100.0,
        theory * 100.0
    );
    for m in models {
        let _ = writeln!(
            md,
            "| {} | {} |",
            m.model,
            pct(&m.first_phase_red_foraged_share)
        );
    }
}

/// The encounter rates measured from the traces, and what they predict (the report's
/// section, as a subsection here).
fn encounters_section(md: &mut String, models: &[ModelSummary]) {
    let mut enc = String::new();
    report::encounters_by_model_markdown(models, &mut enc);
    if let Some(rest) = enc.strip_prefix("## ") {
        let _ = write!(md, "\n### {rest}");
    }
}
