//! `swarm experiment`: the paper's protocol through the real multi-process runtime. Each run
//! is a `swarm run` child process (world-server, 20 robot-agents and a recorder) with its own
//! seed; `--jobs` of them at a time. The traces are then analysed like `swarm analyze` does
//! and set beside the paper's figures in `comparison.md`. `--sweep red-share` runs Fig. 6
//! instead: a fixed red share from 0 % to 100 % over 1000 steps; `--sweep switch-cost` the
//! pucks foraged per unit of energy against the cost of a colour change (`switch_cost.rs`).

use crate::command::ablation;
use crate::command::{usage, Usage};
use anyhow::Context;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Instant, SystemTime, UNIX_EPOCH};
use swarmlab_analysis::{self as analysis, plot, report, MeanCi, RunAnalysis};
use swarmlab_protocol::Model;
use swarmlab_trace::file::utc_stamp;

mod ablation_run;
mod comparison;
mod jobs;
mod switch_cost;

use ablation_run::*;
pub use comparison::*;
use jobs::*;

/// Marks the generated part of a document updated by `--update-doc`.
pub const BEGIN: &str = "<!-- BEGIN swarm experiment -->";
/// End of the generated part.
pub const END: &str = "<!-- END swarm experiment -->";

/// Flags of `swarm experiment`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExperimentArgs {
    /// Runs (seeds 1..=N) per model [default: 20; 5 with --sweep].
    #[arg(long)]
    pub runs: Option<u32>,
    /// Models, comma-separated [default: ratio,history1,history2,noqueue; with --sweep
    /// switch-cost also adaptive].
    #[arg(long)]
    pub models: Option<String>,
    /// Runs at a time (a multi-process run is a world-server, a recorder and one process per
    /// agent block).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Folder for the tables and figures.
    #[arg(long, value_name = "DIR", default_value = "experiments")]
    pub out: PathBuf,
    /// Folder for the traces [default: runs/experiment-<YYYYmmdd-HHMMSS>].
    #[arg(long, value_name = "DIR")]
    pub traces: Option<PathBuf>,
    /// Ticks per run [default: the scenario's 3000; 1000 with --sweep].
    #[arg(long)]
    pub steps: Option<u64>,
    /// `red-share`: Fig. 6, a fixed red share from 0 % to 100 % in steps of 10 %;
    /// `switch-cost`: pucks foraged per unit of energy against `e_switch`.
    #[arg(long, value_name = "WHAT")]
    pub sweep: Option<String>,
    /// The costs of a colour change `--sweep switch-cost` sweeps, comma-separated
    /// [default: 0,1,2,5,10,20,50,100,200].
    #[arg(long, value_name = "E1,E2,...")]
    pub switch_costs: Option<String>,
    /// Replace the part between the markers of this Markdown file with the results.
    #[arg(long, value_name = "FILE")]
    pub update_doc: Option<PathBuf>,
    /// Run the protocol for every value of a reading, `KEY=V1,V2[,...]` (e.g.
    /// `ratio-own=queue,once,none`); repeatable: the cross product of all given. Writes
    /// `ablation.md` and `ablation.json`.
    #[arg(long, value_name = "KEY=V1,V2")]
    pub ablation: Vec<String>,
    /// Each run in one process (`swarm run --in-process`: the same trajectory, no IPC)
    /// instead of a world-server with agent processes.
    #[arg(long)]
    pub in_process: bool,
}

pub(crate) fn parse_models(s: &str) -> Result<Vec<Model>, Usage> {
    s.split(',')
        .filter(|m| !m.trim().is_empty())
        .map(|m| {
            Model::parse(m)
                .ok_or_else(|| Usage(format!("--models: '{m}' is not one of {}", Model::names())))
        })
        .collect()
}

pub(crate) fn relative_to(from_dir: &Path, file: &Path) -> String {
    let from = std::path::absolute(from_dir).unwrap_or_else(|_| from_dir.to_path_buf());
    let to = std::path::absolute(file).unwrap_or_else(|_| file.to_path_buf());
    to.strip_prefix(&from)
        .map(|p| p.display().to_string())
        .unwrap_or_else(|_| to.display().to_string())
}

/// What `swarm experiment`'s flags ask for, checked.
struct Protocol {
    /// The models run.
    models: Vec<Model>,
    /// `--sweep red-share`.
    sweep: bool,
    /// `--sweep switch-cost`.
    switch_cost: bool,
    /// The costs `--sweep switch-cost` sweeps.
    costs: Vec<f64>,
    /// Runs (seeds) per model.
    runs: u32,
    /// The `--ablation` axes.
    axes: Vec<ablation::Axis>,
}

