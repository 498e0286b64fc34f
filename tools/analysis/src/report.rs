//! The one renderer of run summaries: [`render_summary`] draws the same tables as text
//! (`swarm run`) or Markdown (`summary.md`); and `summary.json` and `summary.md` themselves:
//! one run's summary (the keys of `swarm run --json`), or for several traces every run plus
//! the per-model means with 95 % intervals, with the trace's health (truncation, gaps).

use crate::run::RunAnalysis;
use crate::{phase_reached, AnalyzeError, MeanCi, ModelSummary};
use std::fmt::Write;
use std::path::Path;
use swarmlab_protocol::RunSummary;

/// The JSON of `summary.json`.
pub fn summary_json(runs: &[RunAnalysis], models: &[ModelSummary]) -> serde_json::Value {
    if let [one] = runs {
        serde_json::to_value(one).unwrap_or_default()
    } else {
        serde_json::json!({ "runs": runs, "models": models })
    }
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1} %", x * 100.0)
    } else {
        "–".into()
    }
}

/// A share with its interval in percent: "–" without a sample, the mean alone below three
/// samples, mean ± half-width from three on.
pub fn pct_ci(x: &MeanCi) -> String {
    match x.n {
        0 => "–".into(),
        1 | 2 => format!("{:.1} %", x.mean * 100.0),
        _ => format!("{:.1} ± {:.1} %", x.mean * 100.0, x.ci95 * 100.0),
    }
}

/// How a summary is rendered: text tables for a terminal, or Markdown for a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Plain-text tables with aligned columns (`swarm run`).
    Text,
    /// Markdown tables (`summary.md`).
    Markdown,
}

/// A table: a header and rows of cells; columns after the first are right-aligned except
/// those named in `left`.
struct Table {
    header: Vec<&'static str>,
    left: Vec<usize>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn render(&self, format: Format, out: &mut String) {
        match format {
            Format::Markdown => {
                let _ = writeln!(out, "| {} |", self.header.join(" | "));
                let rule: Vec<&str> = (0..self.header.len())
                    .map(|i| {
                        if self.left.contains(&i) {
                            "---"
                        } else {
                            "---:"
                        }
                    })
                    .collect();
                let _ = writeln!(out, "|{}|", rule.join("|"));
                for r in &self.rows {
                    let _ = writeln!(out, "| {} |", r.join(" | "));
                }
            }
            Format::Text => {
                let widths: Vec<usize> = (0..self.header.len())
                    .map(|i| {
                        self.rows
                            .iter()
                            .map(|r| r[i].chars().count())
                            .chain([self.header[i].chars().count()])
                            .max()
                            .unwrap_or(0)
                    })
                    .collect();
                let line = |cells: Vec<&str>, out: &mut String| {
                    let text: Vec<String> = cells
                        .iter()
                        .enumerate()
                        .map(|(i, c)| {
                            let pad = widths[i].saturating_sub(c.chars().count());
                            if self.left.contains(&i) {
                                format!("{c}{}", " ".repeat(pad))
                            } else {
                                format!("{}{c}", " ".repeat(pad))
                            }
                        })
                        .collect();
                    let _ = writeln!(out, "{}", text.join("  ").trim_end());
                };
                line(self.header.clone(), out);
                for r in &self.rows {
                    line(r.iter().map(String::as_str).collect(), out);
                }
            }
        }
    }
}

/// The summary as a person reads it: the scenario in one line, pucks foraged and colour
/// changes per colour, the red-robot share per schedule phase, the robots one by one, and
/// the run's health (rejections, missed deadlines, speed, digest). `swarm run` prints it as
/// text; `summary.md` holds it as Markdown (with the trace's health after it).
pub fn render_summary(s: &RunSummary, format: Format, out: &mut String) {
    render_heading(s, format, out);
    counts_table(s).render(format, out);
    let _ = writeln!(out);
    phase_table(s).render(format, out);
    render_share_and_energy(s, out);
    let _ = writeln!(out);
    robot_table(s).render(format, out);
    render_health(s, out);
}

/// The summary's first line: the scenario, how far the run went and how it ran (followed
/// by a blank line).
fn render_heading(s: &RunSummary, format: Format, out: &mut String) {
    let c = &s.config;
    let md = format == Format::Markdown;
    let processes = if s.engine == "in-process" {
        "in-process engine".to_string()
    } else {
        format!("{} agent processes", s.agents.processes)
    };
    let (b, nl) = if md { ("**", "\n") } else { ("", "") };
    let _ = writeln!(
        out,
        "Model {b}{}{b}, {} robots, {} pucks, seed {}, N = {}, {} ticks of {}, {}{}.{nl}",
        c.model,
        c.robots,
        c.pucks,
        c.seed,
        c.queue_len,
        s.ticks,
        c.steps,
        processes,
        if s.aborted { " [STOPPED EARLY]" } else { "" }
    );
    if !md {
        let _ = writeln!(out);
    }
}

