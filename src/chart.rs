//! A small chart library: reusable SVG plots for the reports, apart from their
//! content: scatter and line series with vertical
//! error bars, several series with a legend, linear or logarithmic axes, vertical
//! marker lines (e.g. v_c), axis labels with units and a title. Built on plotters'
//! SVG backend without TrueType fonts: the backend writes text as native `<text>`
//! elements (sans-serif), so labels render in any browser and stay searchable.
//!
//! On a logarithmic axis points with a non-positive coordinate are left out, and an
//! error bar reaching below zero is cut at the lower edge of the axis.
//!
//! Nothing written hides the data: the legend goes to the first corner (upper right,
//! upper left, lower right, lower left, then the middles of the sides) where it covers
//! no point, error bar, line or marker label, and beside the chart when there is none.
//! The labels of the markers on one line form a stack, beside the line (right, else
//! left) and as high as it can go without covering anything drawn.

use std::path::Path;

use plotters::chart::SeriesAnno;
use plotters::coord::combinators::{BindKeyPoints, LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use thiserror::Error;

/// Why a plot could not be written.
#[derive(Debug, Error)]
pub enum PlotError {
    /// No series holds a point that can be drawn on the chosen axes.
    #[error("plot '{0}': no points to draw")]
    NoData(String),
    /// The drawing backend failed.
    #[error("plot '{title}': drawing failed: {reason}")]
    Draw {
        /// The plot's title.
        title: String,
        /// The backend's message.
        reason: String,
    },
    /// Writing the SVG file failed.
    #[error("writing {path}")]
    Io {
        /// The file written.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// Linear or logarithmic (base 10) axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AxisScale {
    /// Linear axis (default).
    #[default]
    Linear,
    /// Logarithmic axis; only positive values are drawn.
    Log,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeriesStyle {
    /// Markers only (default).
    #[default]
    Markers,
    /// A line through the points in the given order.
    Line,
    /// A line and markers.
    LineAndMarkers,
    /// A dashed line through the points in the given order.
    DashedLine,
}

/// One data point, with an optional symmetric error on y (same unit as y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotPoint {
    /// Abscissa.
    pub x: f64,
    /// Ordinate.
    pub y: f64,
    /// Half-length of the vertical error bar; `None` for no bar.
    pub y_err: Option<f64>,
}

impl PlotPoint {
    /// A point without error bar.
    pub fn new(x: f64, y: f64) -> PlotPoint {
        PlotPoint { x, y, y_err: None }
    }

    /// A point with a vertical error bar of half-length `y_err`.
    pub fn with_err(x: f64, y: f64, y_err: f64) -> PlotPoint {
        PlotPoint {
            x,
            y,
            y_err: Some(y_err),
        }
    }
}

/// A named series of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry; an empty label leaves the series out of the legend.
    pub label: String,
    /// The points.
    pub points: Vec<PlotPoint>,
    /// Markers, line or both.
    pub style: SeriesStyle,
    /// Palette index of the colour; default: the series' position in the plot (so a
    /// fit line can share the colour of its data).
    pub colour: Option<usize>,
}

impl Series {
    /// A series drawn with `style`.
    pub fn new(label: impl Into<String>, points: Vec<PlotPoint>, style: SeriesStyle) -> Series {
        Series {
            label: label.into(),
            points,
            style,
            colour: None,
        }
    }

    /// Draws the series in palette colour `k` (taken modulo the palette size).
    #[must_use]
    pub fn colour(mut self, k: usize) -> Series {
        self.colour = Some(k);
        self
    }
}

/// A labelled vertical line across the plot (e.g. the critical velocity).
#[derive(Debug, Clone, PartialEq)]
pub struct VerticalMarker {
    /// Position on the x axis.
    pub x: f64,
    /// Text written at the top of the line.
    pub label: String,
}

/// A complete plot description.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// Title above the chart.
    pub title: String,
    /// x-axis label, with its unit (e.g. "v_n (cm/s)").
    pub x_label: String,
    /// y-axis label, with its unit.
    pub y_label: String,
    /// Scale of the x axis (default: linear).
    pub x_scale: AxisScale,
    /// Scale of the y axis (default: linear).
    pub y_scale: AxisScale,
    /// Fixed x range; default: from the data, padded.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; default: from the data and error bars, padded.
    pub y_range: Option<(f64, f64)>,
    /// The series, drawn in order, coloured from a colour-blind-safe palette.
    pub series: Vec<Series>,
    /// Vertical marker lines.
    pub markers: Vec<VerticalMarker>,
    /// Width and height in pixels (default: 720 x 480).
    pub size: (u32, u32),
}

