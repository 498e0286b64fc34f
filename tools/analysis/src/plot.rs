//! The paper's figures from analysed runs, each as PNG and SVG (plotters, headless). Text
//! is drawn with a small embedded subset of DejaVu Sans (`font/`, Bitstream Vera licence),
//! so no system font is needed. Several runs of a model become one curve: the mean over
//! seeds with its 95 % confidence band.

use crate::run::RunAnalysis;
use crate::{AnalyzeError, MeanCi};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

static FONT: &[u8] = include_bytes!("font/DejaVuSans-subset.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// The colour a model is drawn in (as the paper's web version: ratio red, History1 blue,
/// History2 green, no-queue cyan).
pub fn model_color(model: &str) -> RGBColor {
    match model {
        "ratio" => RGBColor(214, 39, 40),
        "history1" => RGBColor(31, 119, 180),
        "history2" => RGBColor(44, 160, 44),
        _ => RGBColor(23, 190, 207),
    }
}

/// One curve: `(x, mean, low, high)` points.
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub color: RGBColor,
    /// Points.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// A bar series: legend text, colour, `(x, value)` bars.
pub type Bars = (String, RGBColor, Vec<(f64, f64)>);

/// One panel of a figure.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above it.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Curves with bands.
    pub curves: Vec<Curve>,
    /// Reference lines (black): label and points.
    pub references: Vec<(String, Vec<(f64, f64)>)>,
    /// Bars instead of curves: `(x, value)` per colour series.
    pub bars: Vec<Bars>,
}

fn bounds(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (0.0f64, f64::NEG_INFINITY);
    let mut see = |px: f64, py: f64| {
        if px.is_finite() && py.is_finite() {
            x = (x.0.min(px), x.1.max(px));
            y = (y.0.min(py), y.1.max(py));
        }
    };
    for c in &p.curves {
        for &(px, _, lo, hi) in &c.points {
            see(px, lo);
            see(px, hi);
        }
    }
    for (_, pts) in &p.references {
        for &(px, py) in pts {
            see(px, py);
        }
    }
    for (_, _, pts) in &p.bars {
        for &(px, py) in pts {
            see(px - 0.5, py);
            see(px + 0.5, py);
        }
    }
    if !x.0.is_finite() {
        x = (0.0, 1.0);
    }
    if x.1 <= x.0 {
        x.1 = x.0 + 1.0;
    }
    if !y.1.is_finite() || y.1 <= y.0 {
        y.1 = y.0 + 1.0;
    }
    (x, (y.0, y.1 * 1.05))
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let ((x0, x1), (y0, y1)) = bounds(p);
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let digits = |span: f64| match span {
        s if s >= 20.0 => 0,
        s if s >= 2.0 => 1,
        _ => 2,
    };
    let (x_digits, y_digits) = (digits(x1 - x0), digits(y1 - y0));
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 17))
        .margin(8)
        .margin_right(24)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 12))
        .x_label_formatter(&|v| format!("{v:.x_digits$}"))
        .y_label_formatter(&|v| format!("{v:.y_digits$}"))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e)?;
    let nbars = p.bars.len().max(1) as f64;
    for (k, (label, color, pts)) in p.bars.iter().enumerate() {
        let w = 0.8 / nbars;
        let color = *color;
        chart
            .draw_series(pts.iter().map(|&(x, v)| {
                let left = x - 0.4 + k as f64 * w;
                Rectangle::new([(left, 0.0), (left + w, v)], color.filled())
            }))
            .map_err(e)?
            .label(label.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    }
    for c in &p.curves {
        let color = c.color;
        if c.points.iter().any(|&(_, _, lo, hi)| hi > lo) {
            let mut band: Vec<(f64, f64)> = c.points.iter().map(|&(x, _, _, hi)| (x, hi)).collect();
            band.extend(c.points.iter().rev().map(|&(x, _, lo, _)| (x, lo)));
            chart
                .draw_series(std::iter::once(Polygon::new(band, color.mix(0.18))))
                .map_err(e)?;
        }
        chart
            .draw_series(LineSeries::new(
                c.points.iter().map(|&(x, m, _, _)| (x, m)),
                color.stroke_width(2),
            ))
            .map_err(e)?
            .label(c.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    for (label, pts) in &p.references {
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), BLACK.stroke_width(1)))
            .map_err(e)?
            .label(label.as_str())
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
    }
    if !(p.curves.is_empty() && p.bars.is_empty() && p.references.is_empty()) {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 12))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// A figure: panels in a grid of `cols` columns.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name without extension.
    pub name: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Columns of the grid.
    pub cols: usize,
    /// Size of one panel in pixels.
    pub panel_size: (u32, u32),
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let cols = f.cols.max(1);
    let rows = f.panels.len().div_ceil(cols).max(1);
    let areas = root.split_evenly((rows, cols));
    for (area, p) in areas.iter().zip(&f.panels) {
        draw_panel(area, p)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Writes `f` as `<dir>/<name>.png` and `.svg`; returns both paths.
pub fn render(dir: &Path, f: &Figure) -> Result<Vec<PathBuf>, AnalyzeError> {
    register_font();
    let cols = f.cols.max(1) as u32;
    let rows = f.panels.len().div_ceil(cols as usize).max(1) as u32;
    let size = (f.panel_size.0 * cols, f.panel_size.1 * rows);
    let png = dir.join(format!("{}.png", f.name));
    let svg = dir.join(format!("{}.svg", f.name));
    draw_figure(BitMapBackend::new(&png, size).into_drawing_area(), f).map_err(|message| {
        AnalyzeError::Plot {
            path: png.clone(),
            message,
        }
    })?;
    draw_figure(SVGBackend::new(&svg, size).into_drawing_area(), f).map_err(|message| {
        AnalyzeError::Plot {
            path: svg.clone(),
            message,
        }
    })?;
    Ok(vec![png, svg])
}

/// Runs grouped by model, in `Model::ALL` order.
fn groups(runs: &[RunAnalysis]) -> Vec<(&'static str, Vec<&RunAnalysis>)> {
    swarmlab_services::Model::ALL
        .iter()
        .map(|m| {
            (
                m.name(),
                runs.iter()
                    .filter(|r| r.config.model == *m)
                    .collect::<Vec<_>>(),
            )
        })
        .filter(|(_, rs)| !rs.is_empty())
        .collect()
}

/// A per-tick series averaged over runs: `value(run, index)` at every `step` ticks.
fn curve(
    model: &str,
    runs: &[&RunAnalysis],
    upto: usize,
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
        let m = MeanCi::of(runs.iter().map(|r| value(r, k)));
        points.push((first + k as f64, m.mean, m.mean - m.ci95, m.mean + m.ci95));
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
            model.to_string()
        },
        color: model_color(model),
        points,
    }
}

