//! The reference configuration files, compiled in so that every binary runs with no files
//! on disk. `configs/` in the repository is the single source; these are its bytes.
//!
//! Each kind has a loader that keeps the origin and the text ([`Loaded`], for the checks
//! that span files: `vehicle_loaded`, `loop_loaded`, …, `scenario_loaded`) and a thin
//! wrapper that returns the bare value (`vehicle_or_file`, …, `scenario`).

use super::{
    load_file, load_str, BudgetConfig, ConfigError, ControllerConfig, LoadableConfig, Loaded,
    LoopConfig, ObserverConfig, ScenarioConfig, SensorConfig, VehicleConfig,
};
use std::path::Path;

/// The configuration at `path`, or the embedded `text` (named `embedded:configs/{name}`)
/// when `None`.
fn file_or_embedded<T: LoadableConfig>(
    path: Option<&Path>,
    text: &'static str,
    name: &str,
) -> Result<Loaded<T>, ConfigError> {
    match path {
        Some(p) => load_file(p),
        None => load_str(text, &format!("embedded:configs/{name}")),
    }
}

/// `configs/vehicle-2s1.ron`.
pub const VEHICLE_2S1: &str = include_str!("../../../configs/vehicle-2s1.ron");

/// `configs/sensors.ron`.
pub const SENSORS: &str = include_str!("../../../configs/sensors.ron");

/// The sensor configuration from `path`, or the embedded default when `None`.
pub fn sensors_loaded(path: Option<&Path>) -> Result<Loaded<SensorConfig>, ConfigError> {
    file_or_embedded(path, SENSORS, "sensors.ron")
}

/// [`sensors_loaded`] without the origin.
pub fn sensors_or_file(path: Option<&Path>) -> Result<SensorConfig, ConfigError> {
    sensors_loaded(path).map(Loaded::into_inner)
}

/// `configs/observer.ron`.
pub const OBSERVER: &str = include_str!("../../../configs/observer.ron");

/// The observer configuration from `path`, or the embedded default when `None`.
pub fn observer_loaded(path: Option<&Path>) -> Result<Loaded<ObserverConfig>, ConfigError> {
    file_or_embedded(path, OBSERVER, "observer.ron")
}

/// [`observer_loaded`] without the origin.
pub fn observer_or_file(path: Option<&Path>) -> Result<ObserverConfig, ConfigError> {
    observer_loaded(path).map(Loaded::into_inner)
}

/// `configs/budgets.ron`.
pub const BUDGETS: &str = include_str!("../../../configs/budgets.ron");

/// The latency budgets from `path`, or the embedded default when `None`.
pub fn budgets_loaded(path: Option<&Path>) -> Result<Loaded<BudgetConfig>, ConfigError> {
    file_or_embedded(path, BUDGETS, "budgets.ron")
}

/// [`budgets_loaded`] without the origin.
pub fn budgets_or_file(path: Option<&Path>) -> Result<BudgetConfig, ConfigError> {
    budgets_loaded(path).map(Loaded::into_inner)
}

/// `configs/controller.ron`.
pub const CONTROLLER: &str = include_str!("../../../configs/controller.ron");

/// The controller configuration from `path`, or the embedded default when `None`.
pub fn controller_loaded(path: Option<&Path>) -> Result<Loaded<ControllerConfig>, ConfigError> {
    file_or_embedded(path, CONTROLLER, "controller.ron")
}

/// [`controller_loaded`] without the origin.
pub fn controller_or_file(path: Option<&Path>) -> Result<ControllerConfig, ConfigError> {
    controller_loaded(path).map(Loaded::into_inner)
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
    vehicle_loaded(None)
        .expect("the embedded vehicle configuration is validated by the test suite")
        .into_inner()
}

/// The loop configuration from `path`, or the embedded default when `None`.
pub fn loop_loaded(path: Option<&Path>) -> Result<Loaded<LoopConfig>, ConfigError> {
    file_or_embedded(path, LOOP, "loop.ron")
}

/// [`loop_loaded`] without the origin.
pub fn loop_or_file(path: Option<&Path>) -> Result<LoopConfig, ConfigError> {
    loop_loaded(path).map(Loaded::into_inner)
}

/// The vehicle configuration from `path`, or the embedded default when `None`.
pub fn vehicle_loaded(path: Option<&Path>) -> Result<Loaded<VehicleConfig>, ConfigError> {
    file_or_embedded(path, VEHICLE_2S1, "vehicle-2s1.ron")
}

/// [`vehicle_loaded`] without the origin.
pub fn vehicle_or_file(path: Option<&Path>) -> Result<VehicleConfig, ConfigError> {
    vehicle_loaded(path).map(Loaded::into_inner)
}

/// A scenario by built-in name, or else by path to a RON file.
pub fn scenario_loaded(name_or_path: &str) -> Result<Loaded<ScenarioConfig>, ConfigError> {
    if let Some((name, text)) = SCENARIOS.iter().find(|(n, _)| *n == name_or_path) {
        return load_str(text, &format!("embedded:configs/scenarios/{name}.ron"));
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
    load_file(path)
}

/// [`scenario_loaded`] without the origin.
pub fn scenario(name_or_path: &str) -> Result<ScenarioConfig, ConfigError> {
    scenario_loaded(name_or_path).map(Loaded::into_inner)
}