impl Plot {
    /// An empty plot with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Plot {
        Plot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: AxisScale::Linear,
            y_scale: AxisScale::Linear,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            markers: Vec::new(),
            size: (720, 480),
        }
    }

    /// Sets the axis scales.
    #[must_use]
    pub fn scales(mut self, x: AxisScale, y: AxisScale) -> Plot {
        self.x_scale = x;
        self.y_scale = y;
        self
    }

    /// Adds a series.
    #[must_use]
    pub fn series(mut self, series: Series) -> Plot {
        self.series.push(series);
        self
    }

    /// Adds a vertical marker line at `x` labelled `label`.
    #[must_use]
    pub fn marker(mut self, x: f64, label: impl Into<String>) -> Plot {
        self.markers.push(VerticalMarker {
            x,
            label: label.into(),
        });
        self
    }
}

/// Okabe-Ito colours (without yellow, which is faint on white).
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
];

/// Whether the ticks of an axis over `r` are written in scientific notation: when
/// its largest value is 10^5 or more, or below 10^-3. One notation for the whole
/// axis, so that 50000 and 1e5 never stand side by side.
fn scientific_axis(r: std::ops::Range<f64>) -> bool {
    let m = r.start.abs().max(r.end.abs());
    m >= 1e5 || (m > 0.0 && m < 1e-3)
}

/// A tick label: at most 4 significant digits without trailing zeros; with
/// `scientific`, as m×10ⁿ (5×10⁴, 3.5×10⁹).
fn tick(v: f64, scientific: bool) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if scientific {
        let m = v / 10f64.powi(mag);
        let m = format!("{m:.2}");
        let m = m.trim_end_matches('0').trim_end_matches('.');
        let exp: String = mag
            .to_string()
            .chars()
            .map(|c| match c {
                '-' => '\u{207b}',
                d => [
                    '\u{2070}', '\u{b9}', '\u{b2}', '\u{b3}', '\u{2074}', '\u{2075}', '\u{2076}',
                    '\u{2077}', '\u{2078}', '\u{2079}',
                ][d.to_digit(10).unwrap_or(0) as usize],
            })
            .collect();
        return format!("{m}\u{d7}10{exp}");
    }
    let decimals = (3 - mag).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn usable(v: f64, scale: AxisScale) -> bool {
    v.is_finite() && (scale == AxisScale::Linear || v > 0.0)
}

impl Plot {
    /// Whether `p` can be drawn on this plot's axes.
    fn drawable(&self, p: &PlotPoint) -> bool {
        usable(p.x, self.x_scale) && usable(p.y, self.y_scale)
    }

    /// The points of `s` that can be drawn on this plot's axes.
    fn drawable_points<'a>(&self, s: &'a Series) -> Vec<&'a PlotPoint> {
        s.points.iter().filter(|p| self.drawable(p)).collect()
    }

    /// The ends (low, high) of the error bar of `p`, if it has one; a low end that
    /// cannot be drawn (below zero on a log axis) is cut at `y_floor`.
    fn bar_ends(&self, p: &PlotPoint, y_floor: f64) -> Option<(f64, f64)> {
        let e = p.y_err?.abs();
        let lo = if usable(p.y - e, self.y_scale) {
            p.y - e
        } else {
            y_floor
        };
        Some((lo, p.y + e))
    }
}

impl SeriesStyle {
    /// Whether a line joins the points.
    fn has_line(self) -> bool {
        matches!(
            self,
            SeriesStyle::Line | SeriesStyle::LineAndMarkers | SeriesStyle::DashedLine
        )
    }

    /// Whether markers are drawn at the points.
    fn has_markers(self) -> bool {
        matches!(self, SeriesStyle::Markers | SeriesStyle::LineAndMarkers)
    }
}

/// Data range of `values` on `scale`, padded by 5 % (of the decades, on a log axis).
/// Values that differ by rounding alone (1e-9 relative: e.g. v0 sin theta at one
/// v_n) count as one value, which gets a range around it.
fn padded_range(values: impl Iterator<Item = f64>, scale: AxisScale) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| usable(*v, scale)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    if hi - lo <= 1e-9 * lo.abs().max(hi.abs()) {
        let mid = 0.5 * (lo + hi);
        (lo, hi) = (mid, mid);
    }
    Some(match scale {
        AxisScale::Linear => {
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1.0)
            };
            (lo - pad, hi + pad)
        }
        AxisScale::Log => {
            let f = if hi > lo { (hi / lo).powf(0.05) } else { 2.0 };
            (lo / f, hi * f)
        }
    })
}

