//! Offline analysis: traces in, the paper's tables and figures out. It reads only MCAP files
//! (through [`swarmlab_trace::read`]), recomputes each run's summary from the raw messages
//! with the protocol's one fold ([`run`]), groups runs by model with means and 95 %
//! confidence intervals (here), draws the figures ([`plot`]) and renders summaries as text
//! or Markdown and writes `summary.json` and `summary.md` ([`report`]).

pub mod encounter;
pub mod plot;
pub mod report;
pub mod run;
pub mod series;
pub mod switch_cost;

pub use run::{analyse, analyse_with, Options, RunAnalysis, Snapshot};
pub use swarmlab_trace::read::{read_trace, read_trace_bytes, ReadError, Trace};

use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use swarmlab_protocol::{Model, RunSummary};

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

/// A mean with the half-width of its 95 % confidence interval (Student's t). Displayed as
/// `mean ± half-width` from three samples on, as the mean alone below.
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
        // Below three samples a t-interval says nothing (t = 12.7 for two): the mean alone.
        if self.n >= 3 {
            write!(f, "{:.p$} ± {:.p$}", self.mean, self.ci95)
        } else {
            write!(f, "{:.p$}", self.mean)
        }
    }
}

/// What a band around a mean shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandKind {
    /// No band: one sample (or none).
    None,
    /// The smallest and largest sample (two samples: a t-interval would be meaningless).
    MinMax,
    /// The 95 % confidence interval of the mean (Student's t), three samples or more.
    Ci95,
}

/// A mean with the band drawn around it, clipped to the values the quantity can take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// The mean (NaN for no sample).
    pub mean: f64,
    /// Lower edge.
    pub low: f64,
    /// Upper edge.
    pub high: f64,
    /// Samples.
    pub n: usize,
    /// What the edges are.
    pub kind: BandKind,
}

impl Band {
    /// The band of `xs` (non-finite samples left out): min–max for fewer than 3 samples, the
    /// 95 % t-interval otherwise, both clipped to `limits` (a share to `(0, 1)`, a count to
    /// `(0, ∞)`).
    pub fn of(xs: &[f64], limits: (f64, f64)) -> Band {
        let xs: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
        let clip = |v: f64| v.clamp(limits.0, limits.1);
        let n = xs.len();
        if n == 0 {
            return Band {
                mean: f64::NAN,
                low: f64::NAN,
                high: f64::NAN,
                n,
                kind: BandKind::None,
            };
        }
        let m = MeanCi::of(xs.iter().copied());
        let (low, high, kind) = match n {
            1 => (m.mean, m.mean, BandKind::None),
            2 => (
                xs.iter().copied().fold(f64::INFINITY, f64::min),
                xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                BandKind::MinMax,
            ),
            _ => (m.mean - m.ci95, m.mean + m.ci95, BandKind::Ci95),
        };
        Band {
            mean: clip(m.mean),
            low: clip(low),
            high: clip(high),
            n,
            kind,
        }
    }
}

/// Whether the run stepped into schedule phase `i` (a phase it never reached has no mean).
pub fn phase_reached(s: &RunSummary, i: usize) -> bool {
    s.config
        .schedule
        .phases()
        .get(i)
        .is_some_and(|p| s.ticks > p.start)
}

/// One model's encounter rates and predictions in one schedule phase, over its runs (see
/// [`encounter`]).
#[derive(Debug, Clone, Serialize)]
pub struct ModelEncounters {
    /// The phase, from 1.
    pub phase: usize,
    /// Its red share of pucks p.
    pub puck_red_share: f64,
    /// Runs that reached it.
    pub runs: usize,
    /// ρ, the mean share of red robots.
    pub red_robot_share: MeanCi,
    /// Share of shots that see at least one puck `[red, green]`.
    pub sees: [MeanCi; 2],
    /// Share of red robots' shots that see a red puck, green robots' a green one.
    pub sees_own: [MeanCi; 2],
    /// Measured share of red among the pucks foraged in the phase.
    pub foraged_red_share: MeanCi,
    /// p²/(p² + q²).
    pub paper: f64,
    /// ρp / (ρp + (1 − ρ)q).
    pub linear: MeanCi,
    /// ρ·e_r / (ρ·e_r + (1 − ρ)·e_g): the encounter model.
    pub encounter: MeanCi,
    /// The same with Poisson rates from the puck density.
    pub poisson: MeanCi,
    /// The same with each colour's own-colour rate.
    pub own: MeanCi,
    /// The exponent k of p^k / (p^k + q^k) that fits the measured share.
    pub fitted_exponent: MeanCi,
}

fn model_encounters(rs: &[&RunAnalysis]) -> Vec<ModelEncounters> {
    let phases = rs[0].config.schedule.phases();
    (0..phases.len())
        .filter_map(|i| {
            let ps: Vec<&encounter::PhaseEncounters> = rs
                .iter()
                .filter_map(|r| r.encounters.phases.iter().find(|p| p.phase == i + 1))
                .collect();
            let first = ps.first()?;
            let m = |f: &dyn Fn(&encounter::PhaseEncounters) -> f64| {
                MeanCi::of(ps.iter().map(|p| f(p)).filter(|x| x.is_finite()))
            };
            Some(ModelEncounters {
                phase: i + 1,
                puck_red_share: first.puck_red_share,
                runs: ps.len(),
                red_robot_share: m(&|p| p.red_robot_share),
                sees: [m(&|p| p.all.sees[0]), m(&|p| p.all.sees[1])],
                sees_own: [m(&|p| p.sees_own[0]), m(&|p| p.sees_own[1])],
                foraged_red_share: m(&|p| p.foraged_red_share.unwrap_or(f64::NAN)),
                paper: first.paper,
                linear: m(&|p| p.linear),
                encounter: m(&|p| p.encounter),
                poisson: m(&|p| p.poisson),
                own: m(&|p| p.own),
                fitted_exponent: m(&|p| p.fitted_exponent.unwrap_or(f64::NAN)),
            })
        })
        .collect()
}

