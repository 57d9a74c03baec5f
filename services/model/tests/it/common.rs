//! Helpers shared by the model's integration tests.
#![allow(dead_code)]

use skyloop_model::VehicleModel;
use skyloop_shared_types::config::{embedded, ScenarioConfig, VehicleConfig};

/// The reference vehicle configuration.
pub fn reference_config() -> VehicleConfig {
    embedded::vehicle()
}

/// The reference model.
pub fn reference_model() -> VehicleModel {
    VehicleModel::new(&reference_config()).expect("reference model")
}

/// A built-in scenario.
pub fn scenario(name: &str) -> ScenarioConfig {
    embedded::scenario(name).expect("built-in scenario")
}

/// The bump scenario at `speed_m_s`.
pub fn bump_at(speed_m_s: f64) -> ScenarioConfig {
    let mut s = scenario("bump");
    s.set_speed_m_s(speed_m_s).unwrap();
    s
}
