//! The paper's figures (2, 3, 4 and 5; 7 and the theory of 7 are in `fig7`) from analysed
//! runs: runs grouped by model into mean curves with clipped bands, titles from the
//! scenario; [`paper_figures`] writes them all.

use super::*;
use super::{GREEN, RED};
use crate::run::RunAnalysis;
use crate::{AnalyzeError, Band};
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
    let c = &runs[0].config;
    let last = last_tick(runs);
    let steps = steps_text(runs);
    let notes = TickNotes::of(runs, c, last);
    let mut written = Vec::new();
    written.extend(arena_figure(&runs[0], dir)?);
    let figures = [
        fig2(runs, &steps, &notes),
        fig3(runs, &steps, &notes),
        fig5(runs, c, last, &notes),
        fig7(runs, &notes.band),
        fig7_theory(runs),
        fig4(runs),
    ];
    for f in &figures {
        written.extend(render(dir, f)?);
    }
    Ok(written)
}

/// The legend notes of the figures over the ticks: the bands' alone (shares), and the
/// bands' followed by the schedule's phases (counts).
pub(crate) struct TickNotes {
    /// What the bands are.
    pub(crate) band: Vec<String>,
    /// What the bands are, then the schedule's phases the runs reached.
    pub(crate) with_schedule: Vec<String>,
}

impl TickNotes {
    /// The notes of `runs`, whose schedule is `c`'s, reached up to tick `last`.
    pub(crate) fn of(runs: &[RunAnalysis], c: &Config, last: u64) -> Self {
        let band = band_note(runs);
        let with_schedule = band
            .iter()
            .cloned()
            .chain(schedule_notes(c, last))
            .collect();
        TickNotes {
            band,
            with_schedule,
        }
    }
}

/// A panel of one quantity over the ticks: a count (integer axis, the schedule's phases in
/// its notes) or a share.
pub(crate) fn tick_panel(
    title: String,
    y: &str,
    curves: Vec<Curve>,
    integer: bool,
    notes: &TickNotes,
) -> Panel {
    Panel {
        title,
        x_label: "tick".into(),
        y_label: y.into(),
        curves,
        x_integer: true,
        y_integer: integer,
        y_limits: Some(if integer { COUNT } else { SHARE }),
        notes: if integer {
            notes.with_schedule.clone()
        } else {
            notes.band.clone()
        },
        ..Panel::default()
    }
}

/// Fig. 2: red and green pucks foraged (cumulative) over the ticks.
pub(crate) fn fig2(runs: &[RunAnalysis], steps: &str, notes: &TickNotes) -> Figure {
    let all = usize::MAX;
    Figure {
        name: "fig2-foraged".into(),
        panels: vec![
            tick_panel(
                format!("Fig. 2: red pucks foraged over {steps}"),
                "pucks (cumulative)",
                per_tick(runs, all, COUNT, |r, k| r.series.foraged[k][0] as f64),
                true,
                notes,
            ),
            tick_panel(
                format!("Fig. 2: green pucks foraged over {steps}"),
                "pucks (cumulative)",
                per_tick(runs, all, COUNT, |r, k| r.series.foraged[k][1] as f64),
                true,
                notes,
            ),
        ],
        cols: 1,
        panel_size: (1000, 340),
    }
}

/// Fig. 3: colour changes to red and to green (cumulative) over the ticks.
pub(crate) fn fig3(runs: &[RunAnalysis], steps: &str, notes: &TickNotes) -> Figure {
    let all = usize::MAX;
    Figure {
        name: "fig3-task-changes".into(),
        panels: vec![
            tick_panel(
                format!("Fig. 3: colour changes to red over {steps}"),
                "changes (cumulative)",
                per_tick(runs, all, COUNT, |r, k| r.series.changes[k][0] as f64),
                true,
                notes,
            ),
            tick_panel(
                format!("Fig. 3: colour changes to green over {steps}"),
                "changes (cumulative)",
                per_tick(runs, all, COUNT, |r, k| r.series.changes[k][1] as f64),
                true,
                notes,
            ),
        ],
        cols: 1,
        panel_size: (1000, 340),
    }
}

/// Fig. 5: the share of red robots over the ticks, against the puck schedule.
pub(crate) fn fig5(runs: &[RunAnalysis], c: &Config, last: u64, notes: &TickNotes) -> Figure {
    let sched = schedule_text(c, last);
    let mut fig5 = tick_panel(
        format!("Fig. 5: share of red robots ({sched})"),
        "share of robots",
        per_tick(runs, usize::MAX, SHARE, |r, k| r.series.red_share[k]),
        false,
        notes,
    );
    fig5.references.push(Reference {
        label: "red share of pucks".into(),
        color: BLACK,
        style: LineStyle::Solid,
        points: schedule_line(c, last),
    });
    Figure {
        name: "fig5-red-robot-share".into(),
        panels: vec![fig5],
        cols: 1,
        panel_size: (1000, 380),
    }
}

/// One bar series of Fig. 4: `count` of every robot of `run`, at the robot's id.
fn robot_bars(
    run: &RunAnalysis,
    label: &str,
    color: RGBColor,
    count: impl Fn(&swarmlab_protocol::summary::RobotSummary) -> u32,
) -> Bars {
    (
        label.to_string(),
        color,
        run.robots
            .iter()
            .map(|x| (x.id as f64, count(x) as f64))
            .collect::<Vec<_>>(),
    )
}

/// A panel of Fig. 4: bars of a count per robot.
fn robot_panel(title: String, y: &str, bars: Vec<Bars>) -> Panel {
    Panel {
        title,
        x_label: "robot".into(),
        y_label: y.into(),
        bars,
        x_integer: true,
        y_integer: true,
        y_limits: Some(COUNT),
        ..Panel::default()
    }
}

/// Fig. 4: per robot, for the first run of each model, the pucks foraged and the colour
/// changes.
pub(crate) fn fig4(runs: &[RunAnalysis]) -> Figure {
    let mut panels = Vec::new();
    for (m, rs) in groups(runs) {
        let r = rs[0];
        panels.push(robot_panel(
            format!("Fig. 4: {m}, seed {}: foraged per robot", r.config.seed),
            "pucks",
            vec![
                robot_bars(r, "red", RED, |x| x.foraged_red),
                robot_bars(r, "green", GREEN, |x| x.foraged_green),
            ],
        ));
        panels.push(robot_panel(
            format!(
                "Fig. 4: {m}, seed {}: colour changes per robot",
                r.config.seed
            ),
            "changes",
            vec![
                robot_bars(r, "to red", RED, |x| x.changes_to_red),
                robot_bars(r, "to green", GREEN, |x| x.changes_to_green),
            ],
        ));
    }
    Figure {
        name: "fig4-per-robot".into(),
        panels,
        cols: 2,
        panel_size: (760, 300),
    }
}
