//! The statistics of an ablation: bootstrap ratios over seeds, the response of the red-robot
//! share to schedule changes, tracking error, specialisation, per model and per variant.

use serde::Serialize;
use std::collections::BTreeMap;
use swarmlab_analysis::{MeanCi, RunAnalysis};
use swarmlab_protocol::{Model, Readings};

/// Resamples of the bootstrap over seeds.
pub const BOOTSTRAP_RESAMPLES: usize = 4000;
/// Seed of the bootstrap's resampling stream (fixed, so the tables are reproducible).
pub(crate) const BOOTSTRAP_SEED: u64 = 0x5eed_ab1a;

/// A ratio of two models' mean task changes with its 95 % bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatioCi {
    /// Mean of the numerator's runs over mean of the denominator's.
    pub ratio: f64,
    /// 2.5th percentile of the resampled ratios.
    pub lo: f64,
    /// 97.5th percentile.
    pub hi: f64,
    /// Seeds both models ran.
    pub seeds: usize,
}

impl std::fmt::Display for RatioCi {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.seeds > 1 {
            write!(
                f,
                "{:.1} % [{:.1}, {:.1}]",
                self.ratio * 100.0,
                self.lo * 100.0,
                self.hi * 100.0
            )
        } else {
            write!(f, "{:.1} %", self.ratio * 100.0)
        }
    }
}

/// SplitMix64: the bootstrap's small, fixed resampling stream.
pub(crate) struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// `mean(num) / mean(den)` over the seeds both have, with a 95 % percentile interval from
/// resampling those seeds with replacement (the same seeds for both: a seed fixes the
/// placement and the thresholds, so the pairs are matched). `None` without a common seed
/// or with a zero denominator.
pub fn ratio_ci(num: &BTreeMap<u64, f64>, den: &BTreeMap<u64, f64>) -> Option<RatioCi> {
    let pairs: Vec<(f64, f64)> = num
        .iter()
        .filter_map(|(s, a)| den.get(s).map(|b| (*a, *b)))
        .collect();
    let n = pairs.len();
    let ratio_of = |idx: &mut dyn Iterator<Item = usize>| {
        let (mut a, mut b) = (0.0, 0.0);
        for i in idx {
            a += pairs[i].0;
            b += pairs[i].1;
        }
        (b > 0.0).then(|| a / b)
    };
    let ratio = ratio_of(&mut (0..n))?;
    if n < 2 {
        return Some(RatioCi {
            ratio,
            lo: ratio,
            hi: ratio,
            seeds: n,
        });
    }
    let mut rng = SplitMix(BOOTSTRAP_SEED);
    let mut samples: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .filter_map(|_| {
            let mut idx = (0..n).map(|_| rng.below(n)).collect::<Vec<_>>().into_iter();
            ratio_of(&mut idx)
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
    Some(RatioCi {
        ratio,
        lo: at(0.025),
        hi: at(0.975),
        seeds: n,
    })
}

/// How the red-robot share answers a change of the puck schedule (of the mean curve over
/// the runs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Response {
    /// Tick of the change.
    pub at: u64,
    /// Red share of the pucks before and after.
    pub from: f64,
    /// See `from`.
    pub to: f64,
    /// Ticks until the mean share covered 90 % of the step (`None`: never in the phase).
    pub ticks_to_90: Option<u64>,
    /// How far the mean share went beyond the new target, in the direction of the change
    /// (0 when it never did).
    pub overshoot: f64,
}

/// The mean over runs of the red-robot share at each tick (runs aligned by tick).
pub fn mean_curve(runs: &[&RunAnalysis]) -> Vec<f64> {
    let len = runs
        .iter()
        .map(|r| r.series.first_tick as usize + r.series.red_share.len())
        .max()
        .unwrap_or(0);
    let mut sum = vec![0.0; len];
    let mut n = vec![0u32; len];
    for r in runs {
        for (k, v) in r.series.red_share.iter().enumerate() {
            let t = r.series.first_tick as usize + k;
            sum[t] += v;
            n[t] += 1;
        }
    }
    sum.iter()
        .zip(&n)
        .map(|(s, &k)| if k > 0 { s / k as f64 } else { f64::NAN })
        .collect()
}

/// The response to every change of `phases` (`(start, red share)`, in order) of a curve
/// indexed by tick.
pub fn responses(curve: &[f64], phases: &[(u64, f64)]) -> Vec<Response> {
    let mut out = Vec::new();
    for i in 1..phases.len() {
        let (at, to) = phases[i];
        let from = phases[i - 1].1;
        let end = phases
            .get(i + 1)
            .map(|p| p.0 as usize)
            .unwrap_or(curve.len())
            .min(curve.len());
        let dir = (to - from).signum();
        let step = (to - from).abs();
        let mut ticks_to_90 = None;
        let mut overshoot: f64 = 0.0;
        let start = (at as usize).min(end);
        for (t, &v) in curve.iter().enumerate().take(end).skip(start) {
            if !v.is_finite() {
                continue;
            }
            if ticks_to_90.is_none() && step > 0.0 && dir * (v - from) >= 0.9 * step {
                ticks_to_90 = Some(t as u64 - at);
            }
            overshoot = overshoot.max(dir * (v - to));
        }
        out.push(Response {
            at,
            from,
            to,
            ticks_to_90,
            overshoot,
        });
    }
    out
}

/// Tracking error of one run: the mean over ticks of |red-robot share − red puck share| (the
/// share of that tick's phase), transients and fluctuation included.
pub fn tracking_error(run: &RunAnalysis) -> Option<f64> {
    let phases = run.config.schedule.phases();
    let s = &run.series;
    let errors: Vec<f64> = s
        .red_share
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let tick = s.first_tick + k as u64;
            let target = phases[run.config.schedule.phase_of(tick)].red_share;
            (v - target).abs()
        })
        .collect();
    (!errors.is_empty()).then(|| errors.iter().sum::<f64>() / errors.len() as f64)
}

