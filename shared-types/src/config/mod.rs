//! Configuration schema and loader.
//!
//! Every configuration is a RON file whose fields carry their units in their names. A file
//! is parsed with `deny_unknown_fields` and then validated once, so that the rest of the
//! project works with values that are known to be finite, in range and consistent. Every
//! error names the file, the line and the field (see [`ConfigError`]).
//!
//! The reference files under `configs/` are compiled into the binaries as defaults
//! (see [`embedded`]); `--config FILE` replaces them. [`load_str`] and [`load_file`] keep
//! the origin and text of what they load ([`Loaded`]) for the rules that span files
//! ([`cross`]).

mod budgets;
mod controller;
mod cut;
mod error;
mod loaded;
mod locate;
mod observer;
mod runtime;
mod scenario;
mod sensors;
mod vehicle;

pub mod cross;
pub mod embedded;

pub use budgets::{BudgetConfig, LatencyBudget, LatencyStage};
pub use controller::{
    ControllerConfig, LawFallback, SwapConfig, EXE_DIR_PLACEHOLDER, MAX_SHADOW_ESTIMATES,
};
pub use cut::{cut_long_runs, short_number, MAX_RUN_CHARS};
pub use error::ConfigError;
pub use loaded::Loaded;
pub use observer::{
    ImuBiasSigma, InitialSigma, ObserverConfig, ObserverKind, RoadPrior, ISO8608_CLASS_H_M3,
};
pub use runtime::{
    check_keyframe_period, LoopConfig, ServiceRealtime, DEFAULT_KEYFRAME_EVERY_S,
    DEFAULT_MAX_MISS_RATIO, DEFAULT_SETUP_TIMEOUT_S, MAX_KEYFRAME_EVERY_S, MAX_MISS_LIMIT_TICKS,
    MAX_POLL_WINDOW_US,
};
pub use scenario::{
    BumpRoad, Iso8608Road, RoadClass, RoadConfig, ScenarioConfig, SineCase, SineRoad, StepPattern,
    StepRoad, SweepConfig,
};
pub use sensors::{ChannelConfig, ChannelId, FaultConfig, FaultKind, SensorConfig};
pub use vehicle::{
    BinghamConfig, BodyConfig, ControlConfig, GeometryConfig, GroundContact, IntegratorConfig,
    SpringConfig, VehicleConfig, WheelConfig, MAX_TICK_PERIOD_S, MIN_TICK_PERIOD_S,
};

pub use error::Validator;

/// A configuration type that can be parsed from RON and validated.
pub trait LoadableConfig: serde::de::DeserializeOwned {
    /// Checks the semantic rules of the type; `v` records the first broken rule.
    fn validate(&self, v: &mut Validator<'_>);
}

/// Parses and validates `source`, which came from `file` (a path or an `embedded:` name).
pub fn from_ron_str<T: LoadableConfig>(source: &str, file: &str) -> Result<T, ConfigError> {
    parse_and_validate(source, file)
}

/// Reads, parses and validates the file at `path`.
pub fn from_ron_file<T: LoadableConfig>(path: &std::path::Path) -> Result<T, ConfigError> {
    load_file(path).map(Loaded::into_inner)
}

/// Parses and validates `source`, which came from `file`, keeping both for later checks.
pub fn load_str<T: LoadableConfig>(source: &str, file: &str) -> Result<Loaded<T>, ConfigError> {
    let value = parse_and_validate(source, file)?;
    Ok(Loaded::new(value, file, source))
}

/// Reads, parses and validates the file at `path`, keeping its path and text.
pub fn load_file<T: LoadableConfig>(path: &std::path::Path) -> Result<Loaded<T>, ConfigError> {
    let file = path.display().to_string();
    let source = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        file: file.clone(),
        source,
    })?;
    let value = parse_and_validate(&source, &file)?;
    Ok(Loaded::new(value, file, source))
}

fn parse_and_validate<T: LoadableConfig>(source: &str, file: &str) -> Result<T, ConfigError> {
    let value: T = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES)
        .from_str(source)
        .map_err(|e| ConfigError::from_ron(file, source, e))?;
    let mut v = Validator::new(file, source);
    value.validate(&mut v);
    v.finish()?;
    Ok(value)
}