/// Checks the flags.
fn protocol(args: &ExperimentArgs) -> anyhow::Result<Protocol> {
    let switch_cost = args.sweep.as_deref() == Some("switch-cost");
    let default_models = if switch_cost {
        "ratio,history1,history2,noqueue,adaptive"
    } else {
        "ratio,history1,history2,noqueue"
    };
    let models = parse_models(args.models.as_deref().unwrap_or(default_models))?;
    if models.is_empty() {
        usage!("--models names no model");
    }
    let sweep = match args.sweep.as_deref() {
        None | Some("switch-cost") => false,
        Some("red-share") => true,
        Some(other) => usage!("--sweep {other}: the sweeps are red-share and switch-cost"),
    };
    if args.switch_costs.is_some() && !switch_cost {
        usage!("--switch-costs goes with --sweep switch-cost");
    }
    let costs = switch_cost::parse_costs(args.switch_costs.as_deref())?;
    let runs = args
        .runs
        .unwrap_or(if sweep || switch_cost { 5 } else { 20 });
    if runs == 0 {
        usage!("--runs must be at least 1");
    }
    let axes = args
        .ablation
        .iter()
        .map(|a| ablation::parse_axis(a))
        .collect::<Result<Vec<_>, _>>()
        .map_err(Usage)?;
    for (i, a) in axes.iter().enumerate() {
        if axes[..i].iter().any(|b| b.key == a.key) {
            usage!("--ablation names {} twice", a.key);
        }
    }
    if !axes.is_empty() && (sweep || switch_cost) {
        usage!("--ablation and --sweep do not go together");
    }
    Ok(Protocol {
        models,
        sweep,
        switch_cost,
        costs,
        runs,
        axes,
    })
}

/// The red shares run: eleven with `--sweep red-share`, else the scenario's schedule.
fn shares(sweep: bool) -> Vec<Option<f64>> {
    if sweep {
        (0..=10).map(|i| Some(i as f64 / 10.0)).collect()
    } else {
        vec![None]
    }
}

/// The runs of the protocol: every share, model and seed.
fn protocol_jobs(args: &ExperimentArgs, p: &Protocol, shares: &[Option<f64>]) -> Vec<Job> {
    let (models, runs, sweep) = (&p.models, p.runs, p.sweep);
    let mut jobs = Vec::new();
    for share in shares {
        for m in models {
            for seed in 1..=runs as u64 {
                let name = match share {
                    Some(s) => format!("{}-red{:03}-seed{seed}", m.name(), (s * 100.0).round()),
                    None => format!("{}-seed{seed}", m.name()),
                };
                jobs.push(Job {
                    model: *m,
                    seed,
                    schedule: share.map(|s| format!("0:{s}")),
                    steps: args.steps.or(if sweep { Some(1000) } else { None }),
                    readings: None,
                    name,
                });
            }
        }
    }
    jobs
}

