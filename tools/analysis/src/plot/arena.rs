//! Fig. 1: an arena snapshot from a trace (wall, robots with heading, pucks).

use super::*;
use super::{GREEN, RED};
use crate::run::{RunAnalysis, Snapshot};
use crate::AnalyzeError;
use plotters::coord::Shift;
use std::path::{Path, PathBuf};
use swarmlab_protocol::Color as Colour;

/// Fig. 1: the arena at one tick of one run.
pub(crate) fn draw_snapshot<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    run: &RunAnalysis,
    snap: &Snapshot,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let c = &run.config;
    let title = format!(
        "Fig. 1: {}, seed {}, tick {} of {}",
        c.model, c.seed, snap.tick.0, c.steps
    );
    let (w, _) = root.dim_in_pixel();
    let (plot, legend) = root.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
    let inner = plot.titled(&title, ("sans-serif", 17)).map_err(e)?;
    let (chart, px_per_m) = arena_chart(&inner, c.arena_radius)?;
    draw_walls(&chart, c.arena_radius)?;
    draw_bodies(&chart, snap, px_per_m)?;
    let (entries, notes) = snapshot_legend(run, snap);
    draw_legend(&legend, 60, &entries, &notes)?;
    root.present().map_err(|e| e.to_string())
}

/// The chart of an arena of radius `r` on `inner`, with its axes drawn, one metre as many
/// pixels across as up; and how many pixels a metre is.
fn arena_chart<'a, DB: DrawingBackend>(
    inner: &'a DrawingArea<DB, Shift>,
    r: f64,
) -> Result<(Chart<'a, DB>, f64), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (margin, xl, yl) = (10u32, 36u32, 48u32);
    let (iw, ih) = inner.dim_in_pixel();
    let pw = iw.saturating_sub(2 * margin + yl).max(1) as f64;
    let ph = ih.saturating_sub(2 * margin + xl).max(1) as f64;
    let half = r + 0.4;
    // Equal aspect: one metre is as many pixels across as up.
    let (hx, hy) = if pw >= ph {
        (half * pw / ph, half)
    } else {
        (half, half * ph / pw)
    };
    let xt = nice_ticks(-hx, hx, true);
    let yt = nice_ticks(-hy, hy, true);
    let mut chart = ChartBuilder::on(inner)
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
    Ok((chart, pw / (2.0 * hx)))
}

/// The wall of an arena of radius `r`, and the dotted circle the pucks lie inside.
fn draw_walls<DB: DrawingBackend>(chart: &Chart<'_, DB>, r: f64) -> Result<(), String> {
    let circle = |rad: f64| -> Vec<(f64, f64)> {
        (0..=360)
            .map(|k| {
                let a = (k as f64).to_radians();
                (rad * a.cos(), rad * a.sin())
            })
            .collect()
    };
    stroke(chart, &circle(r), BLACK, 2, LineStyle::Solid)?;
    let margin_r = (r - swarmlab_protocol::consts::PUCK_WALL_MARGIN).max(0.0);
    stroke(chart, &circle(margin_r), GREY, 1, LineStyle::Dotted)
}

/// The pucks of `snap` as dots, then its robots to scale (`px_per_m`, at least 4 pixels
/// across) with a tick along their heading.
fn draw_bodies<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    snap: &Snapshot,
    px_per_m: f64,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let rr = (swarmlab_protocol::consts::ROBOT_RADIUS * px_per_m)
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
    let mark = swarmlab_protocol::consts::ROBOT_RADIUS * 3.0;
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
    Ok(())
}

/// The legend of Fig. 1: its entries (robots and pucks of each colour with their numbers,
/// the wall, the pucks' circle) and its notes (heading, scale, the puck share then).
fn snapshot_legend(run: &RunAnalysis, snap: &Snapshot) -> (Vec<(String, Sample)>, Vec<String>) {
    let c = &run.config;
    let r = c.arena_radius;
    let red_pucks = snap.pucks.iter().filter(|p| p.2 == Colour::Red).count();
    let red_robots = snap.robots.iter().filter(|r| r.3 == Colour::Red).count();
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
            2.0 * swarmlab_protocol::consts::ROBOT_RADIUS
        ),
        format!(
            "puck share now: {:.0} % red",
            100.0
                * c.schedule.phases()[c.schedule.phase_of(snap.tick.0.saturating_sub(1))].red_share
        ),
    ];
    (entries, notes)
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
