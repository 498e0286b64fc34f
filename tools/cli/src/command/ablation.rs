//! `swarm experiment --ablation KEY=V1,V2`: the paper's protocol for every value of one or
//! more readings (the cross product when several keys are given), and the statistics that
//! tell the readings apart: task changes relative to the ratio model with bootstrap
//! intervals, and the measures that set each reading against what the paper says of the
//! ratio model (response, overshoot, phase error, the minor colour, specialisation).
//!
//! A run is identified by its model, its seed and its readings normalised to the keys the
//! model reads ([`Readings::normalized_for`]): the ratio-model keys do not touch History1,
//! so its runs are done once and shared by every ratio-model variant.

use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use swarmlab_analysis::{MeanCi, RunAnalysis};
use swarmlab_services::readings::KEYS;
use swarmlab_services::{Model, Readings};

/// Resamples of the bootstrap over seeds.
pub const BOOTSTRAP_RESAMPLES: usize = 4000;
/// Seed of the bootstrap's resampling stream (fixed, so the tables are reproducible).
const BOOTSTRAP_SEED: u64 = 0x5eed_ab1a;

/// One ablated key and the values to run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Axis {
    /// The reading's key (underscores).
    pub key: &'static str,
    /// Its values, as named.
    pub values: Vec<String>,
}

/// Parses `KEY=V1,V2[,...]` (dashes or underscores in the key); every value is checked.
pub fn parse_axis(spec: &str) -> Result<Axis, String> {
    let (key, values) = spec.split_once('=').ok_or_else(|| {
        format!("--ablation {spec}: expected KEY=V1,V2 (e.g. ratio-own=queue,once,none)")
    })?;
    let wanted = key.trim().replace('-', "_");
    let key = KEYS.iter().copied().find(|k| *k == wanted).ok_or_else(|| {
        format!(
            "--ablation {spec}: '{wanted}' is not a reading (one of {})",
            KEYS.join(", ")
        )
    })?;
    let mut out = Vec::new();
    for v in values.split(',').map(str::trim).filter(|v| !v.is_empty()) {
        Readings::default()
            .set(key, v)
            .map_err(|m| format!("--ablation {spec}: {key}: {m}"))?;
        if !out.iter().any(|o: &String| o == v) {
            out.push(v.to_string());
        }
    }
    if out.is_empty() {
        return Err(format!("--ablation {spec}: no value given"));
    }
    Ok(Axis { key, values: out })
}

/// Every combination of the axes' values (the first axis varies slowest), each over the
/// default readings.
pub fn variants(axes: &[Axis]) -> Vec<Readings> {
    let mut out = vec![Readings::default()];
    for axis in axes {
        out = out
            .iter()
            .flat_map(|base| {
                axis.values.iter().map(move |v| {
                    let mut r = *base;
                    r.set(axis.key, v).expect("values were checked");
                    r
                })
            })
            .collect();
    }
    out
}

/// The label of a variant: the ablated keys' values.
pub fn label(r: &Readings, axes: &[Axis]) -> String {
    axes.iter()
        .map(|a| format!("{}={}", a.key, r.get(a.key).unwrap_or("?")))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A file-name part for normalised readings: the keys off their default, or `default`.
pub fn slug(r: &Readings) -> String {
    let d = Readings::default();
    let parts: Vec<String> = KEYS
        .iter()
        .filter(|k| r.get(k) != d.get(k))
        .map(|k| format!("{}-{}", k.replace('_', ""), r.get(k).unwrap_or("?")))
        .collect();
    if parts.is_empty() {
        "default".into()
    } else {
        parts.join("_")
    }
}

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
struct SplitMix(u64);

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

/// noqueue / ratio at least this: the paper's "many times larger of color changes".
pub const MANY_TIMES: f64 = 3.0;
/// Ratio-model specialisation at most this share of the queue models': "All robots in the
/// ratio model forage red and green pucks equally".
pub const EQUALLY: f64 = 0.5;

/// One ratio-model variant measured against the paper's statements about the ratio model.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// The variant.
    pub label: String,
    /// "the fastest response to changes of environment": faster than both queue models at
    /// every change.
    pub fastest_response: bool,
    /// "the worst overshooting": beyond both queue models at every change.
    pub worst_overshoot: bool,
    /// "the worst ... errors to the desired ratio": a larger tracking error than both.
    pub worst_error: bool,
    /// "sets a few robots to foraging the minor color": at least one robot's worth there.
    pub minor_colour: bool,
    /// "forage red and green pucks equally": specialisation at most [`EQUALLY`] × the
    /// queue models' smaller one.
    pub forage_equally: bool,
    /// no-queue "many times larger": noqueue / ratio at least [`MANY_TIMES`] for both colours.
    pub noqueue_many_times: bool,
    /// Statements met.
    pub met: usize,
    /// Sum of the variant's ranks among the variants on the graded measures (response,
    /// overshoot, tracking error, specialisation, noqueue / ratio); lower is closer.
    pub rank_sum: usize,
}

