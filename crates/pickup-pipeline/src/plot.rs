//! SVG plots of a plan, drawn with plotters' SVG backend into a string (so a file is
//! written whole or not at all by the caller).
//!
//! [`all`] draws the plots `pickup plan --out` writes, in the scenario file's units:
//! `path.svg` (the executed tool path, sampled from the trajectory, in a top view and in a
//! true vertical section along the path, with start, goal, numbered obstacles, the arm at
//! the start, the goal and the instant of least clearance, and the place of any
//! violation), `joints.svg` (joint positions with each joint's limits in its colour),
//! `limits.svg` (velocity, acceleration and jerk as ratios to their limits), `tool.svg`
//! (tool displacement) and, only when a GA ran, `ga.svg` (convergence and the refine step).
//!
//! Plots stay small and never hang: each series keeps at most [`MAX_SERIES_POINTS`]
//! points, coordinates are drawn at 1/[`SUBPIXEL`] pixel, every axis range is computed in
//! closed form from finite values below [`MAX_PLOTTED_MAGNITUDE`], and tick labels never
//! read `-0.0`.

use glam::DVec3;
use plotters::prelude::*;

use crate::arm::Contact;
use crate::display::{self, Format};
use crate::run::Outcome;
use crate::scenario::Obstacle;
use crate::verify::{Check, Evidence, Site};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stroke {
    /// A solid line.
    Solid,
    /// A dashed line (limits, references).
    Dashed,
    /// Separate dots (path points).
    Dots,
}

/// One polyline of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label; empty for no legend entry.
    pub label: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Line style.
    pub stroke: Stroke,
    /// Colour; `None` takes the next palette colour.
    pub color: Option<RGBColor>,
    /// Line width (px).
    pub width: u32,
    /// Whether the series sets the axis ranges (`false`: drawn, clipped, but not fitted).
    pub bounded: bool,
}

impl Series {
    /// A solid data series in the next palette colour.
    #[must_use]
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            stroke: Stroke::Solid,
            color: None,
            width: 2,
            bounded: true,
        }
    }

    /// A dashed horizontal line at `y` from `x0` to `x1` (a limit), dark grey.
    #[must_use]
    pub fn limit(label: impl Into<String>, y: f64, x0: f64, x1: f64) -> Self {
        Self {
            label: label.into(),
            points: vec![(x0, y), (x1, y)],
            stroke: Stroke::Dashed,
            color: Some(LIMIT_GREY),
            width: 1,
            bounded: true,
        }
    }

    /// The same series in `color`.
    #[must_use]
    pub fn colored(mut self, color: RGBColor) -> Self {
        self.color = Some(color);
        self
    }

    /// The same series, drawn but left out of the axis ranges.
    #[must_use]
    pub fn unbounded(mut self) -> Self {
        self.bounded = false;
        self
    }

    /// The same series with `stroke` and `width` (px).
    #[must_use]
    pub fn styled(mut self, stroke: Stroke, width: u32) -> Self {
        self.stroke = stroke;
        self.width = width;
        self
    }
}

/// Marker glyphs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Glyph {
    /// A filled circle.
    Dot,
    /// A filled triangle.
    Triangle,
    /// A cross (violations).
    Cross,
}

/// A shape drawn under the series (obstacles) or over them (markers, labels).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A filled circle (centre x, centre y, radius).
    Circle(f64, f64, f64),
    /// A filled axis-aligned rectangle (min x, min y, max x, max y).
    Rect(f64, f64, f64, f64),
    /// A filled polygon.
    Polygon(Vec<(f64, f64)>),
    /// A marker with its legend label (empty: none) and colour.
    Marker {
        /// Position.
        at: (f64, f64),
        /// Glyph.
        glyph: Glyph,
        /// Colour.
        color: RGBColor,
        /// Legend label.
        label: String,
    },
    /// A text label at a position.
    Label((f64, f64), String),
}

/// Where a panel's legend sits inside its plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendAt {
    /// Upper right corner.
    #[default]
    UpperRight,
    /// Upper left corner.
    UpperLeft,
    /// Lower right corner.
    LowerRight,
    /// Lower left corner.
    LowerLeft,
    /// The corner whose legend box would cover the least of the drawing (map views, where
    /// any fixed corner may hide the path): [`legend_corner`].
    Auto,
}

/// Approximate width of a legend character (px, font 12).
const LEGEND_CHAR_PX: f64 = 6.2;
/// Legend width beside the text: glyph, gaps and margins (px).
const LEGEND_EXTRA_PX: f64 = 44.0;
/// Height of one legend entry (px).
const LEGEND_ENTRY_PX: f64 = 15.0;
/// Legend height beside the entries: margins (px).
const LEGEND_PAD_PX: f64 = 16.0;
/// Points sampled along every drawn segment when judging what a legend box covers.
const COVER_SAMPLES: usize = 16;

/// The fixed corner of [`LegendAt::Auto`]: of the four, in the order upper right, upper
/// left, lower right, lower left, the first whose legend box (its size estimated from the
/// entries) covers the fewest points of the drawing (every series and shape, sampled along
/// its segments); a fixed `legend` is returned as it is.
#[must_use]
pub fn legend_corner(panel: &Panel) -> LegendAt {
    if panel.legend != LegendAt::Auto {
        return panel.legend;
    }
    let labels: Vec<&str> = panel
        .series
        .iter()
        .map(|s| s.label.as_str())
        .chain(panel.shapes.iter().filter_map(|sh| match sh {
            Shape::Marker { label, .. } => Some(label.as_str()),
            _ => None,
        }))
        .filter(|l| !l.is_empty())
        .collect();
    let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let (w, h) = plot_area();
    #[allow(clippy::cast_precision_loss)]
    let (box_w, box_h) = (
        ((chars as f64 * LEGEND_CHAR_PX + LEGEND_EXTRA_PX) / w).min(1.0),
        ((labels.len() as f64 * LEGEND_ENTRY_PX + LEGEND_PAD_PX) / h).min(1.0),
    );
    let ((x0, x1), (y0, y1)) = bounds(panel);
    let points = drawn_points(panel);
    let covered = |right: bool, upper: bool| {
        let xs = if right {
            (x1 - box_w * (x1 - x0), x1)
        } else {
            (x0, x0 + box_w * (x1 - x0))
        };
        let ys = if upper {
            (y1 - box_h * (y1 - y0), y1)
        } else {
            (y0, y0 + box_h * (y1 - y0))
        };
        count_in(&points, xs, ys)
    };
    [
        (LegendAt::UpperRight, covered(true, true)),
        (LegendAt::UpperLeft, covered(false, true)),
        (LegendAt::LowerRight, covered(true, false)),
        (LegendAt::LowerLeft, covered(false, false)),
    ]
    .into_iter()
    .min_by_key(|&(_, n)| n)
    .map_or(LegendAt::UpperRight, |(corner, _)| corner)
}

/// Points of everything a panel draws: its series sampled [`COVER_SAMPLES`] times along
/// every segment (a long straight line has two vertices but covers its whole length), the
/// shapes' vertices and markers: what a legend or a label placed over them would hide.
fn drawn_points(panel: &Panel) -> Vec<(f64, f64)> {
    let mut points: Vec<(f64, f64)> = Vec::new();
    for series in &panel.series {
        let pts = budget(&series.points);
        points.extend(pts.first());
        for pair in pts.windows(2) {
            let ((ax, ay), (bx, by)) = (pair[0], pair[1]);
            for k in 1..=COVER_SAMPLES {
                #[allow(clippy::cast_precision_loss)]
                let f = k as f64 / COVER_SAMPLES as f64;
                points.push((ax + f * (bx - ax), ay + f * (by - ay)));
            }
        }
    }
    for shape in &panel.shapes {
        match shape {
            Shape::Circle(cx, cy, r) => points.extend(circle_points(*cx, *cy, *r)),
            Shape::Rect(ax, ay, bx, by) => {
                points.extend([(*ax, *ay), (*bx, *ay), (*bx, *by), (*ax, *by)]);
            }
            Shape::Polygon(pts) => points.extend(budget(pts)),
            Shape::Marker { at, .. } | Shape::Label(at, _) => points.push(*at),
        }
    }
    points
}

