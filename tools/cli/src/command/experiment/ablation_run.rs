//! `--ablation`: the protocol for every variant of the readings.

use super::*;
use crate::command::ablation;
use anyhow::Context;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;
use swarmlab_analysis::RunAnalysis;
use swarmlab_protocol::{Model, Readings};

/// `--ablation`: the protocol for every variant; runs a variant's key does not touch are
/// done once and shared.
pub(crate) fn run_ablation(
    args: &ExperimentArgs,
    axes: &[ablation::Axis],
    models: &[Model],
    runs: u32,
    traces: &Path,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    let variants = ablation::variants(axes);
    let (jobs, members) = ablation_jobs(args, &variants, models, runs);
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
    write_results(args, axes, runs, &results, robots, &md)?;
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

/// The runs of every variant, each distinct run once: the jobs, and each variant's job
/// indices.
fn ablation_jobs(
    args: &ExperimentArgs,
    variants: &[Readings],
    models: &[Model],
    runs: u32,
) -> (Vec<Job>, Vec<Vec<usize>>) {
    // (model, normalised readings, seed) -> job index.
    let mut index: BTreeMap<(usize, String, u64), usize> = BTreeMap::new();
    let mut jobs: Vec<Job> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for v in variants {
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
    (jobs, members)
}

/// Writes `ablation.md` (the Markdown `md`) and `ablation.json` into `--out`.
fn write_results(
    args: &ExperimentArgs,
    axes: &[ablation::Axis],
    runs: u32,
    results: &[ablation::VariantResult],
    robots: u32,
    md: &str,
) -> anyhow::Result<()> {
    let md_path = args.out.join("ablation.md");
    std::fs::write(&md_path, md).with_context(|| format!("writing {}", md_path.display()))?;
    let json_path = args.out.join("ablation.json");
    let json = serde_json::json!({
        "keys": axes.iter().map(|a| a.key).collect::<Vec<_>>(),
        "runs_per_model": runs,
        "in_process": args.in_process,
        "variants": results,
        "verdicts": ablation::verdicts(results, robots),
    });
    std::fs::write(
        &json_path,
        serde_json::to_string_pretty(&json).unwrap_or_default() + "\n",
    )
    .with_context(|| format!("writing {}", json_path.display()))?;
    Ok(())
}