/// One model's runs, summarised.
#[derive(Debug, Clone, Serialize)]
pub struct ModelSummary {
    /// The model.
    pub model: Model,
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
    /// Mean red-robot share per schedule phase, over the runs that reached it (`n` = 0 for
    /// a phase no run reached).
    pub red_share_per_phase: Vec<MeanCi>,
    /// |mean red-robot share − puck red share| per phase, the same way.
    pub red_share_error_per_phase: Vec<MeanCi>,
    /// Robot-ticks spent wandering.
    pub wandering: MeanCi,
    /// The swarm's energy (see `swarmlab_protocol::energy`).
    pub energy: MeanCi,
    /// Pucks foraged per unit of energy.
    pub pucks_per_energy: MeanCi,
    /// Share of red among the pucks foraged in the first phase.
    pub first_phase_red_foraged_share: MeanCi,
    /// Traces among them that are truncated.
    pub truncated: usize,
    /// Sequence gaps over all its traces.
    pub gaps: usize,
    /// Encounter rates and the red share of foraged pucks they predict, per reached phase.
    pub encounters: Vec<ModelEncounters>,
}

/// Groups runs by model, in the order of `swarmlab_protocol::Model::ALL`.
pub fn by_model(runs: &[RunAnalysis]) -> Vec<ModelSummary> {
    let mut groups: BTreeMap<usize, Vec<&RunAnalysis>> = BTreeMap::new();
    for r in runs {
        let order = swarmlab_protocol::Model::ALL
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
            // Per phase, over the runs that reached it.
            let per_phase = |i: usize, f: &dyn Fn(&RunAnalysis) -> f64| {
                MeanCi::of(
                    rs.iter()
                        .filter(|r| phase_reached(&r.summary, i))
                        .map(|r| f(r)),
                )
            };
            ModelSummary {
                model: rs[0].config.model,
                runs: rs.len(),
                seeds: rs.iter().map(|r| r.config.seed).collect(),
                foraged_red: m(&|r| r.foraged.red as f64),
                foraged_green: m(&|r| r.foraged.green as f64),
                changes_to_red: m(&|r| r.task_changes.to_red as f64),
                changes_to_green: m(&|r| r.task_changes.to_green as f64),
                changes_total: m(&|r| (r.task_changes.to_red + r.task_changes.to_green) as f64),
                red_share_per_phase: (0..phases)
                    .map(|i| per_phase(i, &|r| r.red_robot_share.per_phase_mean[i]))
                    .collect(),
                red_share_error_per_phase: (0..phases)
                    .map(|i| {
                        per_phase(i, &|r| {
                            (r.red_robot_share.per_phase_mean[i]
                                - r.red_robot_share.per_phase_target[i])
                                .abs()
                        })
                    })
                    .collect(),
                wandering: m(&|r| r.recording.wandering_robot_ticks as f64),
                energy: m(&|r| r.energy.total),
                pucks_per_energy: MeanCi::of(rs.iter().filter_map(|r| r.energy.pucks_per_energy)),
                first_phase_red_foraged_share: MeanCi::of(
                    rs.iter()
                        .filter_map(|r| r.recording.first_phase_red_foraged_share),
                ),
                truncated: rs.iter().filter(|r| r.recording.truncated).count(),
                gaps: rs.iter().map(|r| r.recording.gaps.len()).sum(),
                encounters: model_encounters(&rs),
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

    #[test]
    fn bands_are_min_max_below_three_runs_and_clipped() {
        // Two shares: min–max, never a t-interval (which would reach far below 0).
        let b = Band::of(&[0.1, 0.3], (0.0, 1.0));
        assert_eq!(b.kind, BandKind::MinMax);
        assert_eq!((b.low, b.high, b.n), (0.1, 0.3, 2));
        assert!((b.mean - 0.2).abs() < 1e-12);
        // Three shares near 0: the t-interval, clipped at 0 and 1.
        let b = Band::of(&[0.0, 0.02, 0.4], (0.0, 1.0));
        assert_eq!(b.kind, BandKind::Ci95);
        assert_eq!(b.low, 0.0, "a share stays at or above 0");
        let m = MeanCi::of([0.0, 0.02, 0.4]);
        assert!((b.high - (m.mean + m.ci95)).abs() < 1e-12);
        let b = Band::of(&[0.95, 0.99, 0.6], (0.0, 1.0));
        assert_eq!(b.high, 1.0, "a share stays at or below 1");
        // Counts stay at or above 0.
        let b = Band::of(&[0.0, 0.0, 5.0], (0.0, f64::INFINITY));
        assert_eq!(b.low, 0.0);
        // One sample: no band; none: NaN; non-finite samples are left out.
        let b = Band::of(&[2.0, f64::NAN], (0.0, f64::INFINITY));
        assert_eq!((b.kind, b.low, b.high, b.n), (BandKind::None, 2.0, 2.0, 1));
        assert!(Band::of(&[], (0.0, 1.0)).mean.is_nan());
    }
}