/// How many of `points` lie in the box `xs` × `ys`.
fn count_in(points: &[(f64, f64)], xs: (f64, f64), ys: (f64, f64)) -> usize {
    points
        .iter()
        .filter(|&&(x, y)| (xs.0..=xs.1).contains(&x) && (ys.0..=ys.1).contains(&y))
        .count()
}

/// Most obstacles labelled in the top view of `path.svg`. With more obstacles than this, the
/// view fits the path and the arm instead of every obstacle, only the obstacles in view are
/// drawn and the ones nearest the tool path labelled (each label placement counts the drawn
/// points, and a label per obstacle would not fit).
const MAX_PLACED_LABELS: usize = 64;
/// Most obstacles named in the section's "not cut" title (a longer title is cut off at the
/// canvas edge); beyond it they are counted.
const MAX_NAMED_IN_TITLE: usize = 1;
/// Height of a label of font 12 (px).
const LABEL_HEIGHT_PX: f64 = 14.0;
/// Gap between a shape and its label (px).
const LABEL_GAP_PX: f64 = 3.0;

/// Moves every label `labels[i] = (shape index of a Label, (min x, min y, max x, max y)
/// of the shape it names)` beside its shape: right, left, above or below it, whichever
/// covers the fewest drawn points of the panel (ties in that order). Labels are drawn from
/// their top-left corner.
fn place_labels(panel: &mut Panel, labels: &[(usize, [f64; 4])]) {
    let ((x0, x1), (y0, y1)) = bounds(panel);
    let (w, h) = plot_area();
    let (ux, uy) = ((x1 - x0) / w, (y1 - y0) / h);
    let points = drawn_points(panel);
    for &(i, [bx0, by0, bx1, by1]) in labels {
        let Some(Shape::Label(_, text)) = panel.shapes.get(i) else {
            continue;
        };
        #[allow(clippy::cast_precision_loss)]
        let (tw, th) = (
            text.chars().count() as f64 * LEGEND_CHAR_PX * ux,
            LABEL_HEIGHT_PX * uy,
        );
        let (gx, gy) = (LABEL_GAP_PX * ux, LABEL_GAP_PX * uy);
        let (cx, cy) = (0.5 * (bx0 + bx1), 0.5 * (by0 + by1));
        // Top-left corners: right, left, above, below.
        let candidates = [
            (bx1 + gx, cy + 0.5 * th),
            (bx0 - gx - tw, cy + 0.5 * th),
            (cx - 0.5 * tw, by1 + gy + th),
            (cx - 0.5 * tw, by0 - gy),
        ];
        let best = candidates
            .iter()
            .copied()
            .min_by_key(|&(lx, ly)| count_in(&points, (lx, lx + tw), (ly - th, ly)));
        if let (Some(at), Some(Shape::Label(pos, _))) = (best, panel.shapes.get_mut(i)) {
            *pos = at;
        }
    }
}

/// The extent `(min x, min y, max x, max y)` of a filled shape; `None` for markers and
/// labels.
fn shape_extent(shape: &Shape) -> Option<[f64; 4]> {
    match shape {
        Shape::Circle(x, y, r) => Some([x - r, y - r, x + r, y + r]),
        Shape::Rect(ax, ay, bx, by) => Some([ax.min(*bx), ay.min(*by), ax.max(*bx), ay.max(*by)]),
        Shape::Polygon(pts) => pts.iter().fold(None, |acc, &(x, y)| {
            Some(acc.map_or([x, y, x, y], |[a, b, c, d]: [f64; 4]| {
                [a.min(x), b.min(y), c.max(x), d.max(y)]
            }))
        }),
        Shape::Marker { .. } | Shape::Label(..) => None,
    }
}

/// One panel: title, axis labels, series, shapes; `equal` keeps x and y to one scale.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// x-axis label (with unit).
    pub x_label: String,
    /// y-axis label (with unit).
    pub y_label: String,
    /// Series.
    pub series: Vec<Series>,
    /// Shapes: filled ones are drawn under the series, markers and labels over them.
    pub shapes: Vec<Shape>,
    /// Equal axis scales (map views).
    pub equal: bool,
    /// Legend position inside the plotting area.
    pub legend: LegendAt,
    /// Room for the legend: this fraction of the x range is added on the right (time plots
    /// keep their legend right of the curves' end).
    pub legend_room: f64,
    /// Fixed axis ranges `((x0, x1), (y0, y1))`; `None` fits the content. What lies outside
    /// is clipped.
    pub window: Option<((f64, f64), (f64, f64))>,
}

/// The data palette (Tableau 10); joint `j` takes `PALETTE[j % 8]` everywhere.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Colour of limit and reference lines.
const LIMIT_GREY: RGBColor = RGBColor(60, 60, 60);
/// Colour of obstacles.
const OBSTACLE_GREY: RGBColor = RGBColor(175, 175, 175);
/// Colour of violations.
const VIOLATION_RED: RGBColor = RGBColor(200, 0, 0);

/// Width of one panel (px).
const PANEL_WIDTH: u32 = 860;
/// Height of one panel (px).
const PANEL_HEIGHT: u32 = 380;
/// Pixel subdivisions: the chart is drawn this many times larger and shown at its size, so
/// coordinates land on 1/`SUBPIXEL` px (plotters' backends round to whole pixels).
pub const SUBPIXEL: u32 = 4;
/// Fraction of the data range added on each side of a panel.
const MARGIN_FRACTION: f64 = 0.05;
/// Most points kept per series (evenly strided, the last one kept): the SVG size budget.
pub const MAX_SERIES_POINTS: usize = 400;
/// Points of a circle's outline.
const CIRCLE_POINTS: usize = 48;
/// Values of larger magnitude are not plotted (an axis over them would overflow).
pub const MAX_PLOTTED_MAGNITUDE: f64 = 1e150;
/// Smallest axis span, relative to the magnitude of its centre (and absolute, below 1).
const MIN_RELATIVE_SPAN: f64 = 1e-9;
/// Samples of the trajectory drawn in every time plot (spread over the segments, both ends
/// of every segment included).
pub const PLOT_SAMPLES: usize = 400;

fn px(v: u32) -> u32 {
    v * SUBPIXEL
}

fn px_i(v: i32) -> i32 {
    v * i32::try_from(SUBPIXEL).unwrap_or(1)
}

fn plottable(x: f64, y: f64) -> bool {
    x.abs() <= MAX_PLOTTED_MAGNITUDE && y.abs() <= MAX_PLOTTED_MAGNITUDE
}

/// At most [`MAX_SERIES_POINTS`] plottable points of `points`, evenly strided, last kept.
fn budget(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let kept: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(x, y)| plottable(x, y))
        .collect();
    if kept.len() <= MAX_SERIES_POINTS {
        return kept;
    }
    let stride = kept.len().div_ceil(MAX_SERIES_POINTS - 1);
    let mut out: Vec<(f64, f64)> = kept.iter().copied().step_by(stride).collect();
    if let Some(&last) = kept.last() {
        out.push(last);
    }
    out
}

fn circle_points(cx: f64, cy: f64, r: f64) -> Vec<(f64, f64)> {
    (0..=CIRCLE_POINTS)
        .map(|i| {
            #[allow(clippy::cast_precision_loss)]
            let a = i as f64 / CIRCLE_POINTS as f64 * std::f64::consts::TAU;
            (cx + r * a.cos(), cy + r * a.sin())
        })
        .collect()
}