/// Tick positions of a log axis over `(lo, hi)`: 1, 2, 5 times powers of ten, all
/// nine multiples when that gives fewer than four, only the powers over many decades.
fn log_ticks((lo, hi): (f64, f64)) -> Vec<f64> {
    let ticks = |mult: &[f64]| -> Vec<f64> {
        let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        (k0..=k1)
            .flat_map(|k| mult.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .collect()
    };
    let t = ticks(&[1.0, 2.0, 5.0]);
    if t.len() < 4 {
        ticks(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    } else if t.len() > 12 {
        ticks(&[1.0])
    } else {
        t
    }
}

/// A log axis over `range` with [`log_ticks`] as its labelled points.
fn log_axis(range: (f64, f64)) -> WithKeyPoints<LogCoord<f64>> {
    (range.0..range.1)
        .log_scale()
        .with_key_points(log_ticks(range))
}

/// Renders `plot` as an SVG document.
pub fn render_svg(plot: &Plot) -> Result<String, PlotError> {
    let points = || {
        plot.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| plot.drawable(p))
    };
    if points().next().is_none() {
        return Err(PlotError::NoData(plot.title.clone()));
    }
    let x_range = plot.x_range.or_else(|| {
        let marks = plot.markers.iter().map(|m| m.x);
        padded_range(points().map(|p| p.x).chain(marks), plot.x_scale)
    });
    let y_range = plot.y_range.or_else(|| {
        let ends = points().flat_map(|p| {
            let e = p.y_err.unwrap_or(0.0).abs();
            [p.y, p.y - e, p.y + e]
        });
        padded_range(ends, plot.y_scale)
    });
    let (Some(xr), Some(yr)) = (x_range, y_range) else {
        return Err(PlotError::NoData(plot.title.clone()));
    };
    // First with the legend inside the chart; again with it beside the chart when no
    // place inside is free.
    let mut beside = false;
    loop {
        let mut svg = String::new();
        let placed = {
            let root = SVGBackend::with_string(&mut svg, plot.size).into_drawing_area();
            let x_lin: RangedCoordf64 = (xr.0..xr.1).into();
            let y_lin: RangedCoordf64 = (yr.0..yr.1).into();
            let (x_log, y_log) = (|| log_axis(xr), || log_axis(yr));
            let result = match (plot.x_scale, plot.y_scale) {
                (AxisScale::Linear, AxisScale::Linear) => {
                    draw(&root, plot, x_lin, y_lin, yr.0, beside)
                }
                (AxisScale::Linear, AxisScale::Log) => {
                    draw(&root, plot, x_lin, y_log(), yr.0, beside)
                }
                (AxisScale::Log, AxisScale::Linear) => {
                    draw(&root, plot, x_log(), y_lin, yr.0, beside)
                }
                (AxisScale::Log, AxisScale::Log) => {
                    draw(&root, plot, x_log(), y_log(), yr.0, beside)
                }
            };
            result
                .and_then(|placed| root.present().map(|()| placed).map_err(|e| e.to_string()))
                .map_err(|reason| PlotError::Draw {
                    title: plot.title.clone(),
                    reason,
                })?
        };
        if placed || beside {
            return Ok(svg);
        }
        beside = true;
    }
}

/// Writes `plot` as an SVG file at `path`.
pub fn write_svg(plot: &Plot, path: &Path) -> Result<(), PlotError> {
    let svg = render_svg(plot)?;
    std::fs::write(path, svg).map_err(|source| PlotError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Font of the legend and the marker labels.
const LABEL_FONT: (&str, u32) = ("sans-serif", 13);
/// Gap between the chart and a legend beside it, pixels.
const LEGEND_GAP: i32 = 8;

/// Size in pixels of the legend of `labels`, as plotters lays it out (30 pixels of
/// sample line, 10 of margin all round).
fn legend_size(labels: &[&str]) -> (i32, i32) {
    let font: TextStyle = LABEL_FONT.into_font().into();
    let mut text = MultiLineText::<_, &str>::new((0, 0), &font);
    for l in labels {
        text.push_line(*l);
    }
    let (w, h) = text.estimate_dimension().unwrap_or((
        8 * labels.iter().map(|l| l.len()).max().unwrap_or(0) as i32,
        16,
    ));
    (w + 30 + 20, h + 20)
}

/// Size in pixels of one marker label.
fn label_size(label: &str) -> (i32, i32) {
    let font: TextStyle = LABEL_FONT.into_font().into();
    let (w, h) = font
        .font
        .box_size(label)
        .map_or((8 * label.len() as i32, 14), |(w, h)| (w as i32, h as i32));
    (w, h)
}

/// Pixels (relative to the plotting area) where something is drawn, sampled every
/// few pixels along lines and error bars, and how many of them fall in a box.
#[derive(Default)]
struct Drawn {
    pixels: Vec<(i32, i32)>,
}

impl Drawn {
    const STEP: f64 = 3.0;

    fn point(&mut self, p: (i32, i32)) {
        self.pixels.push(p);
    }

    fn segment(&mut self, a: (i32, i32), b: (i32, i32)) {
        let (dx, dy) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
        let n = ((dx.hypot(dy) / Self::STEP).ceil() as usize).clamp(1, 10_000);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            self.pixels
                .push((a.0 + (dx * t).round() as i32, a.1 + (dy * t).round() as i32));
        }
    }

    fn block(&mut self, (x0, y0): (i32, i32), (w, h): (i32, i32)) {
        for y in (y0..=y0 + h).step_by(3) {
            self.segment((x0, y), (x0 + w, y));
        }
    }

    /// How many drawn pixels lie in the box at `(x0, y0)` of size `(w, h)`, widened
    /// by 2 pixels.
    fn count(&self, (x0, y0): (i32, i32), (w, h): (i32, i32)) -> usize {
        let (x0, y0, x1, y1) = (x0 - 2, y0 - 2, x0 + w + 2, y0 + h + 2);
        self.pixels
            .iter()
            .filter(|(x, y)| (x0..=x1).contains(x) && (y0..=y1).contains(y))
            .count()
    }
}

/// Draws the chart on `root` with the given axis specifications; `y_floor` is the
/// lower end of the y axis (where cut error bars end). The legend goes beside the
/// chart with `beside`; otherwise it goes to a free place inside, and without one
/// nothing is drawn and the result is false (draw again with `beside`).
fn draw<X, Y>(
    root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    plot: &Plot,
    x_spec: X,
    y_spec: Y,
    y_floor: f64,
    beside: bool,
) -> Result<bool, String>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let labels: Vec<&str> = plot
        .series
        .iter()
        .map(|s| s.label.as_str())
        .filter(|l| !l.is_empty())
        .collect();
    let legend = (!labels.is_empty()).then(|| legend_size(&labels));
    root.fill(&WHITE).map_err(|e| err(&e))?;
    // Beside the chart: the legend's strip at the right of the root.
    let (chart_area, strip) = match legend {
        Some((w, _)) if beside => {
            // The chart keeps at least half the width, however long the labels.
            let split = (plot.size.0 as i32 - w - 12).max(plot.size.0 as i32 / 2);
            let (left, right) = root.split_horizontally(split);
            (left, Some(right))
        }
        _ => (root.clone(), None),
    };
    let mut samples: Vec<(&str, Sample)> = Vec::new();
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&plot.title, ("sans-serif", 20))
        .margin(12)
        .margin_right(if strip.is_some() { LEGEND_GAP } else { 12 })
        .x_label_area_size(46)
        .y_label_area_size(70)
        .build_cartesian_2d(x_spec, y_spec)
        .map_err(|e| err(&e))?;
    let base = chart.plotting_area().get_base_pixel();
    let (area_w, area_h) = {
        let (w, h) = chart.plotting_area().dim_in_pixel();
        (w as i32, h as i32)
    };
    let (y_lo_axis, y_hi_axis) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    let (x_sci, y_sci) = (
        scientific_axis(chart.x_range()),
        scientific_axis(chart.y_range()),
    );
    // Where the series and marker lines go, and the marker labels' offsets from the
    // tops of their lines.
    let mut drawn = Drawn::default();
    let mut label_at = Vec::new();
    {
        let pixel = |x: f64, y: f64| {
            let (px, py) = chart.backend_coord(&(x, y));
            (px - base.0, py - base.1)
        };
        for s in &plot.series {
            let pts = plot.drawable_points(s);
            for p in &pts {
                drawn.point(pixel(p.x, p.y));
                if let Some((lo, hi)) = plot.bar_ends(p, y_floor) {
                    drawn.segment(pixel(p.x, lo), pixel(p.x, hi));
                }
            }
            if s.style.has_line() {
                for w in pts.windows(2) {
                    drawn.segment(pixel(w[0].x, w[0].y), pixel(w[1].x, w[1].y));
                }
            }
        }
        let tops: Vec<(i32, i32)> = plot.markers.iter().map(|m| pixel(m.x, y_hi_axis)).collect();
        for (m, &top) in plot.markers.iter().zip(&tops) {
            drawn.segment(top, pixel(m.x, y_lo_axis));
        }
        // Markers on the same pixel column share one stack of labels. A stack goes to
        // the first place beside its line (right, else left), from the top down, that
        // covers nothing drawn (lines, points, other labels); else to the top, on the
        // side that covers less.
        label_at.resize(plot.markers.len(), (4, 4));
        let mut placed = vec![false; plot.markers.len()];
        for k in 0..plot.markers.len() {
            if placed[k] {
                continue;
            }
            let top = tops[k];
            let group: Vec<usize> = (k..plot.markers.len())
                .filter(|&j| !placed[j] && (tops[j].0 - top.0).abs() <= 1)
                .collect();
            let w = group
                .iter()
                .map(|&j| label_size(&plot.markers[j].label).0)
                .max()
                .unwrap_or(0);
            let h = 15 * group.len() as i32;
            // (outside the chart, pixels covered) of the stack at offset (dx, dy).
            let cost = |(dx, dy): (i32, i32)| {
                let x0 = top.0 + dx;
                let inside = x0 >= 0 && x0 + w <= area_w && top.1 + dy + h <= area_h;
                (!inside, drawn.count((x0, top.1 + dy), (w, h)))
            };
            let free = (4..area_h - h)
                .step_by(5)
                .flat_map(|y| [(4, y), (-4 - w, y)])
                .find(|&off| cost(off) == (false, 0));
            let off = free.unwrap_or_else(|| {
                let (right, left) = ((4, 4), (-4 - w, 4));
                if cost(left) < cost(right) {
                    left
                } else {
                    right
                }
            });
            drawn.block((top.0 + off.0, top.1 + off.1), (w, h));
            for (n, &j) in group.iter().enumerate() {
                label_at[j] = (off.0, off.1 + 15 * n as i32);
                placed[j] = true;
            }
        }
    }
    // The first free place of the legend inside the chart, if any.
    let legend_at = legend.and_then(|(w, h)| {
        if beside {
            return Some(SeriesLabelPosition::Coordinate(0, 0));
        }
        let (g, xs, ys) = (5, area_w - w - 5, area_h - h - 5);
        let (xm, ym) = ((area_w - w) / 2, (area_h - h) / 2);
        let places = [
            (SeriesLabelPosition::UpperRight, (xs, g)),
            (SeriesLabelPosition::UpperLeft, (g, g)),
            (SeriesLabelPosition::LowerRight, (xs, ys)),
            (SeriesLabelPosition::LowerLeft, (g, ys)),
            (SeriesLabelPosition::MiddleRight, (xs, ym)),
            (SeriesLabelPosition::MiddleLeft, (g, ym)),
            (SeriesLabelPosition::UpperMiddle, (xm, g)),
            (SeriesLabelPosition::LowerMiddle, (xm, ys)),
        ];
        places
            .into_iter()
            .find(|&(_, at)| at.0 >= 0 && at.1 >= 0 && drawn.count(at, (w, h)) == 0)
            .map(|(p, _)| p)
    });
    if legend.is_some() && legend_at.is_none() {
        return Ok(false);
    }
    chart
        .configure_mesh()
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .x_labels(10)
        .y_labels(8)
        .x_label_formatter(&|v| tick(*v, x_sci))
        .y_label_formatter(&|v| tick(*v, y_sci))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(|e| err(&e))?;
    for (i, s) in plot.series.iter().enumerate() {
        let color = PALETTE[s.colour.unwrap_or(i) % PALETTE.len()];
        let pts = plot.drawable_points(s);
        // Error bars: a vertical segment and 3-pixel caps.
        for (p, (lo, hi)) in pts
            .iter()
            .filter_map(|p| Some((p, plot.bar_ends(p, y_floor)?)))
        {
            let style = ShapeStyle::from(&color).stroke_width(1);
            chart
                .draw_series([PathElement::new(vec![(p.x, lo), (p.x, hi)], style)])
                .map_err(|e| err(&e))?;
            chart
                .draw_series([lo, hi].map(|y| {
                    EmptyElement::at((p.x, y)) + PathElement::new(vec![(-3, 0), (3, 0)], style)
                }))
                .map_err(|e| err(&e))?;
        }
        let (line, markers) = (s.style.has_line(), s.style.has_markers());
        let shape = i / PALETTE.len() % 3;
        let xy = || pts.iter().map(|p| (p.x, p.y));
        if s.style == SeriesStyle::DashedLine {
            chart
                .draw_series(DashedLineSeries::new(xy(), 6, 4, color.stroke_width(2)))
                .map_err(|e| err(&e))?;
        } else if line {
            chart
                .draw_series(LineSeries::new(xy(), color.stroke_width(2)))
                .map_err(|e| err(&e))?;
        }
        let line_style = if line {
            color.stroke_width(2)
        } else {
            color.mix(0.0).stroke_width(0)
        };
        let fill = if markers {
            color.filled()
        } else {
            color.mix(0.0).filled()
        };
        let stroke = if markers {
            color.stroke_width(2)
        } else {
            color.mix(0.0).stroke_width(0)
        };
        let sample = Sample {
            shape,
            line: line_style,
            fill,
            stroke,
        };
        // The marker series carries the legend entry (invisible markers for a line).
        let anno = match shape {
            0 => chart.draw_series(xy().map(|c| Circle::new(c, 3, fill))),
            1 => chart.draw_series(xy().map(|c| TriangleMarker::new(c, 4, fill))),
            _ => chart.draw_series(xy().map(|c| Cross::new(c, 4, stroke))),
        }
        .map_err(|e| err(&e))?;
        if !s.label.is_empty() {
            if beside {
                samples.push((s.label.as_str(), sample));
            } else {
                sample.attach(anno, &s.label);
            }
        }
    }
    for (m, off) in plot.markers.iter().zip(label_at) {
        let style = ShapeStyle::from(&BLACK.mix(0.6)).stroke_width(1);
        chart
            .draw_series([PathElement::new(
                vec![(m.x, y_lo_axis), (m.x, y_hi_axis)],
                style,
            )])
            .map_err(|e| err(&e))?;
        chart
            .draw_series([EmptyElement::at((m.x, y_hi_axis))
                + Text::new(m.label.clone(), off, LABEL_FONT.into_font().color(&BLACK))])
            .map_err(|e| err(&e))?;
    }
    match (legend_at, strip) {
        (Some(at), Some(strip)) => {
            // A bare chart on the strip, its top level with the plot's, holds the
            // legend entries only.
            let mut side = ChartBuilder::on(&strip)
                .margin_top(base.1)
                .build_cartesian_2d(0.0..1.0, 0.0..1.0)
                .map_err(|e| err(&e))?;
            for (label, sample) in samples {
                let anno = side
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(|e| err(&e))?;
                sample.attach(anno, label);
            }
            draw_legend(&mut side, at)?;
        }
        (Some(at), None) => draw_legend(&mut chart, at)?,
        _ => {}
    }
    Ok(true)
}

