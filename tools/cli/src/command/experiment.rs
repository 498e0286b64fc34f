//! `swarm experiment`: the paper's protocol through the real multi-process runtime. Each run
//! is a `swarm run` child process (world-server, 20 robot-agents and a recorder) with its own
//! seed; `--jobs` of them at a time. The traces are then analysed like `swarm analyze` does
//! and set beside the paper's figures in `comparison.md`. `--sweep red-share` runs Fig. 6
//! instead: a fixed red share from 0 % to 100 % over 1000 steps.

use crate::command::ablation::{self, pct};
use crate::command::{usage, Usage};
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use swarmlab_analysis::{self as analysis, plot, report, MeanCi, ModelSummary, RunAnalysis};
use swarmlab_proc::{Options, Proc};
use swarmlab_services::readings::KEYS;
use swarmlab_services::{Model, Readings};
use swarmlab_trace::file::utc_stamp;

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
    /// Models, comma-separated.
    #[arg(long, default_value = "ratio,history1,history2,noqueue")]
    pub models: String,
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
    /// `red-share`: Fig. 6, a fixed red share from 0 % to 100 % in steps of 10 %.
    #[arg(long, value_name = "WHAT")]
    pub sweep: Option<String>,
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

/// One run to do.
#[derive(Debug, Clone)]
struct Job {
    model: Model,
    seed: u64,
    schedule: Option<String>,
    steps: Option<u64>,
    /// Every reading, given explicitly (`None`: the defaults).
    readings: Option<Readings>,
    name: String,
}

/// Paper values quoted in the comparison (task changes relative to the ratio model).
const PAPER_RELATIVE: [(&str, &str, &str); 3] = [
    ("history1", "65.2 %", "63.5 %"),
    ("history2", "22.3 %", "22.3 %"),
    ("noqueue", "many times more", "many times more"),
];

fn parse_models(s: &str) -> Result<Vec<Model>, Usage> {
    s.split(',')
        .filter(|m| !m.trim().is_empty())
        .map(|m| {
            Model::parse(m).ok_or_else(|| {
                Usage(format!(
                    "--models: '{m}' is not one of ratio, history1, history2, noqueue"
                ))
            })
        })
        .collect()
}

fn spawn(job: &Job, dir: &Path, index: usize, in_process: bool) -> anyhow::Result<Proc> {
    let exe = std::env::current_exe().context("locating the swarm executable")?;
    let mut cmd = Command::new(exe);
    if in_process {
        cmd.args(["run", "--in-process"]);
    } else {
        cmd.arg("run");
    }
    if let Some(r) = &job.readings {
        for key in KEYS {
            cmd.arg(format!("--{}", key.replace('_', "-")))
                .arg(r.get(key).unwrap_or_default());
        }
    }
    cmd.args(["--json", "--model", job.model.name()])
        .args(["--seed", &job.seed.to_string()])
        .arg("--record")
        .arg(dir.join(format!("{}.mcap", job.name)))
        .args([
            "--run-prefix",
            &format!("exp-{}-{index}", std::process::id()),
        ]);
    if let Some(s) = &job.schedule {
        cmd.args(["--schedule", s]);
    }
    if let Some(n) = job.steps {
        cmd.args(["--steps", &n.to_string()]);
    }
    let out = std::fs::File::create(dir.join(format!("{}.json", job.name)))?;
    let err = std::fs::File::create(dir.join(format!("{}.log", job.name)))?;
    cmd.stdin(Stdio::null()).stdout(out).stderr(err);
    // Its own process group keeps a terminal Ctrl-C to us alone; we stop the children
    // ourselves (SIGTERM, so each finishes its trace).
    Ok(Proc::spawn(
        format!("swarm run ({})", job.name),
        cmd,
        Options::default().own_group(true),
    )?)
}