fn widen((lo, hi): (f64, f64)) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let centre = 0.5 * (lo + hi);
    let span = (hi - lo).max(MIN_RELATIVE_SPAN * centre.abs().max(1.0));
    let half = 0.5 * span * (1.0 + 2.0 * MARGIN_FRACTION);
    (centre - half, centre + half)
}

/// Axis ranges of a panel, in closed form from its plottable values.
fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    if let Some(window) = panel.window {
        return window;
    }
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    let mut add = |x: f64, y: f64| {
        if plottable(x, y) {
            xs = (xs.0.min(x), xs.1.max(x));
            ys = (ys.0.min(y), ys.1.max(y));
        }
    };
    for s in panel.series.iter().filter(|s| s.bounded) {
        for &(x, y) in &s.points {
            add(x, y);
        }
    }
    for shape in &panel.shapes {
        match shape {
            Shape::Circle(x, y, r) => {
                add(x - r, y - r);
                add(x + r, y + r);
            }
            Shape::Rect(x0, y0, x1, y1) => {
                add(*x0, *y0);
                add(*x1, *y1);
            }
            Shape::Polygon(pts) => pts.iter().for_each(|&(x, y)| add(x, y)),
            Shape::Marker { at, .. } | Shape::Label(at, _) => add(at.0, at.1),
        }
    }
    let (mut xr, mut yr) = (widen(xs), widen(ys));
    if panel.legend_room.is_finite() && panel.legend_room > 0.0 {
        xr.1 += (xr.1 - xr.0) * panel.legend_room.min(1.0);
    }
    if panel.equal {
        let (w, h) = plot_area();
        let aspect = w / h;
        let (cx, cy) = ((xr.0 + xr.1) / 2.0, (yr.0 + yr.1) / 2.0);
        let half_w = ((xr.1 - xr.0) / 2.0).max((yr.1 - yr.0) / 2.0 * aspect);
        let half_h = half_w / aspect;
        xr = (cx - half_w, cx + half_w);
        yr = (cy - half_h, cy + half_h);
    }
    (xr, yr)
}

/// Margin around a chart (px, before [`SUBPIXEL`]).
const CHART_MARGIN: u32 = 12;
/// Height of the x label area (px).
const X_LABEL_AREA: u32 = 40;
/// Width of the y label area (px).
const Y_LABEL_AREA: u32 = 66;
/// Height of the caption (px).
const CAPTION_HEIGHT: u32 = 28;

/// Width and height of a panel's plotting area (px), for equal scales.
fn plot_area() -> (f64, f64) {
    (
        f64::from(PANEL_WIDTH - 2 * CHART_MARGIN - Y_LABEL_AREA),
        f64::from(PANEL_HEIGHT - 2 * CHART_MARGIN - X_LABEL_AREA - CAPTION_HEIGHT),
    )
}

/// Decimals of the tick labels of an axis spanning `span`: about two significant digits of
/// a tenth of the span.
fn tick_decimals(span: f64) -> usize {
    let step = span / 10.0;
    if !(step.is_finite() && step > 0.0) {
        return 0;
    }
    let d = -step.log10().floor();
    if d <= 0.0 {
        0
    } else {
        // `d` is at most ~330 for a positive finite step.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let d = d as usize;
        d.min(12)
    }
}

/// Why a plot was not drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// plotters failed drawing a panel (or the canvas, `panel` empty).
    #[error("drawing the plot panel `{panel}` failed: {reason}")]
    Draw {
        /// Title of the panel.
        panel: String,
        /// plotters' message.
        reason: String,
    },
    /// More panels than one SVG can stack.
    #[error("{panels} plot panels exceed the most one SVG stacks, {limit}")]
    TooManyPanels {
        /// Panels asked for.
        panels: usize,
        /// Most panels.
        limit: usize,
    },
    /// The arm's geometry could not be computed at a sampled configuration.
    #[error("arm geometry for a plot: {0}")]
    Kinematics(#[from] dh_kin::KinError),
    /// The trajectory could not be sampled for a plot.
    #[error("sampling the trajectory for a plot: {0}")]
    Sample(#[from] quintic::QuinticError),
}

impl PlotError {
    fn kinematics(e: dh_kin::KinError) -> Self {
        Self::Kinematics(e)
    }
}

/// Most panels one SVG stacks (its height stays within `u32` pixels).
pub const MAX_PANELS: usize = 1000;

/// Draws panels stacked vertically into one SVG document.
///
/// # Errors
/// [`PlotError`] when plotters fails or there are more than [`MAX_PANELS`] panels.
pub fn render(panels: &[Panel]) -> Result<String, PlotError> {
    if panels.len() > MAX_PANELS {
        return Err(PlotError::TooManyPanels {
            panels: panels.len(),
            limit: MAX_PANELS,
        });
    }
    let canvas = |e: DrawingAreaErrorKind<std::io::Error>| PlotError::Draw {
        panel: String::new(),
        reason: e.to_string(),
    };
    let mut svg = String::new();
    let rows = u32::try_from(panels.len().max(1)).unwrap_or(1);
    let (w, h) = (PANEL_WIDTH, PANEL_HEIGHT * rows);
    {
        let root = SVGBackend::with_string(&mut svg, (px(w), px(h))).into_drawing_area();
        root.fill(&WHITE).map_err(canvas)?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_panel(panel, area).map_err(|e| PlotError::Draw {
                panel: panel.title.clone(),
                reason: e.to_string(),
            })?;
        }
        root.present().map_err(canvas)?;
    }
    // Shown at its size: the drawing's units are 1/SUBPIXEL px.
    let svg = svg.replacen(
        &format!("width=\"{}\" height=\"{}\"", px(w), px(h)),
        &format!("width=\"{w}\" height=\"{h}\""),
        1,
    );
    Ok(svg.replace(
        DASH_MARK_ATTR,
        &format!("stroke-dasharray=\"{} {}\"", px(6), px(4)),
    ))
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn font(size: u32) -> (&'static str, u32) {
    ("sans-serif", px(size))
}

fn style(color: RGBColor, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: color.to_rgba(),
        filled: false,
        stroke_width: px(width),
    }
}

/// Opacity that marks a line to be dashed: plotters draws a dashed series as one element
/// per dash (tens of kilobytes per limit line), so a dashed line is drawn solid with this
/// opacity and [`render`] turns the mark into an SVG `stroke-dasharray`.
const DASH_MARK_OPACITY: f64 = 0.999;
/// The SVG attribute a dash mark is written as (before the mark is replaced).
const DASH_MARK_ATTR: &str = "opacity=\"0.999\"";

fn dashed_style(color: RGBColor, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: color.mix(DASH_MARK_OPACITY),
        filled: false,
        stroke_width: px(width),
    }
}