/// Each ratio-model variant against the paper's statements; empty without ratio, history1,
/// history2 and noqueue runs. Ranks are among the variants given.
pub fn verdicts(results: &[VariantResult], robots: u32) -> Vec<Verdict> {
    struct Graded {
        response: f64,
        overshoot: f64,
        error: f64,
        special: f64,
        many: f64,
    }
    let mut rows = Vec::new();
    for v in results {
        let (Some(r), Some(h1), Some(h2)) = (
            stats(v, "ratio"),
            stats(v, "history1"),
            stats(v, "history2"),
        ) else {
            continue;
        };
        let Some(nq) = v.relative.iter().find(|x| x.model == "noqueue") else {
            continue;
        };
        let (Some(nq_r), Some(nq_g)) = (nq.to_red, nq.to_green) else {
            continue;
        };
        let ticks = |s: &ModelStats, i: usize| {
            s.responses[i]
                .ticks_to_90
                .map_or(f64::INFINITY, |t| t as f64)
        };
        let changes = r
            .responses
            .len()
            .min(h1.responses.len())
            .min(h2.responses.len());
        let fastest = (0..changes).all(|i| ticks(r, i) < ticks(h1, i).min(ticks(h2, i)));
        let over = |s: &ModelStats, i: usize| s.responses[i].overshoot;
        let worst_over = (0..changes).all(|i| over(r, i) > over(h1, i).max(over(h2, i)));
        let worst_error =
            r.tracking_error.mean > h1.tracking_error.mean.max(h2.tracking_error.mean);
        let minor = r
            .minor_colour_robot_share
            .is_some_and(|m| m.mean * robots as f64 >= 1.0);
        let equally =
            r.specialisation.mean <= EQUALLY * h1.specialisation.mean.min(h2.specialisation.mean);
        let many = nq_r.ratio >= MANY_TIMES && nq_g.ratio >= MANY_TIMES;
        let flags = [fastest, worst_over, worst_error, minor, equally, many];
        rows.push((
            Verdict {
                label: v.label.clone(),
                fastest_response: fastest,
                worst_overshoot: worst_over,
                worst_error,
                minor_colour: minor,
                forage_equally: equally,
                noqueue_many_times: many,
                met: flags.iter().filter(|f| **f).count(),
                rank_sum: 0,
            },
            Graded {
                response: (0..changes).map(|i| ticks(r, i)).sum(),
                overshoot: (0..changes).map(|i| over(r, i)).sum::<f64>(),
                error: r.tracking_error.mean,
                special: r.specialisation.mean,
                many: (nq_r.ratio + nq_g.ratio) / 2.0,
            },
        ));
    }
    // Rank 1 is the value closest to the statement: fastest, largest overshoot and error,
    // least specialised, most outswitched by no-queue. Ties share the better rank.
    let rank = |key: &dyn Fn(&Graded) -> f64, i: usize| {
        let me = key(&rows[i].1);
        1 + rows.iter().filter(|(_, g)| key(g) < me).count()
    };
    let keys: [&dyn Fn(&Graded) -> f64; 5] = [
        &|g| g.response,
        &|g| -g.overshoot,
        &|g| -g.error,
        &|g| g.special,
        &|g| -g.many,
    ];
    let sums: Vec<usize> = (0..rows.len())
        .map(|i| keys.iter().map(|k| rank(*k, i)).sum())
        .collect();
    rows.into_iter()
        .zip(sums)
        .map(|((mut v, _), s)| {
            v.rank_sum = s;
            v
        })
        .collect()
}