/// Draws the legend of the series of `chart` at `at`.
fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    at: SeriesLabelPosition,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(at)
        .label_font(LABEL_FONT)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()
        .map_err(|e| e.to_string())
}

/// How a series' legend entry is drawn: a 20-pixel line (invisible for markers
/// alone) through its marker.
#[derive(Clone, Copy)]
struct Sample {
    /// 0 circle, 1 triangle, 2 cross.
    shape: usize,
    line: ShapeStyle,
    fill: ShapeStyle,
    stroke: ShapeStyle,
}

impl Sample {
    /// Gives the series of `anno` the legend entry `label` with this sample.
    fn attach<'a, DB: DrawingBackend + 'a>(self, anno: &mut SeriesAnno<'a, DB>, label: &str) {
        let Sample {
            line, fill, stroke, ..
        } = self;
        let base = move |(x, y): (i32, i32)| {
            EmptyElement::at((x, y)) + PathElement::new(vec![(0, 0), (20, 0)], line)
        };
        let anno = anno.label(label);
        match self.shape {
            0 => anno.legend(move |p| base(p) + Circle::new((10, 0), 3, fill)),
            1 => anno.legend(move |p| base(p) + TriangleMarker::new((10, 0), 4, fill)),
            _ => anno.legend(move |p| base(p) + Cross::new((10, 0), 4, stroke)),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks that every tag of `svg` is closed in order (a minimal XML well-formedness
    /// check: no attributes with '>' are written by the backend).
    fn assert_balanced(svg: &str) {
        let mut stack: Vec<String> = Vec::new();
        let mut rest = svg;
        while let Some(start) = rest.find('<') {
            let end = rest[start..].find('>').expect("unterminated tag") + start;
            let tag = &rest[start + 1..end];
            rest = &rest[end + 1..];
            if tag.starts_with('?') || tag.starts_with('!') || tag.ends_with('/') {
                continue;
            }
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(
                    stack.pop().as_deref(),
                    Some(name.trim()),
                    "mismatched </{name}>"
                );
            } else {
                stack.push(tag.split_whitespace().next().unwrap_or("").to_string());
            }
        }
        assert!(stack.is_empty(), "unclosed tags: {stack:?}");
    }

    fn text_elements(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = &t[t.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_string())
            })
            .collect()
    }