#[allow(clippy::too_many_lines)]
fn draw_panel(panel: &Panel, area: &Area<'_>) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let ((x0, x1), (y0, y1)) = bounds(panel);
    let (xd, yd) = (tick_decimals(x1 - x0), tick_decimals(y1 - y0));
    let x_fmt = move |v: &f64| display::fixed(*v, xd);
    let y_fmt = move |v: &f64| display::fixed(*v, yd);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, font(16))
        .margin(px(CHART_MARGIN))
        .x_label_area_size(px(X_LABEL_AREA))
        .y_label_area_size(px(Y_LABEL_AREA))
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_labels(10)
        .y_labels(8)
        .max_light_lines(1)
        .label_style(font(12))
        .axis_desc_style(font(13))
        .bold_line_style(RGBColor(225, 225, 225).stroke_width(px(1)))
        .light_line_style(RGBColor(240, 240, 240).stroke_width(px(1)))
        .axis_style(RGBColor(80, 80, 80).stroke_width(px(1)))
        .draw()?;
    let fill = OBSTACLE_GREY.mix(0.7).filled();
    for shape in &panel.shapes {
        match shape {
            Shape::Circle(cx, cy, r) => {
                chart.draw_series(std::iter::once(Polygon::new(
                    circle_points(*cx, *cy, *r),
                    fill,
                )))?;
            }
            Shape::Rect(ax, ay, bx, by) => {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(*ax, *ay), (*bx, *by)],
                    fill,
                )))?;
            }
            Shape::Polygon(pts) => {
                chart.draw_series(std::iter::once(Polygon::new(budget(pts), fill)))?;
            }
            Shape::Marker { .. } | Shape::Label(..) => {}
        }
    }
    let mut next = 0;
    for s in &panel.series {
        let color = s.color.unwrap_or_else(|| {
            next += 1;
            PALETTE[(next - 1) % PALETTE.len()]
        });
        let st = style(color, s.width);
        let pts = budget(&s.points);
        let drawn = match s.stroke {
            Stroke::Solid => chart.draw_series(LineSeries::new(pts, st))?,
            Stroke::Dashed => {
                chart.draw_series(LineSeries::new(pts, dashed_style(color, s.width)))?
            }
            Stroke::Dots => chart.draw_series(
                pts.into_iter()
                    .map(|p| Circle::new(p, px(s.width + 1), color.filled())),
            )?,
        };
        if !s.label.is_empty() {
            let dashed = s.stroke == Stroke::Dashed;
            drawn.label(s.label.clone()).legend(move |(x, y)| {
                let pts = vec![(x, y), (x + px_i(18), y)];
                PathElement::new(
                    pts,
                    if dashed {
                        dashed_style(color, 2)
                    } else {
                        style(color, 2)
                    },
                )
            });
        }
    }
    for shape in &panel.shapes {
        match shape {
            Shape::Marker {
                at,
                glyph,
                color,
                label,
            } => {
                if !plottable(at.0, at.1) {
                    continue;
                }
                let c = *color;
                let size = px(6);
                let drawn = match glyph {
                    Glyph::Dot => {
                        chart.draw_series(std::iter::once(Circle::new(*at, size, c.filled())))?
                    }
                    Glyph::Triangle => chart.draw_series(std::iter::once(TriangleMarker::new(
                        *at,
                        size,
                        c.filled(),
                    )))?,
                    Glyph::Cross => chart.draw_series(std::iter::once(Cross::new(
                        *at,
                        size,
                        c.stroke_width(px(3)),
                    )))?,
                };
                if !label.is_empty() {
                    let g = *glyph;
                    drawn.label(label.clone()).legend(move |(x, y)| {
                        let at = (x + px_i(8), y);
                        let e: DynElement<'static, SVGBackend<'_>, (i32, i32)> = match g {
                            Glyph::Dot => Circle::new(at, px(5), c.filled()).into_dyn(),
                            Glyph::Triangle => {
                                TriangleMarker::new(at, px(5), c.filled()).into_dyn()
                            }
                            Glyph::Cross => Cross::new(at, px(5), c.stroke_width(px(3))).into_dyn(),
                        };
                        e
                    });
                }
            }
            Shape::Label(at, text) if plottable(at.0, at.1) => {
                chart.draw_series(std::iter::once(Text::new(
                    text.clone(),
                    *at,
                    font(12).into_font().color(&BLACK),
                )))?;
            }
            _ => {}
        }
    }
    let position = match legend_corner(panel) {
        LegendAt::UpperRight | LegendAt::Auto => SeriesLabelPosition::UpperRight,
        LegendAt::UpperLeft => SeriesLabelPosition::UpperLeft,
        LegendAt::LowerRight => SeriesLabelPosition::LowerRight,
        LegendAt::LowerLeft => SeriesLabelPosition::LowerLeft,
    };
    chart
        .configure_series_labels()
        .position(position)
        .margin(px(6))
        .legend_area_size(px(26))
        .label_font(font(12))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150).stroke_width(px(1)))
        .draw()?;
    Ok(())
}

/// One drawn instant: global time, segment and time within the segment. The end of a
/// segment and the start of the next are two instants at one time, so a jerk (or, in via
/// motion, nothing else) that jumps there is drawn as a vertical step.
#[derive(Debug, Clone, Copy)]
struct Instant {
    t: f64,
    seg: usize,
    local: f64,
}

/// The instants drawn in every time plot: about [`PLOT_SAMPLES`] in all, spread over the
/// segments in proportion to their durations, both ends of every segment included.
fn instants(o: &Outcome) -> Vec<Instant> {
    let traj = &o.trajectory;
    let total = traj.total_duration();
    let starts = traj.segment_starts();
    let mut out = Vec::with_capacity(PLOT_SAMPLES + 2 * starts.len());
    for (seg, (segment, &start)) in traj.segments().iter().zip(starts).enumerate() {
        let h = segment.duration();
        let share = if total > 0.0 { h / total } else { 0.0 };
        #[allow(
            clippy::cast_precision_loss,
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss
        )]
        let n = ((share * PLOT_SAMPLES as f64).ceil() as usize).clamp(2, PLOT_SAMPLES);
        for i in 0..n {
            #[allow(clippy::cast_precision_loss)]
            let local = h * i as f64 / (n - 1) as f64;
            out.push(Instant {
                t: start + local,
                seg,
                local,
            });
        }
    }
    out
}

/// Every joint's derivative of `order` (0 position, 1 velocity, 2 acceleration, 3 jerk;
/// SI) at an instant, from its segment's quintics.
fn joint_values(o: &Outcome, at: Instant, order: usize) -> Vec<f64> {
    o.trajectory
        .segments()
        .get(at.seg)
        .map_or_else(Vec::new, |seg| {
            seg.joints()
                .iter()
                .map(|q| match order {
                    0 => q.position(at.local),
                    1 => q.velocity(at.local),
                    2 => q.acceleration(at.local),
                    _ => q.jerk(at.local),
                })
                .collect()
        })
}

/// Joint `j`'s jerk (rad/s³) at `t`, from the segment's quintic.
pub(crate) fn jerk_at(o: &Outcome, t: f64, j: usize) -> f64 {
    let traj = &o.trajectory;
    let starts = traj.segment_starts();
    let i = starts
        .partition_point(|&s| s <= t)
        .saturating_sub(1)
        .min(traj.segments().len().saturating_sub(1));
    traj.segments()
        .get(i)
        .and_then(|seg| seg.joints().get(j))
        .map_or(0.0, |q| q.jerk(t - starts[i]))
}

/// Whether a GA ran for this outcome (`ga.svg` is drawn only then).
#[must_use]
pub fn ga_ran(o: &Outcome) -> bool {
    o.timing
        .segments
        .iter()
        .any(|seg| seg.ga.iter().any(|g| !g.best_so_far.is_empty()))
}

fn to_file(o: &Outcome, p: DVec3) -> DVec3 {
    p / o.scenario.units.length.metres()
}

/// Arm points at `q` (file units): the link points and the tool point.
fn arm_at(o: &Outcome, q: &[f64]) -> Result<Vec<DVec3>, PlotError> {
    let mut pts = o
        .robot
        .chain()
        .link_points(q)
        .map_err(PlotError::kinematics)?;
    let tool = o.robot.tool_position(q).map_err(PlotError::kinematics)?;
    if pts.last().is_none_or(|&l| (l - tool).length() > 0.0) {
        pts.push(tool);
    }
    Ok(pts.into_iter().map(|p| to_file(o, p)).collect())
}

