//! skyloop's in-process measurements: the benchmarks of `skyloop bench` (`sim`,
//! `accuracy`, `law`, `observer`), which print numbers and assert nothing (these machines
//! are shared and noisy), and the results of the in-process runs of `skyloop sim` (its
//! summary and time series) and `skyloop estimate` (the observer scored against the
//! truth).
//!
//! They live together, apart from the crates they measure, because they measure across
//! them: `bench law` loads laws through the controller's loader and exports FMUs,
//! `bench observer` runs the model's closed loop and the observer's estimators, `estimate`
//! draws its figure; putting them into `skyloop-model` or `skyloop-observer` would make
//! those crates depend on the controller, the FMU exporter or the plots.
//!
//! Each benchmark gives its header and its rows one at a time (`text()` of a row is the
//! line `skyloop bench` prints), so that the command prints each row as soon as it is
//! measured.

mod error;
mod estimate_score;
mod integrator_accuracy;
mod law_cost;
mod observer_cost;
mod pin;
mod sim_speed;
mod sim_summary;

pub use error::BenchError;
pub use estimate_score::{EstimateRun, EstimateScore, EstimateScored};
pub use integrator_accuracy::{AccuracyBench, AccuracyOptions, AccuracyRow, ACCURACY_LAWS};
pub use law_cost::{law_cost_report, LawCostBench, LawCostError, LawCostOptions};
pub use observer_cost::{
    measure_observer_cost, observer_cost_header, record_measurements, ObserverCostError,
    ObserverCostRow, OBSERVER_COST_KINDS, OBSERVER_COST_SCENARIOS,
};
pub use pin::pin_to_cpu;
pub use sim_speed::{
    measure_sim_speed, sim_speed_header, SimSpeedOptions, SimSpeedRow, SIM_SPEED_SCENARIOS,
};
pub use sim_summary::{sim_summary_json, sim_summary_text, sim_timeseries_csv};
