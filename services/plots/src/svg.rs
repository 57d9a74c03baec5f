//! Drawing a figure as SVG ([`write_svg`]): a grid of line charts under one title, drawn
//! in memory with `plotters` and written atomically in one go.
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

use crate::axis::{format_linear, format_log, log_ticks, Bounds};
use crate::error::{DrawError, PanelError, PlotError, SeriesError};
use crate::panel::{Panel, Scale, Series};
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
pub fn write_svg(
    path: &Path,
    title: &str,
    panels: &[Panel],
    columns: usize,
) -> Result<(), PlotError> {
    let svg = render_svg(title, panels, columns).map_err(|source| PlotError::Draw {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(skyloop_runtime::results::write_atomically(
        path,
        svg.as_bytes(),
    )?)
}

/// Draws the figure described by [`write_svg`] and returns the SVG text.
fn render_svg(title: &str, panels: &[Panel], columns: usize) -> Result<String, DrawError> {
    if panels.is_empty() {
        return Err(DrawError::NoPanels);
    }
    if columns == 0 {
        return Err(DrawError::NoColumns);
    }
    let prepared = panels
        .iter()
        .map(|panel| {
            PreparedPanel::new(panel).map_err(|source| DrawError::Panel {
                title: panel.title.clone(),
                source,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;

    let columns = columns.min(panels.len());
    let rows = panels.len().div_ceil(columns);
    let title_height = if title.is_empty() { 0 } else { TITLE_HEIGHT };
    let width = to_u32(columns)?
        .checked_mul(PANEL_WIDTH)
        .ok_or(DrawError::TooManyColumns(columns))?;
    let height = to_u32(rows)?
        .checked_mul(PANEL_HEIGHT)
        .and_then(|h| h.checked_add(title_height))
        .ok_or(DrawError::TooManyPanels(panels.len()))?;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_backend_err)?;
        let grid_area = if title.is_empty() {
            root.clone()
        } else {
            let (top, rest) = root.split_vertically(title_height);
            top.titled(title, (FONT, 28)).map_err(figure_backend_err)?;
            rest
        };
        let cells = grid_area.split_evenly((rows, columns));
        for (panel, cell) in prepared.iter().zip(cells.iter()) {
            draw_panel(cell, panel).map_err(|source| DrawError::Panel {
                title: panel.panel.title.clone(),
                source,
            })?;
        }
        root.present().map_err(figure_backend_err)?;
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
    fn new(panel: &'a Panel) -> Result<Self, PanelError> {
        if panel.series.is_empty() {
            return Err(PanelError::NoSeries);
        }
        let log_x = panel.x_scale == Scale::Log;
        let mut segments = Vec::with_capacity(panel.series.len());
        let mut x_bounds = Bounds::default();
        let mut y_bounds = Bounds::default();
        for series in &panel.series {
            let runs = split_series(series, log_x).map_err(|source| PanelError::Series {
                label: series.label.clone(),
                source,
            })?;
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
        .map_err(PanelError::XAxis)?;
        let y_range = y_bounds.linear_range().map_err(PanelError::YAxis)?;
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
fn split_series(series: &Series, log_x: bool) -> Result<Vec<Vec<(f64, f64)>>, SeriesError> {
    if series.x.len() != series.y.len() {
        return Err(SeriesError::Lengths {
            x: series.x.len(),
            y: series.y.len(),
        });
    }
    if series.x.is_empty() {
        return Err(SeriesError::Empty);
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
        return Err(SeriesError::NothingDrawable {
            points: series.x.len(),
            log_x,
        });
    }
    Ok(runs)
}

/// Draws one panel into `area`.
fn draw_panel(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    p: &PreparedPanel,
) -> Result<(), PanelError> {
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
                .map_err(panel_backend_err)?;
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
                .map_err(panel_backend_err)?;
            draw_chart(chart, p, &|v: &f64| format_log(*v))
        }
    }
}

/// Draws the mesh, the series and the legend of a panel whose chart is built.
fn draw_chart<'a, X>(
    mut chart: ChartContext<'a, SVGBackend<'a>, Cartesian2d<X, RangedCoordf64>>,
    p: &PreparedPanel,
    x_format: &dyn Fn(&f64) -> String,
) -> Result<(), PanelError>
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
        .map_err(panel_backend_err)?;

    for (i, (series, runs)) in p.panel.series.iter().zip(&p.segments).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let line = color.stroke_width(2);
        chart
            .draw_series(
                runs.iter()
                    .filter(|run| run.len() > 1)
                    .map(|run| PathElement::new(run.clone(), line)),
            )
            .map_err(panel_backend_err)?
            .label(series.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], line));
        // Isolated points have no line to draw; show them as dots.
        chart
            .draw_series(
                runs.iter()
                    .filter(|run| run.len() == 1)
                    .map(|run| Circle::new(run[0], 3, color.filled())),
            )
            .map_err(panel_backend_err)?;
    }

    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE)
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
        .map_err(panel_backend_err)?;
    Ok(())
}

/// Converts a grid dimension to pixels' integer type.
fn to_u32(n: usize) -> Result<u32, DrawError> {
    u32::try_from(n).map_err(|_| DrawError::GridTooLarge(n))
}

/// A plotters error (generic over the backend) while drawing the figure's frame.
fn figure_backend_err<E: std::fmt::Display>(e: E) -> DrawError {
    DrawError::Backend(e.to_string())
}

/// A plotters error (generic over the backend) while drawing a panel.
fn panel_backend_err<E: std::fmt::Display>(e: E) -> PanelError {
    PanelError::Backend(e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// `err` and its causes, one after the other as `anyhow`'s `{:#}` prints them.
    fn chain(err: &dyn std::error::Error) -> String {
        let mut text = err.to_string();
        let mut cause = err.source();
        while let Some(c) = cause {
            text = format!("{text}: {c}");
            cause = c.source();
        }
        text
    }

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
        let msg = chain(&err);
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
            let msg = chain(&err);
            assert!(msg.starts_with("cannot draw figure "), "{msg}");
            assert!(msg.contains(expected), "{msg} lacks {expected}");
            assert!(!path.exists());
        }
        let ok = [panel("P", Scale::Linear, vec![sine("s", 0.0)])];
        let err = write_svg(&path, "t", &ok, 0).expect_err("zero columns");
        assert!(chain(&err).contains("columns"));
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
        let msg = chain(&err);
        assert!(
            msg.starts_with(&format!("cannot write {}", path.display())),
            "{msg}"
        );
        assert!(msg.contains("No such file or directory"), "{msg}");
    }
}
