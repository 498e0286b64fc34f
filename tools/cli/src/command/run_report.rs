//! A finished `swarm run`: its [`RunReport`] (the summary, the trace and its continuations,
//! the live view), the faults it ended with, and how it is printed (tables or JSON).

use crate::command::run_live::LiveReport;
use crate::supervise::EXHAUSTED;
use std::path::{Path, PathBuf};
use swarmlab_analysis::report;
use swarmlab_protocol::RunSummary;

/// A finished run: its summary and where its trace is.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The summary.
    pub summary: RunSummary,
    /// The trace file, when the run was recorded.
    pub trace: Option<PathBuf>,
    /// Why the recording is incomplete, when it is (a recorder failed).
    pub recording_incomplete: Option<String>,
    /// Continuations of the trace, written by recorders started again after one died.
    pub continuations: Vec<PathBuf>,
    /// What the live view served and dropped, when the run was served (`--live`).
    pub live: Option<LiveReport>,
}

impl RunReport {
    /// The faults the run ended with, unresolved, one phrase each: agents lost and not
    /// restored, agents out of restarts, an incomplete recording. Empty for a clean run.
    pub fn unresolved_faults(&self) -> Vec<String> {
        let f = &self.summary.faults;
        let mut out = Vec::new();
        let offline = f.agents_lost.saturating_sub(f.restarts);
        if offline > 0 {
            out.push(format!(
                "{offline} agent block{} lost and not restored",
                if offline == 1 { "" } else { "s" }
            ));
        }
        for r in f.log.iter().filter(|r| r.action == EXHAUSTED) {
            out.push(format!(
                "robot-agent {} ran out of restarts at tick {}",
                r.agent, r.tick
            ));
        }
        if let Some(why) = &self.recording_incomplete {
            out.push(format!("the recording is incomplete ({why})"));
        }
        out
    }
}

impl std::ops::Deref for RunReport {
    type Target = RunSummary;
    fn deref(&self) -> &RunSummary {
        &self.summary
    }
}

/// Prints a finished run's summary (and, with `--json`, the trace path as `"trace"`).
pub fn print(report: &RunReport, json: bool) -> anyhow::Result<()> {
    if json {
        let mut v = serde_json::to_value(&report.summary)?;
        if let (Some(obj), Some(trace)) = (v.as_object_mut(), &report.trace) {
            obj.insert(
                "trace".into(),
                serde_json::Value::String(trace.display().to_string()),
            );
            if !report.continuations.is_empty() {
                let files = report.continuations.iter();
                obj.insert(
                    "trace_continuations".into(),
                    files.map(|p| p.display().to_string()).collect(),
                );
            }
            obj.insert("recording".into(), recording_json(trace, report));
        }
        if let (Some(obj), Some(live)) = (v.as_object_mut(), &report.live) {
            obj.insert("live".into(), live.json());
        }
        println!("{}", serde_json::to_string(&v)?);
    } else {
        let mut text = String::new();
        report::render_summary(&report.summary, report::Format::Text, &mut text);
        print!("{text}");
        if let Some(trace) = &report.trace {
            println!("trace: {}", trace.display());
        }
        for more in &report.continuations {
            println!("trace continued in: {}", more.display());
        }
    }
    Ok(())
}

/// What was recorded: whether the recording is complete and, when it is not, each file
/// (the trace and its continuations) with the ticks it holds, whether it was cut and the
/// samples it lost (read back from the files).
fn recording_json(trace: &Path, report: &RunReport) -> serde_json::Value {
    let Some(why) = &report.recording_incomplete else {
        return serde_json::json!({
            "complete": true,
            "files": [{ "path": trace.display().to_string() }],
        });
    };
    let files: Vec<serde_json::Value> = std::iter::once(trace)
        .chain(report.continuations.iter().map(PathBuf::as_path))
        .map(|p| match swarmlab_trace::read::read_trace(p) {
            Ok(t) => serde_json::json!({
                "path": p.display().to_string(),
                "first_tick": t.robots.first().map(|r| r.tick),
                "last_tick": t.robots.last().map(|r| r.tick),
                "truncated": t.truncated,
                "gaps": t.gaps.len(),
            }),
            Err(e) => serde_json::json!({
                "path": p.display().to_string(),
                "unreadable": e.to_string(),
            }),
        })
        .collect();
    serde_json::json!({ "complete": false, "incomplete": why, "files": files })
}

#[cfg(test)]
#[path = "run_tests.rs"]
mod tests;
