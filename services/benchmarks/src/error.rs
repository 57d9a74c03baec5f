//! Why a benchmark, or the scoring of an in-process run, could not run.

use skyloop_model::ModelError;
use skyloop_shared_types::config::ConfigError;

/// Why a benchmark of this crate failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A configuration (scenario, sensors, controller) could not be loaded or does not
    /// suit the vehicle.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A scenario's speed could not be set.
    #[error("{0}")]
    Scenario(String),
    /// The vehicle model of an integrator setting could not be built.
    #[error("cannot build the vehicle model")]
    Model(#[source] ModelError),
}
