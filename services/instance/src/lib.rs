//! One instance of the loop, run for real: the three services (observer, controller,
//! plant) started as child processes — with the flight recorder first when asked — and
//! supervised until the plant has run its scenario, their output forwarded line by line
//! on standard error under their names, their summaries gathered into run.json. Before
//! any process starts everything is checked: the configurations, the scenario's
//! overrides, a run of at least one tick, that the output directory is writable, that the
//! IPC root and the instance's files are safe, and that no other process holds the
//! instance. `skyloop run`, the latency harness (`skyloop bench latency`) and
//! `skyloop demo` start their instances through [`run`] with a [`RunOptions`].
//!
//! Also here: the law swapper a run can be driven with ([`swapper`]), and the demo's
//! drives and comparison ([`demo`]).

mod binaries;
mod child;
pub mod child_output;
mod claim;
pub mod demo;
mod error;
mod options;
mod outcome;
mod plan;
mod recorder;
mod run;
pub mod run_json;
mod supervise;
pub mod swapper;
mod warning;

pub use binaries::{service_binary, SERVICES};
pub use error::InstanceError;
pub use options::{ObserverOptions, RecordOptions, RunOptions};
pub use outcome::Outcome;
pub use run::{run, FinishedRun};
pub use run_json::{misses_of, observer_of, RunResult};
