//! `skyloop fmu export` as a library: the 2S1 model (the plant) and the built-in control
//! laws as FMI 2.0 and FMI 3.0 co-simulation FMUs, so that Simulink, Dymola,
//! OpenModelica or FMPy can import them. Layers, bottom up:
//!
//! - [`layout`] (value references, decoded without allocation), [`units`],
//!   [`fmi_version`], [`kind`];
//! - [`variables`]: the one variable table (names from `signal_names`, value references
//!   from [`layout`]) that everything below reads;
//! - [`model_description`] (the XML, both versions, over [`xml`]) and [`documentation`];
//! - [`baked`]: `resources/skyloop-fmu.ron`, the configuration and token the binary reads;
//! - the slave logic in plain safe Rust: [`state_machine`], [`ticks`] (whole-tick steps),
//!   [`plant_slave`] and [`law_slave`] behind [`slave::CoSimulationSlave`];
//! - [`package`]: [`export`], which writes the `.fmu` atomically.
//!
//! The C functions of FMI live in `skyloop-fmu-binary` (`services/fmu-export/binary`), a
//! cdylib over [`slave`]; this crate has no `unsafe`. The semantics, and how the FMUs
//! reproduce `skyloop sim` bit for bit: `docs/fmu-export.md`.

pub mod baked;
pub mod documentation;
pub mod error;
pub mod fmi_version;
pub mod kind;
pub mod law_slave;
pub mod layout;
pub mod model_description;
pub mod package;
pub mod plant_slave;
pub mod slave;
pub mod state_machine;
pub mod ticks;
pub mod units;
pub mod variables;
pub mod xml;

pub use baked::{BakedConfig, BakedError, RESOURCE_FILE};
pub use error::{ExportError, SlaveError};
pub use fmi_version::FmiVersion;
pub use kind::ExportKind;
pub use package::{export, ExportReport, ExportRequest};
pub use slave::{instantiate, CoSimulationSlave, FmuState, InstantiateError};
pub use state_machine::FmiState;
pub use variables::{VariableCounts, VariableTable};
