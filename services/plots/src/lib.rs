//! SVG figures of skyloop's results: line charts of simulation runs, transmissibility
//! curves, benchmark timings.
//!
//! The simulator's outputs (body heave and pitch, road-wheel travel, frequency responses,
//! benchmark timings, …) are easiest to check by eye, and reproducing the paper's figures
//! needs them drawn the same way every time. This crate turns a few named series into a
//! self-contained SVG file with the `plotters` crate, so that a figure is written next to
//! its numbers without any Python or system plotting tools.
//!
//! - [`write_svg`] draws a grid of [`Panel`]s (each a chart of [`Series`] over a
//!   [`Scale::Linear`] or [`Scale::Log`] x axis) under one title and writes the file
//!   atomically (`skyloop_runtime::results`: a reader sees the whole file or none).
//! - [`Series::decimated`] keeps a long time series to [`MAX_POINTS`] without losing a
//!   peak ([`min_max_buckets`]).
//! - [`figures`] holds the figure sets of the simulator's runs: time responses, a
//!   recording's signals, transmissibility curves.
//! - Every failure is a [`PlotError`], whose causes name the panel and series at fault.

mod axis;
mod error;
pub mod figures;
mod panel;
mod svg;

pub use error::{DrawError, PanelError, PlotError, RangeError, SeriesError};
pub use panel::{min_max_buckets, Panel, Scale, Series, MAX_POINTS};
pub use svg::write_svg;
