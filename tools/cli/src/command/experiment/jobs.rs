//! The runs of an experiment: one `swarm run` child per job, `--jobs` at a time with a
//! progress bar, and their traces analysed and checked against the runs' own summaries.

use super::*;
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use swarmlab_analysis::RunAnalysis;
use swarmlab_proc::{Options, Proc};
use swarmlab_protocol::readings::KEYS;
use swarmlab_protocol::{Model, Readings};

/// One run to do.
#[derive(Debug, Clone)]
pub(crate) struct Job {
    pub(crate) model: Model,
    pub(crate) seed: u64,
    pub(crate) schedule: Option<String>,
    pub(crate) steps: Option<u64>,
    /// Every reading, given explicitly (`None`: the defaults).
    pub(crate) readings: Option<Readings>,
    pub(crate) name: String,
}

pub(crate) fn spawn(job: &Job, dir: &Path, index: usize, in_process: bool) -> anyhow::Result<Proc> {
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
pub(crate) fn run_all(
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

/// The traces of a batch of runs, analysed and each checked against its run's summary.
pub(crate) struct Checked {
    pub(crate) analysed: Vec<RunAnalysis>,
    pub(crate) unreadable: usize,
    pub(crate) mismatches: usize,
    pub(crate) gaps: usize,
}

impl Checked {
    /// The sentence that opens the generated text: what ran, what held.
    pub(crate) fn note(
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
    pub(crate) fn outcome(&self, failed: usize) -> anyhow::Result<()> {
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
pub(crate) fn analyse_jobs(jobs: &[Job], failed: &[String], traces: &Path) -> Checked {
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
