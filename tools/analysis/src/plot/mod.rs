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

use plotters::prelude::*;
use std::sync::Once;
use swarmlab_protocol::Model;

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

/// How a model is drawn: its colour, line style and marker. Every model of the registry has
/// its own (the `match` in [`Look::of`] has no fallback, so a new model does not compile
/// until it is given one; a test checks that no two models look alike).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Look {
    /// Line and marker colour.
    pub color: RGBColor,
    /// Line style.
    pub style: LineStyle,
    /// Marker shape.
    pub marker: Marker,
}

impl Look {
    /// The look of `model`. Colours: the paper's web version had ratio red, History1 blue,
    /// History2 green, no-queue cyan; these are their colour-blind-safe neighbours. Line
    /// styles, the paper's: ratio dash-dot, History1 dotted, History2 solid, no-queue dashed.
    pub fn of(model: Model) -> Look {
        let (color, style, marker) = match model {
            Model::Ratio => (RED, LineStyle::DashDot, Marker::Diamond),
            Model::History1 => (BLUE, LineStyle::Dotted, Marker::Square),
            Model::History2 => (GREEN, LineStyle::Solid, Marker::Circle),
            Model::NoQueue => (SKY, LineStyle::Dashed, Marker::Triangle),
            Model::Adaptive => (ORANGE, LineStyle::Solid, Marker::Cross),
        };
        Look {
            color,
            style,
            marker,
        }
    }
}

/// The colour a model is drawn in (see [`Look::of`]).
pub fn model_color(model: Model) -> RGBColor {
    Look::of(model).color
}

/// The line style a model is drawn with (see [`Look::of`]).
pub fn model_style(model: Model) -> LineStyle {
    Look::of(model).style
}

/// The marker a model's points are drawn with (see [`Look::of`]).
pub fn model_marker(model: Model) -> Marker {
    Look::of(model).marker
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

mod arena;
mod draw;
mod fig7;
mod panel;
mod paper;
mod sweep;
#[cfg(test)]
mod tests;

pub use arena::*;
pub use draw::*;
pub use fig7::*;
pub(crate) use panel::*;
pub use paper::*;
pub use sweep::*;
