//! ISO 8608 campaigns: where each control law pays, for comfort and for keeping the
//! wheels on the ground.
//!
//! A campaign ([`CampaignSpec`], RON; the default compiled in) is the product of road
//! classes, speeds, laws, road seeds, vehicle files and wheel-ground contact models; each
//! combination ([`Cell`]) is one simulated drive. [`run_campaign`] runs them on all the
//! threads it is given, storing each result as it comes, so a campaign stopped midway
//! resumes without computing a finished cell again. [`CampaignReport`] compares every
//! law with passive on the same road (comfort: ISO 2631 Wk RMS and VDV; road holding:
//! dynamic load coefficient, time off the ground, smallest ground force; suspension
//! travel), says where `skyhook-nonlinear` and `skyhook-linear` differ by more than
//! [`report::NOTABLE_PCT`] and where the hybrid law holds the road better than skyhook and
//! at what cost in comfort, and gives the tables and figures a person reads.

pub mod cell;
pub mod report;
pub mod runner;
pub mod spec;
pub mod store;

pub use cell::{Cell, CellMetrics, CellResult};
pub use report::{CampaignReport, Figure, FigurePanel, FigureSeries};
pub use runner::{run_campaign, CampaignOutcome, Progress, RunOptions};
pub use spec::CampaignSpec;

/// What can stop a campaign.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The campaign or a vehicle file does not load.
    #[error(transparent)]
    Config(#[from] skyloop_shared_types::ConfigError),
    /// A vehicle has no static equilibrium (or another model error).
    #[error("vehicle {vehicle}: {source}")]
    Vehicle {
        /// The vehicle as listed.
        vehicle: String,
        /// Why.
        source: skyloop_model::ModelError,
    },
    /// A file could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
}