/// The z interval (file units) in which the vertical line through `(x, y)` meets
/// `obstacle` (file units), if it does.
fn vertical_cut(obstacle: &Obstacle, k: f64, x: f64, y: f64) -> Option<(f64, f64)> {
    match *obstacle {
        Obstacle::Sphere { center, radius } => {
            let (c, r) = (center * k, radius * k);
            let d2 = (x - c.x).powi(2) + (y - c.y).powi(2);
            (d2 <= r * r).then(|| {
                let h = (r * r - d2).sqrt();
                (c.z - h, c.z + h)
            })
        }
        Obstacle::Cylinder {
            center,
            radius,
            height,
        } => {
            let (c, r, hh) = (center * k, radius * k, 0.5 * height * k);
            ((x - c.x).powi(2) + (y - c.y).powi(2) <= r * r).then_some((c.z - hh, c.z + hh))
        }
        Obstacle::Box {
            center,
            half_extents,
        } => {
            let (lo, hi) = ((center - half_extents) * k, (center + half_extents) * k);
            (x >= lo.x && x <= hi.x && y >= lo.y && y <= hi.y).then_some((lo.z, hi.z))
        }
        // The ground is drawn as its own line in the section, not as a cut.
        Obstacle::Ground { .. } => None,
    }
}

fn obstacle_center(obstacle: &Obstacle) -> DVec3 {
    match *obstacle {
        Obstacle::Sphere { center, .. }
        | Obstacle::Cylinder { center, .. }
        | Obstacle::Box { center, .. } => center,
        Obstacle::Ground { height } => DVec3::new(0.0, 0.0, height),
    }
}

/// Top-view shape of an obstacle (file units); `None` for the ground (it is everywhere).
fn top_shape(obstacle: &Obstacle, k: f64) -> Option<Shape> {
    Some(match *obstacle {
        Obstacle::Sphere { center: c, radius }
        | Obstacle::Cylinder {
            center: c, radius, ..
        } => Shape::Circle(c.x * k, c.y * k, radius * k),
        Obstacle::Box {
            center: c,
            half_extents: h,
        } => {
            let (lo, hi) = ((c - h) * k, (c + h) * k);
            Shape::Rect(lo.x, lo.y, hi.x, hi.y)
        }
        Obstacle::Ground { .. } => return None,
    })
}

/// Top-view shapes and `obstacles[i]` labels of every obstacle of `s` (file units, `k` =
/// file units per metre).
pub(crate) fn obstacle_shapes_top(s: &crate::scenario::Scenario, k: f64) -> Vec<Shape> {
    let mut out = Vec::new();
    for (i, ob) in s.obstacles.iter().enumerate() {
        if let Some(shape) = top_shape(ob, k) {
            out.push(shape);
            let c = obstacle_center(ob) * k;
            out.push(Shape::Label((c.x, c.y), format!("obstacles[{i}]")));
        }
    }
    out
}

/// Instants worth marking: least clearance, and violations with where they happen.
struct Moments {
    /// Time of the least whole-arm clearance, with the clearance (m).
    least: Option<(f64, f64)>,
    /// Violations: time, a short label, and the arm point where it happens (m) when it is
    /// not the tool point.
    violations: Vec<(f64, String, Option<DVec3>)>,
}

/// The point of arm piece `piece` nearest `obstacles[obstacle]` at time `t` (m), as
/// verification finds it ([`apf_plan::certify::segment_minimum`]).
fn arm_place(o: &Outcome, t: f64, piece: Option<usize>, obstacle: usize) -> Option<DVec3> {
    let fields = crate::run::obstacle_fields(&o.scenario.obstacles).ok()?;
    let field = fields.get(obstacle)?;
    let q = o.trajectory.sample_at(t).position;
    let pts = o.robot.chain().link_points(&q).ok()?;
    let i = piece?;
    let (a, b) = (*pts.get(i)?, *pts.get(i + 1)?);
    Some(apf_plan::certify::segment_minimum(field.as_ref(), a, b).point)
}

fn moments(o: &Outcome) -> Moments {
    let v = &o.verification;
    let f = Format::new(o.scenario.units);
    // The findings of verification ([`crate::verify::Verification::findings`]), each with a
    // short label.
    let violations = v
        .findings(o.scenario.units)
        .into_iter()
        .map(|finding| {
            let t = finding.site.time();
            let joint = match finding.site {
                Site::Joint { joint, .. } => joint + 1,
                Site::Approach { .. } | Site::Tool { .. } => 0,
            };
            let (obstacle, piece) = match finding.site {
                Site::Approach {
                    contact: Contact::Obstacle { obstacle, piece },
                    ..
                } => (obstacle, piece),
                _ => (0, None),
            };
            let depth = match finding.site {
                Site::Approach { sampled, .. } => f.length(-sampled),
                Site::Joint { .. } | Site::Tool { .. } => String::new(),
            };
            let collision = finding.evidence == Evidence::Collision;
            match finding.check {
                Check::ArmClearance => (
                    t,
                    match finding.evidence {
                        Evidence::Collision => {
                            format!("collision with obstacles[{obstacle}], depth {depth}")
                        }
                        Evidence::Violated => format!("arm too close to obstacles[{obstacle}]"),
                        _ => format!("may touch obstacles[{obstacle}]"),
                    },
                    arm_place(o, t, piece, obstacle),
                ),
                Check::ToolClearance => {
                    (t, format!("tool too close to obstacles[{obstacle}]"), None)
                }
                Check::Ground | Check::SelfCollision => {
                    let what = if finding.check == Check::Ground {
                        "the ground"
                    } else {
                        "itself"
                    };
                    let label = if collision {
                        format!("arm meets {what}, depth {depth}")
                    } else {
                        format!("arm may touch {what}")
                    };
                    (t, label, None)
                }
                Check::Position => (t, format!("joint {joint} beyond its position limits"), None),
                Check::ToolTilt => (t, "tool tilted beyond its limit".to_string(), None),
                _ => {
                    let name = match finding.check {
                        Check::Velocity => "velocity",
                        Check::Acceleration => "acceleration",
                        _ => "jerk",
                    };
                    (t, format!("joint {joint} {name} over its limit"), None)
                }
            }
        })
        .collect();
    Moments {
        least: v.links.map(|a| (a.time, a.clearance)),
        violations,
    }
}

