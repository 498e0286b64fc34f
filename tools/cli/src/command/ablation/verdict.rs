//! Each ratio-model variant against what the paper says of the ratio model, and the pick.

use super::*;
use serde::Serialize;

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
