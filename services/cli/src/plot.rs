//! SVG figures for the `skyloop` command: line charts of simulation results.
//!
//! The simulator's outputs (body heave and pitch, road-wheel travel, frequency
//! responses, benchmark timings, …) are easiest to check by eye, and reproducing
//! the paper's figures needs them drawn the same way every time. This module
//! turns a few named series into a self-contained SVG file with the `plotters`
//! crate, so the CLI can write a figure next to its numbers without any Python
//! or system plotting tools.
//!
//! A figure is a grid of [`Panel`]s under one title. Each panel is a line chart
//! with a mesh, axis labels, a legend and either a linear or a logarithmic
//! x axis. Points whose coordinates are NaN or infinite (or, on a log axis,
//! not positive) are skipped and break the line there; a series with nothing
//! left to draw is an error, not an empty chart.
//!
//! Text is written as SVG `<text>` elements in a generic `sans-serif` font.
//! No font files are read (plotters is built without its `ttf`/`ab_glyph`
//! features), so plotters only estimates text widths while laying out the
//! chart; the viewer of the SVG picks the actual font.

use std::ops::Range;
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// Width of one panel in pixels.
const PANEL_WIDTH: u32 = 520;
/// Height of one panel in pixels.
const PANEL_HEIGHT: u32 = 360;
/// Height reserved above the panels for the figure title.
const TITLE_HEIGHT: u32 = 40;
/// Font used for every piece of text; the SVG viewer resolves it.
const FONT: &str = "sans-serif";
/// Relative margin added on each side of the data range.
const MARGIN: f64 = 0.05;
/// Largest number of labelled ticks on a log axis.
const MAX_LOG_LABELS: usize = 8;

/// Series colours, in order: series `i` of a panel gets `PALETTE[i % len]`.
const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4), // blue
    RGBColor(0xd6, 0x27, 0x28), // red
    RGBColor(0x2c, 0xa0, 0x2c), // green
    RGBColor(0xff, 0x7f, 0x0e), // orange
    RGBColor(0x94, 0x67, 0xbd), // purple
    RGBColor(0x8c, 0x56, 0x4b), // brown
    RGBColor(0xe3, 0x77, 0xc2), // pink
    RGBColor(0x17, 0xbe, 0xcf), // cyan
    RGBColor(0x7f, 0x7f, 0x7f), // grey
    RGBColor(0xbc, 0xbd, 0x22), // olive
];

/// One line on a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Name shown in the panel's legend.
    pub label: String,
    /// X coordinates; must have the same length as `y`.
    pub x: Vec<f64>,
    /// Y coordinates; must have the same length as `x`.
    pub y: Vec<f64>,
}

/// Most points drawn per time series: longer series are decimated by
/// [`min_max_buckets`].
pub const MAX_POINTS: usize = 5000;

impl Series {
    /// The series `label` over (`x`, `y`), decimated to at most [`MAX_POINTS`] points by
    /// [`min_max_buckets`], so that every peak is still drawn.
    pub fn decimated(label: impl Into<String>, x: &[f64], y: &[f64]) -> Self {
        let kept = min_max_buckets(y, MAX_POINTS);
        Self {
            label: label.into(),
            x: kept.iter().map(|&i| x[i]).collect(),
            y: kept.iter().map(|&i| y[i]).collect(),
        }
    }
}

/// The indices of `y` to draw when at most `max_points` (≥ 2) may be: all of them if
/// they fit, else `y` cut into `max_points / 2` buckets of equal length and each
/// bucket's smallest and largest value, in time order (once if they are the same
/// sample). A spike of a single sample therefore survives, whatever its bucket. NaN is
/// neither a bucket's smallest nor its largest value; a bucket of NaN only keeps its
/// first sample (the line breaks there, as it would undecimated).
pub fn min_max_buckets(y: &[f64], max_points: usize) -> Vec<usize> {
    if y.len() <= max_points {
        return (0..y.len()).collect();
    }
    let size = y.len().div_ceil((max_points / 2).max(1));
    let mut kept = Vec::with_capacity(max_points);
    for start in (0..y.len()).step_by(size) {
        let bucket = &y[start..(start + size).min(y.len())];
        let (mut lo, mut hi) = (0, 0);
        for (i, &v) in bucket.iter().enumerate() {
            if !v.is_nan() && (bucket[lo].is_nan() || v < bucket[lo]) {
                lo = i;
            }
            if !v.is_nan() && (bucket[hi].is_nan() || v > bucket[hi]) {
                hi = i;
            }
        }
        kept.push(start + lo.min(hi));
        if lo != hi {
            kept.push(start + lo.max(hi));
        }
    }
    kept
}