    fn demo(x: AxisScale, y: AxisScale) -> Plot {
        let a: Vec<PlotPoint> = (1..=10)
            .map(|i| PlotPoint::with_err(50.0 * i as f64, 1.0 / i as f64, 0.05))
            .collect();
        let b: Vec<PlotPoint> = (1..=10)
            .map(|i| PlotPoint::new(50.0 * i as f64, 0.5 / (i as f64).sqrt()))
            .collect();
        Plot::new(
            "Largest fragment vs normal speed",
            "v_n (cm/s)",
            "m_max / m_tot",
        )
        .scales(x, y)
        .series(Series::new(
            "theta = 90 deg",
            a,
            SeriesStyle::LineAndMarkers,
        ))
        .series(Series::new("theta = 45 deg & fit", b, SeriesStyle::Markers))
        .marker(250.0, "v_c")
    }

    #[test]
    fn svg_contains_title_labels_legend_and_marker() {
        for (x, y) in [
            (AxisScale::Linear, AxisScale::Linear),
            (AxisScale::Log, AxisScale::Log),
            (AxisScale::Linear, AxisScale::Log),
            (AxisScale::Log, AxisScale::Linear),
        ] {
            let svg = render_svg(&demo(x, y)).unwrap();
            assert!(svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
            assert_balanced(&svg);
            let texts = text_elements(&svg);
            for want in [
                "Largest fragment vs normal speed",
                "v_n (cm/s)",
                "m_max / m_tot",
                "theta = 90 deg",
                "theta = 45 deg &amp; fit",
                "v_c",
            ] {
                assert!(
                    texts.iter().any(|t| t == want),
                    "{x:?}/{y:?}: no <text>{want}</text> in {texts:?}"
                );
            }
            // Tick labels are written as text too.
            assert!(texts.len() > 10, "{texts:?}");
        }
    }

    /// A box (x0, y0, x1, y1), pixels.
    type Corners = (f64, f64, f64, f64);

    /// The numeric attribute `name` of the SVG tag text `tag` (what follows a `<`).
    fn attr(tag: &str, name: &str) -> Option<f64> {
        let k = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        tag[k..k + tag[k..].find('"')?].parse().ok()
    }

    /// The position (x, y) of the `<text>` element that holds `label`.
    fn text_at(svg: &str, label: &str) -> (f64, f64) {
        let t = svg
            .split("<text")
            .find(|t| t.contains(&format!(">{label}</text>")) || t.contains(&format!(">\n{label}")))
            .unwrap_or_else(|| panic!("no {label}"));
        (attr(t, "x").unwrap(), attr(t, "y").unwrap())
    }

    /// The legend's box and the centres of the circle markers, pixels.
    fn legend_and_circles(svg: &str) -> (Corners, Vec<(f64, f64)>) {
        let num = |tag: &str, name: &str| attr(tag, name).expect(name);
        let rect = svg
            .split('<')
            .find(|t| t.starts_with("rect") && t.contains("opacity=\"0.85\""))
            .expect("a legend");
        let (x, y) = (num(rect, "x"), num(rect, "y"));
        let legend = (x, y, x + num(rect, "width"), y + num(rect, "height"));
        // The data's circles: those drawn before the legend (which has its own).
        let before = &svg[..svg.find("opacity=\"0.85\"").unwrap()];
        let circles = before
            .split('<')
            .filter(|t| t.starts_with("circle"))
            .map(|t| (num(t, "cx"), num(t, "cy")))
            .collect();
        (legend, circles)
    }

    fn grid_plot(corners: &[(f64, f64)]) -> Plot {
        // A few points in each of the given corners of the unit square.
        let mut pts = vec![PlotPoint::new(0.5, 0.5)];
        for &(cx, cy) in corners {
            for k in 0..5 {
                let d = 0.02 * k as f64;
                pts.push(PlotPoint::new(cx + d * (0.5 - cx), cy + d * (0.5 - cy)));
            }
        }
        let mut plot = Plot::new("corners", "x", "y").series(Series::new(
            "a long legend entry",
            pts,
            SeriesStyle::Markers,
        ));
        plot.x_range = Some((0.0, 1.0));
        plot.y_range = Some((0.0, 1.0));
        plot
    }

    #[test]
    fn the_legend_goes_where_it_hides_no_point() {
        let inside = |(x0, y0, x1, y1): Corners, (x, y): (f64, f64)| {
            x >= x0 - 3.0 && x <= x1 + 3.0 && y >= y0 - 3.0 && y <= y1 + 3.0
        };
        // Points in the upper right corner: the legend moves to the upper left.
        let svg = render_svg(&grid_plot(&[(0.98, 0.98)])).unwrap();
        let (legend, circles) = legend_and_circles(&svg);
        assert!(legend.0 < 200.0 && legend.1 < 100.0, "{legend:?}");
        assert!(!circles.iter().any(|&c| inside(legend, c)));
        // Points in every corner and side: beside the chart, right of every point.
        let all = [0.02, 0.5, 0.98];
        let corners: Vec<(f64, f64)> = all
            .iter()
            .flat_map(|&x| all.iter().map(move |&y| (x, y)))
            .collect();
        let svg = render_svg(&grid_plot(&corners)).unwrap();
        assert_balanced(&svg);
        let (legend, circles) = legend_and_circles(&svg);
        let right = circles.iter().map(|c| c.0).fold(f64::MIN, f64::max);
        assert!(
            legend.0 > right + 5.0,
            "{legend:?} vs points up to x = {right}"
        );
        assert!(legend.2 <= 720.0, "{legend:?}");
        assert!(texts_include(&svg, "a long legend entry"));
        // A legend wider than the plot still gives a drawing.
        let mut wide = grid_plot(&corners);
        wide.series[0].label = "x".repeat(200);
        let svg = render_svg(&wide).unwrap();
        assert_balanced(&svg);
        let (_, circles) = legend_and_circles(&svg);
        let right = circles.iter().map(|c| c.0).fold(f64::MIN, f64::max);
        assert!(
            right > 300.0,
            "the chart keeps half the width: points up to x = {right}"
        );
    }

    fn texts_include(svg: &str, want: &str) -> bool {
        text_elements(svg).iter().any(|t| t == want)
    }

    #[test]
    fn marker_labels_on_one_line_stack_and_avoid_points() {
        // A point right of the marker near the top: its labels go left or lower.
        let mut plot = Plot::new("markers", "x", "y")
            .series(Series::new(
                "",
                vec![PlotPoint::new(0.55, 0.97), PlotPoint::new(0.0, 0.0)],
                SeriesStyle::Markers,
            ))
            .marker(0.5, "first label")
            .marker(0.5, "second label");
        plot.x_range = Some((0.0, 1.0));
        plot.y_range = Some((0.0, 1.0));
        let svg = render_svg(&plot).unwrap();
        let (a, b) = (text_at(&svg, "first label"), text_at(&svg, "second label"));
        // One stack: same x, 15 pixels apart.
        assert_eq!(a.0, b.0);
        assert_eq!(b.1 - a.1, 15.0);
        // The line is at x = 0.5, about 395 pixels; the point at 0.55 (31 pixels to
        // its right) near the top: labels to the right at the top would cover it, so
        // they go left (or lower).
        let line_x = 82.0 + 0.5 * (708.0 - 82.0);
        assert!(a.0 < line_x - 4.0 || a.1 > 80.0, "labels at {a:?}, {b:?}");
        // Without the point they stay at the top right of the line.
        plot.series[0].points.remove(0);
        let (x, _) = text_at(&render_svg(&plot).unwrap(), "first label");
        assert!(x > line_x, "label at x = {x}");
    }

    #[test]
    fn values_equal_up_to_rounding_get_a_readable_axis() {
        let pts = [500.0, 500.0000000001, 499.99999999995]
            .iter()
            .zip([1.0, 2.0, 3.0])
            .map(|(&x, y)| PlotPoint::new(x, y))
            .collect();
        let plot = Plot::new("one v_n", "v_n (cm/s)", "y").series(Series::new(
            "",
            pts,
            SeriesStyle::Markers,
        ));
        let svg = render_svg(&plot).unwrap();
        // The numeric texts and their heights: the x ticks are the lowest row.
        let ticks: Vec<(f64, String)> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| {
                let y = attr(t, "y")?;
                let body = t[t.find('>')? + 1..t.find("</text>")?].trim().to_string();
                body.parse::<f64>().is_ok().then_some((y, body))
            })
            .collect();
        let bottom = ticks.iter().map(|t| t.0).fold(f64::MIN, f64::max);
        let x_ticks: std::collections::BTreeSet<&str> = ticks
            .iter()
            .filter(|t| t.0 == bottom)
            .map(|t| t.1.as_str())
            .collect();
        assert!(x_ticks.len() >= 4, "x ticks {x_ticks:?}");
        assert!(x_ticks.contains("500"), "x ticks {x_ticks:?}");
    }