/// Specialisation of one run: the mean over robots that foraged of |red − green| / (red +
/// green) of their pucks (0: every robot forages both equally; 1: each forages one colour).
pub fn specialisation(run: &RunAnalysis) -> Option<f64> {
    let xs: Vec<f64> = run
        .robots
        .iter()
        .filter(|r| r.foraged_red + r.foraged_green > 0)
        .map(|r| {
            (r.foraged_red as f64 - r.foraged_green as f64).abs()
                / (r.foraged_red + r.foraged_green) as f64
        })
        .collect();
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

/// One model's runs under one variant.
#[derive(Debug, Clone, Serialize)]
pub struct ModelStats {
    /// The model.
    pub model: String,
    /// Its runs.
    pub runs: usize,
    /// Switches to red per run.
    pub changes_to_red: MeanCi,
    /// Switches to green per run.
    pub changes_to_green: MeanCi,
    /// Red pucks foraged per run.
    pub foraged_red: MeanCi,
    /// Green pucks foraged per run.
    pub foraged_green: MeanCi,
    /// |mean red-robot share − puck red share| per schedule phase.
    pub red_share_error_per_phase: Vec<MeanCi>,
    /// The same, over all phases of a run.
    pub red_share_error: MeanCi,
    /// Mean |red-robot share − puck share| over ticks (see [`tracking_error`]).
    pub tracking_error: MeanCi,
    /// Red share of the pucks foraged in the first phase.
    pub first_phase_red_foraged_share: MeanCi,
    /// Share of robots on the minor colour in the phase with the most uneven pucks.
    pub minor_colour_robot_share: Option<MeanCi>,
    /// The puck share of the minor colour in that phase.
    pub minor_colour_puck_share: Option<f64>,
    /// Per-robot specialisation (see [`specialisation`]).
    pub specialisation: MeanCi,
    /// How the mean red-robot share answered each schedule change.
    pub responses: Vec<Response>,
}

/// Statistics of one model's runs.
pub fn model_stats(model: Model, runs: &[&RunAnalysis]) -> ModelStats {
    let m = |f: &dyn Fn(&RunAnalysis) -> f64| MeanCi::of(runs.iter().map(|r| f(r)));
    let phases = runs
        .iter()
        .map(|r| r.red_robot_share.per_phase_mean.len())
        .min()
        .unwrap_or(0);
    let error = |r: &RunAnalysis, i: usize| {
        (r.red_robot_share.per_phase_mean[i] - r.red_robot_share.per_phase_target[i]).abs()
    };
    let targets: Vec<f64> = runs
        .first()
        .map(|r| r.red_robot_share.per_phase_target.clone())
        .unwrap_or_default();
    let uneven = (0..phases.min(targets.len())).max_by(|&a, &b| {
        (targets[a] - 0.5)
            .abs()
            .total_cmp(&(targets[b] - 0.5).abs())
    });
    let minor = uneven.filter(|&i| targets[i] != 0.5).map(|i| {
        let red_minor = targets[i] < 0.5;
        let share = MeanCi::of(runs.iter().map(|r| {
            let red = r.red_robot_share.per_phase_mean[i];
            if red_minor {
                red
            } else {
                1.0 - red
            }
        }));
        let puck = if red_minor {
            targets[i]
        } else {
            1.0 - targets[i]
        };
        (share, puck)
    });
    let schedule: Vec<(u64, f64)> = runs
        .first()
        .map(|r| {
            r.config
                .schedule
                .phases()
                .iter()
                .map(|p| (p.start, p.red_share))
                .collect()
        })
        .unwrap_or_default();
    ModelStats {
        model: model.name().into(),
        runs: runs.len(),
        changes_to_red: m(&|r| r.task_changes.to_red as f64),
        changes_to_green: m(&|r| r.task_changes.to_green as f64),
        foraged_red: m(&|r| r.foraged.red as f64),
        foraged_green: m(&|r| r.foraged.green as f64),
        red_share_error_per_phase: (0..phases).map(|i| m(&|r| error(r, i))).collect(),
        red_share_error: m(&|r| {
            (0..phases).map(|i| error(r, i)).sum::<f64>() / phases.max(1) as f64
        }),
        tracking_error: MeanCi::of(runs.iter().filter_map(|r| tracking_error(r))),
        first_phase_red_foraged_share: MeanCi::of(
            runs.iter()
                .filter_map(|r| r.recording.first_phase_red_foraged_share),
        ),
        minor_colour_robot_share: minor.map(|m| m.0),
        minor_colour_puck_share: minor.map(|m| m.1),
        specialisation: MeanCi::of(runs.iter().filter_map(|r| specialisation(r))),
        responses: responses(&mean_curve(runs), &schedule),
    }
}

/// Task changes of one model relative to the ratio model's, per colour.
#[derive(Debug, Clone, Serialize)]
pub struct Relative {
    /// The model.
    pub model: String,
    /// Changes to red, relative.
    pub to_red: Option<RatioCi>,
    /// Changes to green, relative.
    pub to_green: Option<RatioCi>,
}

/// One variant's results.
#[derive(Debug, Clone, Serialize)]
pub struct VariantResult {
    /// The ablated keys' values.
    pub label: String,
    /// Every reading of the variant.
    pub readings: Readings,
    /// Per model.
    pub models: Vec<ModelStats>,
    /// Every other model's task changes relative to the ratio model's.
    pub relative: Vec<Relative>,
}

/// The results of one variant from its runs (every model's runs under it).
pub fn variant_result(label: String, readings: Readings, runs: &[&RunAnalysis]) -> VariantResult {
    let mut by_model: BTreeMap<usize, (Model, Vec<&RunAnalysis>)> = BTreeMap::new();
    for r in runs {
        let order = Model::ALL
            .iter()
            .position(|m| *m == r.config.model)
            .unwrap_or(0);
        by_model
            .entry(order)
            .or_insert((r.config.model, Vec::new()))
            .1
            .push(r);
    }
    let per_seed = |rs: &[&RunAnalysis], f: fn(&RunAnalysis) -> f64| -> BTreeMap<u64, f64> {
        rs.iter().map(|r| (r.config.seed, f(r))).collect()
    };
    let to_red = |r: &RunAnalysis| r.task_changes.to_red as f64;
    let to_green = |r: &RunAnalysis| r.task_changes.to_green as f64;
    let ratio_runs = by_model
        .values()
        .find(|(m, _)| *m == Model::Ratio)
        .map(|(_, rs)| rs.clone());
    let relative = by_model
        .values()
        .filter(|(m, _)| *m != Model::Ratio)
        .map(|(m, rs)| Relative {
            model: m.name().into(),
            to_red: ratio_runs
                .as_ref()
                .and_then(|d| ratio_ci(&per_seed(rs, to_red), &per_seed(d, to_red))),
            to_green: ratio_runs
                .as_ref()
                .and_then(|d| ratio_ci(&per_seed(rs, to_green), &per_seed(d, to_green))),
        })
        .collect();
    VariantResult {
        label,
        readings,
        models: by_model
            .values()
            .map(|(m, rs)| model_stats(*m, rs))
            .collect(),
        relative,
    }
}