fn per_tick(
    runs: &[RunAnalysis],
    upto: usize,
    value: impl Fn(&RunAnalysis, usize) -> f64 + Copy,
) -> Vec<Curve> {
    groups(runs)
        .into_iter()
        .map(|(m, rs)| curve(m, &rs, upto, value))
        .collect()
}

/// Figures 2, 3, 4, 5 and 7 of the paper from these runs; returns the files written.
pub fn paper_figures(runs: &[RunAnalysis], dir: &Path) -> Result<Vec<PathBuf>, AnalyzeError> {
    if runs.is_empty() {
        return Ok(Vec::new());
    }
    let all = usize::MAX;
    let panel = |title: &str, y: &str, curves: Vec<Curve>| Panel {
        title: title.into(),
        x_label: "tick".into(),
        y_label: y.into(),
        curves,
        ..Panel::default()
    };
    let mut figures = vec![
        Figure {
            name: "fig2-foraged".into(),
            panels: vec![
                panel(
                    "Fig. 2: red pucks foraged",
                    "pucks",
                    per_tick(runs, all, |r, k| r.series.foraged[k][0] as f64),
                ),
                panel(
                    "Fig. 2: green pucks foraged",
                    "pucks",
                    per_tick(runs, all, |r, k| r.series.foraged[k][1] as f64),
                ),
            ],
            cols: 1,
            panel_size: (760, 340),
        },
        Figure {
            name: "fig3-task-changes".into(),
            panels: vec![
                panel(
                    "Fig. 3: colour changes to red",
                    "changes",
                    per_tick(runs, all, |r, k| r.series.changes[k][0] as f64),
                ),
                panel(
                    "Fig. 3: colour changes to green",
                    "changes",
                    per_tick(runs, all, |r, k| r.series.changes[k][1] as f64),
                ),
            ],
            cols: 1,
            panel_size: (760, 340),
        },
    ];
    // Fig. 5: red-robot share against the puck schedule.
    let mut fig5 = panel(
        "Fig. 5: share of red robots",
        "share",
        per_tick(runs, all, |r, k| r.series.red_share[k]),
    );
    let c = &runs[0].config;
    let mut sched = Vec::new();
    for (i, p) in c.schedule.phases().iter().enumerate() {
        let end = c
            .schedule
            .phases()
            .get(i + 1)
            .map(|n| n.start)
            .unwrap_or(c.steps);
        sched.push((p.start as f64, p.red_share));
        sched.push((end as f64, p.red_share));
    }
    fig5.references.push(("red share of pucks".into(), sched));
    figures.push(Figure {
        name: "fig5-red-robot-share".into(),
        panels: vec![fig5],
        cols: 1,
        panel_size: (760, 380),
    });
    // Fig. 7: share of red among foraged pucks in the first phase, against p²/(p²+q²).
    let phase1_end = c
        .schedule
        .phases()
        .get(1)
        .map(|p| p.start)
        .unwrap_or(c.steps);
    let p = c.schedule.phases()[0].red_share;
    let theory = p * p / (p * p + (1.0 - p) * (1.0 - p));
    let mut fig7 = panel(
        "Fig. 7: share of red among foraged pucks, first phase",
        "red share",
        per_tick(runs, phase1_end as usize + 1, |r, k| {
            let f = r.series.foraged[k];
            let t = f[0] + f[1];
            if t == 0 {
                f64::NAN
            } else {
                f[0] as f64 / t as f64
            }
        }),
    );
    for curve in &mut fig7.curves {
        curve.points.retain(|pt| pt.1.is_finite() && pt.0 >= 50.0);
    }
    fig7.references.push((
        format!("p²/(p²+q²) = {:.1} %", theory * 100.0),
        vec![(0.0, theory), (phase1_end as f64, theory)],
    ));
    figures.push(Figure {
        name: "fig7-red-foraged-share".into(),
        panels: vec![fig7],
        cols: 1,
        panel_size: (760, 380),
    });
    // Fig. 4: per robot, for the first run of each model.
    let mut fig4 = Vec::new();
    for (m, rs) in groups(runs) {
        let r = rs[0];
        let bars =
            |label: &str,
             color: RGBColor,
             f: &dyn Fn(&swarmlab_services::summary::RobotSummary) -> u32| {
                (
                    label.to_string(),
                    color,
                    r.robots
                        .iter()
                        .map(|x| (x.id as f64, f(x) as f64))
                        .collect::<Vec<_>>(),
                )
            };
        fig4.push(Panel {
            title: format!("Fig. 4: {m}, seed {}: foraged per robot", r.config.seed),
            x_label: "robot".into(),
            y_label: "pucks".into(),
            bars: vec![
                bars("red", RGBColor(214, 39, 40), &|x| x.foraged_red),
                bars("green", RGBColor(44, 160, 44), &|x| x.foraged_green),
            ],
            ..Panel::default()
        });
        fig4.push(Panel {
            title: format!(
                "Fig. 4: {m}, seed {}: colour changes per robot",
                r.config.seed
            ),
            x_label: "robot".into(),
            y_label: "changes".into(),
            bars: vec![
                bars("to red", RGBColor(214, 39, 40), &|x| x.changes_to_red),
                bars("to green", RGBColor(44, 160, 44), &|x| x.changes_to_green),
            ],
            ..Panel::default()
        });
    }
    figures.push(Figure {
        name: "fig4-per-robot".into(),
        panels: fig4,
        cols: 2,
        panel_size: (560, 300),
    });
    let mut written = Vec::new();
    for f in &figures {
        written.extend(render(dir, f)?);
    }
    Ok(written)
}

