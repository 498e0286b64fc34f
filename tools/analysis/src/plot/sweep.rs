//! Fig. 6: the red-share sweep.

use super::*;
use crate::run::RunAnalysis;
use crate::{AnalyzeError, Band, MeanCi};
use std::path::{Path, PathBuf};
use swarmlab_protocol::Model;

/// One point of Fig. 6's table: a model's runs at one fixed red share.
#[derive(Debug, Clone)]
pub struct SweepPoint {
    /// The model.
    pub model: String,
    /// The red share of pucks.
    pub red_share: f64,
    /// Robot-ticks wandering.
    pub wandering: MeanCi,
    /// Colour changes.
    pub changes: MeanCi,
}

/// Fig. 6 from the sweep's runs: per model and first-phase red share, the wandering count
/// and the colour changes, with bands (min–max below 3 runs), titled with the runs' steps.
pub fn sweep_figure_runs(runs: &[RunAnalysis], dir: &Path) -> Result<Vec<PathBuf>, AnalyzeError> {
    let mut series = Vec::new();
    for (m, rs) in groups(runs) {
        let mut shares: Vec<f64> = rs
            .iter()
            .map(|r| r.config.schedule.phases()[0].red_share)
            .collect();
        shares.sort_by(f64::total_cmp);
        shares.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for s in shares {
            let at: Vec<&&RunAnalysis> = rs
                .iter()
                .filter(|r| (r.config.schedule.phases()[0].red_share - s).abs() < 1e-9)
                .collect();
            let w: Vec<f64> = at
                .iter()
                .map(|r| r.recording.wandering_robot_ticks as f64)
                .collect();
            let ch: Vec<f64> = at.iter().map(|r| r.total_changes() as f64).collect();
            let (w, ch) = (Band::of(&w, COUNT), Band::of(&ch, COUNT));
            series.push((m, s, (w.mean, w.low, w.high), (ch.mean, ch.low, ch.high)));
        }
    }
    let notes = band_note(runs);
    sweep_render(&series, runs.first().map(|_| steps_text(runs)), notes, dir)
}

type SweepSeries = (Model, f64, (f64, f64, f64), (f64, f64, f64));

pub(crate) fn sweep_render(
    series: &[SweepSeries],
    steps: Option<String>,
    notes: Vec<String>,
    dir: &Path,
) -> Result<Vec<PathBuf>, AnalyzeError> {
    let mut wander = Vec::new();
    let mut changes = Vec::new();
    for &m in Model::ALL {
        let pts: Vec<&SweepSeries> = series.iter().filter(|p| p.0 == m).collect();
        if pts.is_empty() {
            continue;
        }
        let c = |f: &dyn Fn(&SweepSeries) -> (f64, f64, f64)| Curve {
            label: m.name().into(),
            color: model_color(m),
            style: model_style(m),
            points: pts
                .iter()
                .map(|p| {
                    let (v, lo, hi) = f(p);
                    (p.1 * 100.0, v, lo, hi)
                })
                .collect(),
        };
        wander.push(c(&|p| p.2));
        changes.push(c(&|p| p.3));
    }
    let over = steps.map(|s| format!(" over {s}")).unwrap_or_default();
    let panel = |title: String, y: &str, curves: Vec<Curve>| Panel {
        title,
        x_label: "red pucks (%)".into(),
        y_label: y.into(),
        curves,
        y_integer: true,
        y_limits: Some(COUNT),
        notes: notes.clone(),
        ..Panel::default()
    };
    let fig = Figure {
        name: "fig6-red-share-sweep".into(),
        panels: vec![
            panel(
                format!("Fig. 6: wandering (robot-ticks){over}"),
                "robot-ticks",
                wander,
            ),
            panel(format!("Fig. 6: colour changes{over}"), "changes", changes),
        ],
        cols: 1,
        panel_size: (1000, 340),
    };
    render(dir, &fig)
}

/// The switching-cost figure: per model, pucks foraged per unit of energy against the cost
/// of a colour change, the mean over seeds with a band, titled with the runs' steps.
pub fn switch_cost_figure(
    runs: &[RunAnalysis],
    costs: &[f64],
    dir: &Path,
) -> Result<Vec<PathBuf>, AnalyzeError> {
    let points = crate::switch_cost::switch_cost_points(runs, costs);
    let mut curves = Vec::new();
    for &m in Model::ALL {
        let pts: Vec<_> = points.iter().filter(|p| p.model == m).collect();
        if pts.is_empty() {
            continue;
        }
        curves.push(Curve {
            label: m.name().into(),
            color: model_color(m),
            style: model_style(m),
            points: pts
                .iter()
                .map(|p| {
                    let b = Band::of(&p.runs, COUNT);
                    (p.e_switch, b.mean, b.low, b.high)
                })
                .collect(),
        });
    }
    let over = if runs.is_empty() {
        String::new()
    } else {
        format!(" over {}", steps_text(runs))
    };
    let fig = Figure {
        name: "switch-cost-sweep".into(),
        panels: vec![Panel {
            title: format!("Pucks foraged per unit of energy against the switching cost{over}"),
            x_label: "e_switch (energy per colour change, in metres of travel)".into(),
            y_label: "pucks per unit of energy".into(),
            curves,
            y_limits: Some(COUNT),
            notes: band_note(runs),
            ..Panel::default()
        }],
        cols: 1,
        panel_size: (1000, 420),
    };
    render(dir, &fig)
}