    #[test]
    fn write_svg_creates_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plot.svg");
        write_svg(&demo(AxisScale::Log, AxisScale::Log), &path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        println!("wrote {} bytes of SVG", text.len());
        assert!(text.contains("<text") && (text.contains("<polyline") || text.contains("<path")));
    }

    #[test]
    fn log_ticks_label_narrow_and_wide_ranges() {
        let nine: Vec<f64> = (2..=10).map(|k| 100.0 * k as f64).collect();
        assert_eq!(log_ticks((150.0, 1600.0)), nine);
        assert_eq!(log_ticks((0.5, 20.0)), vec![0.5, 1.0, 2.0, 5.0, 10.0, 20.0]);
        assert_eq!(log_ticks((1e-3, 1e8)).len(), 12);
    }

    #[test]
    fn a_dashed_line_is_drawn_in_dashes() {
        let svg = |style| {
            let plot = Plot::new("d", "x", "y").series(Series::new(
                "fit",
                vec![PlotPoint::new(0.0, 0.0), PlotPoint::new(10.0, 10.0)],
                style,
            ));
            render_svg(&plot).unwrap()
        };
        let pieces = |s: &str| s.matches("<polyline").count() + s.matches("<line").count();
        let (solid, dashed) = (svg(SeriesStyle::Line), svg(SeriesStyle::DashedLine));
        assert!(
            pieces(&dashed) > pieces(&solid) + 10,
            "{} vs {}",
            pieces(&dashed),
            pieces(&solid)
        );
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(2.0e9, true), "2\u{d7}10\u{2079}");
        assert_eq!(tick(3.5e9, true), "3.5\u{d7}10\u{2079}");
        assert_eq!(tick(5e4, true), "5\u{d7}10\u{2074}");
        assert_eq!(tick(1.25e-5, true), "1.25\u{d7}10\u{207b}\u{2075}");
        assert_eq!(tick(200.0, false), "200");
        assert_eq!(tick(0.25, false), "0.25");
        assert_eq!(tick(1500.0, false), "1500");
        assert_eq!(tick(50000.0, false), "50000");
        assert_eq!(tick(0.0, true), "0");
        // One notation per axis: 50000 and 1e5 on one axis are both scientific.
        assert!(scientific_axis(0.0..1.2e5));
        assert!(!scientific_axis(0.0..9.9e4));
        assert!(scientific_axis(1e-5..5e-4));
        assert!(!scientific_axis(-2.0..3.0));
    }

    #[test]
    fn nothing_drawable_is_an_error() {
        let plot = Plot::new("empty", "x", "y")
            .scales(AxisScale::Log, AxisScale::Linear)
            .series(Series::new(
                "neg",
                vec![PlotPoint::new(-1.0, 1.0)],
                SeriesStyle::Markers,
            ));
        assert!(matches!(render_svg(&plot), Err(PlotError::NoData(_))));
    }

    #[test]
    fn log_axis_cuts_error_bars_below_zero() {
        let plot = Plot::new("cut", "m (g)", "F(m) (1/g)")
            .scales(AxisScale::Log, AxisScale::Log)
            .series(Series::new(
                "",
                vec![
                    PlotPoint::with_err(1.0, 1.0, 2.0),
                    PlotPoint::new(10.0, 0.01),
                ],
                SeriesStyle::Markers,
            ));
        let svg = render_svg(&plot).unwrap();
        assert_balanced(&svg);
        assert!(!svg.contains("NaN"), "non-finite coordinates in the SVG");
    }
}