/// `path.svg`: the executed tool path in a top view and in a vertical section along it.
#[allow(clippy::too_many_lines)]
fn path_plot(o: &Outcome, times: &[Instant]) -> Result<String, PlotError> {
    let s = &o.scenario;
    let f = Format::new(s.units);
    let lu = f.length_unit();
    let k = 1.0 / s.units.length.metres();
    let mut tool = Vec::with_capacity(times.len());
    for &at in times {
        let q = joint_values(o, at, 0);
        tool.push(to_file(
            o,
            o.robot.tool_position(&q).map_err(PlotError::kinematics)?,
        ));
    }
    let m = moments(o);
    let total = o.trajectory.total_duration();
    let mut arms: Vec<(String, f64, RGBColor)> = vec![
        ("arm at the start".into(), 0.0, RGBColor(44, 160, 44)),
        ("arm at the goal".into(), total, RGBColor(148, 103, 189)),
    ];
    if let Some((t, c)) = m.least {
        arms.push((
            format!(
                "arm at least clearance ({}, t = {})",
                f.length(c),
                display::time(t)
            ),
            t,
            RGBColor(255, 127, 14),
        ));
    }
    let tool_at = |t: f64| -> Result<DVec3, PlotError> {
        let q = o.trajectory.sample_at(t).position;
        Ok(to_file(
            o,
            o.robot.tool_position(&q).map_err(PlotError::kinematics)?,
        ))
    };

    // Top view.
    let mut top = Panel {
        title: "executed tool path, top view".into(),
        x_label: format!("x ({lu})"),
        y_label: format!("y ({lu})"),
        equal: true,
        legend: LegendAt::Auto,
        ..Panel::default()
    };
    // Obstacles (index, shape, centre, extent), added once everything else is in.
    let mut top_obstacles: Vec<(usize, Shape, DVec3, [f64; 4])> = s
        .obstacles
        .iter()
        .enumerate()
        .filter_map(|(i, ob)| {
            let shape = top_shape(ob, k)?;
            let c = obstacle_center(ob) * k;
            let extent = shape_extent(&shape).unwrap_or([c.x, c.y, c.x, c.y]);
            Some((i, shape, c, extent))
        })
        .collect();
    for (label, t, color) in &arms {
        let q = o.trajectory.sample_at(*t).position;
        let pts = arm_at(o, &q)?;
        // The arms set the view too: their base is in sight, not cut off at an edge.
        top.series.push(
            Series::line(label.clone(), pts.iter().map(|p| (p.x, p.y)).collect())
                .colored(*color)
                .styled(Stroke::Solid, 3),
        );
    }
    top.series.push(
        Series::line(
            "path points",
            o.path.iter().map(|p| (p.x * k, p.y * k)).collect(),
        )
        .colored(RGBColor(120, 120, 120))
        .styled(Stroke::Dots, 1),
    );
    top.series.push(
        Series::line(
            "executed tool path",
            tool.iter().map(|p| (p.x, p.y)).collect(),
        )
        .colored(PALETTE[0]),
    );

    // Section along the path: horizontal arc length s, height z.
    let mut along = Vec::with_capacity(tool.len());
    let mut acc = 0.0;
    for (i, p) in tool.iter().enumerate() {
        if i > 0 {
            acc += (p.truncate() - tool[i - 1].truncate()).length();
        }
        along.push(acc);
    }
    let mut section = Panel {
        title: "vertical section along the tool path (obstacles as the section cuts them)".into(),
        x_label: format!("horizontal distance along the path ({lu})"),
        y_label: format!("z ({lu})"),
        equal: true,
        legend: LegendAt::Auto,
        ..Panel::default()
    };
    let mut not_cut = Vec::new();
    for (i, ob) in s.obstacles.iter().enumerate() {
        let mut cut_any = false;
        let mut run: Vec<(f64, f64, f64)> = Vec::new();
        let flush = |run: &mut Vec<(f64, f64, f64)>, section: &mut Panel| {
            if run.is_empty() {
                return;
            }
            let mut poly: Vec<(f64, f64)> = run.iter().map(|&(s, _, hi)| (s, hi)).collect();
            poly.extend(run.iter().rev().map(|&(s, lo, _)| (s, lo)));
            if run.len() == 1 {
                // A cut at a single sample: a thin sliver one sample wide.
                let (s0, lo, hi) = run[0];
                poly = vec![(s0, lo), (s0, hi)];
            }
            let mid = run[run.len() / 2];
            section.shapes.push(Shape::Polygon(poly));
            section
                .shapes
                .push(Shape::Label((mid.0, mid.2), format!("obstacles[{i}]")));
            run.clear();
        };
        for (p, &sx) in tool.iter().zip(&along) {
            match vertical_cut(ob, k, p.x, p.y) {
                Some((lo, hi)) => {
                    cut_any = true;
                    run.push((sx, lo, hi));
                }
                None => flush(&mut run, &mut section),
            }
        }
        flush(&mut run, &mut section);
        if !cut_any {
            not_cut.push(format!("obstacles[{i}]"));
        }
    }
    if not_cut.len() > MAX_NAMED_IN_TITLE {
        section.title = format!("{}; {} obstacles not cut", section.title, not_cut.len());
    } else if !not_cut.is_empty() {
        section.title = format!("{}; not cut: {}", section.title, not_cut.join(", "));
    }
    section.series.push(
        Series::line(
            "executed tool path",
            tool.iter().zip(&along).map(|(p, &sx)| (sx, p.z)).collect(),
        )
        .colored(PALETTE[0]),
    );
    let along_at = |t: f64| -> f64 {
        let i = times
            .partition_point(|x| x.t < t)
            .min(along.len().saturating_sub(1));
        along.get(i).copied().unwrap_or(0.0)
    };
    // (time, glyph, colour, legend label, arm point in the top view instead of the tool)
    let mut marks: Vec<(f64, Glyph, RGBColor, String, Option<DVec3>)> = vec![
        (0.0, Glyph::Dot, RGBColor(44, 160, 44), "start".into(), None),
        (
            total,
            Glyph::Triangle,
            RGBColor(148, 103, 189),
            "goal".into(),
            None,
        ),
    ];
    if let Some((t, _)) = m.least {
        marks.push((t, Glyph::Dot, RGBColor(255, 127, 14), String::new(), None));
    }
    for (t, what, place) in &m.violations {
        marks.push((
            *t,
            Glyph::Cross,
            VIOLATION_RED,
            format!("{what} (t = {})", display::time(*t)),
            *place,
        ));
    }
    for (t, glyph, color, label, place) in marks {
        let p = tool_at(t)?;
        let top_at = place.map_or(p, |q| to_file(o, q));
        top.shapes.push(Shape::Marker {
            at: (top_at.x, top_at.y),
            glyph,
            color,
            label: label.clone(),
        });
        section.shapes.push(Shape::Marker {
            at: (along_at(t), p.z),
            glyph,
            color,
            label,
        });
    }
    let all = top_obstacles.len();
    if all > MAX_PLACED_LABELS {
        // Many obstacles: the view fits the path, the arms and the marks; the obstacles in
        // it are drawn, the ones nearest the tool path labelled, the others left out.
        let window = bounds(&top);
        top.window = Some(window);
        let ((x0, x1), (y0, y1)) = window;
        top_obstacles.retain(|(.., e)| e[2] >= x0 && e[0] <= x1 && e[3] >= y0 && e[1] <= y1);
        let probe = budget(&tool.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>());
        let gap = |c: DVec3| {
            probe
                .iter()
                .map(|&(x, y)| (x - c.x).hypot(y - c.y))
                .fold(f64::INFINITY, f64::min)
        };
        top_obstacles.sort_by(|a, b| gap(a.2).total_cmp(&gap(b.2)));
        top.title = format!(
            "{}; {} of {all} obstacles in view",
            top.title,
            top_obstacles.len()
        );
    }
    let mut top_labels = Vec::new();
    for (n, (i, shape, c, extent)) in top_obstacles.into_iter().enumerate() {
        top.shapes.push(shape);
        if n < MAX_PLACED_LABELS {
            top_labels.push((top.shapes.len(), extent));
            top.shapes
                .push(Shape::Label((c.x, c.y), format!("obstacles[{i}]")));
        }
    }
    place_labels(&mut top, &top_labels);
    render(&[top, section])
}

/// Room kept right of the curves of a time plot for its legend (fraction of the x range).
const TIME_LEGEND_ROOM: f64 = 0.24;
/// Pieces of a limit line shared by several joints: the pieces take the joints' colours in
/// turn, each drawn over [`SHARED_DASH_FILL`] of its length.
const SHARED_LIMIT_PIECES: usize = 30;
/// Drawn fraction of each piece of a shared limit line.
const SHARED_DASH_FILL: f64 = 0.6;
/// Two curves (or limits) closer than this (relative to the larger magnitude, at least 1)
/// are the same.
const SAME_VALUE: f64 = 1e-9;

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_VALUE * a.abs().max(b.abs()).max(1.0)
}

/// Legend labels of `joints` (0-based; `curves[i]` is joint `joints[i]`'s): `joint 1`..; a
/// joint whose curve equals an earlier one's is labelled `joint 5 (= joint 1)` so that the
/// hidden curve is named.
fn joint_labels(joints: &[usize], curves: &[Vec<(f64, f64)>]) -> Vec<String> {
    (0..curves.len())
        .map(|i| {
            let twin = (0..i).find(|&k| {
                curves[k].len() == curves[i].len()
                    && curves[k]
                        .iter()
                        .zip(&curves[i])
                        .all(|(a, b)| same(a.1, b.1))
            });
            match twin {
                Some(k) => format!("joint {} (= joint {})", joints[i] + 1, joints[k] + 1),
                None => format!("joint {}", joints[i] + 1),
            }
        })
        .collect()
}

