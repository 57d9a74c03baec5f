//! Helpers shared by the model's integration tests.
#![allow(dead_code)]

use skyloop_model::random::SplitMix64;
use skyloop_model::VehicleModel;
use skyloop_shared_types::config::{embedded, ScenarioConfig, VehicleConfig};
use skyloop_shared_types::state::VehicleState;
use skyloop_shared_types::stations::NUM_DOF;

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

/// A state with positions up to ±5 cm (rad at 1 m) and velocities whose deflection rates
/// fall anywhere from deep in the friction's stick band to well into slip.
pub fn random_state(rng: &mut SplitMix64, velocity_scale_m_s: f64) -> VehicleState {
    let mut s = VehicleState::AT_REST;
    for i in 0..NUM_DOF {
        s.position[i] = 0.05 * (2.0 * rng.next_unit() - 1.0);
        s.velocity[i] = velocity_scale_m_s * (2.0 * rng.next_unit() - 1.0);
    }
    s
}
