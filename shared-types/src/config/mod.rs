//! Configuration schema and loader.
//!
//! Every configuration is a RON file whose fields carry their units in their names. A file
//! is parsed with `deny_unknown_fields` and then validated once, so that the rest of the
//! project works with values that are known to be finite, in range and consistent. Every
//! error names the file, the line and the field (see [`ConfigError`]).
//!
//! The reference files under `configs/` are compiled into the binaries as defaults
//! (see [`embedded`]); `--config FILE` replaces them.

mod budgets;
mod controller;
mod error;
mod locate;
mod observer;
mod runtime;
mod scenario;
mod sensors;
mod vehicle;

pub mod embedded;

pub use budgets::{BudgetConfig, LatencyBudget, LatencyStage};
pub use controller::{
    ControllerConfig, LawFallback, SwapConfig, EXE_DIR_PLACEHOLDER, MAX_SHADOW_ESTIMATES,
};
pub use error::ConfigError;
pub use observer::{ImuBiasSigma, InitialSigma, ObserverConfig, ObserverKind, RoadPrior};
pub use runtime::{LoopConfig, ServiceRealtime};
pub use scenario::{
    BumpRoad, Iso8608Road, RoadClass, RoadConfig, ScenarioConfig, SineCase, SineRoad, StepPattern,
    StepRoad, SweepConfig,
};
pub use sensors::{ChannelConfig, ChannelId, FaultConfig, FaultKind, SensorConfig};
pub use vehicle::{
    BinghamConfig, BodyConfig, ControlConfig, GeometryConfig, IntegratorConfig, SpringConfig,
    VehicleConfig, WheelConfig,
};

use error::Validator;

/// A configuration type that can be parsed from RON and validated.
pub trait LoadableConfig: serde::de::DeserializeOwned {
    /// Checks the semantic rules of the type; `v` records the first broken rule.
    fn validate(&self, v: &mut Validator<'_>);
}

/// Parses and validates `source`, which came from `file` (a path or an `embedded:` name).
pub fn from_ron_str<T: LoadableConfig>(source: &str, file: &str) -> Result<T, ConfigError> {
    let value: T = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES)
        .from_str(source)
        .map_err(|e| ConfigError::from_ron(file, source, e))?;
    let mut v = Validator::new(file, source);
    value.validate(&mut v);
    v.finish()?;
    Ok(value)
}

/// Reads, parses and validates the file at `path`.
pub fn from_ron_file<T: LoadableConfig>(path: &std::path::Path) -> Result<T, ConfigError> {
    let file = path.display().to_string();
    let source = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        file: file.clone(),
        source,
    })?;
    from_ron_str(&source, &file)
}