/// A panel of one curve per joint (joint `j` in `PALETTE[j]`) over the instants.
fn joint_panel(
    title: String,
    y_label: String,
    times: &[Instant],
    value: &dyn Fn(Instant, usize) -> f64,
    joints: &[usize],
) -> Panel {
    let curves: Vec<Vec<(f64, f64)>> = joints
        .iter()
        .map(|&j| times.iter().map(|&at| (at.t, value(at, j))).collect())
        .collect();
    let labels = joint_labels(joints, &curves);
    let series = curves
        .into_iter()
        .zip(labels)
        .zip(joints)
        .map(|((c, label), &j)| Series::line(label, c).colored(PALETTE[j % PALETTE.len()]))
        .collect();
    Panel {
        title,
        x_label: "t (s)".into(),
        y_label,
        series,
        legend: LegendAt::UpperRight,
        legend_room: TIME_LEGEND_ROOM,
        ..Panel::default()
    }
}

/// `joints.svg`: joint positions, each joint's limits dashed in its colour (a limit shared
/// by several joints in their colours in turn).
fn joints_plot(o: &Outcome, times: &[Instant]) -> Result<String, PlotError> {
    let f = Format::new(o.scenario.units);
    let dof = o.robot.dof();
    let total = o.trajectory.total_duration();
    let a = o.scenario.units.angle.radians();
    let mut panel = joint_panel(
        "joint positions (dashed: each joint's limits in its colour)".into(),
        format!("q ({})", f.angle_unit()),
        times,
        &|at, j| joint_values(o, at, 0).get(j).map_or(f64::NAN, |q| q / a),
        &(0..dof).collect::<Vec<_>>(),
    );
    // Limits grouped by value: (value in the file's unit, joints).
    let mut groups: Vec<(f64, Vec<usize>)> = Vec::new();
    for (j, joint) in o.robot.chain().joints().iter().enumerate() {
        for lim in [joint.min / a, joint.max / a] {
            if !plottable(0.0, lim) {
                continue;
            }
            match groups.iter_mut().find(|(v, _)| same(*v, lim)) {
                Some((_, js)) => js.push(j),
                None => groups.push((lim, vec![j])),
            }
        }
    }
    for (value, joints) in groups {
        if let [j] = joints[..] {
            panel.series.push(
                Series::limit("", value, 0.0, total)
                    .colored(PALETTE[j % PALETTE.len()])
                    .styled(Stroke::Dashed, 2),
            );
            continue;
        }
        #[allow(clippy::cast_precision_loss)]
        let piece = total / SHARED_LIMIT_PIECES as f64;
        for i in 0..SHARED_LIMIT_PIECES {
            let j = joints[i % joints.len()];
            #[allow(clippy::cast_precision_loss)]
            let x0 = piece * i as f64;
            panel.series.push(
                Series::line(
                    "",
                    vec![(x0, value), (x0 + piece * SHARED_DASH_FILL, value)],
                )
                .colored(PALETTE[j % PALETTE.len()]),
            );
        }
    }
    render(&[panel])
}

/// Joint `j`'s derivative of `order` at `at` divided by `limit(j)`.
fn ratio(o: &Outcome, at: Instant, order: usize, j: usize, limit: &dyn Fn(usize) -> f64) -> f64 {
    joint_values(o, at, order)
        .get(j)
        .map_or(f64::NAN, |v| v / limit(j))
}

/// `limits.svg`: velocity, acceleration and jerk of every joint as signed ratios to their
/// limits, ±1 marked; jerk in the file's units where a joint has no jerk limit.
fn limits_plot(o: &Outcome, times: &[Instant]) -> Result<String, PlotError> {
    let f = Format::new(o.scenario.units);
    let au = f.angle_unit();
    let a = o.scenario.units.angle.radians();
    let dof = o.robot.dof();
    let total = o.trajectory.total_duration();
    let jerk_limits: Vec<Option<f64>> = o
        .scenario
        .robot
        .as_ref()
        .map(|r| r.limits.iter().map(|l| l.jerk).collect())
        .unwrap_or_default();
    let all: Vec<usize> = (0..dof).collect();
    let (limited, unlimited): (Vec<usize>, Vec<usize>) = all
        .iter()
        .partition(|&&j| jerk_limits.get(j).is_some_and(Option::is_some));
    let vmax = |j: usize| o.robot.max_velocity[j];
    let amax = |j: usize| o.robot.max_acceleration[j];
    let jmax = |j: usize| jerk_limits[j].unwrap_or(f64::INFINITY);
    let unit = |_: usize| a;
    let mut panels = vec![
        joint_panel(
            "joint velocity / its limit".into(),
            "v / vmax".into(),
            times,
            &|at, j| ratio(o, at, 1, j, &vmax),
            &all,
        ),
        joint_panel(
            "joint acceleration / its limit".into(),
            "a / amax".into(),
            times,
            &|at, j| ratio(o, at, 2, j, &amax),
            &all,
        ),
    ];
    if !limited.is_empty() {
        panels.push(joint_panel(
            if unlimited.is_empty() {
                "joint jerk / its limit".into()
            } else {
                "joint jerk / its limit (the joints with a jerk limit)".into()
            },
            "jerk / jmax".into(),
            times,
            &|at, j| ratio(o, at, 3, j, &jmax),
            &limited,
        ));
    }
    for p in &mut panels {
        p.series.push(Series::limit("limit ±1", 1.0, 0.0, total));
        p.series.push(Series::limit("", -1.0, 0.0, total));
    }
    if !unlimited.is_empty() {
        panels.push(joint_panel(
            format!("joint jerk (no jerk limit), {au}/s³"),
            format!("jerk ({au}/s³)"),
            times,
            &|at, j| ratio(o, at, 3, j, &unit),
            &unlimited,
        ));
    }
    render(&panels)
}

/// `tool.svg`: tool coordinates over time (the paper's Fig. 15).
fn tool_plot(o: &Outcome, times: &[Instant]) -> Result<String, PlotError> {
    let lu = o.scenario.units.length.symbol();
    let mut axes = [Vec::new(), Vec::new(), Vec::new()];
    for &at in times {
        let q = joint_values(o, at, 0);
        let p = to_file(o, o.robot.tool_position(&q).map_err(PlotError::kinematics)?);
        for (axis, v) in axes.iter_mut().zip([p.x, p.y, p.z]) {
            axis.push((at.t, v));
        }
    }
    let [x, y, z] = axes;
    render(&[Panel {
        title: "tool displacement (the paper's Fig. 15)".into(),
        x_label: "t (s)".into(),
        y_label: format!("position ({lu})"),
        series: vec![
            Series::line("x", x),
            Series::line("y", y),
            Series::line("z", z),
        ],
        legend: LegendAt::UpperRight,
        legend_room: TIME_LEGEND_ROOM,
        ..Panel::default()
    }])
}