/// Pucks foraged and colour changes, per colour and in total.
fn counts_table(s: &RunSummary) -> Table {
    Table {
        header: vec!["", "red", "green", "total"],
        left: vec![0],
        rows: vec![
            vec![
                "pucks foraged".into(),
                s.foraged.red.to_string(),
                s.foraged.green.to_string(),
                (s.foraged.red + s.foraged.green).to_string(),
            ],
            vec![
                "colour changes to".into(),
                s.task_changes.to_red.to_string(),
                s.task_changes.to_green.to_string(),
                s.total_changes().to_string(),
            ],
        ],
    }
}

/// Per schedule phase: its first tick, its red share of pucks and the mean share of red
/// robots in it ("–" for a phase the run never reached).
fn phase_table(s: &RunSummary) -> Table {
    Table {
        header: vec!["phase", "from tick", "red pucks", "mean red robots"],
        left: vec![],
        rows: s
            .config
            .schedule
            .phases()
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mean = s
                    .red_robot_share
                    .per_phase_mean
                    .get(i)
                    .copied()
                    .filter(|_| phase_reached(s, i));
                vec![
                    (i + 1).to_string(),
                    p.start.to_string(),
                    pct(p.red_share),
                    mean.map_or("–".into(), pct),
                ]
            })
            .collect(),
    }
}

/// The share of red robots at the end, and the energy spent, per term, with the
/// coefficients and the pucks foraged per unit of energy.
fn render_share_and_energy(s: &RunSummary, out: &mut String) {
    let _ = writeln!(
        out,
        "\nRed robots at the end: {}.",
        pct(s.red_robot_share.final_share)
    );
    let (e, k) = (&s.energy, &s.config.energy);
    let _ = writeln!(
        out,
        "\nEnergy: {:.1} (moving {:.1}, shots {:.1}, grasps {:.1}, colour changes {:.1}; \
         coefficients {} per m, {} per shot, {} per grasp, {} per change); pucks foraged per unit of energy: {}.",
        e.total,
        e.terms.moving,
        e.terms.shots,
        e.terms.grasps,
        e.terms.switches,
        k.e_move,
        k.e_shot,
        k.e_grasp,
        k.e_switch,
        e.pucks_per_energy.map_or("–".into(), |p| format!("{p:.4}")),
    );
}

/// The robots one by one: red threshold, final colour, pucks foraged, colour changes and
/// energy.
fn robot_table(s: &RunSummary) -> Table {
    Table {
        header: vec![
            "robot",
            "θ red",
            "final",
            "foraged red/green",
            "changes to red/green",
            "energy",
        ],
        left: vec![2],
        rows: s
            .robots
            .iter()
            .map(|x| {
                vec![
                    x.id.to_string(),
                    format!("{:.3}", x.thresholds[0]),
                    x.final_color.to_string(),
                    format!("{} / {}", x.foraged_red, x.foraged_green),
                    format!("{} / {}", x.changes_to_red, x.changes_to_green),
                    format!("{:.1}", x.energy),
                ]
            })
            .collect(),
    }
}

/// The run's health: commands rejected, missed deadlines, speed and state digest, and the
/// faults when there were any.
fn render_health(s: &RunSummary, out: &mut String) {
    let rejected: u64 = s.commands_rejected.values().sum();
    let _ = writeln!(
        out,
        "\nCommands rejected: {rejected}. Missed deadlines (robot-ticks): {}. Ticks per second: {}. State digest: {}.",
        s.commands_missed,
        s.ticks_per_second
            .map_or("unknown".into(), |t| format!("{t:.0}")),
        s.state_digest.as_deref().unwrap_or("none (the run did not end normally)"),
    );
    let f = &s.faults;
    if f.kills + f.agents_lost + f.restarts > 0 {
        let _ = writeln!(
            out,
            "Faults: {} agent process{} killed, {} block{} found dead, {} restart{} (the log in --json's `faults`).",
            f.kills,
            if f.kills == 1 { "" } else { "es" },
            f.agents_lost,
            if f.agents_lost == 1 { "" } else { "s" },
            f.restarts,
            if f.restarts == 1 { "" } else { "s" },
        );
    }
}

