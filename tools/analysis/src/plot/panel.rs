//! One panel of a figure: its chart and axes, then its bars, bands, curves, reference
//! lines and markers, and its legend.

use super::*;
use plotters::coord::Shift;

/// One panel on `area`: its chart with axes, then bars, bands, curves, reference lines and
/// markers in that order, and its legend at the right.
pub(crate) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<(), String> {
    let (plot, legend) =
        area.split_horizontally(area.dim_in_pixel().0.saturating_sub(legend_width(p)));
    let mut chart = panel_chart(&plot, p)?;
    let mut entries: Vec<(String, Sample)> = Vec::new();
    draw_bars(&mut chart, p, &mut entries)?;
    draw_bands(&mut chart, p, &mut entries)?;
    draw_lines(&chart, p, &mut entries)?;
    draw_markers(&chart, p, &mut entries)?;
    draw_legend(&legend, 40, &entries, &p.notes)
}

/// The chart of `p` on `plot`: its title, and its axes with ticks and labels (a model's
/// name for each tick when the panel names them).
fn panel_chart<'a, DB: DrawingBackend>(
    plot: &'a DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<Chart<'a, DB>, String> {
    let ((x0, x1), (y0, y1)) = bounds(p);
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let xt = if p.x_names.is_empty() {
        nice_ticks(x0, x1, p.x_integer)
    } else {
        (0..p.x_names.len()).map(|i| i as f64).collect()
    };
    let yt = nice_ticks(y0, y1, p.y_integer);
    let (xd, yd) = (decimals(&xt), decimals(&yt));
    let mut chart = ChartBuilder::on(plot)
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
    Ok(chart)
}

/// The bar series of `p`, side by side around each x; their legend entries to `entries`.
fn draw_bars<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    p: &Panel,
    entries: &mut Vec<(String, Sample)>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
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
    Ok(())
}

/// The bands of the curves of `p` that have one (a polygon per stretch of finite points);
/// every curve's legend entry to `entries`.
fn draw_bands<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    p: &Panel,
    entries: &mut Vec<(String, Sample)>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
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
    Ok(())
}

/// The mean lines of the curves of `p` over the bands, then its reference lines; their
/// legend entries to `entries`.
fn draw_lines<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    p: &Panel,
    entries: &mut Vec<(String, Sample)>,
) -> Result<(), String> {
    for c in &p.curves {
        let pts: Vec<(f64, f64)> = c.points.iter().map(|&(x, m, _, _)| (x, m)).collect();
        stroke(chart, &pts, c.color, 2, c.style)?;
    }
    for r in &p.references {
        stroke(chart, &r.points, r.color, 1, r.style)?;
        entries.push((r.label.clone(), Sample::Line(r.color, r.style, false)));
    }
    Ok(())
}

/// The marker series of `p`, each point with its error bar when it has one; their legend
/// entries to `entries`.
fn draw_markers<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    p: &Panel,
    entries: &mut Vec<(String, Sample)>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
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
    Ok(())
}