/// One point of Fig. 6: a model's runs at one fixed red share.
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

/// Fig. 6: wandering count and colour changes against the red share of pucks.
pub fn sweep_figure(points: &[SweepPoint], dir: &Path) -> Result<Vec<PathBuf>, AnalyzeError> {
    let mut wander = Vec::new();
    let mut changes = Vec::new();
    for m in swarmlab_services::Model::ALL {
        let pts: Vec<&SweepPoint> = points.iter().filter(|p| p.model == m.name()).collect();
        if pts.is_empty() {
            continue;
        }
        let c = |f: &dyn Fn(&SweepPoint) -> MeanCi| Curve {
            label: m.name().into(),
            color: model_color(m.name()),
            points: pts
                .iter()
                .map(|p| {
                    let v = f(p);
                    (
                        p.red_share * 100.0,
                        v.mean,
                        v.mean - v.ci95,
                        v.mean + v.ci95,
                    )
                })
                .collect(),
        };
        wander.push(c(&|p| p.wandering));
        changes.push(c(&|p| p.changes));
    }
    let fig = Figure {
        name: "fig6-red-share-sweep".into(),
        panels: vec![
            Panel {
                title: "Fig. 6: wandering (robot-ticks) over 1000 steps".into(),
                x_label: "red pucks (%)".into(),
                y_label: "robot-ticks".into(),
                curves: wander,
                ..Panel::default()
            },
            Panel {
                title: "Fig. 6: colour changes over 1000 steps".into(),
                x_label: "red pucks (%)".into(),
                y_label: "changes".into(),
                curves: changes,
                ..Panel::default()
            },
        ],
        cols: 1,
        panel_size: (760, 340),
    };
    render(dir, &fig)
}