/// Runs `swarm experiment`.
pub fn run(args: &ExperimentArgs, stop: &AtomicBool) -> anyhow::Result<()> {
    let p = protocol(args)?;
    let (models, sweep, switch_cost, runs) = (&p.models, p.sweep, p.switch_cost, p.runs);
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let traces = args
        .traces
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/experiment-{}", utc_stamp(now))));
    std::fs::create_dir_all(&traces).with_context(|| format!("creating {}", traces.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    if !p.axes.is_empty() {
        return run_ablation(args, &p.axes, models, runs, &traces, stop);
    }
    let shares = shares(sweep);
    let jobs = protocol_jobs(args, &p, &shares);
    eprintln!(
        "swarm experiment: {} runs ({} models × {runs} seeds{}), {} at a time; traces in {}",
        jobs.len(),
        models.len(),
        if sweep { " × 11 red shares" } else { "" },
        args.jobs.max(1),
        traces.display()
    );
    let started = Instant::now();
    let failed = run_all(&jobs, args.jobs, args.in_process, &traces, stop)?;
    let wall = started.elapsed();
    let checked = analyse_jobs(&jobs, &failed, &traces);
    let note = checked.note(jobs.len(), failed.len(), wall, args, runs);
    let outcome = checked.outcome(failed.len());
    let analysed = checked.analysed;
    let doc_dir = args
        .update_doc
        .as_deref()
        .and_then(Path::parent)
        .filter(|p| !p.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let generated = if switch_cost {
        switch_cost::report(&analysed, &p.costs, &note, &args.out, &doc_dir)?
    } else if sweep {
        sweep_report(&analysed, &shares, models, &note, &args.out, &doc_dir)?
    } else {
        protocol_report(&analysed, &note, &traces, &args.out, &doc_dir)?
    };
    println!("{generated}");
    if let Some(doc) = &args.update_doc {
        let (marker_begin, marker_end) = markers(&p);
        update_doc(doc, &marker_begin, &marker_end, &generated)?;
        eprintln!("swarm experiment: updated {}", doc.display());
    }
    outcome
}

/// Fig. 6, the red-share sweep: `sweep.md` and its figures in `out`; the Markdown for the
/// document in `doc_dir`.
fn sweep_report(
    analysed: &[RunAnalysis],
    shares: &[Option<f64>],
    models: &[Model],
    note: &str,
    out: &Path,
    doc_dir: &Path,
) -> anyhow::Result<String> {
    let mut points = Vec::new();
    let mut table = String::from(
        "| model | red pucks | wandering (robot-ticks) | colour changes |\n|---|---:|---:|---:|\n",
    );
    for share in shares.iter().flatten() {
        for m in models {
            let rs: Vec<&RunAnalysis> = analysed
                .iter()
                .filter(|r| {
                    r.config.model == *m
                        && (r.config.schedule.phases()[0].red_share - share).abs() < 1e-9
                })
                .collect();
            if rs.is_empty() {
                continue;
            }
            let p = plot::SweepPoint {
                model: m.name().into(),
                red_share: *share,
                wandering: MeanCi::of(rs.iter().map(|r| r.recording.wandering_robot_ticks as f64)),
                changes: MeanCi::of(
                    rs.iter()
                        .map(|r| (r.task_changes.to_red + r.task_changes.to_green) as f64),
                ),
            };
            let _ = writeln!(
                table,
                "| {} | {:.0} % | {:.0} | {:.1} |",
                p.model,
                share * 100.0,
                p.wandering,
                p.changes
            );
            points.push(p);
        }
    }
    let figures = plot::sweep_figure_runs(analysed, out)?;
    std::fs::write(out.join("sweep.md"), &table)
        .with_context(|| format!("writing {}", out.join("sweep.md").display()))?;
    let mut generated = format!("## Fig. 6: red-share sweep\n\n{note}\n\n{table}\n");
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let _ = writeln!(generated, "![Fig. 6]({})\n", relative_to(doc_dir, f));
    }
    Ok(generated)
}

/// The paper's protocol: the runs' summaries with the traces, `models.json`,
/// `comparison.md` and the figures in `out`; the Markdown for the document in `doc_dir`.
fn protocol_report(
    analysed: &[RunAnalysis],
    note: &str,
    traces: &Path,
    out: &Path,
    doc_dir: &Path,
) -> anyhow::Result<String> {
    let by_model = analysis::by_model(analysed);
    let figures = plot::paper_figures(analysed, out)?;
    // Every run's own summary stays with the traces; the folder for the tables gets the
    // per-model figures only (it is meant to be small enough to commit).
    report::write(traces, analysed, &by_model, &[])?;
    let models_json = out.join("models.json");
    std::fs::write(
        &models_json,
        serde_json::to_string_pretty(&by_model).unwrap_or_default() + "\n",
    )
    .with_context(|| format!("writing {}", models_json.display()))?;
    let cmp = comparison_markdown(&by_model, analysed, note);
    std::fs::write(out.join("comparison.md"), &cmp)
        .with_context(|| format!("writing {}", out.join("comparison.md").display()))?;
    let mut generated = format!("## The paper's protocol\n\n{cmp}\n");
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let name = f
            .file_stem()
            .map(|s| s.to_string_lossy())
            .unwrap_or_default();
        let _ = writeln!(generated, "![{name}]({})\n", relative_to(doc_dir, f));
    }
    Ok(generated)
}

/// The markers of the generated part of `--update-doc`, one pair per kind of experiment.
fn markers(p: &Protocol) -> (String, String) {
    if p.switch_cost {
        (
            BEGIN.replace("experiment", "experiment --sweep switch-cost"),
            END.replace("experiment", "experiment --sweep switch-cost"),
        )
    } else if p.sweep {
        (
            BEGIN.replace("experiment", "experiment --sweep"),
            END.replace("experiment", "experiment --sweep"),
        )
    } else {
        (BEGIN.to_string(), END.to_string())
    }
}

/// Replaces the text between the markers `begin` and `end` in `doc` (appends both if
/// missing), so the hand-written rest of the document stays.
pub fn update_doc(doc: &Path, begin: &str, end: &str, generated: &str) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(doc).unwrap_or_default();
    let block = format!("{begin}\n{generated}\n{end}");
    let new = match (text.find(begin), text.find(end)) {
        (Some(a), Some(b)) if b > a => format!("{}{block}{}", &text[..a], &text[b + end.len()..]),
        _ => format!("{text}\n{block}\n"),
    };
    std::fs::write(doc, new).with_context(|| format!("writing {}", doc.display()))
}
