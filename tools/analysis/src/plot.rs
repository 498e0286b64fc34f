//! The paper's figures from analysed runs, each as PNG and SVG (plotters, headless). Text
//! is drawn with a small embedded subset of DejaVu Sans (`font/`, Bitstream Vera licence),
//! so no system font is needed.
//!
//! Conventions every figure follows: several runs of a model become one curve, the mean over
//! seeds with a band, the 95 % confidence interval (Student's t) from three runs on and the
//! smallest to largest run below three, clipped to the values the quantity can take (a share
//! to [0, 1], a count to ≥ 0); models differ by line style as well as by colour (the
//! Okabe–Ito palette, readable with colour-blindness; the paper's styles: ratio dash-dot,
//! History1 dotted, History2 solid, no-queue dashed); count axes have integer ticks; legends
//! sit beside the plot area, never on the data; titles come from the runs' scenario (steps,
//! schedule); and a schedule phase the runs never reached is left empty.

use crate::encounter::paper_theory;
use crate::run::{RunAnalysis, Snapshot};
use crate::{AnalyzeError, Band, BandKind, MeanCi};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;
use swarmlab_services::Color as Colour;
use swarmlab_services::Config;

static FONT: &[u8] = include_bytes!("font/DejaVuSans-subset.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Okabe–Ito vermillion: red pucks, red robots, the ratio model.
pub const RED: RGBColor = RGBColor(213, 94, 0);
/// Okabe–Ito bluish green: green pucks, green robots, History2.
pub const GREEN: RGBColor = RGBColor(0, 158, 115);
/// Okabe–Ito blue: History1.
pub const BLUE: RGBColor = RGBColor(0, 114, 178);
/// Okabe–Ito sky blue: no-queue.
pub const SKY: RGBColor = RGBColor(86, 180, 233);
/// Okabe–Ito orange.
pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
/// Reference lines.
pub const GREY: RGBColor = RGBColor(90, 90, 90);

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineStyle {
    /// Unbroken.
    Solid,
    /// Long dashes.
    Dashed,
    /// Dots.
    Dotted,
    /// Dash, dot.
    DashDot,
}

impl LineStyle {
    /// On and off lengths in pixels, repeated (empty: solid).
    fn pattern(self) -> &'static [f64] {
        match self {
            LineStyle::Solid => &[],
            LineStyle::Dashed => &[9.0, 5.0],
            LineStyle::Dotted => &[2.0, 4.0],
            LineStyle::DashDot => &[10.0, 4.0, 2.0, 4.0],
        }
    }
}

/// The colour a model is drawn in (the paper's web version had ratio red, History1 blue,
/// History2 green, no-queue cyan; these are their colour-blind-safe neighbours).
pub fn model_color(model: &str) -> RGBColor {
    match model {
        "ratio" => RED,
        "history1" => BLUE,
        "history2" => GREEN,
        _ => SKY,
    }
}

/// The line style a model is drawn with, the paper's: ratio dash-dot, History1 dotted,
/// History2 solid, no-queue dashed.
pub fn model_style(model: &str) -> LineStyle {
    match model {
        "ratio" => LineStyle::DashDot,
        "history1" => LineStyle::Dotted,
        "history2" => LineStyle::Solid,
        _ => LineStyle::Dashed,
    }
}

/// The marker a model's points are drawn with.
pub fn model_marker(model: &str) -> Marker {
    match model {
        "ratio" => Marker::Diamond,
        "history1" => Marker::Square,
        "history2" => Marker::Circle,
        _ => Marker::Triangle,
    }
}

/// One curve: `(x, mean, low, high)` points (`low == high`: no band there; NaN: a gap).
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub color: RGBColor,
    /// Line style.
    pub style: LineStyle,
    /// Points.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Filled square.
    Square,
    /// Filled diamond.
    Diamond,
    /// Filled triangle.
    Triangle,
    /// An ×.
    Cross,
}