/// Axis scaling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Evenly spaced values.
    Linear,
    /// Base-10 logarithmic; only positive values can be shown.
    Log,
}

/// One chart: a title, axis labels (with units, e.g. `time [s]`), and its series.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption drawn above the chart.
    pub title: String,
    /// Label of the x axis, with units.
    pub x_label: String,
    /// Label of the y axis, with units.
    pub y_label: String,
    /// Scaling of the x axis (the y axis is always linear).
    pub x_scale: Scale,
    /// The lines to draw; at least one.
    pub series: Vec<Series>,
}

/// Writes a figure of one or more panels laid out in a grid of `columns` columns to `path` as SVG.
/// `title` is drawn above all panels. Each panel has a legend (series labels) and a mesh.
/// The figure size is about 520×360 px per panel.
///
/// Panels fill the grid row by row; `columns` larger than the number of panels
/// is reduced to it. Non-finite points (and non-positive x on a log axis) are
/// skipped. It is an error to pass no panels, `columns == 0`, a panel without
/// series, a series whose `x` and `y` differ in length, or a series with no
/// drawable point. The figure is drawn in memory and written in one go, so a
/// drawing error leaves no file behind.
pub fn write_svg(path: &Path, title: &str, panels: &[Panel], columns: usize) -> Result<()> {
    let context = || format!("cannot draw figure {}", path.display());
    let svg = render_svg(title, panels, columns).with_context(context)?;
    crate::output::write_atomically(path, svg.as_bytes())
}

