//! What the FMI binary drives: a co-simulation slave, the plant ([`PlantSlave`]) or a law
//! ([`LawSlave`]), behind one trait whose calls mirror FMI's (set and get by value
//! reference, the life cycle of [`crate::state_machine`], `doStep`, FMU states) in plain
//! safe Rust. The binary turns C pointers into slices, calls these, and logs the
//! [`SlaveError`] of a refused call.
//!
//! Batches are checked whole before anything is set: a refused `set` changes nothing.

use crate::baked::BakedConfig;
use crate::error::SlaveError;
use crate::fmi_version::FmiVersion;
use crate::kind::ExportKind;
use crate::law_slave::{LawSlave, LawState};
use crate::plant_slave::{PlantSlave, PlantState};
use crate::state_machine::{advance, check, Call, FmiState};

/// A saved FMU state (`fmi2GetFMUstate` / `fmi3GetFMUState`): everything the slave's
/// future depends on.
#[derive(Debug, Clone)]
pub enum FmuState {
    /// The plant's: a copy of the whole plant, sensors and inputs.
    Plant(Box<PlantState>),
    /// The law's: time, tick, inputs, last outputs.
    Law(Box<LawState>),
}

/// A co-simulation slave.
pub trait CoSimulationSlave: Send {
    /// What it is.
    fn kind(&self) -> ExportKind;
    /// Where it is in its life.
    fn fmi_state(&self) -> FmiState;
    /// The same, for the life-cycle calls below to move it on.
    fn fmi_state_mut(&mut self) -> &mut FmiState;
    /// Its present time, s.
    fn time_s(&self) -> f64;
    /// Sets the start and (if defined) stop time (FMI 2.0 `fmi2SetupExperiment`, FMI 3.0's
    /// `fmi3EnterInitializationMode` arguments); the tolerance is not used. Allowed in the
    /// instantiated state only; then [`CoSimulationSlave::take_experiment`].
    fn setup_experiment(
        &mut self,
        start_time_s: f64,
        stop_time_s: Option<f64>,
    ) -> Result<(), SlaveError> {
        check(Call::SetupExperiment, self.fmi_state())?;
        self.take_experiment(start_time_s, stop_time_s)
    }
    /// What [`CoSimulationSlave::setup_experiment`] does once allowed: checks the times
    /// and keeps them.
    fn take_experiment(
        &mut self,
        start_time_s: f64,
        stop_time_s: Option<f64>,
    ) -> Result<(), SlaveError>;
    /// Enters initialization mode.
    fn enter_initialization_mode(&mut self) -> Result<(), SlaveError> {
        advance(Call::EnterInitializationMode, self.fmi_state_mut())
    }
    /// Checks the parameters ([`CoSimulationSlave::prepare_step_mode`]) and enters step
    /// mode; a refusal leaves it in initialization mode.
    fn exit_initialization_mode(&mut self) -> Result<(), SlaveError> {
        check(Call::ExitInitializationMode, self.fmi_state())?;
        self.prepare_step_mode()?;
        advance(Call::ExitInitializationMode, self.fmi_state_mut())
    }
    /// What leaving initialization mode needs first (the plant builds its run from the
    /// parameters); nothing unless a slave says so.
    fn prepare_step_mode(&mut self) -> Result<(), SlaveError> {
        Ok(())
    }
    /// Terminates.
    fn terminate(&mut self) -> Result<(), SlaveError> {
        advance(Call::Terminate, self.fmi_state_mut())
    }
    /// Back to the instantiated state with every start value.
    fn reset(&mut self);
    /// Sets Real variables.
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), SlaveError>;
    /// Reads Real variables (`&mut`: the plant evaluates and samples its sensors lazily).
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), SlaveError>;
    /// Sets Integer variables.
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), SlaveError>;
    /// Reads Integer variables.
    fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<(), SlaveError>;
    /// Sets String variables.
    fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<(), SlaveError>;
    /// Reads one String variable.
    fn get_string(&mut self, vr: u32) -> Result<&str, SlaveError>;
    /// Refuses `vrs` for a type this FMU has no variable of (FMI 3.0's Float32, Int8, …,
    /// Boolean, Binary, Clock, FMI 2.0's Boolean): `Ok` for none, else the first one's
    /// error (unknown, or of another type).
    fn refuse_type(&self, vrs: &[u32], wanted: &'static str) -> Result<(), SlaveError> {
        match vrs.first() {
            None => Ok(()),
            Some(&vr) if self.has_variable(vr) => Err(SlaveError::WrongType { vr, wanted }),
            Some(&vr) => Err(SlaveError::UnknownValueReference { vr }),
        }
    }
    /// True when `vr` is one of this FMU's variables (in its FMI version).
    fn has_variable(&self, vr: u32) -> bool;
    /// Advances from `current_s` (the present time) by `step_s`, a whole number of ticks.
    fn do_step(&mut self, current_s: f64, step_s: f64) -> Result<(), SlaveError>;
    /// A copy of the present state.
    fn get_state(&self) -> FmuState;
    /// Returns to a state from [`CoSimulationSlave::get_state`].
    fn set_state(&mut self, state: &FmuState) -> Result<(), SlaveError>;
    /// The bytes of a state (`fmi2SerializeFMUstate`).
    fn serialize_state(&self, state: &FmuState) -> Result<Vec<u8>, SlaveError>;
    /// A state from its bytes (`fmi2DeSerializeFMUstate`).
    fn deserialize_state(&self, bytes: &[u8]) -> Result<FmuState, SlaveError>;
}

/// Why a slave could not be built from its baked configuration.
#[derive(Debug, thiserror::Error)]
pub enum InstantiateError {
    /// The vehicle model cannot be built.
    #[error("the vehicle model cannot be built: {0}")]
    Model(#[from] skyloop_model::ModelError),
    /// The sensors cannot be built.
    #[error("the sensors cannot be built: {0}")]
    Sensors(String),
    /// The configuration names a law this crate does not have.
    #[error("unknown law `{0}`")]
    UnknownLaw(String),
}

/// The slave of a baked configuration (read and checked by [`BakedConfig::from_ron`]).
pub fn instantiate(baked: &BakedConfig) -> Result<Box<dyn CoSimulationSlave>, InstantiateError> {
    let fmi: FmiVersion = baked.fmi;
    match baked.kind().map_err(InstantiateError::UnknownLaw)? {
        ExportKind::Plant => Ok(Box::new(PlantSlave::new(
            fmi,
            &baked.vehicle,
            &baked.sensors,
        )?)),
        ExportKind::Law(k) => Ok(Box::new(LawSlave::new(fmi, k, &baked.vehicle)?)),
    }
}

/// Checks that a batch has one value per value reference (the binary passes matching
/// slices; a library caller might not).
pub(crate) fn same_length(vrs: usize, values: usize) -> Result<(), SlaveError> {
    if vrs == values {
        Ok(())
    } else {
        Err(SlaveError::ValueCount { vrs, values })
    }
}
