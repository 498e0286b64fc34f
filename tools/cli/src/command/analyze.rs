//! `swarm analyze RUN.mcap... [--out DIR]`: the paper's tables and figures from traces alone
//! (`summary.json`, `summary.md`, PNG and SVG figures). A damaged trace is analysed as far
//! as it is intact and flagged; a file that is not a trace is reported by name and skipped.

use anyhow::{bail, Context};
use std::path::PathBuf;
use swarmlab_analysis::{self as analysis, plot, report, RunAnalysis};
use swarmlab_protocol::Tick;

/// Flags of `swarm analyze`.
#[derive(Debug, Clone, clap::Args)]
pub struct AnalyzeArgs {
    /// Trace files (MCAP) written by `swarm run` or `swarm record`.
    #[arg(required = true, value_name = "RUN.mcap")]
    pub files: Vec<PathBuf>,
    /// Folder for summary.json, summary.md and the figures.
    #[arg(long, value_name = "DIR", default_value = "analysis")]
    pub out: PathBuf,
    /// Write no figures.
    #[arg(long)]
    pub no_plots: bool,
    /// The tick of the arena snapshot (Fig. 1, from the first trace); its last tick if not
    /// given, the last tick at or before it otherwise.
    #[arg(long, value_name = "TICK")]
    pub snapshot_tick: Option<u64>,
}

/// What an analysis produced.
#[derive(Debug)]
pub struct Analyzed {
    /// The runs analysed.
    pub runs: Vec<RunAnalysis>,
    /// Files that could not be analysed, with why.
    pub failed: Vec<String>,
    /// Figures written.
    pub figures: Vec<PathBuf>,
}

/// Reads and analyses every file; errors are collected per file.
pub fn analyse_files(files: &[PathBuf]) -> (Vec<RunAnalysis>, Vec<String>) {
    analyse_files_with(files, analysis::Options::default())
}

/// [`analyse_files`] with analysis options (the snapshot tick).
pub fn analyse_files_with(
    files: &[PathBuf],
    options: analysis::Options,
) -> (Vec<RunAnalysis>, Vec<String>) {
    let mut runs = Vec::new();
    let mut failed = Vec::new();
    for f in files {
        match analysis::read_trace(f)
            .map_err(analysis::AnalyzeError::from)
            .and_then(|t| analysis::analyse_with(&t, options))
        {
            Ok(r) => runs.push(r),
            Err(e) => failed.push(e.to_string()),
        }
    }
    (runs, failed)
}

/// Runs `swarm analyze`.
pub fn run(args: &AnalyzeArgs) -> anyhow::Result<Analyzed> {
    let options = analysis::Options {
        snapshot_tick: args.snapshot_tick.map(Tick),
    };
    let (runs, failed) = analyse_files_with(&args.files, options);
    for f in &failed {
        eprintln!("swarm analyze: {f}");
    }
    if runs.is_empty() {
        bail!("no trace could be analysed");
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let models = analysis::by_model(&runs);
    let figures = if args.no_plots {
        Vec::new()
    } else {
        plot::paper_figures(&runs, &args.out)?
    };
    report::write(&args.out, &runs, &models, &figures)?;
    for r in &runs {
        let t = &r.recording;
        let gaps: u64 = t.gaps.iter().map(|g| g.missing as u64).sum();
        println!(
            "{}: {} {} ticks {}..={}, foraged {}/{}, changes {}/{}{}{}",
            t.file.display(),
            r.config.model,
            r.engine,
            t.first_tick.0,
            t.last_tick.0,
            r.foraged.red,
            r.foraged.green,
            r.task_changes.to_red,
            r.task_changes.to_green,
            if t.truncated { ", TRUNCATED" } else { "" },
            if gaps > 0 {
                format!(", {gaps} messages missing in {} gaps", t.gaps.len())
            } else {
                String::new()
            }
        );
    }
    println!(
        "wrote {}/summary.json, summary.md and {} figure files",
        args.out.display(),
        figures.len()
    );
    Ok(Analyzed {
        runs,
        failed,
        figures,
    })
}
