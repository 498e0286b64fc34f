//! The ablation as Markdown tables.

use super::*;
use std::fmt::Write as _;
use swarmlab_analysis::report::pct_ci as pct;
use swarmlab_protocol::{Model, Readings};

/// The paper's task changes relative to the ratio model (red, green).
pub(crate) const PAPER: [(&str, &str); 2] = [
    ("history1", "65.2 % / 63.5 %"),
    ("history2", "22.3 % / 22.3 %"),
];

pub(crate) fn rel(v: &VariantResult, model: &str) -> (String, String) {
    v.relative
        .iter()
        .find(|r| r.model == model)
        .map(|r| {
            let f = |x: &Option<RatioCi>| x.map(|c| c.to_string()).unwrap_or_else(|| "–".into());
            (f(&r.to_red), f(&r.to_green))
        })
        .unwrap_or(("–".into(), "–".into()))
}

pub(crate) fn stats<'a>(v: &'a VariantResult, model: &str) -> Option<&'a ModelStats> {
    v.models.iter().find(|m| m.model == model)
}

/// The rows of a per-model table: each model once per distinct run set (a model that reads
/// none of the ablated keys has one row, labelled "every variant").
pub(crate) fn rows<'a>(
    results: &'a [VariantResult],
    axes: &[Axis],
    models: &[&str],
) -> Vec<(String, &'a ModelStats)> {
    let mut seen = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    for v in results {
        for &name in models {
            let (Some(s), Some(model)) = (stats(v, name), Model::parse(name)) else {
                continue;
            };
            if !seen.insert((name, slug(&v.readings.normalized_for(model)))) {
                continue;
            }
            let reads = axes.iter().any(|a| Readings::matters(a.key, model));
            let label = if reads {
                v.label.clone()
            } else {
                "every variant".into()
            };
            out.push((label, s));
        }
    }
    out
}

/// The ablation as Markdown: the headline ratios, the ratio model against the paper's
/// statements, and every model's figures per variant.
pub fn markdown(results: &[VariantResult], axes: &[Axis], robots: u32, note: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "{note}\n");
    headline(&mut md, results);
    ratio_model(&mut md, results, axes);
    statements(&mut md, results, axes, robots);
    every_model(&mut md, results, axes);
    md
}

/// The headline: task changes relative to the ratio model per variant, and their span
/// beside the paper's.
fn headline(md: &mut String, results: &[VariantResult]) {
    let _ = writeln!(
        md,
        "### Task changes relative to the ratio model (95 % bootstrap interval over seeds)\n\n\
         | variant | ratio: changes/run | history1 / ratio, red | green | history2 / ratio, red | green | noqueue / ratio, red | green |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|"
    );
    for v in results {
        let ratio = stats(v, "ratio")
            .map(|s| format!("{:.1}", s.changes_to_red.mean + s.changes_to_green.mean))
            .unwrap_or_else(|| "–".into());
        let (h1r, h1g) = rel(v, "history1");
        let (h2r, h2g) = rel(v, "history2");
        let (nqr, nqg) = rel(v, "noqueue");
        let _ = writeln!(
            md,
            "| {} | {ratio} | {h1r} | {h1g} | {h2r} | {h2g} | {nqr} | {nqg} |",
            v.label
        );
    }
    let paper: Vec<String> = PAPER.iter().map(|(m, p)| format!("{m} {p}")).collect();
    let _ = writeln!(
        md,
        "| paper | – | {} | | {} | | many times more | |",
        PAPER[0].1, PAPER[1].1
    );
    let span = |model: &str| {
        let xs: Vec<f64> = results
            .iter()
            .filter_map(|v| v.relative.iter().find(|r| r.model == model))
            .flat_map(|r| [r.to_red, r.to_green])
            .flatten()
            .map(|c| c.ratio)
            .collect();
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (!xs.is_empty()).then(|| format!("{:.0} % to {:.0} %", lo * 100.0, hi * 100.0))
    };
    let _ = writeln!(
        md,
        "\nThe readings span history1 / ratio {} and history2 / ratio {} (paper: {}).",
        span("history1").unwrap_or_else(|| "–".into()),
        span("history2").unwrap_or_else(|| "–".into()),
        paper.join(", ")
    );
}

