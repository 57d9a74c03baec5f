//! Types every skyloop service shares: the vehicle state vector, the station and damper
//! layout of the 2S1, and the configuration schema with its validating loader.
//!
//! This crate holds data and the rules that make data valid; the physics lives in
//! `skyloop-model`. Later the wire messages of the three-process loop join it, so that a
//! plant, an observer and a controller built from the same commit agree on every byte.

pub mod config;
pub mod messages;
pub mod signal_names;
pub mod state;
pub mod stations;
pub mod telemetry;
pub mod timing;

pub use config::{ConfigError, ScenarioConfig, VehicleConfig};
pub use state::{DamperCurrents, VehicleState};
pub use stations::{Side, DAMPER_STATIONS, NUM_AXLES, NUM_DAMPERS, NUM_DOF, NUM_STATIONS};
