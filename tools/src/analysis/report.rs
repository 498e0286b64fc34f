//! `summary.json` and `summary.md`: one run's summary (the keys of `swarm run --json`), or
//! for several traces every run plus the per-model means with 95 % intervals; Markdown
//! tables for a person, including the trace's health (truncation, gaps).

use super::run::RunAnalysis;
use super::{AnalyzeError, ModelSummary};
use std::fmt::Write;
use std::path::Path;

/// The JSON of `summary.json`.
pub fn summary_json(runs: &[RunAnalysis], models: &[ModelSummary]) -> serde_json::Value {
    if let [one] = runs {
        serde_json::to_value(one).unwrap_or_default()
    } else {
        serde_json::json!({ "runs": runs, "models": models })
    }
}

fn pct(x: f64) -> String {
    format!("{:.1} %", x * 100.0)
}

/// One run as Markdown.
pub fn run_markdown(r: &RunAnalysis, out: &mut String) {
    let c = &r.config;
    let t = &r.recording;
    let _ = writeln!(out, "## {}\n", t.file.display());
    let _ = writeln!(
        out,
        "Model **{}**, {} robots, {} pucks, seed {}, N = {}, {} ticks of {} ({}){}.\n",
        c.model,
        c.robots,
        c.pucks,
        c.seed,
        c.queue_len,
        r.ticks,
        c.steps,
        r.engine,
        if t.truncated {
            " — **TRUNCATED trace: figures cover what it holds**"
        } else {
            ""
        }
    );
    let _ = writeln!(out, "| | red | green | total |\n|---|---:|---:|---:|");
    let _ = writeln!(
        out,
        "| pucks foraged | {} | {} | {} |",
        r.foraged.red,
        r.foraged.green,
        r.foraged.red + r.foraged.green
    );
    let _ = writeln!(
        out,
        "| colour changes to | {} | {} | {} |\n",
        r.task_changes.to_red,
        r.task_changes.to_green,
        r.task_changes.to_red + r.task_changes.to_green
    );
    let _ = writeln!(
        out,
        "| phase | from tick | red pucks | mean red robots |\n|---:|---:|---:|---:|"
    );
    for (i, p) in c.schedule.phases().iter().enumerate() {
        let mean = r
            .red_robot_share
            .per_phase_mean
            .get(i)
            .copied()
            .unwrap_or(0.0);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} |",
            i + 1,
            p.start,
            pct(p.red_share),
            pct(mean)
        );
    }
    let _ = writeln!(
        out,
        "\nRed robots at the end: {}. Wandering: {} robot-ticks.",
        pct(r.red_robot_share.final_share),
        t.wandering_robot_ticks
    );
    if let Some(s) = t.first_phase_red_foraged_share {
        let p = c.schedule.phases()[0].red_share;
        let theory = p * p / (p * p + (1.0 - p) * (1.0 - p));
        let _ = writeln!(
            out,
            "Red among pucks foraged in phase 1: {} (p²/(p²+q²) = {}).",
            pct(s),
            pct(theory)
        );
    }
    let _ = writeln!(
        out,
        "\n| robot | θ red | final | foraged red/green | changes to red/green |\n|---:|---:|---|---:|---:|"
    );
    for x in &r.robots {
        let _ = writeln!(
            out,
            "| {} | {:.3} | {} | {} / {} | {} / {} |",
            x.id,
            x.thresholds[0],
            x.final_color,
            x.foraged_red,
            x.foraged_green,
            x.changes_to_red,
            x.changes_to_green
        );
    }
    let gaps: u64 = t.gaps.iter().map(|g| g.missing as u64).sum();
    let _ = writeln!(
        out,
        "\nTrace: {} bytes ({:.1} bytes per robot-tick), ticks {}..={}, ended: {}, sequence gaps: {} ({} messages), events agree with counters: {}{}{}.\n",
        t.bytes,
        t.bytes_per_robot_tick,
        t.first_tick,
        t.last_tick,
        t.ended.as_deref().unwrap_or("unknown (no run_end record)"),
        t.gaps.len(),
        gaps,
        if t.events_match_counters { "yes" } else { "NO" },
        t.damage
            .as_ref()
            .map(|d| format!(", reading stopped at: {d}"))
            .unwrap_or_default(),
        t.decode_error
            .as_ref()
            .map(|d| format!(
                ", UNDECODABLE messages skipped: {} (the first: {d})",
                t.undecodable
            ))
            .unwrap_or_default()
    );
}

/// The per-model table as Markdown.
pub fn models_markdown(models: &[ModelSummary], out: &mut String) {
    let _ = writeln!(out, "## By model (mean ± 95 % CI over runs)\n");
    let _ = writeln!(
        out,
        "| model | runs | foraged red | foraged green | changes to red | changes to green | red robots per phase | wandering |\n|---|---:|---:|---:|---:|---:|---|---:|"
    );
    for m in models {
        let phases = m
            .red_share_per_phase
            .iter()
            .map(|x| format!("{:.1} ± {:.1} %", x.mean * 100.0, x.ci95 * 100.0))
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            out,
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {:.0} |",
            m.model,
            m.runs,
            m.foraged_red,
            m.foraged_green,
            m.changes_to_red,
            m.changes_to_green,
            phases,
            m.wandering
        );
    }
    let _ = writeln!(out);
}

/// Writes `summary.json` and `summary.md` into `dir`.
pub fn write(
    dir: &Path,
    runs: &[RunAnalysis],
    models: &[ModelSummary],
    figures: &[std::path::PathBuf],
) -> Result<(), AnalyzeError> {
    let put = |name: &str, text: String| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| AnalyzeError::Write { path, source })
    };
    let json = serde_json::to_string_pretty(&summary_json(runs, models)).unwrap_or_default();
    put("summary.json", json + "\n")?;
    let mut md = String::from("# swarmlab trace analysis\n\n");
    if runs.len() > 1 {
        models_markdown(models, &mut md);
    }
    if !figures.is_empty() {
        let _ = writeln!(md, "## Figures\n");
        for f in figures
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
        {
            if let Some(name) = f.file_name() {
                let _ = writeln!(md, "![{0}]({0})\n", name.to_string_lossy());
            }
        }
    }
    for r in runs {
        run_markdown(r, &mut md);
    }
    put("summary.md", md)
}