/// The variant the statements pick: the most statements met, then the lowest rank sum,
/// then the first given.
pub fn chosen(verdicts: &[Verdict]) -> Option<&Verdict> {
    verdicts
        .iter()
        .enumerate()
        .min_by_key(|(i, v)| (std::cmp::Reverse(v.met), v.rank_sum, *i))
        .map(|(_, v)| v)
}

/// The paper's task changes relative to the ratio model (red, green).
const PAPER: [(&str, &str); 2] = [
    ("history1", "65.2 % / 63.5 %"),
    ("history2", "22.3 % / 22.3 %"),
];

/// A share with its interval as a percentage: "–" for no sample, the mean alone below three
/// (as the tables' other figures), mean ± half-width from three on.
pub(crate) fn pct(m: &MeanCi) -> String {
    match m.n {
        0 => "–".into(),
        1 | 2 => format!("{:.1} %", m.mean * 100.0),
        _ => format!("{:.1} ± {:.1} %", m.mean * 100.0, m.ci95 * 100.0),
    }
}

fn rel(v: &VariantResult, model: &str) -> (String, String) {
    v.relative
        .iter()
        .find(|r| r.model == model)
        .map(|r| {
            let f = |x: &Option<RatioCi>| x.map(|c| c.to_string()).unwrap_or_else(|| "–".into());
            (f(&r.to_red), f(&r.to_green))
        })
        .unwrap_or(("–".into(), "–".into()))
}

fn stats<'a>(v: &'a VariantResult, model: &str) -> Option<&'a ModelStats> {
    v.models.iter().find(|m| m.model == model)
}

/// The rows of a per-model table: each model once per distinct run set (a model that reads
/// none of the ablated keys has one row, labelled "every variant").
fn rows<'a>(
    results: &'a [VariantResult],
    axes: &[Axis],
    models: &[&str],
) -> Vec<(String, &'a ModelStats)> {
    let mut seen = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    for v in results {
        for &name in models {
            let (Some(s), Some(model)) = (stats(v, name), Model::parse(name)) else {
                continue;
            };
            if !seen.insert((name, slug(&v.readings.normalized_for(model)))) {
                continue;
            }
            let reads = axes.iter().any(|a| Readings::matters(a.key, model));
            let label = if reads {
                v.label.clone()
            } else {
                "every variant".into()
            };
            out.push((label, s));
        }
    }
    out
}

