//! Why a figure could not be drawn or written. The causes nest as the figure does (the
//! figure, one of its panels, one of its series or axes), so that `{:#}` of an
//! `anyhow::Error` made from a [`PlotError`] reads as one line from the file down to
//! the reason, e.g. `cannot draw figure f.svg: panel 'Bad': series 'neg': none of its 3
//! points has finite coordinates and x > 0 (the x axis is logarithmic)`.

use skyloop_runtime::results::WriteError;
use std::path::PathBuf;

/// Why [`crate::write_svg`] (or a figure set of [`crate::figures`]) failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The figure could not be drawn; nothing was written.
    #[error("cannot draw figure {}", path.display())]
    Draw {
        /// The figure's file.
        path: PathBuf,
        /// What was wrong with the figure.
        #[source]
        source: DrawError,
    },
    /// The drawn figure could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// What was wrong with a figure as a whole.
#[derive(Debug, thiserror::Error)]
pub enum DrawError {
    /// No panel was given.
    #[error("no panels to draw")]
    NoPanels,
    /// `columns` was 0.
    #[error("the number of columns must be at least 1")]
    NoColumns,
    /// The figure would be wider than a `u32` of pixels.
    #[error("too many columns: {0}")]
    TooManyColumns(usize),
    /// The figure would be taller than a `u32` of pixels.
    #[error("too many panels: {0}")]
    TooManyPanels(usize),
    /// A grid dimension does not fit a `u32`.
    #[error("grid dimension {0} is too large")]
    GridTooLarge(usize),
    /// One panel could not be drawn.
    #[error("panel '{title}'")]
    Panel {
        /// The panel's title.
        title: String,
        /// What was wrong with it.
        #[source]
        source: PanelError,
    },
    /// The SVG backend failed.
    #[error("plotting failed: {0}")]
    Backend(String),
}

/// What was wrong with one panel.
#[derive(Debug, thiserror::Error)]
pub enum PanelError {
    /// The panel has no series.
    #[error("it has no series")]
    NoSeries,
    /// One of its series cannot be drawn.
    #[error("series '{label}'")]
    Series {
        /// The series' label.
        label: String,
        /// What was wrong with it.
        #[source]
        source: SeriesError,
    },
    /// The x axis has no drawable range.
    #[error("x axis")]
    XAxis(#[source] RangeError),
    /// The y axis has no drawable range.
    #[error("y axis")]
    YAxis(#[source] RangeError),
    /// The SVG backend failed.
    #[error("plotting failed: {0}")]
    Backend(String),
}

/// What was wrong with one series.
#[derive(Debug, thiserror::Error)]
pub enum SeriesError {
    /// `x` and `y` differ in length.
    #[error("x has {x} points but y has {y}")]
    Lengths {
        /// Length of `x`.
        x: usize,
        /// Length of `y`.
        y: usize,
    },
    /// The series has no point.
    #[error("the series is empty")]
    Empty,
    /// No point has finite coordinates (and, on a log axis, x > 0).
    #[error(
        "none of its {points} points has finite coordinates{}",
        if *log_x { " and x > 0 (the x axis is logarithmic)" } else { "" }
    )]
    NothingDrawable {
        /// Number of points of the series.
        points: usize,
        /// Whether the x axis is logarithmic.
        log_x: bool,
    },
}

/// Why an axis has no drawable range.
#[derive(Debug, thiserror::Error)]
pub enum RangeError {
    /// No value at all.
    #[error("no data")]
    NoData,
    /// A log axis over a value that is not positive.
    #[error("a log axis needs positive values, got {0:e}")]
    NotPositive(f64),
    /// The range does not fit an `f64`.
    #[error("the data range {lo:e}..{hi:e} is too wide to draw")]
    TooWide {
        /// Smallest value.
        lo: f64,
        /// Largest value.
        hi: f64,
    },
}
