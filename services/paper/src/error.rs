//! Why `skyloop paper` could not compute or write its results.

use skyloop_plots::PlotError;
use skyloop_runtime::results::WriteError;
use skyloop_shared_types::config::ConfigError;

/// Why [`crate::run`] or [`crate::Paper::write_files`] failed.
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    /// An embedded scenario could not be loaded, or its road does not suit the vehicle
    /// (a wheel would lift off).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A bump speed of Tables 2–4 could not be set on the bump scenario.
    #[error("{0}")]
    Speed(String),
    /// The embedded `sine` scenario has another kind of road.
    #[error("the embedded sine scenario is not a sine road")]
    NotASineRoad,
    /// A worker thread stopped before returning its simulation's result.
    #[error("simulation {simulation} did not finish (a worker panicked)")]
    WorkerPanicked {
        /// Index of the job in the plan.
        simulation: usize,
    },
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A table could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}