/// The ablation as Markdown: the headline ratios, the ratio model against the paper's
/// statements, and every model's figures per variant.
pub fn markdown(results: &[VariantResult], axes: &[Axis], robots: u32, note: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "{note}\n");
    let _ = writeln!(
        md,
        "### Task changes relative to the ratio model (95 % bootstrap interval over seeds)\n\n\
         | variant | ratio: changes/run | history1 / ratio, red | green | history2 / ratio, red | green | noqueue / ratio, red | green |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|"
    );
    for v in results {
        let ratio = stats(v, "ratio")
            .map(|s| format!("{:.1}", s.changes_to_red.mean + s.changes_to_green.mean))
            .unwrap_or_else(|| "–".into());
        let (h1r, h1g) = rel(v, "history1");
        let (h2r, h2g) = rel(v, "history2");
        let (nqr, nqg) = rel(v, "noqueue");
        let _ = writeln!(
            md,
            "| {} | {ratio} | {h1r} | {h1g} | {h2r} | {h2g} | {nqr} | {nqg} |",
            v.label
        );
    }
    let paper: Vec<String> = PAPER.iter().map(|(m, p)| format!("{m} {p}")).collect();
    let _ = writeln!(
        md,
        "| paper | – | {} | | {} | | many times more | |",
        PAPER[0].1, PAPER[1].1
    );
    let span = |model: &str| {
        let xs: Vec<f64> = results
            .iter()
            .filter_map(|v| v.relative.iter().find(|r| r.model == model))
            .flat_map(|r| [r.to_red, r.to_green])
            .flatten()
            .map(|c| c.ratio)
            .collect();
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (!xs.is_empty()).then(|| format!("{:.0} % to {:.0} %", lo * 100.0, hi * 100.0))
    };
    let _ = writeln!(
        md,
        "\nThe readings span history1 / ratio {} and history2 / ratio {} (paper: {}).",
        span("history1").unwrap_or_else(|| "–".into()),
        span("history2").unwrap_or_else(|| "–".into()),
        paper.join(", ")
    );

    let _ = writeln!(
        md,
        "\n### The ratio model against what the paper says of it\n\n\
         \"the fastest response to changes of environment, but ... the worst overshooting and errors to the desired ratio\"; \
         \"even in an extreme case, the ratio model sets a few robots to foraging the minor color pucks\"; \
         \"All robots in the ratio model forage red and green pucks equally\"; no-queue \"shows many times larger of color changes\". \
         Response: ticks until the mean red-robot share over the runs covered 90 % of a schedule step; overshoot: how far it went past the new target. \
         Queue models (history1 / history2) beside it for comparison.\n"
    );
    let mut header = String::from("| variant | model |");
    let mut rule = String::from("|---|---|");
    if let Some(first) = results
        .first()
        .and_then(|v| stats(v, "ratio").or(v.models.first()))
    {
        for r in &first.responses {
            let _ = write!(
                header,
                " response at {} ({:.0}→{:.0} %) | overshoot |",
                r.at,
                r.from * 100.0,
                r.to * 100.0
            );
            rule.push_str("---:|---:|");
        }
        if let Some(p) = first.minor_colour_puck_share {
            let _ = write!(
                header,
                " robots on the minor colour ({:.0} % of pucks) |",
                p * 100.0
            );
            rule.push_str("---:|");
        }
    }
    header.push_str(" phase-mean error | tracking error | specialisation | noqueue / ratio |");
    rule.push_str("---:|---:|---:|---:|");
    let _ = writeln!(md, "{header}\n{rule}");
    for (label, s) in rows(results, axes, &["ratio", "history1", "history2"]) {
        let _ = write!(md, "| {label} | {} |", s.model);
        for r in &s.responses {
            let t = r
                .ticks_to_90
                .map(|t| t.to_string())
                .unwrap_or_else(|| "never".into());
            let _ = write!(md, " {t} | {:.1} % |", r.overshoot * 100.0);
        }
        if let Some(m) = &s.minor_colour_robot_share {
            let _ = write!(md, " {} |", pct(m));
        }
        let nq = match results
            .iter()
            .find(|v| label == v.label && s.model == "ratio")
        {
            Some(v) => {
                let (r, g) = rel(v, "noqueue");
                format!("{r} / {g}")
            }
            None => "–".into(),
        };
        let _ = writeln!(
            md,
            " {} | {} | {:.2} ± {:.2} | {nq} |",
            pct(&s.red_share_error),
            pct(&s.tracking_error),
            s.specialisation.mean,
            s.specialisation.ci95
        );
    }

    let verdicts = verdicts(results, robots);
    // The statements are about the ratio model's behaviour: only keys that change it (the
    // ratio model reports its thresholds but does not use them) make a choice to pick.
    let about_ratio = axes
        .iter()
        .any(|a| a.key != "thresholds" && Readings::matters(a.key, Model::Ratio));
    if verdicts.len() > 1 && about_ratio {
        let yes = |b: bool| if b { "yes" } else { "no" };
        let _ = writeln!(
            md,
            "\n### Which reading the statements pick\n\n\
             A statement is met when: the response is faster than both queue models' at every change; the overshoot larger at every change; \
             the tracking error larger; at least one robot's worth on the minor colour; the specialisation at most {EQUALLY} × the queue models'; \
             noqueue / ratio at least {MANY_TIMES} for both colours. Rank sum: the variant's ranks among these variants on response, overshoot, \
             tracking error, specialisation and noqueue / ratio (1 = closest to the statement). The pick: most statements met, then the lowest rank sum.\n\n\
             | variant | fastest response | worst overshoot | worst error | minor colour | forage equally | noqueue many times | met | rank sum |\n\
             |---|---|---|---|---|---|---|---:|---:|"
        );
        for v in &verdicts {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                v.label,
                yes(v.fastest_response),
                yes(v.worst_overshoot),
                yes(v.worst_error),
                yes(v.minor_colour),
                yes(v.forage_equally),
                yes(v.noqueue_many_times),
                v.met,
                v.rank_sum
            );
        }
        if let Some(c) = chosen(&verdicts) {
            let _ = writeln!(md, "\nPicked by the statements: **{}**.", c.label);
        }
    }

    let _ = writeln!(
        md,
        "\n### Every model per variant\n\n\
         | variant | model | runs | changes to red | changes to green | foraged red | foraged green | phase errors | red among foraged, phase 1 |\n\
         |---|---|---:|---:|---:|---:|---:|---|---:|"
    );
    let all: Vec<&str> = Model::ALL.iter().map(|m| m.name()).collect();
    {
        for (label, s) in rows(results, axes, &all) {
            let errors: Vec<String> = s.red_share_error_per_phase.iter().map(pct).collect();
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.1} | {:.1} | {:.0} | {:.0} | {} | {} |",
                label,
                s.model,
                s.runs,
                s.changes_to_red,
                s.changes_to_green,
                s.foraged_red,
                s.foraged_green,
                errors.join(" / "),
                pct(&s.first_phase_red_foraged_share)
            );
        }
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_with_dashes_and_name_what_is_wrong() {
        let a = parse_axis("ratio-own=queue,once,none").unwrap();
        assert_eq!(a.key, "ratio_own");
        assert_eq!(a.values, ["queue", "once", "none"]);
        assert!(parse_axis("ratio-own").unwrap_err().contains("KEY=V1,V2"));
        assert!(parse_axis("colour=red")
            .unwrap_err()
            .contains("not a reading"));
        let e = parse_axis("ratio_rule=step,fuzzy").unwrap_err();
        assert!(e.contains("ratio_rule") && e.contains("fuzzy"), "{e}");
        assert!(parse_axis("shot_push=").unwrap_err().contains("no value"));
    }

    #[test]
    fn variants_are_the_cross_product() {
        let axes = [
            parse_axis("ratio_own=queue,once,none").unwrap(),
            parse_axis("ratio_rule=probabilistic,step").unwrap(),
        ];
        let v = variants(&axes);
        assert_eq!(v.len(), 6);
        assert_eq!(
            label(&v[0], &axes),
            "ratio_own=queue, ratio_rule=probabilistic"
        );
        assert_eq!(label(&v[5], &axes), "ratio_own=none, ratio_rule=step");
        assert_eq!(
            v[5].shot_push,
            Readings::default().shot_push,
            "other keys stay"
        );
        assert_eq!(slug(&Readings::default()), "default");
        assert_eq!(slug(&v[0]), "ratioown-queue_ratiorule-probabilistic");
        assert_eq!(slug(&v[5]), "default", "none and step are the defaults");
    }

    #[test]
    fn the_bootstrap_ratio_is_the_ratio_of_means_and_brackets_it() {
        let num: BTreeMap<u64, f64> = [(1, 10.0), (2, 12.0), (3, 8.0), (4, 10.0)].into();
        let den: BTreeMap<u64, f64> = [(1, 20.0), (2, 20.0), (3, 20.0), (4, 20.0), (9, 5.0)].into();
        let r = ratio_ci(&num, &den).unwrap();
        assert_eq!(r.seeds, 4, "only the common seeds");
        assert!((r.ratio - 0.5).abs() < 1e-12);
        assert!(
            r.lo <= 0.5 && r.hi >= 0.5 && r.lo >= 0.4 && r.hi <= 0.6,
            "{r:?}"
        );
        assert_eq!(ratio_ci(&num, &den), Some(r), "the resampling is fixed");
        // Identical pairs: no spread.
        let same: BTreeMap<u64, f64> = [(1, 3.0), (2, 3.0)].into();
        let r = ratio_ci(&same, &same).unwrap();
        assert_eq!((r.ratio, r.lo, r.hi), (1.0, 1.0, 1.0));
        assert_eq!(ratio_ci(&same, &BTreeMap::new()), None);
    }

    /// A model's statistics with the measures the verdict reads.
    fn stat(model: &str, ticks: u64, overshoot: f64, error: f64, special: f64) -> ModelStats {
        let one = |x: f64| MeanCi {
            mean: x,
            ci95: 0.0,
            n: 1,
        };
        ModelStats {
            model: model.into(),
            runs: 1,
            changes_to_red: one(10.0),
            changes_to_green: one(10.0),
            foraged_red: one(1.0),
            foraged_green: one(1.0),
            red_share_error_per_phase: vec![],
            red_share_error: one(error),
            tracking_error: one(error),
            first_phase_red_foraged_share: one(0.2),
            minor_colour_robot_share: Some(one(0.25)),
            minor_colour_puck_share: Some(0.2),
            specialisation: one(special),
            responses: vec![Response {
                at: 1000,
                from: 0.3,
                to: 0.8,
                ticks_to_90: Some(ticks),
                overshoot,
            }],
        }
    }

    fn variant(label: &str, ratio: ModelStats, noqueue_times: f64) -> VariantResult {
        let ci = |r: f64| {
            Some(RatioCi {
                ratio: r,
                lo: r,
                hi: r,
                seeds: 1,
            })
        };
        VariantResult {
            label: label.into(),
            readings: Readings::default(),
            models: vec![
                ratio,
                stat("history1", 130, 0.03, 0.10, 0.55),
                stat("history2", 340, 0.01, 0.13, 0.61),
            ],
            relative: vec![Relative {
                model: "noqueue".into(),
                to_red: ci(noqueue_times),
                to_green: ci(noqueue_times),
            }],
        }
    }

    #[test]
    fn the_statements_pick_the_variant_that_meets_most_then_ranks_best() {
        let results = [
            // Slow: not the fastest response; otherwise like the others.
            variant("slow", stat("ratio", 200, 0.10, 0.09, 0.2), 5.0),
            // Meets the statements the others meet, and no-queue switches 8 times as often.
            variant("good", stat("ratio", 60, 0.12, 0.09, 0.2), 8.0),
            // Meets as many, ranks lower (less overshoot, no-queue only 4 times).
            variant("fine", stat("ratio", 70, 0.11, 0.09, 0.2), 4.0),
            // Specialised: fails "forage equally", and no-queue only twice.
            variant("special", stat("ratio", 50, 0.20, 0.09, 0.5), 2.0),
        ];
        let v = verdicts(&results, 20);
        assert_eq!(v.len(), 4);
        assert!(!v[0].fastest_response && v[1].fastest_response);
        assert!(v[1].worst_overshoot && v[1].minor_colour && v[1].forage_equally);
        assert!(!v[1].worst_error, "0.09 is below the queue models' errors");
        assert!(!v[3].forage_equally && !v[3].noqueue_many_times);
        assert_eq!(v[1].met, 5);
        assert_eq!(v[2].met, 5);
        assert!(v[1].rank_sum < v[2].rank_sum);
        assert_eq!(chosen(&v).map(|c| c.label.as_str()), Some("good"));
    }

    #[test]
    fn responses_by_hand() {
        // 0.3 until tick 10, then 0.8: the curve reaches 0.75 (90 % of the step) at tick 13
        // and peaks at 0.9; then 0.5 from tick 20, reached at once, dipping to 0.45.
        let mut curve = vec![0.3; 10];
        curve.extend([0.4, 0.5, 0.6, 0.76, 0.9, 0.85, 0.8, 0.8, 0.8, 0.8]);
        curve.extend([0.5, 0.45, 0.5, 0.5]);
        let r = responses(&curve, &[(0, 0.3), (10, 0.8), (20, 0.5)]);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].ticks_to_90, Some(3));
        assert!((r[0].overshoot - 0.1).abs() < 1e-12);
        assert_eq!(r[1].ticks_to_90, Some(0));
        assert!((r[1].overshoot - 0.05).abs() < 1e-12);
        // A step never covered.
        let flat = vec![0.3; 30];
        let r = responses(&flat, &[(0, 0.3), (10, 0.8)]);
        assert_eq!(r[0].ticks_to_90, None);
        assert_eq!(r[0].overshoot, 0.0);
    }
}