/// `ga.svg`: the total of the segments' best durations per generation, the refine step
/// down to the reported total, and the exact optimum.
fn ga_plot(o: &Outcome) -> Result<String, PlotError> {
    let segments = &o.timing.segments;
    let generations = segments
        .iter()
        .flat_map(|seg| seg.ga.iter().map(|g| g.best_so_far.len()))
        .max()
        .unwrap_or(0);
    let mut convergence = Vec::with_capacity(generations);
    for g in 0..generations {
        // A run that stopped early keeps its last best.
        let total: Option<f64> = segments
            .iter()
            .map(|seg| {
                seg.ga
                    .iter()
                    .map(|r| {
                        r.best_so_far
                            .get(g)
                            .or(r.best_so_far.last())
                            .copied()
                            .flatten()
                    })
                    .try_fold(0.0f64, |acc, b| b.map(|b| acc.max(b)))
            })
            .sum();
        if let Some(total) = total {
            #[allow(clippy::cast_precision_loss)]
            convergence.push((g as f64, total));
        }
    }
    let method = o.scenario.timing.method.name();
    #[allow(clippy::cast_precision_loss)]
    let last = generations.saturating_sub(1) as f64;
    let refine_at = last + (last * 0.04).max(1.0);
    let mut series = vec![
        Series::line(format!("{method}: best total"), convergence.clone()).colored(PALETTE[0]),
    ];
    let total = o.timing.total();
    if let Some(&(_, ga_end)) = convergence.last()
        && o.scenario.timing.refine
    {
        series.push(
            Series::line(
                format!("refine down the grid: {}", display::time(total)),
                vec![(last, ga_end), (refine_at, ga_end), (refine_at, total)],
            )
            .colored(PALETTE[3]),
        );
    }
    let exact = o.timing.exact_total();
    series.push(
        Series::limit(
            format!("exact optimum {}", display::time(exact)),
            exact,
            0.0,
            refine_at,
        )
        .colored(PALETTE[2]),
    );
    render(&[Panel {
        title: "GA convergence: total of the segments' best durations".into(),
        x_label: "generation".into(),
        y_label: "total time (s)".into(),
        series,
        legend: LegendAt::UpperRight,
        ..Panel::default()
    }])
}

/// Every plot `pickup plan --out` writes: `(file name, svg text)`; `ga.svg` only when a GA
/// ran ([`ga_ran`]).
///
/// # Errors
/// Drawing or kinematics errors, as text.
pub fn all(o: &Outcome) -> Result<Vec<(&'static str, String)>, PlotError> {
    let times = instants(o);
    let mut out = vec![
        ("path.svg", path_plot(o, &times)?),
        ("joints.svg", joints_plot(o, &times)?),
        ("limits.svg", limits_plot(o, &times)?),
        ("tool.svg", tool_plot(o, &times)?),
    ];
    if ga_ran(o) {
        out.push(("ga.svg", ga_plot(o)?));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_an_svg_with_every_series_label() {
        let panel = Panel {
            title: "demo".into(),
            x_label: "t (s)".into(),
            y_label: "q (deg)".into(),
            series: vec![
                Series::line("joint 1", vec![(0.0, 0.0), (1.0, 2.0)]),
                Series::limit("limit", 1.5, 0.0, 1.0),
            ],
            shapes: vec![Shape::Circle(0.5, 1.0, 0.1)],
            ..Panel::default()
        };
        let svg = render(&[panel.clone(), panel]).expect("svg");
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("joint 1") && svg.contains("limit") && svg.contains("demo"));
        // Shown at its size, drawn at SUBPIXEL times the resolution.
        assert!(
            svg.contains(&format!("width=\"{PANEL_WIDTH}\"")),
            "{}",
            &svg[..200]
        );
        assert!(svg.contains(&format!(
            "viewBox=\"0 0 {} {}\"",
            PANEL_WIDTH * SUBPIXEL,
            2 * PANEL_HEIGHT * SUBPIXEL
        )));
    }

    /// A map panel whose drawing fills its upper right quarter (a dense diagonal there).
    fn crowded_upper_right() -> Panel {
        let line: Vec<(f64, f64)> = (0..=50)
            .map(|i| {
                let f = f64::from(i) / 50.0;
                (5.0 + 5.0 * f, 10.0 - 5.0 * f)
            })
            .collect();
        Panel {
            series: vec![
                Series::line("a path with a long legend label", line),
                Series::line("frame", vec![(0.0, 0.0), (10.0, 0.0)]),
            ],
            shapes: vec![Shape::Circle(9.0, 9.0, 0.5)],
            legend: LegendAt::Auto,
            ..Panel::default()
        }
    }

    #[test]
    fn an_automatic_legend_avoids_the_drawing_and_a_fixed_one_stays() {
        let panel = crowded_upper_right();
        let corner = legend_corner(&panel);
        // The diagonal runs from (5, 10) to (10, 5): it crosses the upper right corner, the
        // upper left one (x < 5 at the top) is empty.
        assert_eq!(corner, LegendAt::UpperLeft);
        let fixed = Panel {
            legend: LegendAt::LowerLeft,
            ..panel.clone()
        };
        assert_eq!(legend_corner(&fixed), LegendAt::LowerLeft);
        let svg = render(&[panel]).expect("svg");
        assert!(svg.contains("a path with a long legend label"));
    }

    #[test]
    fn a_label_moves_beside_its_shape_off_the_lines() {
        // A horizontal line through the circle's centre and one just above it: the label goes
        // below (right, left and above are crossed).
        let mut panel = Panel {
            series: vec![
                Series::line("", vec![(0.0, 5.0), (10.0, 5.0)]),
                Series::line("", vec![(0.0, 5.34), (10.0, 5.34)]),
            ],
            shapes: vec![
                Shape::Circle(5.0, 5.0, 0.3),
                Shape::Label((5.0, 5.0), "obstacles[0]".into()),
            ],
            ..Panel::default()
        };
        let extent = shape_extent(&panel.shapes[0]).expect("circle");
        for (got, want) in extent.iter().zip([4.7, 4.7, 5.3, 5.3]) {
            assert!((got - want).abs() < 1e-12, "{extent:?}");
        }
        place_labels(&mut panel, &[(1, extent)]);
        let Shape::Label((x, y), _) = panel.shapes[1] else {
            panic!("label kept");
        };
        // Top-left corner below the circle, centred on it.
        assert!(y < 4.7, "label top {y} not below the circle");
        assert!(x < 5.0 && x > 3.0, "label left {x}");
    }

    #[test]
    fn empty_panel_still_renders() {
        let svg = render(&[Panel::default()]).expect("svg");
        assert!(svg.contains("</svg>"));
    }

    #[test]
    fn huge_and_non_finite_values_do_not_hang_or_break_the_axes() {
        let panel = Panel {
            series: vec![
                Series::line("a", vec![(0.0, 1e308), (1.0, -1e308), (2.0, f64::NAN)]),
                Series::line("b", vec![(0.0, 1.0), (1.0, 2.0)]),
                Series::limit("l", f64::MAX, 0.0, 1.0),
            ],
            ..Panel::default()
        };
        let ((x0, x1), (y0, y1)) = bounds(&panel);
        assert!(x0 < 0.0 && x1 > 1.0, "{x0} {x1}");
        assert!(y0 < 1.0 && y1 > 2.0 && y1 < 3.0, "{y0} {y1}");
        let svg = render(&[panel]).expect("svg");
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    #[test]
    fn a_series_keeps_at_most_its_point_budget_with_both_ends() {
        #[allow(clippy::cast_precision_loss)]
        let pts: Vec<(f64, f64)> = (0..10_001).map(|i| (i as f64, 0.0)).collect();
        let kept = budget(&pts);
        assert!(kept.len() <= MAX_SERIES_POINTS, "{}", kept.len());
        assert_eq!(kept.first(), Some(&(0.0, 0.0)));
        assert_eq!(kept.last(), Some(&(10_000.0, 0.0)));
    }

    #[test]
    fn tick_labels_never_read_negative_zero() {
        let panel = Panel {
            series: vec![Series::line("a", vec![(-1.0, -0.2), (1.0, 0.2)])],
            ..Panel::default()
        };
        let svg = render(&[panel]).expect("svg");
        assert!(
            !svg.contains(">-0<") && !svg.contains(">-0.0<"),
            "a -0 tick label"
        );
        assert_eq!(tick_decimals(2.0), 1);
        assert_eq!(tick_decimals(2000.0), 0);
        assert_eq!(tick_decimals(0.0), 0);
    }
}
