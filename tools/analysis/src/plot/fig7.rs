//! Fig. 7 of the paper (the red share of foraged pucks over the first schedule phase) and
//! `fig7-theory` (that share per model and per run beside what the encounter model and the
//! paper's theory predict).

use super::*;
use crate::encounter::{paper_theory, PhaseEncounters};
use crate::run::RunAnalysis;
use crate::{Band, BandKind};
use swarmlab_protocol::Model;

/// Pucks every run must have foraged before Fig. 7 draws the share (before that, one or two
/// pucks make it 0 or 1).
pub const SHARE_FROM_PUCKS: u32 = 10;

/// Fig. 7: the paper's three panels over the first schedule phase.
pub(crate) fn fig7(runs: &[RunAnalysis], notes: &[String]) -> Figure {
    let c = &runs[0].config;
    let end = phase1_end(c).min(last_tick(runs));
    let p = c.schedule.phases()[0].red_share;
    let theory = paper_theory(p);
    let upto = end as usize + 1;
    let phase = format!("first phase, ticks 0–{end}, {:.0} % red pucks", p * 100.0);
    let counts = |title: String, colour: usize| Panel {
        title,
        x_label: "tick".into(),
        y_label: "pucks (cumulative)".into(),
        curves: per_tick(runs, upto, COUNT, move |r, k| {
            r.series.foraged[k][colour] as f64
        }),
        x_integer: true,
        y_integer: true,
        y_limits: Some(COUNT),
        notes: notes.to_vec(),
        ..Panel::default()
    };
    let mut share = Panel {
        title: format!("Fig. 7: share of red among pucks foraged so far ({phase})"),
        x_label: "tick".into(),
        y_label: "red share of foraged".into(),
        curves: per_tick(runs, upto, SHARE, |r, k| {
            let f = r.series.foraged[k];
            let t = f[0] + f[1];
            if t < SHARE_FROM_PUCKS {
                f64::NAN
            } else {
                f[0] as f64 / t as f64
            }
        }),
        x_integer: true,
        y_limits: Some(SHARE),
        notes: notes
            .iter()
            .cloned()
            .chain([format!("drawn once every run foraged {SHARE_FROM_PUCKS}")])
            .collect(),
        ..Panel::default()
    };
    share.references.push(Reference {
        label: format!("p²/(p²+q²) = {:.1} %", theory * 100.0),
        color: BLACK,
        style: LineStyle::Solid,
        points: vec![(0.0, theory), (end as f64, theory)],
    });
    let predicted: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.encounters.first_phase())
        .map(|e| e.encounter)
        .filter(|x| x.is_finite())
        .collect();
    if !predicted.is_empty() {
        let m = predicted.iter().sum::<f64>() / predicted.len() as f64;
        share.references.push(Reference {
            label: format!("encounter model = {:.1} %", m * 100.0),
            color: GREY,
            style: LineStyle::Dashed,
            points: vec![(0.0, m), (end as f64, m)],
        });
    }
    Figure {
        name: "fig7-red-foraged-share".into(),
        panels: vec![
            counts(format!("Fig. 7: red pucks foraged ({phase})"), 0),
            counts(format!("Fig. 7: green pucks foraged ({phase})"), 1),
            share,
        ],
        cols: 1,
        panel_size: (1000, 320),
    }
}

/// `fig7-theory`: per model, the measured red share of pucks foraged in the first phase
/// beside what the encounter rates predict (and ρp / (ρp + (1 − ρ)q)), against the paper's
/// p²/(p²+q²); and, for every run and reached phase, measured against predicted.
pub(crate) fn fig7_theory(runs: &[RunAnalysis]) -> Figure {
    let gs = groups(runs);
    Figure {
        name: "fig7-theory".into(),
        panels: vec![first_phase_panel(runs, &gs), every_phase_panel(&gs)],
        cols: 2,
        panel_size: (760, 480),
    }
}

/// The first phase's red share of foraged pucks per model, with its spread over runs: the
/// measured points, the encounter model's and the density model's, each at the model's
/// place with an offset.
pub(crate) struct FirstPhasePoints {
    /// Measured, left of the model's place.
    pub(crate) measured: Vec<(f64, f64, f64, f64)>,
    /// The encounter model's prediction, at the model's place.
    pub(crate) encounter: Vec<(f64, f64, f64, f64)>,
    /// The density model's prediction, right of the model's place.
    pub(crate) linear: Vec<(f64, f64, f64, f64)>,
    /// What each model's measured band is.
    pub(crate) kinds: Vec<BandKind>,
}