/// One trace's analysis as Markdown: its summary, then what the trace says of itself.
pub fn run_markdown(r: &RunAnalysis, out: &mut String) {
    let c = &r.config;
    let t = &r.recording;
    let _ = writeln!(out, "## {}\n", t.file.display());
    if t.truncated {
        let _ = writeln!(out, "**TRUNCATED trace: figures cover what it holds.**\n");
    }
    render_summary(&r.summary, Format::Markdown, out);
    let _ = writeln!(out, "\nWandering: {} robot-ticks.", t.wandering_robot_ticks);
    if let Some(s) = t.first_phase_red_foraged_share {
        let p = c.schedule.phases()[0].red_share;
        let theory = crate::encounter::paper_theory(p);
        let _ = writeln!(
            out,
            "Red among pucks foraged in phase 1: {} (p²/(p²+q²) = {}).",
            pct(s),
            pct(theory)
        );
    }
    encounters_markdown(r, out);
    let gaps: u64 = t.gaps.iter().map(|g| g.missing as u64).sum();
    let _ = writeln!(
        out,
        "\nTrace: {} bytes ({:.1} bytes per robot-tick), ticks {}..={}, ended: {}, sequence gaps: {} ({} messages), events agree with counters: {}{}{}.\n",
        t.bytes,
        t.bytes_per_robot_tick,
        t.first_tick.0,
        t.last_tick.0,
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

/// One run's encounter rates per phase as a Markdown table.
fn encounters_markdown(r: &RunAnalysis, out: &mut String) {
    let e = &r.encounters;
    if e.phases.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "\nCamera shots replayed from the trace (a shot covers {:.2} m², pucks lie in {:.0} m²): \
         per phase, the share of shots that see a red / a green puck (all robots), the share of \
         each colour's robots' shots that see their own colour, and the red share of foraged \
         pucks measured and predicted.\n",
        e.camera_area, e.puck_area
    );
    let _ = writeln!(
        out,
        "| phase | red pucks p | red robots ρ | shots | see red | see green | red robots see red | green robots see green | red foraged | p²/(p²+q²) | ρp/(ρp+(1−ρ)q) | encounter model |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for p in &e.phases {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            p.phase,
            pct(p.puck_red_share),
            pct(p.red_robot_share),
            p.all.shots,
            pct(p.all.sees[0]),
            pct(p.all.sees[1]),
            pct(p.sees_own[0]),
            pct(p.sees_own[1]),
            p.foraged_red_share.map_or("–".into(), pct),
            pct(p.paper),
            pct(p.linear),
            pct(p.encounter),
        );
    }
    if let Some(c) = e.replay_check {
        let _ = writeln!(
            out,
            "\nReplay check (no-queue model, whose stimulus is the colour share of its latest \
             shot): {} of {} replayed shots give the shares the robots reported.",
            c.matching, c.shots
        );
    }
}

/// Per model, the red share of foraged pucks in each phase: measured, the paper's theory,
/// and what the measured encounter rates predict, as Markdown.
pub fn encounters_by_model_markdown(models: &[ModelSummary], out: &mut String) {
    if models.iter().all(|m| m.encounters.is_empty()) {
        return;
    }
    let _ = writeln!(
        out,
        "## Red share of foraged pucks: measured and predicted (mean ± 95 % CI over runs; \
         the mean alone below 3 runs)\n\n\
         e_r, e_g: the share of camera shots (all robots) that see at least one red / green \
         puck; ρ: the mean share of red robots; encounter model: ρ·e_r / (ρ·e_r + (1 − ρ)·e_g); \
         k: the exponent with p^k / (p^k + q^k) equal to the measured share (the paper's is 2).\n"
    );
    let _ = writeln!(
        out,
        "| model | phase | red pucks p | runs | red robots ρ | e_r | e_g | red foraged (measured) | p²/(p²+q²) | ρp/(ρp+(1−ρ)q) | encounter model | measured − encounter | k |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for m in models {
        for e in &m.encounters {
            let diff = if e.foraged_red_share.n > 0 && e.encounter.n > 0 {
                format!(
                    "{:+.1} pp",
                    (e.foraged_red_share.mean - e.encounter.mean) * 100.0
                )
            } else {
                "–".into()
            };
            let k = match e.fitted_exponent.n {
                0 => "–".into(),
                _ => format!("{:.2}", e.fitted_exponent),
            };
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                m.model,
                e.phase,
                pct(e.puck_red_share),
                e.runs,
                pct_ci(&e.red_robot_share),
                pct_ci(&e.sees[0]),
                pct_ci(&e.sees[1]),
                pct_ci(&e.foraged_red_share),
                pct(e.paper),
                pct_ci(&e.linear),
                pct_ci(&e.encounter),
                diff,
                k
            );
        }
    }
    let _ = writeln!(out);
}

/// The per-model table as Markdown.
pub fn models_markdown(models: &[ModelSummary], out: &mut String) {
    let _ = writeln!(
        out,
        "## By model (mean ± 95 % CI over runs; the mean alone below 3 runs)\n"
    );
    let _ = writeln!(
        out,
        "| model | runs | foraged red | foraged green | changes to red | changes to green | red robots per phase | wandering | energy | pucks per energy |\n|---|---:|---:|---:|---:|---:|---|---:|---:|---:|"
    );
    for m in models {
        let phases = m
            .red_share_per_phase
            .iter()
            .map(pct_ci)
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            out,
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {:.0} | {:.0} | {:.4} |",
            m.model,
            m.runs,
            m.foraged_red,
            m.foraged_green,
            m.changes_to_red,
            m.changes_to_green,
            phases,
            m.wandering,
            m.energy,
            m.pucks_per_energy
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
        encounters_by_model_markdown(models, &mut md);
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
