//! Small reusable SVG plots for the reports: scatter and line series with vertical
//! error bars, several series with a legend, linear or logarithmic axes, vertical
//! marker lines (e.g. v_c), axis labels with units and a title. Built on plotters'
//! SVG backend without TrueType fonts: the backend writes text as native `<text>`
//! elements (sans-serif), so labels render in any browser and stay searchable.
//!
//! On a logarithmic axis points with a non-positive coordinate are left out, and an
//! error bar reaching below zero is cut at the lower edge of the axis.

use std::path::Path;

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

/// A tick label: at most 4 significant digits without trailing zeros, scientific
/// notation outside [1e-3, 1e5).
fn tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-3..5).contains(&mag) {
        let m = v / 10f64.powi(mag);
        let m = format!("{m:.2}");
        let m = m.trim_end_matches('0').trim_end_matches('.');
        return format!("{m}e{mag}");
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

/// Data range of `values` on `scale`, padded by 5 % (of the decades, on a log axis).
fn padded_range(values: impl Iterator<Item = f64>, scale: AxisScale) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| usable(*v, scale)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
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
    let drawable = |p: &PlotPoint| usable(p.x, plot.x_scale) && usable(p.y, plot.y_scale);
    let points = || {
        plot.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| drawable(p))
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
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, plot.size).into_drawing_area();
        let x_lin: RangedCoordf64 = (xr.0..xr.1).into();
        let y_lin: RangedCoordf64 = (yr.0..yr.1).into();
        let result = match (plot.x_scale, plot.y_scale) {
            (AxisScale::Linear, AxisScale::Linear) => draw(&root, plot, x_lin, y_lin, yr.0),
            (AxisScale::Linear, AxisScale::Log) => draw(&root, plot, x_lin, log_axis(yr), yr.0),
            (AxisScale::Log, AxisScale::Linear) => draw(&root, plot, log_axis(xr), y_lin, yr.0),
            (AxisScale::Log, AxisScale::Log) => draw(&root, plot, log_axis(xr), log_axis(yr), yr.0),
        };
        result
            .and_then(|()| root.present().map_err(|e| e.to_string()))
            .map_err(|reason| PlotError::Draw {
                title: plot.title.clone(),
                reason,
            })?;
    }
    Ok(svg)
}

/// Writes `plot` as an SVG file at `path`.
pub fn write_svg(plot: &Plot, path: &Path) -> Result<(), PlotError> {
    let svg = render_svg(plot)?;
    std::fs::write(path, svg).map_err(|source| PlotError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Draws the chart on `root` with the given axis specifications; `y_floor` is the
/// lower end of the y axis (where cut error bars end).
fn draw<X, Y>(
    root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    plot: &Plot,
    x_spec: X,
    y_spec: Y,
    y_floor: f64,
) -> Result<(), String>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(root)
        .caption(&plot.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(46)
        .y_label_area_size(70)
        .build_cartesian_2d(x_spec, y_spec)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .x_labels(10)
        .y_labels(8)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(|e| err(&e))?;
    let (y_lo_axis, y_hi_axis) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    for (i, s) in plot.series.iter().enumerate() {
        let color = PALETTE[s.colour.unwrap_or(i) % PALETTE.len()];
        let pts: Vec<&PlotPoint> = s
            .points
            .iter()
            .filter(|p| usable(p.x, plot.x_scale) && usable(p.y, plot.y_scale))
            .collect();
        // Error bars: a vertical segment and 3-pixel caps.
        for p in pts.iter().filter(|p| p.y_err.is_some()) {
            let e = p.y_err.unwrap_or(0.0).abs();
            let lo = if usable(p.y - e, plot.y_scale) {
                p.y - e
            } else {
                y_floor
            };
            let hi = p.y + e;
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
        let line = matches!(s.style, SeriesStyle::Line | SeriesStyle::LineAndMarkers);
        let markers = matches!(s.style, SeriesStyle::Markers | SeriesStyle::LineAndMarkers);
        let shape = i / PALETTE.len() % 3;
        let xy = || pts.iter().map(|p| (p.x, p.y));
        if line {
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
        let legend_line = move |x: i32, y: i32| {
            EmptyElement::at((x, y)) + PathElement::new(vec![(0, 0), (20, 0)], line_style)
        };
        // The marker series carries the legend entry (invisible markers for a line).
        let anno = match shape {
            0 => {
                let a = chart
                    .draw_series(xy().map(|c| Circle::new(c, 3, fill)))
                    .map_err(|e| err(&e))?;
                if !s.label.is_empty() {
                    a.label(s.label.as_str())
                        .legend(move |(x, y)| legend_line(x, y) + Circle::new((10, 0), 3, fill));
                }
                Ok(())
            }
            1 => {
                let a = chart
                    .draw_series(xy().map(|c| TriangleMarker::new(c, 4, fill)))
                    .map_err(|e| err(&e))?;
                if !s.label.is_empty() {
                    a.label(s.label.as_str()).legend(move |(x, y)| {
                        legend_line(x, y) + TriangleMarker::new((10, 0), 4, fill)
                    });
                }
                Ok(())
            }
            _ => {
                let stroke = if markers {
                    color.stroke_width(2)
                } else {
                    color.mix(0.0).stroke_width(0)
                };
                let a = chart
                    .draw_series(xy().map(|c| Cross::new(c, 4, stroke)))
                    .map_err(|e| err(&e))?;
                if !s.label.is_empty() {
                    a.label(s.label.as_str())
                        .legend(move |(x, y)| legend_line(x, y) + Cross::new((10, 0), 4, stroke));
                }
                Ok::<(), String>(())
            }
        };
        anno?;
    }
    // Marker labels stagger downwards so that close lines keep readable labels.
    for (k, m) in plot.markers.iter().enumerate() {
        let style = ShapeStyle::from(&BLACK.mix(0.6)).stroke_width(1);
        chart
            .draw_series([PathElement::new(
                vec![(m.x, y_lo_axis), (m.x, y_hi_axis)],
                style,
            )])
            .map_err(|e| err(&e))?;
        chart
            .draw_series([EmptyElement::at((m.x, y_hi_axis))
                + Text::new(
                    m.label.clone(),
                    (4, 4 + 15 * k as i32),
                    ("sans-serif", 13).into_font().color(&BLACK),
                )])
            .map_err(|e| err(&e))?;
    }
    if plot.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()
            .map_err(|e| err(&e))?;
    }
    Ok(())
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
    fn tick_labels_are_short() {
        assert_eq!(tick(2.0e9), "2e9");
        assert_eq!(tick(1.25e-5), "1.25e-5");
        assert_eq!(tick(200.0), "200");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(1500.0), "1500");
        assert_eq!(tick(0.0), "0");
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
