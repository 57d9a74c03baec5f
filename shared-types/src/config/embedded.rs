//! The reference configuration files, compiled in so that every binary runs with no files
//! on disk. `configs/` in the repository is the single source; these are its bytes.

use super::{from_ron_file, from_ron_str, ConfigError, LoopConfig, ScenarioConfig, VehicleConfig};
use std::path::Path;

/// `configs/vehicle-2s1.ron`.
pub const VEHICLE_2S1: &str = include_str!("../../../configs/vehicle-2s1.ron");

/// `configs/sensors.ron`.
pub const SENSORS: &str = include_str!("../../../configs/sensors.ron");

/// The sensor configuration from `path`, or the embedded default when `None`.
pub fn sensors_or_file(path: Option<&Path>) -> Result<super::SensorConfig, ConfigError> {
    match path {
        Some(p) => from_ron_file(p),
        None => from_ron_str(SENSORS, "embedded:configs/sensors.ron"),
    }
}

/// `configs/observer.ron`.
pub const OBSERVER: &str = include_str!("../../../configs/observer.ron");

/// The observer configuration from `path`, or the embedded default when `None`.
pub fn observer_or_file(path: Option<&Path>) -> Result<super::ObserverConfig, ConfigError> {
    match path {
        Some(p) => from_ron_file(p),
        None => from_ron_str(OBSERVER, "embedded:configs/observer.ron"),
    }
}

/// `configs/budgets.ron`.
pub const BUDGETS: &str = include_str!("../../../configs/budgets.ron");

/// The latency budgets from `path`, or the embedded default when `None`.
pub fn budgets_or_file(path: Option<&Path>) -> Result<super::BudgetConfig, ConfigError> {
    match path {
        Some(p) => from_ron_file(p),
        None => from_ron_str(BUDGETS, "embedded:configs/budgets.ron"),
    }
}

/// `configs/controller.ron`.
pub const CONTROLLER: &str = include_str!("../../../configs/controller.ron");

/// The controller configuration from `path`, or the embedded default when `None`.
pub fn controller_or_file(path: Option<&Path>) -> Result<super::ControllerConfig, ConfigError> {
    match path {
        Some(p) => from_ron_file(p),
        None => from_ron_str(CONTROLLER, "embedded:configs/controller.ron"),
    }
}

/// `configs/loop.ron`.
pub const LOOP: &str = include_str!("../../../configs/loop.ron");

/// The built-in scenarios, by name, with their file contents.
pub const SCENARIOS: &[(&str, &str)] = &[
    ("flat", include_str!("../../../configs/scenarios/flat.ron")),
    (
        "step-heave",
        include_str!("../../../configs/scenarios/step-heave.ron"),
    ),
    (
        "step-pitch",
        include_str!("../../../configs/scenarios/step-pitch.ron"),
    ),
    (
        "step-roll",
        include_str!("../../../configs/scenarios/step-roll.ron"),
    ),
    ("bump", include_str!("../../../configs/scenarios/bump.ron")),
    ("sine", include_str!("../../../configs/scenarios/sine.ron")),
    (
        "iso8608",
        include_str!("../../../configs/scenarios/iso8608.ron"),
    ),
];

/// The default vehicle configuration.
pub fn vehicle() -> VehicleConfig {
    from_ron_str(VEHICLE_2S1, "embedded:configs/vehicle-2s1.ron")
        .expect("the embedded vehicle configuration is validated by the test suite")
}

/// The loop configuration from `path`, or the embedded default when `None`.
pub fn loop_or_file(path: Option<&Path>) -> Result<LoopConfig, ConfigError> {
    match path {
        Some(p) => from_ron_file(p),
        None => from_ron_str(LOOP, "embedded:configs/loop.ron"),
    }
}

/// The vehicle configuration from `path`, or the embedded default when `None`.
pub fn vehicle_or_file(path: Option<&Path>) -> Result<VehicleConfig, ConfigError> {
    match path {
        Some(p) => from_ron_file(p),
        None => Ok(vehicle()),
    }
}

/// A scenario by built-in name, or else by path to a RON file.
pub fn scenario(name_or_path: &str) -> Result<ScenarioConfig, ConfigError> {
    if let Some((name, text)) = SCENARIOS.iter().find(|(n, _)| *n == name_or_path) {
        return from_ron_str(text, &format!("embedded:configs/scenarios/{name}.ron"));
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        return Err(ConfigError::UnknownScenario {
            name: name_or_path.to_string(),
            known: SCENARIOS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    from_ron_file(path)
}