/// Points with error bars: `(x, y, low, high)`.
#[derive(Debug, Clone)]
pub struct Markers {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Shape.
    pub marker: Marker,
    /// Points.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// A reference line (theory, schedule).
#[derive(Debug, Clone)]
pub struct Reference {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Style.
    pub style: LineStyle,
    /// Points (NaN: a gap).
    pub points: Vec<(f64, f64)>,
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
    /// Reference lines.
    pub references: Vec<Reference>,
    /// Bars: `(x, value)` per colour series.
    pub bars: Vec<Bars>,
    /// Points with error bars.
    pub markers: Vec<Markers>,
    /// X ticks at integers only.
    pub x_integer: bool,
    /// Y ticks at integers only (counts).
    pub y_integer: bool,
    /// The values the y quantity can take (the axis never goes beyond them).
    pub y_limits: Option<(f64, f64)>,
    /// Names of categories at x = 0, 1, ... (instead of numbers).
    pub x_names: Vec<String>,
    /// Lines of text under the legend.
    pub notes: Vec<String>,
}

/// Ticks for the range `lo..hi`: about six at a round step (an integer step for `integer`).
pub fn nice_ticks(lo: f64, hi: f64, integer: bool) -> Vec<f64> {
    if hi <= lo || !lo.is_finite() || !hi.is_finite() {
        return vec![lo];
    }
    let raw = (hi - lo) / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let mut step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    if integer {
        step = step.max(1.0).round();
        if step > 2.0 && step < 5.0 {
            step = if step < 3.0 { 2.0 } else { 5.0 };
        }
    }
    let mut t = (lo / step).ceil() * step;
    let mut ticks = Vec::new();
    while t <= hi + step * 1e-9 {
        ticks.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    ticks
}

fn decimals(ticks: &[f64]) -> usize {
    let step = match ticks {
        [a, b, ..] => b - a,
        _ => 1.0,
    };
    if step >= 1.0 && ticks.iter().all(|t| (t - t.round()).abs() < 1e-9) {
        0
    } else {
        (0..6)
            .find(|&d| {
                let f = 10f64.powi(d as i32);
                ticks
                    .iter()
                    .all(|t| ((t * f) - (t * f).round()).abs() < 1e-6)
            })
            .unwrap_or(3)
    }
}

fn bounds(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    let mut see = |px: f64, py: f64| {
        if px.is_finite() && py.is_finite() {
            x = (x.0.min(px), x.1.max(px));
            y = (y.0.min(py), y.1.max(py));
        }
    };
    for c in &p.curves {
        for &(px, m, lo, hi) in &c.points {
            see(px, m);
            see(px, lo);
            see(px, hi);
        }
    }
    for r in &p.references {
        for &(px, py) in &r.points {
            see(px, py);
        }
    }
    for (_, _, pts) in &p.bars {
        for &(px, py) in pts {
            see(px - 0.5, py);
            see(px + 0.5, py);
            see(px, 0.0);
        }
    }
    for m in &p.markers {
        for &(px, py, lo, hi) in &m.points {
            see(px, py);
            see(px, lo);
            see(px, hi);
        }
    }
    if !p.x_names.is_empty() {
        x = (-0.5, p.x_names.len() as f64 - 0.5);
    }
    if !x.0.is_finite() {
        x = (0.0, 1.0);
    }
    if x.1 <= x.0 {
        x.1 = x.0 + 1.0;
    }
    let (floor, ceil) = p.y_limits.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    if !y.0.is_finite() {
        y = (0.0, 1.0);
    }
    // Counts and shares start at 0.
    if floor.is_finite() {
        y.0 = y.0.min(floor).max(floor);
        y.0 = floor.max(0.0f64.min(y.0));
    }
    let span = (y.1 - y.0).max(if p.y_integer { 1.0 } else { 1e-3 });
    let mut top = (y.0 + span * 1.06).min(ceil);
    // A share that reaches high shows the whole of [0, 1].
    if ceil == 1.0 && top > 0.75 {
        top = 1.0;
    }
    (
        x,
        (y.0, top.max(y.0 + if p.y_integer { 1.0 } else { 1e-3 })),
    )
}

/// A linear axis `lo..hi` with ticks exactly where asked (plotters' own picks fractional
/// ticks on small count ranges).
#[derive(Debug, Clone)]
pub struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl Axis {
    /// The axis `lo..hi` ticked at `ticks`.
    pub fn new(lo: f64, hi: f64, ticks: Vec<f64>) -> Axis {
        Axis { lo, hi, ticks }
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        limit.0 + (t * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, _hint: Hint) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Axis, Axis>>;

/// Strokes `pts` (data coordinates, NaN breaks the line) in `style` on the chart.
fn stroke<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    pts: &[(f64, f64)],
    color: RGBColor,
    width: u32,
    style: LineStyle,
) -> Result<(), String> {
    let area = chart.plotting_area();
    let pixels = area.strip_coord_spec();
    let base = area.get_base_pixel();
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &(x, y) in pts {
        if x.is_finite() && y.is_finite() {
            let (px, py) = area.map_coordinate(&(x, y));
            runs.last_mut()
                .expect("one run")
                .push(((px - base.0) as f64, (py - base.1) as f64));
        } else if !runs.last().expect("one run").is_empty() {
            runs.push(Vec::new());
        }
    }
    for run in runs.iter().filter(|r| r.len() > 1) {
        for seg in dash(run, style.pattern()) {
            pixels
                .draw(&PathElement::new(seg, color.stroke_width(width)))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Cuts the polyline `pts` (pixels) into the "on" pieces of `pattern` (on, off, on, ...).
pub fn dash(pts: &[(f64, f64)], pattern: &[f64]) -> Vec<Vec<(i32, i32)>> {
    let round = |p: (f64, f64)| (p.0.round() as i32, p.1.round() as i32);
    if pattern.is_empty() {
        return vec![pts.iter().copied().map(round).collect()];
    }
    let mut out = Vec::new();
    let mut current: Vec<(i32, i32)> = Vec::new();
    let (mut k, mut left) = (0usize, pattern[0]);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut at = 0.0;
        while at < len {
            let on = k % 2 == 0;
            let take = left.min(len - at);
            let p0 = (a.0 + (b.0 - a.0) * at / len, a.1 + (b.1 - a.1) * at / len);
            at += take;
            left -= take;
            let p1 = (a.0 + (b.0 - a.0) * at / len, a.1 + (b.1 - a.1) * at / len);
            if on {
                if current.is_empty() {
                    current.push(round(p0));
                }
                current.push(round(p1));
            }
            if left <= 1e-9 {
                if on && !current.is_empty() {
                    out.push(std::mem::take(&mut current));
                }
                k = (k + 1) % pattern.len();
                left = pattern[k];
            }
        }
    }
    if current.len() > 1 {
        out.push(current);
    }
    out
}

fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    marker: Marker,
    color: RGBColor,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (x, y) = at;
    let s = 5;
    let fill = color.filled();
    let edge = BLACK.stroke_width(1);
    match marker {
        Marker::Circle => {
            area.draw(&Circle::new(at, s, fill)).map_err(e)?;
            area.draw(&Circle::new(at, s, edge)).map_err(e)?;
        }
        Marker::Square => {
            area.draw(&Rectangle::new([(x - s, y - s), (x + s, y + s)], fill))
                .map_err(e)?;
            area.draw(&Rectangle::new([(x - s, y - s), (x + s, y + s)], edge))
                .map_err(e)?;
        }
        Marker::Diamond => {
            let d = s + 1;
            let pts = vec![(x, y - d), (x + d, y), (x, y + d), (x - d, y)];
            area.draw(&Polygon::new(pts.clone(), fill)).map_err(e)?;
            let mut closed = pts.clone();
            closed.push(pts[0]);
            area.draw(&PathElement::new(closed, edge)).map_err(e)?;
        }
        Marker::Triangle => {
            let d = s + 1;
            let pts = vec![(x, y - d), (x + d, y + d - 1), (x - d, y + d - 1)];
            area.draw(&Polygon::new(pts.clone(), fill)).map_err(e)?;
            let mut closed = pts.clone();
            closed.push(pts[0]);
            area.draw(&PathElement::new(closed, edge)).map_err(e)?;
        }
        Marker::Cross => {
            let st = color.stroke_width(2);
            area.draw(&PathElement::new(vec![(x - s, y - s), (x + s, y + s)], st))
                .map_err(e)?;
            area.draw(&PathElement::new(vec![(x - s, y + s), (x + s, y - s)], st))
                .map_err(e)?;
        }
    }
    Ok(())
}

/// Width of the legend strip beside every panel, pixels.
const LEGEND_WIDTH: u32 = 260;

/// One legend entry's sample.
enum Sample {
    Line(RGBColor, LineStyle, bool),
    Box(RGBColor),
    Dot(RGBColor),
    Mark(RGBColor, Marker, bool),
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    top: i32,
    entries: &[(String, Sample)],
    notes: &[String],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let font = ("sans-serif", 12).into_font();
    let mut y = top;
    for (label, sample) in entries {
        let (x0, x1) = (6, 34);
        match sample {
            Sample::Line(c, style, band) => {
                if *band {
                    area.draw(&Rectangle::new(
                        [(x0, y - 6), (x1, y + 6)],
                        c.mix(0.2).filled(),
                    ))
                    .map_err(e)?;
                }
                for seg in dash(
                    &[(x0 as f64, y as f64), (x1 as f64, y as f64)],
                    style.pattern(),
                ) {
                    area.draw(&PathElement::new(seg, c.stroke_width(2)))
                        .map_err(e)?;
                }
            }
            Sample::Box(c) => {
                area.draw(&Rectangle::new(
                    [(x0 + 6, y - 5), (x1 - 6, y + 5)],
                    c.filled(),
                ))
                .map_err(e)?;
            }
            Sample::Dot(c) => {
                area.draw(&Circle::new(((x0 + x1) / 2, y), 3, c.filled()))
                    .map_err(e)?;
            }
            Sample::Mark(c, m, bar) => {
                if *bar {
                    area.draw(&PathElement::new(
                        vec![((x0 + x1) / 2, y - 7), ((x0 + x1) / 2, y + 7)],
                        c.stroke_width(1),
                    ))
                    .map_err(e)?;
                }
                draw_marker(area, ((x0 + x1) / 2, y), *m, *c)?;
            }
        }
        area.draw(&Text::new(
            label.clone(),
            (x1 + 6, y - 7),
            font.clone().color(&BLACK),
        ))
        .map_err(e)?;
        y += 19;
    }
    y += 4;
    let small = ("sans-serif", 12).into_font().color(&GREY);
    for n in notes {
        area.draw(&Text::new(n.clone(), (6, y - 6), small.clone()))
            .map_err(e)?;
        y += 15;
    }
    Ok(())
}

/// The legend strip's width for a panel: enough for its longest entry or note.
fn legend_width(p: &Panel) -> u32 {
    let labels = p
        .curves
        .iter()
        .map(|c| c.label.chars().count() + 7)
        .chain(p.references.iter().map(|r| r.label.chars().count() + 7))
        .chain(p.markers.iter().map(|m| m.label.chars().count() + 7))
        .chain(p.bars.iter().map(|b| b.0.chars().count() + 7))
        .chain(p.notes.iter().map(|n| n.chars().count() + 2))
        .max()
        .unwrap_or(0) as u32;
    (labels * 7 + 16).clamp(90, LEGEND_WIDTH)
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let ((x0, x1), (y0, y1)) = bounds(p);
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (plot, legend) =
        area.split_horizontally(area.dim_in_pixel().0.saturating_sub(legend_width(p)));
    let xt = if p.x_names.is_empty() {
        nice_ticks(x0, x1, p.x_integer)
    } else {
        (0..p.x_names.len()).map(|i| i as f64).collect()
    };
    let yt = nice_ticks(y0, y1, p.y_integer);
    let (xd, yd) = (decimals(&xt), decimals(&yt));
    let mut chart = ChartBuilder::on(&plot)
        .caption(&p.title, ("sans-serif", 16))
        .margin(8)
        .margin_right(16)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(Axis::new(x0, x1, xt), Axis::new(y0, y1, yt))
        .map_err(e)?;
    let names = p.x_names.clone();
    let x_fmt = move |v: &f64| {
        if names.is_empty() {
            format!("{v:.xd$}")
        } else {
            names
                .get(v.round().max(0.0) as usize)
                .cloned()
                .unwrap_or_default()
        }
    };
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 12))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&|v| format!("{v:.yd$}"))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(e)?;
    let mut entries: Vec<(String, Sample)> = Vec::new();
    let nbars = p.bars.len().max(1) as f64;
    for (k, (label, color, pts)) in p.bars.iter().enumerate() {
        let w = 0.8 / nbars;
        let color = *color;
        chart
            .draw_series(pts.iter().map(|&(x, v)| {
                let left = x - 0.4 + k as f64 * w;
                Rectangle::new([(left, 0.0), (left + w, v)], color.filled())
            }))
            .map_err(e)?;
        entries.push((label.clone(), Sample::Box(color)));
    }
    for c in &p.curves {
        let color = c.color;
        let banded = c.points.iter().any(|&(_, _, lo, hi)| hi > lo);
        if banded {
            // One polygon per stretch of finite points.
            let mut stretch: Vec<(f64, f64, f64)> = Vec::new();
            let mut flush = |s: &mut Vec<(f64, f64, f64)>| -> Result<(), String> {
                if s.len() > 1 {
                    let mut band: Vec<(f64, f64)> = s.iter().map(|&(x, _, hi)| (x, hi)).collect();
                    band.extend(s.iter().rev().map(|&(x, lo, _)| (x, lo)));
                    chart
                        .draw_series(std::iter::once(Polygon::new(band, color.mix(0.2))))
                        .map_err(e)?;
                }
                s.clear();
                Ok(())
            };
            for &(x, _, lo, hi) in &c.points {
                if x.is_finite() && lo.is_finite() && hi.is_finite() {
                    stretch.push((x, lo, hi));
                } else {
                    flush(&mut stretch)?;
                }
            }
            flush(&mut stretch)?;
        }
        entries.push((c.label.clone(), Sample::Line(color, c.style, banded)));
    }
    for c in &p.curves {
        let pts: Vec<(f64, f64)> = c.points.iter().map(|&(x, m, _, _)| (x, m)).collect();
        stroke(&chart, &pts, c.color, 2, c.style)?;
    }
    for r in &p.references {
        stroke(&chart, &r.points, r.color, 1, r.style)?;
        entries.push((r.label.clone(), Sample::Line(r.color, r.style, false)));
    }
    let pixels = chart.plotting_area().strip_coord_spec();
    let base = chart.plotting_area().get_base_pixel();
    for m in &p.markers {
        let mut bar = false;
        for &(x, y, lo, hi) in &m.points {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            if lo.is_finite() && hi.is_finite() && hi > lo {
                bar = true;
                let a = chart.plotting_area().map_coordinate(&(x, lo));
                let b = chart.plotting_area().map_coordinate(&(x, hi));
                let (a, b) = ((a.0 - base.0, a.1 - base.1), (b.0 - base.0, b.1 - base.1));
                let st = m.color.stroke_width(2);
                pixels.draw(&PathElement::new(vec![a, b], st)).map_err(e)?;
                for end in [a, b] {
                    pixels
                        .draw(&PathElement::new(
                            vec![(end.0 - 4, end.1), (end.0 + 4, end.1)],
                            st,
                        ))
                        .map_err(e)?;
                }
            }
            let c = chart.plotting_area().map_coordinate(&(x, y));
            draw_marker(&pixels, (c.0 - base.0, c.1 - base.1), m.marker, m.color)?;
        }
        entries.push((m.label.clone(), Sample::Mark(m.color, m.marker, bar)));
    }
    draw_legend(&legend, 40, &entries, &p.notes)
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
    /// Size of one panel in pixels (the legend strip included).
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

/// Draws `draw` into `<dir>/<name>.png` and `.svg` of `size`; returns both paths.
fn render_with(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    png_draw: impl Fn(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
    svg_draw: impl Fn(DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<Vec<PathBuf>, AnalyzeError> {
    register_font();
    let png = dir.join(format!("{name}.png"));
    let svg = dir.join(format!("{name}.svg"));
    png_draw(BitMapBackend::new(&png, size).into_drawing_area()).map_err(|message| {
        AnalyzeError::Plot {
            path: png.clone(),
            message,
        }
    })?;
    svg_draw(SVGBackend::new(&svg, size).into_drawing_area()).map_err(|message| {
        AnalyzeError::Plot {
            path: svg.clone(),
            message,
        }
    })?;
    Ok(vec![png, svg])
}

/// Writes `f` as `<dir>/<name>.png` and `.svg`; returns both paths.
pub fn render(dir: &Path, f: &Figure) -> Result<Vec<PathBuf>, AnalyzeError> {
    let cols = f.cols.max(1) as u32;
    let rows = f.panels.len().div_ceil(cols as usize).max(1) as u32;
    let size = (f.panel_size.0 * cols, f.panel_size.1 * rows);
    render_with(
        dir,
        &f.name,
        size,
        |a| draw_figure(a, f),
        |a| draw_figure(a, f),
    )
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

/// The legend note that says what the bands of `runs`-run groups are.
fn band_note(runs: &[RunAnalysis]) -> Vec<String> {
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
fn curve(
    model: &str,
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
            model.to_string()
        },
        color: model_color(model),
        style: model_style(model),
        points,
    }
}

fn per_tick(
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

const COUNT: (f64, f64) = (0.0, f64::INFINITY);
const SHARE: (f64, f64) = (0.0, 1.0);

/// The last tick the longest of `runs` reached.
fn last_tick(runs: &[RunAnalysis]) -> u64 {
    runs.iter()
        .map(|r| r.recording.last_tick)
        .max()
        .unwrap_or(0)
}

/// "3000 steps" from the runs, "2500 of 3000 steps" when they stopped short.
fn steps_text(runs: &[RunAnalysis]) -> String {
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
fn schedule_notes(c: &Config, last: u64) -> Vec<String> {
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
fn schedule_line(c: &Config, last: u64) -> Vec<(f64, f64)> {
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
fn phase1_end(c: &Config) -> u64 {
    c.schedule
        .phases()
        .get(1)
        .map(|p| p.start)
        .unwrap_or(c.steps)
}

/// Fig. 1: the arena at one tick of one run.
fn draw_snapshot<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    run: &RunAnalysis,
    snap: &Snapshot,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let c = &run.config;
    let red_pucks = snap.pucks.iter().filter(|p| p.2 == Colour::Red).count();
    let red_robots = snap.robots.iter().filter(|r| r.3 == Colour::Red).count();
    let title = format!(
        "Fig. 1: {}, seed {}, tick {} of {}",
        c.model, c.seed, snap.tick, c.steps
    );
    let (w, _) = root.dim_in_pixel();
    let (plot, legend) = root.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
    let inner = plot.titled(&title, ("sans-serif", 17)).map_err(e)?;
    let (margin, xl, yl) = (10u32, 36u32, 48u32);
    let (iw, ih) = inner.dim_in_pixel();
    let pw = iw.saturating_sub(2 * margin + yl).max(1) as f64;
    let ph = ih.saturating_sub(2 * margin + xl).max(1) as f64;
    let r = c.arena_radius;
    let half = r + 0.4;
    // Equal aspect: one metre is as many pixels across as up.
    let (hx, hy) = if pw >= ph {
        (half * pw / ph, half)
    } else {
        (half, half * ph / pw)
    };
    let xt = nice_ticks(-hx, hx, true);
    let yt = nice_ticks(-hy, hy, true);
    let mut chart = ChartBuilder::on(&inner)
        .margin(margin)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(Axis::new(-hx, hx, xt), Axis::new(-hy, hy, yt))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 12))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.05))
        .draw()
        .map_err(e)?;
    let circle = |rad: f64| -> Vec<(f64, f64)> {
        (0..=360)
            .map(|k| {
                let a = (k as f64).to_radians();
                (rad * a.cos(), rad * a.sin())
            })
            .collect()
    };
    stroke(&chart, &circle(r), BLACK, 2, LineStyle::Solid)?;
    let margin_r = (r - swarmlab_services::consts::PUCK_WALL_MARGIN).max(0.0);
    stroke(&chart, &circle(margin_r), GREY, 1, LineStyle::Dotted)?;
    let px_per_m = pw / (2.0 * hx);
    let rr = (swarmlab_services::consts::ROBOT_RADIUS * px_per_m)
        .round()
        .max(4.0) as i32;
    let area = chart.plotting_area();
    let pixels = area.strip_coord_spec();
    let base = area.get_base_pixel();
    let at = |x: f64, y: f64| {
        let p = area.map_coordinate(&(x, y));
        (p.0 - base.0, p.1 - base.1)
    };
    let colour = |c: Colour| if c == Colour::Red { RED } else { GREEN };
    for &(x, y, col) in &snap.pucks {
        pixels
            .draw(&Circle::new(at(x, y), 3, colour(col).filled()))
            .map_err(e)?;
    }
    let mark = swarmlab_services::consts::ROBOT_RADIUS * 3.0;
    for &(x, y, h, col) in &snap.robots {
        let p = at(x, y);
        pixels
            .draw(&Circle::new(p, rr, colour(col).filled()))
            .map_err(e)?;
        pixels
            .draw(&Circle::new(p, rr, BLACK.stroke_width(1)))
            .map_err(e)?;
        let tip = at(x + mark * h.cos(), y + mark * h.sin());
        pixels
            .draw(&PathElement::new(vec![p, tip], BLACK.stroke_width(2)))
            .map_err(e)?;
    }
    let entries = vec![
        (
            format!("robot foraging red ({red_robots})"),
            Sample::Mark(RED, Marker::Circle, false),
        ),
        (
            format!("robot foraging green ({})", snap.robots.len() - red_robots),
            Sample::Mark(GREEN, Marker::Circle, false),
        ),
        (format!("red puck ({red_pucks})"), Sample::Dot(RED)),
        (
            format!("green puck ({})", snap.pucks.len() - red_pucks),
            Sample::Dot(GREEN),
        ),
        (
            format!("wall (r = {r:.2} m)"),
            Sample::Line(BLACK, LineStyle::Solid, false),
        ),
        (
            "pucks lie inside".into(),
            Sample::Line(GREY, LineStyle::Dotted, false),
        ),
    ];
    let notes = vec![
        "black tick: heading".to_string(),
        format!(
            "robots drawn to scale ({:.2} m)",
            2.0 * swarmlab_services::consts::ROBOT_RADIUS
        ),
        format!(
            "puck share now: {:.0} % red",
            100.0 * c.schedule.phases()[c.schedule.phase_of(snap.tick.saturating_sub(1))].red_share
        ),
    ];
    draw_legend(&legend, 60, &entries, &notes)?;
    root.present().map_err(|e| e.to_string())
}

/// Fig. 1: the arena snapshot of `run` as `fig1-arena.png` and `.svg` (nothing without one).
pub fn arena_figure(run: &RunAnalysis, dir: &Path) -> Result<Vec<PathBuf>, AnalyzeError> {
    let Some(snap) = &run.snapshot else {
        return Ok(Vec::new());
    };
    render_with(
        dir,
        "fig1-arena",
        (640 + LEGEND_WIDTH, 640),
        |a| draw_snapshot(a, run, snap),
        |a| draw_snapshot(a, run, snap),
    )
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
fn fig7(runs: &[RunAnalysis], notes: &[String]) -> Figure {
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
fn fig7_theory(runs: &[RunAnalysis]) -> Figure {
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
            color: model_color(m),
            marker: model_marker(m),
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

/// Fig. 6: wandering count and colour changes against the red share of pucks, from means
/// with intervals (a point of fewer than 3 runs gets no band: its min–max is not known
/// here; [`sweep_figure_runs`] draws it from the runs themselves, titles included).
pub fn sweep_figure(points: &[SweepPoint], dir: &Path) -> Result<Vec<PathBuf>, AnalyzeError> {
    let band = |v: MeanCi| {
        if v.n >= 3 {
            (v.mean, (v.mean - v.ci95).max(0.0), v.mean + v.ci95)
        } else {
            (v.mean, v.mean, v.mean)
        }
    };
    let series = points
        .iter()
        .map(|p| {
            (
                p.model.clone(),
                p.red_share,
                band(p.wandering),
                band(p.changes),
            )
        })
        .collect::<Vec<_>>();
    let n = points.iter().map(|p| p.wandering.n).max().unwrap_or(0);
    let notes = if n >= 3 {
        vec!["bands: 95 % CI (t) over runs".to_string()]
    } else {
        vec!["fewer than 3 runs: no band".to_string()]
    };
    sweep_render(&series, None, notes, dir)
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
            series.push((
                m.to_string(),
                s,
                (w.mean, w.low, w.high),
                (ch.mean, ch.low, ch.high),
            ));
        }
    }
    let notes = band_note(runs);
    sweep_render(&series, runs.first().map(|_| steps_text(runs)), notes, dir)
}

type SweepSeries = (String, f64, (f64, f64, f64), (f64, f64, f64));

fn sweep_render(
    series: &[SweepSeries],
    steps: Option<String>,
    notes: Vec<String>,
    dir: &Path,
) -> Result<Vec<PathBuf>, AnalyzeError> {
    let mut wander = Vec::new();
    let mut changes = Vec::new();
    for m in swarmlab_services::Model::ALL {
        let pts: Vec<&SweepSeries> = series.iter().filter(|p| p.0 == m.name()).collect();
        if pts.is_empty() {
            continue;
        }
        let c = |f: &dyn Fn(&SweepSeries) -> (f64, f64, f64)| Curve {
            label: m.name().into(),
            color: model_color(m.name()),
            style: model_style(m.name()),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn count_axes_tick_at_integers() {
        for (lo, hi) in [
            (0.0, 3.0),
            (0.0, 1.0),
            (0.0, 7.3),
            (0.0, 1234.0),
            (0.0, 30.0),
        ] {
            let t = nice_ticks(lo, hi, true);
            assert!(!t.is_empty());
            assert!(t.iter().all(|x| x.fract() == 0.0), "{lo}..{hi}: {t:?}");
            assert!(t.windows(2).all(|w| w[1] > w[0]));
            assert_eq!(decimals(&t), 0);
        }
        assert_eq!(nice_ticks(0.0, 3.0, true), vec![0.0, 1.0, 2.0, 3.0]);
        let t = nice_ticks(0.0, 0.3, false);
        assert_eq!(decimals(&t), 2, "{t:?}");
    }

    #[test]
    fn dashes_cover_the_pattern() {
        // 30 px, 10 on 5 off: on 0–10, 15–25, 30.
        let d = dash(&[(0.0, 0.0), (30.0, 0.0)], &[10.0, 5.0]);
        assert_eq!(d[0], vec![(0, 0), (10, 0)]);
        assert_eq!(d[1], vec![(15, 0), (25, 0)]);
        assert_eq!(dash(&[(0.0, 0.0), (30.0, 0.0)], &[]).len(), 1);
        // The pattern carries over a corner.
        let d = dash(&[(0.0, 0.0), (6.0, 0.0), (6.0, 6.0)], &[10.0, 5.0]);
        assert_eq!(d[0], vec![(0, 0), (6, 0), (6, 4)]);
    }

    #[test]
    fn an_unreached_phase_is_not_drawn() {
        let c = swarmlab_services::Scenario {
            steps: Some(3000),
            schedule: Some("0:0.3,1000:0.8,2000:0.5".into()),
            ..swarmlab_services::Scenario::default()
        }
        .validate()
        .unwrap();
        assert_eq!(
            schedule_line(&c, 1500),
            vec![(0.0, 0.3), (1000.0, 0.3), (1000.0, 0.8), (1500.0, 0.8)]
        );
        assert_eq!(
            schedule_text(&c, 1500),
            "30 % red to tick 1000, 80 % to 1500"
        );
        assert_eq!(
            schedule_text(&c, 3000),
            "30 % red to tick 1000, 80 % to 2000, 50 % to 3000"
        );
    }
}