/// The ratio model (and the queue models beside it) against what the paper says of it.
fn ratio_model(md: &mut String, results: &[VariantResult], axes: &[Axis]) {
    let _ = writeln!(
        md,
        "\n### The ratio model against what the paper says of it\n\n\
         \"the fastest response to changes of environment, but ... the worst overshooting and errors to the desired ratio\"; \
         \"even in an extreme case, the ratio model sets a few robots to foraging the minor color pucks\"; \
         \"All robots in the ratio model forage red and green pucks equally\"; no-queue \"shows many times larger of color changes\". \
         Response: ticks until the mean red-robot share over the runs covered 90 % of a schedule step; overshoot: how far it went past the new target. \
         Queue models (history1 / history2) beside it for comparison.\n"
    );
    let mut header = String::from("| variant | model |");
    let mut rule = String::from("|---|---|");
    if let Some(first) = results
        .first()
        .and_then(|v| stats(v, "ratio").or(v.models.first()))
    {
        for r in &first.responses {
            let _ = write!(
                header,
                " response at {} ({:.0}→{:.0} %) | overshoot |",
                r.at,
                r.from * 100.0,
                r.to * 100.0
            );
            rule.push_str("---:|---:|");
        }
        if let Some(p) = first.minor_colour_puck_share {
            let _ = write!(
                header,
                " robots on the minor colour ({:.0} % of pucks) |",
                p * 100.0
            );
            rule.push_str("---:|");
        }
    }
    header.push_str(" phase-mean error | tracking error | specialisation | noqueue / ratio |");
    rule.push_str("---:|---:|---:|---:|");
    let _ = writeln!(md, "{header}\n{rule}");
    for (label, s) in rows(results, axes, &["ratio", "history1", "history2"]) {
        let _ = write!(md, "| {label} | {} |", s.model);
        for r in &s.responses {
            let t = r
                .ticks_to_90
                .map(|t| t.to_string())
                .unwrap_or_else(|| "never".into());
            let _ = write!(md, " {t} | {:.1} % |", r.overshoot * 100.0);
        }
        if let Some(m) = &s.minor_colour_robot_share {
            let _ = write!(md, " {} |", pct(m));
        }
        let nq = match results
            .iter()
            .find(|v| label == v.label && s.model == "ratio")
        {
            Some(v) => {
                let (r, g) = rel(v, "noqueue");
                format!("{r} / {g}")
            }
            None => "–".into(),
        };
        let _ = writeln!(
            md,
            " {} | {} | {:.2} ± {:.2} | {nq} |",
            pct(&s.red_share_error),
            pct(&s.tracking_error),
            s.specialisation.mean,
            s.specialisation.ci95
        );
    }
}

/// Which variant the paper's statements pick, when the ablation changes the ratio model.
fn statements(md: &mut String, results: &[VariantResult], axes: &[Axis], robots: u32) {
    let verdicts = verdicts(results, robots);
    // The statements are about the ratio model's behaviour: only keys that change it (the
    // ratio model reports its thresholds but does not use them) make a choice to pick.
    let about_ratio = axes
        .iter()
        .any(|a| a.key != "thresholds" && Readings::matters(a.key, Model::Ratio));
    if verdicts.len() > 1 && about_ratio {
        let yes = |b: bool| if b { "yes" } else { "no" };
        let _ = writeln!(
            md,
            "\n### Which reading the statements pick\n\n\
             A statement is met when: the response is faster than both queue models' at every change; the overshoot larger at every change; \
             the tracking error larger; at least one robot's worth on the minor colour; the specialisation at most {EQUALLY} × the queue models'; \
             noqueue / ratio at least {MANY_TIMES} for both colours. Rank sum: the variant's ranks among these variants on response, overshoot, \
             tracking error, specialisation and noqueue / ratio (1 = closest to the statement). The pick: most statements met, then the lowest rank sum.\n\n\
             | variant | fastest response | worst overshoot | worst error | minor colour | forage equally | noqueue many times | met | rank sum |\n\
             |---|---|---|---|---|---|---|---:|---:|"
        );
        for v in &verdicts {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                v.label,
                yes(v.fastest_response),
                yes(v.worst_overshoot),
                yes(v.worst_error),
                yes(v.minor_colour),
                yes(v.forage_equally),
                yes(v.noqueue_many_times),
                v.met,
                v.rank_sum
            );
        }
        if let Some(c) = chosen(&verdicts) {
            let _ = writeln!(md, "\nPicked by the statements: **{}**.", c.label);
        }
    }
}

/// Every model's figures per variant.
fn every_model(md: &mut String, results: &[VariantResult], axes: &[Axis]) {
    let _ = writeln!(
        md,
        "\n### Every model per variant\n\n\
         | variant | model | runs | changes to red | changes to green | foraged red | foraged green | phase errors | red among foraged, phase 1 |\n\
         |---|---|---:|---:|---:|---:|---:|---|---:|"
    );
    let all: Vec<&str> = Model::ALL.iter().map(|m| m.name()).collect();
    {
        for (label, s) in rows(results, axes, &all) {
            let errors: Vec<String> = s.red_share_error_per_phase.iter().map(pct).collect();
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.1} | {:.1} | {:.0} | {:.0} | {} | {} |",
                label,
                s.model,
                s.runs,
                s.changes_to_red,
                s.changes_to_green,
                s.foraged_red,
                s.foraged_green,
                errors.join(" / "),
                pct(&s.first_phase_red_foraged_share)
            );
        }
    }
}