impl FirstPhasePoints {
    /// The points of the model groups `gs`, in their order.
    pub(crate) fn of(gs: &[(Model, Vec<&RunAnalysis>)]) -> Self {
        let mut points = FirstPhasePoints {
            measured: Vec::new(),
            encounter: Vec::new(),
            linear: Vec::new(),
            kinds: Vec::new(),
        };
        for (i, (_, rs)) in gs.iter().enumerate() {
            let ps: Vec<_> = rs
                .iter()
                .filter_map(|r| r.encounters.first_phase())
                .collect();
            let b = |f: &dyn Fn(&PhaseEncounters) -> f64| {
                let xs: Vec<f64> = ps.iter().map(|p| f(p)).collect();
                Band::of(&xs, SHARE)
            };
            let m = b(&|p| p.foraged_red_share.unwrap_or(f64::NAN));
            let x = i as f64;
            points.kinds.push(m.kind);
            points.measured.push((x - 0.18, m.mean, m.low, m.high));
            let e = b(&|p| p.encounter);
            points.encounter.push((x, e.mean, e.low, e.high));
            let l = b(&|p| p.linear);
            points.linear.push((x + 0.18, l.mean, l.low, l.high));
        }
        points
    }
}

/// The legend notes of the first-phase panel: what its bars are (by the bands `kinds`) and
/// what the symbols of its models mean.
pub(crate) fn first_phase_notes(kinds: &[BandKind]) -> Vec<String> {
    let mut notes = vec!["bars: spread over runs".to_string()];
    if kinds.contains(&BandKind::Ci95) {
        notes.push("95 % CI (t), n ≥ 3 runs".into());
    }
    if kinds.contains(&BandKind::MinMax) {
        notes.push("min–max, 2 runs".into());
    }
    notes.push("R: measured share of red robots".into());
    notes.push("e_c: share of camera shots that".into());
    notes.push("  see ≥ 1 puck of colour c".into());
    notes.push("p, q: shares of red, green pucks".into());
    notes
}

/// The left panel of `fig7-theory`: per model group of `gs`, the first phase's measured red
/// share of foraged pucks beside the encounter and density models, against p²/(p²+q²).
pub(crate) fn first_phase_panel(runs: &[RunAnalysis], gs: &[(Model, Vec<&RunAnalysis>)]) -> Panel {
    let p = runs[0].config.schedule.phases()[0].red_share;
    let theory = paper_theory(p);
    let points = FirstPhasePoints::of(gs);
    Panel {
        title: format!(
            "Red share of pucks foraged in the first phase ({:.0} % red pucks)",
            p * 100.0
        ),
        x_label: "model".into(),
        y_label: "red share of foraged".into(),
        x_names: gs.iter().map(|(m, _)| m.to_string()).collect(),
        y_limits: Some(SHARE),
        markers: vec![
            Markers {
                label: "measured".into(),
                color: BLACK,
                marker: Marker::Circle,
                points: points.measured,
            },
            Markers {
                label: "encounter: R·e_r/(R·e_r+(1−R)·e_g)".into(),
                color: ORANGE,
                marker: Marker::Diamond,
                points: points.encounter,
            },
            Markers {
                label: "density: R·p/(R·p+(1−R)·q)".into(),
                color: SKY,
                marker: Marker::Square,
                points: points.linear,
            },
        ],
        references: vec![Reference {
            label: format!("p²/(p²+q²) = {:.1} %", theory * 100.0),
            color: BLACK,
            style: LineStyle::Dashed,
            points: vec![(-0.5, theory), (gs.len() as f64 - 0.5, theory)],
        }],
        notes: first_phase_notes(&points.kinds),
        ..Panel::default()
    }
}

/// The right panel of `fig7-theory`: every run and reached phase of the model groups `gs`,
/// measured against the encounter model (per model) and the paper's theory (all runs).
pub(crate) fn every_phase_panel(gs: &[(Model, Vec<&RunAnalysis>)]) -> Panel {
    let mut markers = Vec::new();
    let mut paper = Vec::new();
    for (m, rs) in gs {
        let pts: Vec<(f64, f64, f64, f64)> = rs
            .iter()
            .flat_map(|r| r.encounters.phases.iter())
            .filter_map(|p| {
                let s = p.foraged_red_share?;
                paper.push((p.paper, s, s, s));
                Some((p.encounter, s, s, s))
            })
            .collect();
        markers.push(Markers {
            label: format!("{m}: encounter model"),
            color: model_color(*m),
            marker: model_marker(*m),
            points: pts,
        });
    }
    markers.push(Markers {
        label: "all: p²/(p²+q²)".into(),
        color: GREY,
        marker: Marker::Cross,
        points: paper,
    });
    Panel {
        title: "Every run and schedule phase: measured against predicted".into(),
        x_label: "predicted red share of foraged".into(),
        y_label: "measured red share of foraged".into(),
        y_limits: Some(SHARE),
        markers,
        references: vec![Reference {
            label: "measured = predicted".into(),
            color: BLACK,
            style: LineStyle::Dotted,
            points: vec![(0.0, 0.0), (1.0, 1.0)],
        }],
        notes: vec!["one point per run and phase".into()],
        ..Panel::default()
    }
}