/// Draws the figure described by [`write_svg`] and returns the SVG text.
fn render_svg(title: &str, panels: &[Panel], columns: usize) -> Result<String> {
    if panels.is_empty() {
        bail!("no panels to draw");
    }
    if columns == 0 {
        bail!("the number of columns must be at least 1");
    }
    let prepared = panels
        .iter()
        .map(PreparedPanel::new)
        .collect::<Result<Vec<_>>>()?;

    let columns = columns.min(panels.len());
    let rows = panels.len().div_ceil(columns);
    let title_height = if title.is_empty() { 0 } else { TITLE_HEIGHT };
    let width = to_u32(columns)?
        .checked_mul(PANEL_WIDTH)
        .ok_or_else(|| anyhow!("too many columns: {columns}"))?;
    let height = to_u32(rows)?
        .checked_mul(PANEL_HEIGHT)
        .and_then(|h| h.checked_add(title_height))
        .ok_or_else(|| anyhow!("too many panels: {}", panels.len()))?;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let grid_area = if title.is_empty() {
            root.clone()
        } else {
            let (top, rest) = root.split_vertically(title_height);
            top.titled(title, (FONT, 28)).map_err(plot_err)?;
            rest
        };
        let cells = grid_area.split_evenly((rows, columns));
        for (panel, cell) in prepared.iter().zip(cells.iter()) {
            draw_panel(cell, panel).with_context(|| format!("panel '{}'", panel.panel.title))?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// A panel whose points have been filtered and whose axis ranges are known.
struct PreparedPanel<'a> {
    /// The caller's panel (titles, labels, scale).
    panel: &'a Panel,
    /// Per series, the runs of consecutive drawable points.
    segments: Vec<Vec<Vec<(f64, f64)>>>,
    /// X range including margins.
    x_range: Range<f64>,
    /// Y range including margins.
    y_range: Range<f64>,
}

impl<'a> PreparedPanel<'a> {
    /// Checks `panel`, splits its series at undrawable points and computes the axis ranges.
    fn new(panel: &'a Panel) -> Result<Self> {
        let context = || format!("panel '{}'", panel.title);
        if panel.series.is_empty() {
            return Err(anyhow!("it has no series")).with_context(context);
        }
        let log_x = panel.x_scale == Scale::Log;
        let mut segments = Vec::with_capacity(panel.series.len());
        let mut x_bounds = Bounds::default();
        let mut y_bounds = Bounds::default();
        for series in &panel.series {
            let runs = split_series(series, log_x)
                .with_context(|| format!("series '{}'", series.label))
                .with_context(context)?;
            for &(x, y) in runs.iter().flatten() {
                x_bounds.add(x);
                y_bounds.add(y);
            }
            segments.push(runs);
        }
        let x_range = if log_x {
            x_bounds.log_range()
        } else {
            x_bounds.linear_range()
        }
        .context("x axis")
        .with_context(context)?;
        let y_range = y_bounds
            .linear_range()
            .context("y axis")
            .with_context(context)?;
        Ok(Self {
            panel,
            segments,
            x_range,
            y_range,
        })
    }
}

/// Splits a series into runs of consecutive drawable points.
///
/// A point is drawable when both coordinates are finite and, on a log x axis,
/// `x > 0`. Errors if the lengths differ or nothing is drawable.
fn split_series(series: &Series, log_x: bool) -> Result<Vec<Vec<(f64, f64)>>> {
    if series.x.len() != series.y.len() {
        bail!(
            "x has {} points but y has {}",
            series.x.len(),
            series.y.len()
        );
    }
    if series.x.is_empty() {
        bail!("the series is empty");
    }
    let mut runs = Vec::new();
    let mut current = Vec::new();
    for (&x, &y) in series.x.iter().zip(&series.y) {
        if x.is_finite() && y.is_finite() && (!log_x || x > 0.0) {
            current.push((x, y));
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    if runs.is_empty() {
        if log_x {
            bail!(
                "none of its {} points has finite coordinates and x > 0 (the x axis is logarithmic)",
                series.x.len()
            );
        }
        bail!(
            "none of its {} points has finite coordinates",
            series.x.len()
        );
    }
    Ok(runs)
}

/// Running minimum and maximum of finite values.
#[derive(Default)]
struct Bounds {
    /// Smallest and largest value seen so far.
    min_max: Option<(f64, f64)>,
}

impl Bounds {
    /// Includes `v` (which must be finite).
    fn add(&mut self, v: f64) {
        self.min_max = Some(match self.min_max {
            None => (v, v),
            Some((lo, hi)) => (lo.min(v), hi.max(v)),
        });
    }

    /// The range with a 5 % margin on each side; never empty.
    fn linear_range(&self) -> Result<Range<f64>> {
        let (lo, hi) = self.min_max.ok_or_else(|| anyhow!("no data"))?;
        let scale = lo.abs().max(hi.abs()).max(1.0);
        let span = hi - lo;
        let pad = if span > 0.0 {
            (span * MARGIN).max(1e-9 * scale)
        } else if lo != 0.0 {
            // A flat series: show a band of ±5 % of its value around it.
            (lo.abs() * MARGIN).max(1e-9 * scale)
        } else {
            1.0
        };
        let range = (lo - pad)..(hi + pad);
        if !(range.end - range.start).is_finite() {
            bail!("the data range {lo:e}..{hi:e} is too wide to draw");
        }
        Ok(range)
    }

    /// The range (of positive values) with a 5 % margin on each side in log space.
    fn log_range(&self) -> Result<Range<f64>> {
        let (lo, hi) = self.min_max.ok_or_else(|| anyhow!("no data"))?;
        if lo <= 0.0 {
            bail!("a log axis needs positive values, got {lo:e}");
        }
        let (l0, l1) = (lo.log10(), hi.log10());
        let pad = if l1 > l0 {
            ((l1 - l0) * MARGIN).max(1e-9)
        } else {
            // A single x value: one twentieth of a decade on each side.
            MARGIN
        };
        let range = 10f64.powf(l0 - pad)..10f64.powf(l1 + pad);
        if range.start <= 0.0 || !range.end.is_finite() {
            bail!("the data range {lo:e}..{hi:e} is too wide to draw");
        }
        Ok(range)
    }
}

/// Draws one panel into `area`.
fn draw_panel(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    p: &PreparedPanel,
) -> Result<()> {
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&p.panel.title, (FONT, 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70);
    match p.panel.x_scale {
        Scale::Linear => {
            let chart = builder
                .build_cartesian_2d(p.x_range.clone(), p.y_range.clone())
                .map_err(plot_err)?;
            let span = p.x_range.end - p.x_range.start;
            draw_chart(chart, p, &move |v: &f64| format_linear(*v, span))
        }
        Scale::Log => {
            let (bold, light) = log_ticks(p.x_range.start, p.x_range.end);
            let x_coord = p
                .x_range
                .clone()
                .log_scale()
                .with_key_points(bold)
                .with_light_points(light);
            let chart = builder
                .build_cartesian_2d(x_coord, p.y_range.clone())
                .map_err(plot_err)?;
            draw_chart(chart, p, &|v: &f64| format_log(*v))
        }
    }
}

/// Draws the mesh, the series and the legend of a panel whose chart is built.
fn draw_chart<'a, X>(
    mut chart: ChartContext<'a, SVGBackend<'a>, Cartesian2d<X, RangedCoordf64>>,
    p: &PreparedPanel,
    x_format: &dyn Fn(&f64) -> String,
) -> Result<()>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let y_span = p.y_range.end - p.y_range.start;
    let y_format = move |v: &f64| format_linear(*v, y_span);
    chart
        .configure_mesh()
        .x_desc(p.panel.x_label.as_str())
        .y_desc(p.panel.y_label.as_str())
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(x_format)
        .y_label_formatter(&y_format)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(0xe8, 0xe8, 0xe8))
        .bold_line_style(RGBColor(0xc8, 0xc8, 0xc8))
        .draw()
        .map_err(plot_err)?;

    for (i, (series, runs)) in p.panel.series.iter().zip(&p.segments).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let line = color.stroke_width(2);
        chart
            .draw_series(
                runs.iter()
                    .filter(|run| run.len() > 1)
                    .map(|run| PathElement::new(run.clone(), line)),
            )
            .map_err(plot_err)?
            .label(series.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], line));
        // Isolated points have no line to draw; show them as dots.
        chart
            .draw_series(
                runs.iter()
                    .filter(|run| run.len() == 1)
                    .map(|run| Circle::new(run[0], 3, color.filled())),
            )
            .map_err(plot_err)?;
    }

    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE)
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// Chooses labelled (bold) and unlabelled (light) tick positions for a log axis over `lo..hi`.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let in_range = |v: f64| v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12);
    let first = lo.log10().floor() as i32;
    let last = hi.log10().ceil() as i32;
    let at = |mantissas: &[f64]| -> Vec<f64> {
        (first..=last)
            .flat_map(|d| mantissas.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|&v| in_range(v))
            .collect()
    };
    let all = at(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    if all.len() < 2 {
        // Less than a decade between two integer mantissas: fall back to linear ticks.
        return (linear_ticks(lo, hi, 5), Vec::new());
    }
    let bold = if all.len() <= MAX_LOG_LABELS {
        all.clone()
    } else {
        let one_two_five = at(&[1.0, 2.0, 5.0]);
        if one_two_five.len() <= MAX_LOG_LABELS {
            one_two_five
        } else {
            let decades = at(&[1.0]);
            let every = decades.len().div_ceil(MAX_LOG_LABELS);
            decades.into_iter().step_by(every).collect()
        }
    };
    let light = if all.len() <= 200 {
        all.into_iter()
            .filter(|v| !bold.iter().any(|b| (b - v).abs() <= 1e-9 * v))
            .collect()
    } else {
        Vec::new()
    };
    (bold, light)
}

