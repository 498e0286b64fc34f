//! The paper's figures (2, 3, 4, 5, 7 and the theory of 7) from analysed runs: runs grouped
//! by model into mean curves with clipped bands, titles from the scenario.

use super::*;
use super::{GREEN, RED};
use crate::encounter::paper_theory;
use crate::run::RunAnalysis;
use crate::{AnalyzeError, Band, BandKind};
use std::path::{Path, PathBuf};
use swarmlab_protocol::{Config, Model};

/// Runs grouped by model, in `Model::ALL` order.
pub(crate) fn groups(runs: &[RunAnalysis]) -> Vec<(Model, Vec<&RunAnalysis>)> {
    Model::ALL
        .iter()
        .map(|m| {
            (
                *m,
                runs.iter()
                    .filter(|r| r.config.model == *m)
                    .collect::<Vec<_>>(),
            )
        })
        .filter(|(_, rs)| !rs.is_empty())
        .collect()
}

/// The legend note that says what the bands of `runs`-run groups are.
pub(crate) fn band_note(runs: &[RunAnalysis]) -> Vec<String> {
    let sizes: Vec<usize> = groups(runs).iter().map(|(_, rs)| rs.len()).collect();
    let (small, large) = (sizes.contains(&2), sizes.iter().any(|&n| n >= 3));
    let mut notes = vec!["lines: mean over runs".to_string()];
    if large {
        notes.push("bands: 95 % CI (t), n ≥ 3 runs".into());
    }
    if small {
        notes.push("bands: min–max, 2 runs".into());
    }
    if !small && !large {
        notes = vec!["one run per model: no band".into()];
    }
    notes
}

/// A per-tick series averaged over runs: `value(run, index)` (NaN: no value) with its band
/// clipped to `limits`, at most about 300 points, over indices `< upto`.
pub(crate) fn curve(
    model: Model,
    runs: &[&RunAnalysis],
    upto: usize,
    limits: (f64, f64),
    value: impl Fn(&RunAnalysis, usize) -> f64,
) -> Curve {
    let len = runs
        .iter()
        .map(|r| r.series.red_share.len())
        .min()
        .unwrap_or(0)
        .min(upto);
    let step = (len / 300).max(1);
    let first = runs.first().map(|r| r.series.first_tick).unwrap_or(0) as f64;
    let mut points = Vec::with_capacity(len / step + 2);
    let mut k = 0;
    while k < len {
        let xs: Vec<f64> = runs.iter().map(|r| value(r, k)).collect();
        let b = if xs.iter().all(|x| x.is_finite()) {
            Band::of(&xs, limits)
        } else {
            Band::of(&[], limits)
        };
        points.push((first + k as f64, b.mean, b.low, b.high));
        if k + 1 < len && k + step >= len {
            k = len - 1;
        } else {
            k += step;
        }
    }
    let n = runs.len();
    Curve {
        label: if n > 1 {
            format!("{model} (n = {n})")
        } else {
            model.name().to_string()
        },
        color: model_color(model),
        style: model_style(model),
        points,
    }
}

pub(crate) fn per_tick(
    runs: &[RunAnalysis],
    upto: usize,
    limits: (f64, f64),
    value: impl Fn(&RunAnalysis, usize) -> f64 + Copy,
) -> Vec<Curve> {
    groups(runs)
        .into_iter()
        .map(|(m, rs)| curve(m, &rs, upto, limits, value))
        .collect()
}

pub(crate) const COUNT: (f64, f64) = (0.0, f64::INFINITY);
pub(crate) const SHARE: (f64, f64) = (0.0, 1.0);

/// The last tick the longest of `runs` reached.
pub(crate) fn last_tick(runs: &[RunAnalysis]) -> u64 {
    runs.iter()
        .map(|r| r.recording.last_tick.0)
        .max()
        .unwrap_or(0)
}

/// "3000 steps" from the runs, "2500 of 3000 steps" when they stopped short.
pub(crate) fn steps_text(runs: &[RunAnalysis]) -> String {
    let c = &runs[0].config;
    let last = last_tick(runs);
    if last >= c.steps {
        format!("{} steps", c.steps)
    } else {
        format!("{last} of {} steps", c.steps)
    }
}

/// The schedule as the runs reached it: "30 % red to tick 1000, 80 % to 2000, 50 % to 3000".
pub fn schedule_text(c: &Config, last: u64) -> String {
    let phases = c.schedule.phases();
    let mut parts = Vec::new();
    for (i, p) in phases.iter().enumerate() {
        if p.start >= last && i > 0 {
            break;
        }
        let end = phases.get(i + 1).map_or(c.steps, |n| n.start).min(last);
        let share = format!("{:.0} %", p.red_share * 100.0);
        parts.push(if i == 0 {
            format!("{share} red to tick {end}")
        } else {
            format!("{share} to {end}")
        });
    }
    parts.join(", ")
}

