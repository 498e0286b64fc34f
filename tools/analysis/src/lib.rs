//! Offline analysis: traces in, the paper's tables and figures out. It reads only MCAP files
//! (through [`swarmlab_trace::read`]), recomputes each run's summary from the raw messages
//! with the protocol's one fold ([`run`]), groups runs by model with means and 95 %
//! confidence intervals (here), draws the figures ([`plot`]) and renders summaries as text
//! or Markdown and writes `summary.json` and `summary.md` ([`report`]).

pub mod plot;
pub mod report;
pub mod run;

pub use run::{analyse, RunAnalysis};
pub use swarmlab_trace::read::{read_trace, read_trace_bytes, ReadError, Trace};

use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Why a trace could not be analysed.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    /// The file could not be read as a trace.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// No `/robots` message could be read.
    #[error("{0} holds no /robots message: nothing to analyse")]
    NoTicks(PathBuf),
    /// `/robots` messages are there, but none decodes.
    #[error("{path}: no /robots message decodes; the first: {first}")]
    Undecodable {
        /// The file.
        path: PathBuf,
        /// Why the first undecodable message did not decode.
        first: String,
    },
    /// Writing an output failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The output file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Drawing a figure failed.
    #[error("cannot draw {path}: {message}")]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// A mean with the half-width of its 95 % confidence interval (Student's t).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct MeanCi {
    /// Mean.
    pub mean: f64,
    /// Half-width of the 95 % interval (0 for one sample).
    pub ci95: f64,
    /// Samples.
    pub n: usize,
}

/// Two-sided 97.5 % quantiles of Student's t for 1..=30 degrees of freedom.
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

impl MeanCi {
    /// Of a sample.
    pub fn of(xs: impl IntoIterator<Item = f64>) -> MeanCi {
        let xs: Vec<f64> = xs.into_iter().collect();
        let n = xs.len();
        if n == 0 {
            return MeanCi::default();
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return MeanCi { mean, ci95: 0.0, n };
        }
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let t = T975.get(n - 2).copied().unwrap_or(1.96);
        MeanCi {
            mean,
            ci95: t * (var / n as f64).sqrt(),
            n,
        }
    }
}

impl std::fmt::Display for MeanCi {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = f.precision().unwrap_or(1);
        if self.n > 1 {
            write!(f, "{:.p$} ± {:.p$}", self.mean, self.ci95)
        } else {
            write!(f, "{:.p$}", self.mean)
        }
    }
}

/// One model's runs, summarised.
#[derive(Debug, Clone, Serialize)]
pub struct ModelSummary {
    /// The model.
    pub model: String,
    /// Runs (traces) of it.
    pub runs: usize,
    /// Seeds of those runs.
    pub seeds: Vec<u64>,
    /// Red pucks foraged.
    pub foraged_red: MeanCi,
    /// Green pucks foraged.
    pub foraged_green: MeanCi,
    /// Switches to red.
    pub changes_to_red: MeanCi,
    /// Switches to green.
    pub changes_to_green: MeanCi,
    /// All switches.
    pub changes_total: MeanCi,
    /// Mean red-robot share per schedule phase.
    pub red_share_per_phase: Vec<MeanCi>,
    /// |mean red-robot share − puck red share| per phase.
    pub red_share_error_per_phase: Vec<MeanCi>,
    /// Robot-ticks spent wandering.
    pub wandering: MeanCi,
    /// Share of red among the pucks foraged in the first phase.
    pub first_phase_red_foraged_share: MeanCi,
    /// Traces among them that are truncated.
    pub truncated: usize,
    /// Sequence gaps over all its traces.
    pub gaps: usize,
}

/// Groups runs by model, in the order of `swarmlab_services::Model::ALL`.
pub fn by_model(runs: &[RunAnalysis]) -> Vec<ModelSummary> {
    let mut groups: BTreeMap<usize, Vec<&RunAnalysis>> = BTreeMap::new();
    for r in runs {
        let order = swarmlab_services::Model::ALL
            .iter()
            .position(|m| *m == r.config.model)
            .unwrap_or(0);
        groups.entry(order).or_default().push(r);
    }
    groups
        .into_values()
        .map(|rs| {
            let m = |f: &dyn Fn(&RunAnalysis) -> f64| MeanCi::of(rs.iter().map(|r| f(r)));
            let phases = rs
                .iter()
                .map(|r| r.red_robot_share.per_phase_mean.len())
                .min()
                .unwrap_or(0);
            ModelSummary {
                model: rs[0].model().to_string(),
                runs: rs.len(),
                seeds: rs.iter().map(|r| r.config.seed).collect(),
                foraged_red: m(&|r| r.foraged.red as f64),
                foraged_green: m(&|r| r.foraged.green as f64),
                changes_to_red: m(&|r| r.task_changes.to_red as f64),
                changes_to_green: m(&|r| r.task_changes.to_green as f64),
                changes_total: m(&|r| (r.task_changes.to_red + r.task_changes.to_green) as f64),
                red_share_per_phase: (0..phases)
                    .map(|i| m(&|r| r.red_robot_share.per_phase_mean[i]))
                    .collect(),
                red_share_error_per_phase: (0..phases)
                    .map(|i| {
                        m(&|r| {
                            (r.red_robot_share.per_phase_mean[i]
                                - r.red_robot_share.per_phase_target[i])
                                .abs()
                        })
                    })
                    .collect(),
                wandering: m(&|r| r.recording.wandering_robot_ticks as f64),
                first_phase_red_foraged_share: MeanCi::of(
                    rs.iter()
                        .filter_map(|r| r.recording.first_phase_red_foraged_share),
                ),
                truncated: rs.iter().filter(|r| r.recording.truncated).count(),
                gaps: rs.iter().map(|r| r.recording.gaps.len()).sum(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_interval_by_hand() {
        let m = MeanCi::of([1.0, 2.0, 3.0]);
        assert_eq!(m.mean, 2.0);
        // s = 1, t(2) = 4.303, half-width = 4.303 / sqrt(3)
        assert!((m.ci95 - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(MeanCi::of([5.0]).ci95, 0.0);
        assert_eq!(MeanCi::of(std::iter::empty()).n, 0);
    }
}
