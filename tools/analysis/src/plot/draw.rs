//! Drawing: tick choice, axes, dashed strokes, markers, legends beside the plot, and
//! figures of panels (one panel is drawn in `panel`), to PNG and SVG.

use super::*;
use crate::AnalyzeError;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use std::path::{Path, PathBuf};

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

pub(crate) fn decimals(ticks: &[f64]) -> usize {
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

pub(crate) fn bounds(p: &Panel) -> ((f64, f64), (f64, f64)) {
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

/// A chart of the figures: data coordinates on two [`Axis`].
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Axis, Axis>>;

/// Strokes `pts` (data coordinates, NaN breaks the line) in `style` on the chart.
pub(crate) fn stroke<DB: DrawingBackend>(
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

pub(crate) fn draw_marker<DB: DrawingBackend>(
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
pub(crate) const LEGEND_WIDTH: u32 = 260;

/// One legend entry's sample.
pub(crate) enum Sample {
    Line(RGBColor, LineStyle, bool),
    Box(RGBColor),
    Dot(RGBColor),
    Mark(RGBColor, Marker, bool),
}

pub(crate) fn draw_legend<DB: DrawingBackend>(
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
pub(crate) fn legend_width(p: &Panel) -> u32 {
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

pub(crate) fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    f: &Figure,
) -> Result<(), String> {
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
pub(crate) fn render_with(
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