/// About `count` evenly spaced round values (steps of 1, 2 or 5 × 10^k) within `lo..hi`.
fn linear_ticks(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 {
        return vec![lo];
    }
    let raw = span / count.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|&s| span / s <= count as f64)
        .unwrap_or(10.0 * magnitude);
    let start = (lo / step).ceil() as i64;
    let end = (hi / step).floor() as i64;
    (start..=end).map(|k| k as f64 * step).collect()
}

/// Formats a tick value on a linear axis spanning `span`, compactly.
fn format_linear(v: f64, span: f64) -> String {
    if v.abs() <= span.abs() * 1e-9 {
        // Rounding noise around zero (e.g. 1e-17) is shown as zero.
        return "0".to_owned();
    }
    // Enough decimals to tell neighbouring ticks apart, at least three.
    let decimals = (-(span / 10.0).log10()).ceil().clamp(3.0, 9.0) as usize;
    format_number(v, decimals)
}

/// Formats a tick value on a log axis compactly.
fn format_log(v: f64) -> String {
    format_number(v, 6)
}

/// `v` with at most `decimals` decimals and no trailing zeros, or in scientific
/// notation when `|v|` is below 1e-3 or at least 1e5.
fn format_number(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".to_owned();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.3e}");
        return match s.split_once('e') {
            Some((mantissa, exponent)) => format!("{}e{exponent}", trim_zeros(mantissa)),
            None => s,
        };
    }
    let s = trim_zeros(&format!("{v:.decimals$}")).to_owned();
    if s == "-0" {
        "0".to_owned()
    } else {
        s
    }
}