/// The schedule, one legend note line per phase the runs reached.
pub(crate) fn schedule_notes(c: &Config, last: u64) -> Vec<String> {
    let phases = c.schedule.phases();
    let mut notes = vec!["red pucks:".to_string()];
    for (i, p) in phases.iter().enumerate() {
        if p.start >= last && i > 0 {
            break;
        }
        let end = phases.get(i + 1).map_or(c.steps, |n| n.start).min(last);
        notes.push(format!(
            "  {:.0} %, ticks {}–{end}",
            p.red_share * 100.0,
            p.start
        ));
    }
    notes
}

/// The schedule's red share as a step line over the ticks the runs reached (a phase never
/// reached is not drawn).
pub(crate) fn schedule_line(c: &Config, last: u64) -> Vec<(f64, f64)> {
    let phases = c.schedule.phases();
    let mut pts = Vec::new();
    for (i, p) in phases.iter().enumerate() {
        if p.start >= last && i > 0 {
            break;
        }
        let end = phases.get(i + 1).map_or(c.steps, |n| n.start).min(last);
        pts.push((p.start as f64, p.red_share));
        pts.push((end as f64, p.red_share));
    }
    pts
}

/// The end of the first schedule phase (or of the run).
pub(crate) fn phase1_end(c: &Config) -> u64 {
    c.schedule
        .phases()
        .get(1)
        .map(|p| p.start)
        .unwrap_or(c.steps)
}