/// Runs every job, `jobs` at a time, with a progress bar. Returns the names that failed.
fn run_all(
    jobs: &[Job],
    parallel: usize,
    in_process: bool,
    dir: &Path,
    stop: &AtomicBool,
) -> anyhow::Result<Vec<String>> {
    let bar = ProgressBar::new(jobs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} runs {pos}/{len} [{bar:40}] {elapsed_precise} elapsed, {eta} left {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut running: Vec<(usize, Proc)> = Vec::new();
    let mut next = 0;
    let mut failed = Vec::new();
    while next < jobs.len() || !running.is_empty() {
        if stop.load(Ordering::Relaxed) {
            for (_, c) in running.iter_mut() {
                c.signal(libc::SIGTERM);
            }
            for (_, c) in running.iter_mut() {
                c.wait_timeout(Duration::from_secs(30));
            }
            bar.abandon_with_message("stopped");
            bail!("stopped after {} of {} runs", bar.position(), jobs.len());
        }
        while running.len() < parallel.max(1) && next < jobs.len() {
            bar.set_message(jobs[next].name.clone());
            running.push((next, spawn(&jobs[next], dir, next, in_process)?));
            next += 1;
        }
        let mut k = 0;
        while k < running.len() {
            match running[k].1.poll() {
                Some(status) => {
                    let (i, _) = running.swap_remove(k);
                    if !status.success() {
                        failed.push(jobs[i].name.clone());
                        bar.suspend(|| {
                            eprintln!(
                                "swarm experiment: run {} failed ({status}); see {}",
                                jobs[i].name,
                                dir.join(format!("{}.log", jobs[i].name)).display()
                            )
                        });
                    }
                    bar.inc(1);
                }
                _ => k += 1,
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    bar.finish_with_message("done");
    Ok(failed)
}

fn rel(a: &MeanCi, b: &MeanCi) -> String {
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


/// The comparison with the paper, as Markdown.
pub fn comparison_markdown(models: &[ModelSummary], runs: &[RunAnalysis], note: &str) -> String {
    let mut md = String::new();
    let ratio = models.iter().find(|m| m.model == "ratio");
    let _ = writeln!(md, "{note}\n");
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
        let (pr, pg) = PAPER_RELATIVE
            .iter()
            .find(|p| p.0 == m.model)
            .map(|p| (p.1, p.2))
            .unwrap_or(("100 %", "100 %"));
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {:.1} | {} | {} | {} | {} |",
            m.model, m.runs, m.changes_to_red, m.changes_to_green, ours_r, ours_g, pr, pg
        );
    }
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
    if let Some(p) = runs
        .first()
        .map(|r| r.config.schedule.phases()[0].red_share)
    {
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
    // The encounter rates measured from the traces, and what they predict (a subsection
    // here).
    let mut enc = String::new();
    report::encounters_by_model_markdown(models, &mut enc);
    if let Some(rest) = enc.strip_prefix("## ") {
        let _ = write!(md, "\n### {rest}");
    }
    md
}

fn relative_to(from_dir: &Path, file: &Path) -> String {
    let from = std::path::absolute(from_dir).unwrap_or_else(|_| from_dir.to_path_buf());
    let to = std::path::absolute(file).unwrap_or_else(|_| file.to_path_buf());
    to.strip_prefix(&from)
        .map(|p| p.display().to_string())
        .unwrap_or_else(|_| to.display().to_string())
}

/// The traces of a batch of runs, analysed and each checked against its run's summary.
struct Checked {
    analysed: Vec<RunAnalysis>,
    unreadable: usize,
    mismatches: usize,
    gaps: usize,
}

impl Checked {
    /// The sentence that opens the generated text: what ran, what held.
    fn note(
        &self,
        jobs: usize,
        failed: usize,
        wall: Duration,
        args: &ExperimentArgs,
        runs: u32,
    ) -> String {
        format!(
            "{} runs of {} ({} failed, {} traces unreadable), {:.0} s wall time with {} at a time on this machine{}; \
             every trace analysed alone: {} sequence gaps, {} disagreements with `swarm run --json`. \
             Mean ± 95 % confidence interval (Student's t) over seeds 1..={runs}.",
            self.analysed.len(),
            jobs,
            failed,
            self.unreadable,
            wall.as_secs_f64(),
            args.jobs.max(1),
            if args.in_process {
                " (in-process runs)"
            } else {
                ""
            },
            self.gaps,
            self.mismatches
        )
    }

    /// Fails when a run failed or a trace was unreadable or disagreed with its run.
    fn outcome(&self, failed: usize) -> anyhow::Result<()> {
        if failed > 0 || self.unreadable > 0 || self.mismatches > 0 {
            bail!(
                "{failed} runs failed, {} traces unreadable, {} traces disagree with their run",
                self.unreadable,
                self.mismatches
            );
        }
        Ok(())
    }
}

/// Analyses the traces of the jobs that did not fail and checks each against the summary its
/// run printed: the recorder must not lose anything.
fn analyse_jobs(jobs: &[Job], failed: &[String], traces: &Path) -> Checked {
    let files: Vec<PathBuf> = jobs
        .iter()
        .filter(|j| !failed.contains(&j.name))
        .map(|j| traces.join(format!("{}.mcap", j.name)))
        .collect();
    let (analysed, bad) = crate::command::analyze::analyse_files(&files);
    for b in &bad {
        eprintln!("swarm experiment: {b}");
    }
    let mut mismatches = 0;
    for r in &analysed {
        let json = r.recording.file.with_extension("json");
        let same = std::fs::read_to_string(&json)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .is_some_and(|v| {
                v["foraged"]["red"] == r.foraged.red
                    && v["foraged"]["green"] == r.foraged.green
                    && v["task_changes"]["to_red"] == r.task_changes.to_red
                    && v["task_changes"]["to_green"] == r.task_changes.to_green
                    && v["ticks"] == r.ticks
            });
        if !same {
            mismatches += 1;
            eprintln!(
                "swarm experiment: {} disagrees with its run's summary",
                r.recording.file.display()
            );
        }
    }
    let gaps = analysed.iter().map(|r| r.recording.gaps.len()).sum();
    Checked {
        analysed,
        unreadable: bad.len(),
        mismatches,
        gaps,
    }
}

/// `--ablation`: the protocol for every variant; runs a variant's key does not touch are
/// done once and shared.
fn run_ablation(
    args: &ExperimentArgs,
    axes: &[ablation::Axis],
    models: &[Model],
    runs: u32,
    traces: &Path,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    let variants = ablation::variants(axes);
    // (model, normalised readings, seed) -> job index.
    let mut index: BTreeMap<(usize, String, u64), usize> = BTreeMap::new();
    let mut jobs: Vec<Job> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for v in &variants {
        let mut mine = Vec::new();
        for (order, m) in models.iter().enumerate() {
            let normal = v.normalized_for(*m);
            let slug = ablation::slug(&normal);
            for seed in 1..=runs as u64 {
                let i = *index.entry((order, slug.clone(), seed)).or_insert_with(|| {
                    jobs.push(Job {
                        model: *m,
                        seed,
                        schedule: None,
                        steps: args.steps,
                        readings: Some(normal),
                        name: format!("{}-{slug}-seed{seed}", m.name()),
                    });
                    jobs.len() - 1
                });
                mine.push(i);
            }
        }
        members.push(mine);
    }
    eprintln!(
        "swarm experiment: ablation of {} ({} variants × {} models × {runs} seeds; {} distinct runs), {} at a time{}; traces in {}",
        axes.iter().map(|a| a.key).collect::<Vec<_>>().join(" × "),
        variants.len(),
        models.len(),
        jobs.len(),
        args.jobs.max(1),
        if args.in_process { ", in-process" } else { "" },
        traces.display()
    );
    let started = Instant::now();
    let failed = run_all(&jobs, args.jobs, args.in_process, traces, stop)?;
    let wall = started.elapsed();
    let checked = analyse_jobs(&jobs, &failed, traces);
    let by_file: BTreeMap<PathBuf, &RunAnalysis> = checked
        .analysed
        .iter()
        .map(|r| (r.recording.file.clone(), r))
        .collect();
    let results: Vec<ablation::VariantResult> = variants
        .iter()
        .zip(&members)
        .map(|(v, idx)| {
            let rs: Vec<&RunAnalysis> = idx
                .iter()
                .filter_map(|&i| by_file.get(&traces.join(format!("{}.mcap", jobs[i].name))))
                .copied()
                .collect();
            ablation::variant_result(ablation::label(v, axes), *v, &rs)
        })
        .collect();
    let note = format!(
        "{} Ablation of {}; {} variants, {} distinct runs (a model's runs are shared by the variants that differ only in keys it does not read). \
         Relative task changes: ratio of the means over seeds, with a percentile interval from {} bootstrap resamples of the seeds.",
        checked.note(jobs.len(), failed.len(), wall, args, runs),
        axes.iter().map(|a| a.key).collect::<Vec<_>>().join(" × "),
        variants.len(),
        jobs.len(),
        ablation::BOOTSTRAP_RESAMPLES
    );
    let robots = checked
        .analysed
        .first()
        .map(|r| r.config.robots)
        .unwrap_or(20);
    let md = ablation::markdown(&results, axes, robots, &note);
    let md_path = args.out.join("ablation.md");
    std::fs::write(&md_path, &md).with_context(|| format!("writing {}", md_path.display()))?;
    let json_path = args.out.join("ablation.json");
    let json = serde_json::json!({
        "keys": axes.iter().map(|a| a.key).collect::<Vec<_>>(),
        "runs_per_model": runs,
        "in_process": args.in_process,
        "variants": results,
        "verdicts": ablation::verdicts(&results, robots),
    });
    std::fs::write(
        &json_path,
        serde_json::to_string_pretty(&json).unwrap_or_default() + "\n",
    )
    .with_context(|| format!("writing {}", json_path.display()))?;
    let keys = axes.iter().map(|a| a.key).collect::<Vec<_>>().join(",");
    let generated = format!("## Ablation: {}\n\n{md}", keys.replace(',', " × "));
    println!("{generated}");
    if let Some(doc) = &args.update_doc {
        let begin = BEGIN.replace("experiment", &format!("experiment --ablation {keys}"));
        let end = END.replace("experiment", &format!("experiment --ablation {keys}"));
        update_doc(doc, &begin, &end, &generated)?;
        eprintln!("swarm experiment: updated {}", doc.display());
    }
    checked.outcome(failed.len())
}

/// Runs `swarm experiment`.
pub fn run(args: &ExperimentArgs, stop: &AtomicBool) -> anyhow::Result<()> {
    let models = parse_models(&args.models)?;
    if models.is_empty() {
        usage!("--models names no model");
    }
    let sweep = match args.sweep.as_deref() {
        None => false,
        Some("red-share") => true,
        Some(other) => usage!("--sweep {other}: the only sweep is red-share"),
    };
    let runs = args.runs.unwrap_or(if sweep { 5 } else { 20 });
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
    if !axes.is_empty() && sweep {
        usage!("--ablation and --sweep do not go together");
    }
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
    if !axes.is_empty() {
        return run_ablation(args, &axes, &models, runs, &traces, stop);
    }
    let shares: Vec<Option<f64>> = if sweep {
        (0..=10).map(|i| Some(i as f64 / 10.0)).collect()
    } else {
        vec![None]
    };
    let mut jobs = Vec::new();
    for share in &shares {
        for m in &models {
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
    let mut generated;
    if sweep {
        let mut points = Vec::new();
        let mut table = String::from(
            "| model | red pucks | wandering (robot-ticks) | colour changes |\n|---|---:|---:|---:|\n",
        );
        for share in shares.iter().flatten() {
            for m in &models {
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
                    wandering: MeanCi::of(
                        rs.iter().map(|r| r.recording.wandering_robot_ticks as f64),
                    ),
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
        let figures = plot::sweep_figure_runs(&analysed, &args.out)?;
        std::fs::write(args.out.join("sweep.md"), &table)
            .with_context(|| format!("writing {}", args.out.join("sweep.md").display()))?;
        generated = format!("## Fig. 6: red-share sweep\n\n{note}\n\n{table}\n");
        for f in figures
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
        {
            let _ = writeln!(generated, "![Fig. 6]({})\n", relative_to(&doc_dir, f));
        }
    } else {
        let by_model = analysis::by_model(&analysed);
        let figures = plot::paper_figures(&analysed, &args.out)?;
        // Every run's own summary stays with the traces; the folder for the tables gets the
        // per-model figures only (it is meant to be small enough to commit).
        report::write(&traces, &analysed, &by_model, &[])?;
        let models_json = args.out.join("models.json");
        std::fs::write(
            &models_json,
            serde_json::to_string_pretty(&by_model).unwrap_or_default() + "\n",
        )
        .with_context(|| format!("writing {}", models_json.display()))?;
        let cmp = comparison_markdown(&by_model, &analysed, &note);
        std::fs::write(args.out.join("comparison.md"), &cmp)
            .with_context(|| format!("writing {}", args.out.join("comparison.md").display()))?;
        generated = format!("## The paper's protocol\n\n{cmp}\n");
        for f in figures
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
        {
            let name = f
                .file_stem()
                .map(|s| s.to_string_lossy())
                .unwrap_or_default();
            let _ = writeln!(generated, "![{name}]({})\n", relative_to(&doc_dir, f));
        }
    }
    println!("{generated}");
    if let Some(doc) = &args.update_doc {
        let marker_begin = if sweep {
            BEGIN.replace("experiment", "experiment --sweep")
        } else {
            BEGIN.to_string()
        };
        let marker_end = if sweep {
            END.replace("experiment", "experiment --sweep")
        } else {
            END.to_string()
        };
        update_doc(doc, &marker_begin, &marker_end, &generated)?;
        eprintln!("swarm experiment: updated {}", doc.display());
    }
    outcome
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