/// Removes trailing zeros after a decimal point, and the point if nothing follows it.
fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// Converts a grid dimension to pixels' integer type.
fn to_u32(n: usize) -> Result<u32> {
    u32::try_from(n).map_err(|_| anyhow!("grid dimension {n} is too large"))
}

/// Turns a plotters error (generic over the backend) into an `anyhow::Error`.
fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh directory under the system temp dir, removed when dropped.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(name: &str) -> Self {
            static COUNTER: AtomicUsize = AtomicUsize::new(0);
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let dir = std::env::temp_dir().join(format!(
                "skyloop-plot-test-{}-{n}-{name}",
                std::process::id()
            ));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).expect("create temp dir");
            Self(dir)
        }

        fn file(&self, name: &str) -> PathBuf {
            self.0.join(name)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn series(label: &str, x: Vec<f64>, y: Vec<f64>) -> Series {
        Series {
            label: label.to_owned(),
            x,
            y,
        }
    }

    fn panel(title: &str, x_scale: Scale, series: Vec<Series>) -> Panel {
        Panel {
            title: title.to_owned(),
            x_label: "time [s]".to_owned(),
            y_label: "heave [m]".to_owned(),
            x_scale,
            series,
        }
    }

    fn sine(label: &str, phase: f64) -> Series {
        let x: Vec<f64> = (0..200).map(|i| i as f64 * 0.05).collect();
        let y = x.iter().map(|t| (t * 2.0 + phase).sin() * 0.1).collect();
        series(label, x, y)
    }

    /// Writes a figure and returns the SVG text, checking the basics.
    fn write_and_read(dir: &TempDir, title: &str, panels: &[Panel], columns: usize) -> String {
        let path = dir.file("figure.svg");
        write_svg(&path, title, panels, columns).expect("write_svg");
        assert!(path.is_file(), "{} was not written", path.display());
        let svg = std::fs::read_to_string(&path).expect("read svg");
        assert!(svg.trim_start().starts_with("<svg"), "not SVG: {svg:.80}");
        assert!(svg.trim_end().ends_with("</svg>"));
        assert!(!svg.contains("NaN"), "NaN in SVG");
        assert!(!svg.contains("inf"), "inf in SVG");
        svg
    }

    /// The `stroke` attribute value plotters writes for a palette colour.
    fn stroke_of(i: usize) -> String {
        let RGBColor(r, g, b) = PALETTE[i % PALETTE.len()];
        format!("stroke=\"#{r:02X}{g:02X}{b:02X}\"")
    }

    /// Number of `<polyline>` elements stroked with palette colour `i`.
    fn polylines_of(svg: &str, i: usize) -> usize {
        let stroke = stroke_of(i);
        svg.split("<polyline")
            .skip(1)
            .filter(|element| element.split('>').next().unwrap_or("").contains(&stroke))
            .count()
    }

    /// X pixel coordinates of the first polyline stroked with palette colour `i`.
    fn polyline_xs(svg: &str, i: usize) -> Vec<f64> {
        let stroke = stroke_of(i);
        let element = svg
            .split("<polyline")
            .skip(1)
            .map(|e| e.split('>').next().unwrap_or(""))
            .find(|e| e.contains(&stroke))
            .expect("polyline");
        let points = element
            .split("points=\"")
            .nth(1)
            .and_then(|p| p.split('"').next())
            .expect("points attribute");
        points
            .split_whitespace()
            .map(|pair| pair.split(',').next().unwrap().parse().unwrap())
            .collect()
    }

    fn text_elements(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = t.split_once('>')?.1;
                Some(body.split("</text>").next()?.trim().to_owned())
            })
            .collect()
    }

    #[test]
    fn decimation_keeps_a_one_sample_spike_and_bounds_the_length() {
        for n in [10_001, 60_000, 123_457] {
            let mut y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01).sin()).collect();
            for spike in [0, 1, n / 3 + 7, n - 1] {
                let saved = y[spike];
                y[spike] = 50.0;
                let x: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
                let s = Series::decimated("s", &x, &y);
                assert!(s.y.len() <= MAX_POINTS, "{n}: {} points", s.y.len());
                assert!(s.y.len() > MAX_POINTS / 3, "{n}: {} points", s.y.len());
                assert!(s.y.contains(&50.0), "spike at {spike} of {n} lost");
                assert!(s.x.contains(&x[spike]), "spike at {spike} of {n} misplaced");
                assert!(s.x.windows(2).all(|w| w[0] < w[1]), "not in time order");
                // The trough of every bucket survives too.
                y[spike] = -50.0;
                assert!(Series::decimated("s", &x, &y).y.contains(&-50.0));
                y[spike] = saved;
            }
        }
    }

    #[test]
    fn decimation_keeps_short_series_whole_and_skips_nan() {
        let y = [1.0, f64::NAN, 3.0];
        assert_eq!(min_max_buckets(&y, 4), vec![0, 1, 2]);
        // Two buckets of three: [NaN, 1, 5] keeps 1 and 5, [NaN, NaN, NaN] its first.
        let y = [f64::NAN, 1.0, 5.0, f64::NAN, f64::NAN, f64::NAN];
        assert_eq!(min_max_buckets(&y, 4), vec![1, 2, 3]);
    }

    #[test]
    fn writes_svg_with_title_labels_and_one_line_per_series() {
        let dir = TempDir::new("basic");
        let names = [
            "hull", "wheel 1", "wheel 2", "wheel 3", "wheel 4", "wheel 5", "wheel 6",
        ];
        let all: Vec<Series> = names
            .iter()
            .enumerate()
            .map(|(i, n)| sine(n, i as f64))
            .collect();
        let svg = write_and_read(
            &dir,
            "2S1 heave response",
            &[panel("Heave", Scale::Linear, all)],
            1,
        );
        let texts = text_elements(&svg);
        for expected in ["2S1 heave response", "Heave", "time [s]", "heave [m]"] {
            assert!(
                texts.iter().any(|t| t == expected),
                "no text {expected:?} in {texts:?}"
            );
        }
        for (i, name) in names.iter().enumerate() {
            assert!(texts.iter().any(|t| t == name), "no legend entry {name:?}");
            // The line itself plus the legend sample.
            assert_eq!(polylines_of(&svg, i), 2, "series {i} ({name})");
        }
        // Six distinguishable colours at least: the first six are all different.
        let strokes: std::collections::HashSet<String> = (0..6).map(stroke_of).collect();
        assert_eq!(strokes.len(), 6);
        assert!(svg.contains("stroke-width=\"2\""));
        // Legend box with a white background.
        assert!(svg.contains("fill=\"#FFFFFF\""));
    }

    #[test]
    fn grid_size_follows_panels_and_columns() {
        let dir = TempDir::new("grid");
        let panels: Vec<Panel> = (0..3)
            .map(|i| panel(&format!("Panel {i}"), Scale::Linear, vec![sine("s", 0.0)]))
            .collect();
        let svg = write_and_read(&dir, "Grid", &panels, 2);
        assert!(svg.contains("width=\"1040\""), "{:.120}", svg);
        assert!(svg.contains(&format!("height=\"{}\"", 2 * 360 + 40)));
        let texts = text_elements(&svg);
        for i in 0..3 {
            assert!(texts.contains(&format!("Panel {i}")));
        }
        // More columns than panels: no empty columns.
        let svg = write_and_read(&dir, "", &panels[..1], 4);
        assert!(svg.contains("width=\"520\""));
        assert!(svg.contains("height=\"360\""));
    }

    #[test]
    fn log_axis_skips_non_positive_x_and_labels_decades() {
        let dir = TempDir::new("log");
        let x: Vec<f64> = [-1.0, 0.0]
            .into_iter()
            .chain((0..=50).map(|i| 10f64.powf(-1.0 + i as f64 * 0.08)))
            .collect();
        let y = x.iter().map(|f| 1.0 / (1.0 + f * f)).collect();
        let svg = write_and_read(
            &dir,
            "Transmissibility",
            &[panel(
                "Frequency response",
                Scale::Log,
                vec![series("|H|", x, y)],
            )],
            1,
        );
        let texts = text_elements(&svg);
        for decade in ["0.1", "1", "10", "100", "1000"] {
            assert!(
                texts.iter().any(|t| t == decade),
                "no tick {decade} in {texts:?}"
            );
        }
        assert_eq!(polylines_of(&svg, 0), 2);
        // Points are placed logarithmically: 1, 10 and 100 are evenly spaced.
        let svg = write_and_read(
            &dir,
            "Decades",
            &[panel(
                "p",
                Scale::Log,
                vec![series("s", vec![1.0, 10.0, 100.0], vec![0.0, 1.0, 2.0])],
            )],
            1,
        );
        let xs = polyline_xs(&svg, 0);
        assert_eq!(xs.len(), 3, "{xs:?}");
        let (d1, d2) = (xs[1] - xs[0], xs[2] - xs[1]);
        assert!(d1 > 50.0 && (d1 - d2).abs() <= 1.0, "{xs:?}");
    }

    #[test]
    fn log_axis_without_positive_x_is_an_error() {
        let dir = TempDir::new("log-err");
        let path = dir.file("figure.svg");
        let bad = panel(
            "Bad",
            Scale::Log,
            vec![series(
                "neg",
                vec![-1.0, 0.0, f64::NAN],
                vec![1.0, 2.0, 3.0],
            )],
        );
        let err = write_svg(&path, "t", &[bad], 1).expect_err("must fail");
        let msg = format!("{err:#}");
        assert!(msg.starts_with("cannot draw figure "), "{msg}");
        assert!(msg.contains("x > 0"), "{msg}");
        assert!(msg.contains("'neg'") && msg.contains("'Bad'"), "{msg}");
        assert!(!path.exists());
    }

    #[test]
    fn non_finite_points_are_skipped_and_break_the_line() {
        let dir = TempDir::new("nan");
        let x = vec![0.0, 1.0, 2.0, f64::NAN, 4.0, 5.0, 6.0, 7.0, 8.0];
        let y = vec![
            0.0,
            1.0,
            0.5,
            1.0,
            f64::INFINITY,
            2.0,
            3.0,
            f64::NEG_INFINITY,
            1e300,
        ];
        let svg = write_and_read(
            &dir,
            "Diverging run",
            &[panel(
                "With gaps",
                Scale::Linear,
                vec![series("pitch", x, y)],
            )],
            1,
        );
        // Runs [0,1,2] and [5,6] become lines, the lone point at 8 a dot, plus the legend sample.
        assert_eq!(polylines_of(&svg, 0), 3);
        assert_eq!(svg.matches("<circle").count(), 1);
        // The y range comes from finite values only; the huge value is shown in scientific form.
        let texts = text_elements(&svg);
        assert!(
            texts
                .iter()
                .any(|t| t.contains("e299") || t.contains("e300")),
            "{texts:?}"
        );
    }

    #[test]
    fn empty_or_all_nan_data_is_an_error() {
        let dir = TempDir::new("empty");
        let path = dir.file("figure.svg");
        let cases = [
            (
                vec![panel(
                    "P",
                    Scale::Linear,
                    vec![series("empty", vec![], vec![])],
                )],
                "empty",
            ),
            (
                vec![panel(
                    "P",
                    Scale::Linear,
                    vec![series("nan", vec![f64::NAN, 1.0], vec![1.0, f64::NAN])],
                )],
                "finite",
            ),
            (vec![panel("P", Scale::Linear, vec![])], "no series"),
            (
                vec![panel(
                    "P",
                    Scale::Linear,
                    vec![series("odd", vec![1.0, 2.0], vec![1.0])],
                )],
                "x has 2 points but y has 1",
            ),
            (vec![], "no panels"),
        ];
        for (panels, expected) in cases {
            let err = write_svg(&path, "t", &panels, 1).expect_err(expected);
            let msg = format!("{err:#}");
            assert!(msg.starts_with("cannot draw figure "), "{msg}");
            assert!(msg.contains(expected), "{msg} lacks {expected}");
            assert!(!path.exists());
        }
        let ok = [panel("P", Scale::Linear, vec![sine("s", 0.0)])];
        let err = write_svg(&path, "t", &ok, 0).expect_err("zero columns");
        assert!(format!("{err:#}").contains("columns"));
    }

    #[test]
    fn flat_series_and_single_point_get_a_non_empty_range() {
        let dir = TempDir::new("flat");
        let svg = write_and_read(
            &dir,
            "Flat",
            &[
                panel(
                    "Constant",
                    Scale::Linear,
                    vec![series("c", vec![0.0, 1.0, 2.0], vec![3.0; 3])],
                ),
                panel(
                    "Zero",
                    Scale::Linear,
                    vec![series("z", vec![0.0, 1.0], vec![0.0; 2])],
                ),
                panel(
                    "One point",
                    Scale::Log,
                    vec![series("p", vec![5.0], vec![1.0])],
                ),
            ],
            3,
        );
        assert_eq!(polylines_of(&svg, 0), 2 + 2 + 1);
        assert_eq!(svg.matches("<circle").count(), 1);
        let mut b = Bounds::default();
        b.add(3.0);
        let r = b.linear_range().expect("range");
        assert!(r.start < 3.0 && r.end > 3.0);
        let r = b.log_range().expect("range");
        assert!(r.start > 0.0 && r.start < 3.0 && r.end > 3.0);
    }

    #[test]
    fn range_has_five_percent_margin() {
        let mut b = Bounds::default();
        for v in [2.0, -8.0, 12.0] {
            b.add(v);
        }
        let r = b.linear_range().expect("range");
        assert!((r.start - -9.0).abs() < 1e-12, "{r:?}");
        assert!((r.end - 13.0).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn text_is_escaped() {
        let dir = TempDir::new("escape");
        let svg = write_and_read(
            &dir,
            "a < b & c",
            &[panel("P", Scale::Linear, vec![sine("x<y", 0.0)])],
            1,
        );
        assert!(svg.contains("a &lt; b &amp; c"));
        assert!(svg.contains("x&lt;y"));
    }

    #[test]
    fn unwritable_path_is_an_error_with_context() {
        let dir = TempDir::new("unwritable");
        let path = dir.file("missing-dir").join("figure.svg");
        let err = write_svg(
            &path,
            "t",
            &[panel("P", Scale::Linear, vec![sine("s", 0.0)])],
            1,
        )
        .expect_err("missing directory");
        let msg = format!("{err:#}");
        assert!(
            msg.starts_with(&format!("cannot write {}", path.display())),
            "{msg}"
        );
        assert!(msg.contains("No such file or directory"), "{msg}");
    }

    #[test]
    fn numbers_are_compact() {
        assert_eq!(format_number(0.0, 3), "0");
        assert_eq!(format_number(1.5, 3), "1.5");
        assert_eq!(format_number(2.0, 3), "2");
        assert_eq!(format_number(-0.25, 3), "-0.25");
        assert_eq!(format_number(0.0001, 3), "1e-4");
        assert_eq!(format_number(1.5e-7, 3), "1.5e-7");
        assert_eq!(format_number(250000.0, 3), "2.5e5");
        assert_eq!(format_number(12345.678, 3), "12345.678");
        assert_eq!(format_linear(1e-17, 1.0), "0");
        assert_eq!(format_linear(0.30000000000000004, 1.0), "0.3");
        // Narrow ranges keep enough decimals to tell ticks apart.
        assert_eq!(format_linear(1.0002, 0.001), "1.0002");
        assert_eq!(format_log(0.002), "0.002");
    }

    #[test]
    fn log_ticks_cover_narrow_and_wide_ranges() {
        let (bold, light) = log_ticks(0.08, 1200.0);
        assert_eq!(bold, vec![0.1, 1.0, 10.0, 100.0, 1000.0]);
        assert!(light.iter().any(|v| (v - 20.0).abs() < 1e-9));
        let (bold, _) = log_ticks(2.1, 2.9);
        assert!(bold.len() >= 2, "{bold:?}");
        assert!(bold.iter().all(|v| (2.1..=2.9).contains(v)));
        let (bold, _) = log_ticks(1e-100, 1e100);
        assert!(bold.len() >= 2 && bold.len() <= MAX_LOG_LABELS, "{bold:?}");
    }
}