/// Figures 1, 2, 3, 4, 5 and 7 of the paper from these runs, and `fig7-theory` (the red
/// share of foraged pucks against the encounter model); returns the files written.
pub fn paper_figures(runs: &[RunAnalysis], dir: &Path) -> Result<Vec<PathBuf>, AnalyzeError> {
    if runs.is_empty() {
        return Ok(Vec::new());
    }
    let all = usize::MAX;
    let c = &runs[0].config;
    let last = last_tick(runs);
    let steps = steps_text(runs);
    let notes = band_note(runs);
    let sched = schedule_text(c, last);
    let with_schedule: Vec<String> = notes
        .iter()
        .cloned()
        .chain(schedule_notes(c, last))
        .collect();
    let panel = |title: String, y: &str, curves: Vec<Curve>, integer: bool| Panel {
        title,
        x_label: "tick".into(),
        y_label: y.into(),
        curves,
        x_integer: true,
        y_integer: integer,
        y_limits: Some(if integer { COUNT } else { SHARE }),
        notes: if integer {
            with_schedule.clone()
        } else {
            notes.clone()
        },
        ..Panel::default()
    };
    let mut written = Vec::new();
    written.extend(arena_figure(&runs[0], dir)?);
    let mut figures = vec![
        Figure {
            name: "fig2-foraged".into(),
            panels: vec![
                panel(
                    format!("Fig. 2: red pucks foraged over {steps}"),
                    "pucks (cumulative)",
                    per_tick(runs, all, COUNT, |r, k| r.series.foraged[k][0] as f64),
                    true,
                ),
                panel(
                    format!("Fig. 2: green pucks foraged over {steps}"),
                    "pucks (cumulative)",
                    per_tick(runs, all, COUNT, |r, k| r.series.foraged[k][1] as f64),
                    true,
                ),
            ],
            cols: 1,
            panel_size: (1000, 340),
        },
        Figure {
            name: "fig3-task-changes".into(),
            panels: vec![
                panel(
                    format!("Fig. 3: colour changes to red over {steps}"),
                    "changes (cumulative)",
                    per_tick(runs, all, COUNT, |r, k| r.series.changes[k][0] as f64),
                    true,
                ),
                panel(
                    format!("Fig. 3: colour changes to green over {steps}"),
                    "changes (cumulative)",
                    per_tick(runs, all, COUNT, |r, k| r.series.changes[k][1] as f64),
                    true,
                ),
            ],
            cols: 1,
            panel_size: (1000, 340),
        },
    ];
    // Fig. 5: red-robot share against the puck schedule.
    let mut fig5 = panel(
        format!("Fig. 5: share of red robots ({sched})"),
        "share of robots",
        per_tick(runs, all, SHARE, |r, k| r.series.red_share[k]),
        false,
    );
    fig5.references.push(Reference {
        label: "red share of pucks".into(),
        color: BLACK,
        style: LineStyle::Solid,
        points: schedule_line(c, last),
    });
    figures.push(Figure {
        name: "fig5-red-robot-share".into(),
        panels: vec![fig5],
        cols: 1,
        panel_size: (1000, 380),
    });
    figures.push(fig7(runs, &notes));
    figures.push(fig7_theory(runs));
    // Fig. 4: per robot, for the first run of each model.
    let mut fig4 = Vec::new();
    for (m, rs) in groups(runs) {
        let r = rs[0];
        let bars =
            |label: &str,
             color: RGBColor,
             f: &dyn Fn(&swarmlab_protocol::summary::RobotSummary) -> u32| {
                (
                    label.to_string(),
                    color,
                    r.robots
                        .iter()
                        .map(|x| (x.id as f64, f(x) as f64))
                        .collect::<Vec<_>>(),
                )
            };
        let bar_panel = |title: String, y: &str, bars: Vec<Bars>| Panel {
            title,
            x_label: "robot".into(),
            y_label: y.into(),
            bars,
            x_integer: true,
            y_integer: true,
            y_limits: Some(COUNT),
            ..Panel::default()
        };
        fig4.push(bar_panel(
            format!("Fig. 4: {m}, seed {}: foraged per robot", r.config.seed),
            "pucks",
            vec![
                bars("red", RED, &|x| x.foraged_red),
                bars("green", GREEN, &|x| x.foraged_green),
            ],
        ));
        fig4.push(bar_panel(
            format!(
                "Fig. 4: {m}, seed {}: colour changes per robot",
                r.config.seed
            ),
            "changes",
            vec![
                bars("to red", RED, &|x| x.changes_to_red),
                bars("to green", GREEN, &|x| x.changes_to_green),
            ],
        ));
    }
    figures.push(Figure {
        name: "fig4-per-robot".into(),
        panels: fig4,
        cols: 2,
        panel_size: (760, 300),
    });
    for f in &figures {
        written.extend(render(dir, f)?);
    }
    Ok(written)
}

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
    let c = &runs[0].config;
    let p = c.schedule.phases()[0].red_share;
    let theory = paper_theory(p);
    let gs = groups(runs);
    let names: Vec<String> = gs.iter().map(|(m, _)| m.to_string()).collect();
    let mut measured = Vec::new();
    let mut encounter = Vec::new();
    let mut linear = Vec::new();
    let mut kinds = Vec::new();
    for (i, (_, rs)) in gs.iter().enumerate() {
        let ps: Vec<_> = rs
            .iter()
            .filter_map(|r| r.encounters.first_phase())
            .collect();
        let b = |f: &dyn Fn(&crate::encounter::PhaseEncounters) -> f64| {
            let xs: Vec<f64> = ps.iter().map(|p| f(p)).collect();
            Band::of(&xs, SHARE)
        };
        let m = b(&|p| p.foraged_red_share.unwrap_or(f64::NAN));
        let x = i as f64;
        kinds.push(m.kind);
        measured.push((x - 0.18, m.mean, m.low, m.high));
        let e = b(&|p| p.encounter);
        encounter.push((x, e.mean, e.low, e.high));
        let l = b(&|p| p.linear);
        linear.push((x + 0.18, l.mean, l.low, l.high));
    }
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
    let first = Panel {
        title: format!(
            "Red share of pucks foraged in the first phase ({:.0} % red pucks)",
            p * 100.0
        ),
        x_label: "model".into(),
        y_label: "red share of foraged".into(),
        x_names: names,
        y_limits: Some(SHARE),
        markers: vec![
            Markers {
                label: "measured".into(),
                color: BLACK,
                marker: Marker::Circle,
                points: measured,
            },
            Markers {
                label: "encounter: R·e_r/(R·e_r+(1−R)·e_g)".into(),
                color: ORANGE,
                marker: Marker::Diamond,
                points: encounter,
            },
            Markers {
                label: "density: R·p/(R·p+(1−R)·q)".into(),
                color: SKY,
                marker: Marker::Square,
                points: linear,
            },
        ],
        references: vec![Reference {
            label: format!("p²/(p²+q²) = {:.1} %", theory * 100.0),
            color: BLACK,
            style: LineStyle::Dashed,
            points: vec![(-0.5, theory), (gs.len() as f64 - 0.5, theory)],
        }],
        notes,
        ..Panel::default()
    };
    // Every run and phase: measured against the encounter model and the paper's theory.
    let mut markers = Vec::new();
    let mut paper = Vec::new();
    for (m, rs) in &gs {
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
    let second = Panel {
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
    };
    Figure {
        name: "fig7-theory".into(),
        panels: vec![first, second],
        cols: 2,
        panel_size: (760, 480),
    }
}
