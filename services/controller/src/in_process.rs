//! A law for an in-process run (`skyloop sim`, `skyloop estimate`): a built-in law (its
//! plugin beside the executable when a parameter file is given), a law library (a Rust or
//! C plugin) or a co-simulation FMU, behind the simulator's
//! [`ControlLaw`], stepped from tick 0 with the very input the controller gives it, so an
//! in-process run and the loop run the same law the same way.
//!
//! A file law is judged by the checks that do not depend on timing — an error, a panic, a
//! non-finite current or one outside `[0, i_max]` ([`check_currents`]); from its first
//! fault on, the run continues at the safe current and [`InProcessLaw::fault`] says what
//! happened and when, so that the command can report the run as not the law's. (Time,
//! allocations and blocking are the real-time loop's business.)

use crate::active_law::{check_currents, LawFault};
use crate::law_spec::{LawFileKind, LawSpec};
use skyloop_fmi::{FmuLaw, FmuLawLibrary, FmuLimits};
use skyloop_law_abi::host::open_verified;
use skyloop_law_abi::{LawInput, PluginLaw, PluginLibrary, PluginPolicy, StepFault};
use skyloop_model::laws::ControlLaw;
use skyloop_model::{LawParams, VehicleModel};
use skyloop_shared_types::config::VehicleConfig;
use skyloop_shared_types::state::{DamperCurrents, VehicleState};
use std::path::Path;

/// Why an in-process law could not be made.
#[derive(Debug, thiserror::Error)]
pub enum InProcessLawError {
    /// The law file was refused (what the controller would refuse, with the reason).
    #[error("{0}")]
    Refused(String),
    /// The vehicle configuration could not be handed to the law.
    #[error("cannot encode the vehicle configuration for the law: {0}")]
    Vehicle(String),
}

/// The first fault of a file law in a run.
#[derive(Debug, Clone, PartialEq)]
pub struct InProcessFault {
    /// The tick at which the law faulted.
    pub tick: u64,
    /// What happened.
    pub fault: LawFault,
}

enum Body {
    Builtin(Box<dyn ControlLaw>),
    Plugin(Box<PluginLaw>),
    Fmu(Box<FmuLaw>),
}

/// A law of any kind, for the simulator.
pub struct InProcessLaw {
    name: String,
    body: Body,
    max_current_a: f64,
    safe: DamperCurrents,
    fault: Option<InProcessFault>,
}

impl InProcessLaw {
    /// The law `spec` for `model` (built from `vehicle`), with the parameter text
    /// `params_ron` from `params_origin` (empty: the law's defaults; a built-in law takes
    /// none); after a fault the run goes on at `safe_current_a`.
    pub fn open(
        spec: &LawSpec,
        vehicle: &VehicleConfig,
        model: &VehicleModel,
        params_ron: &str,
        params_origin: &str,
        safe_current_a: f64,
    ) -> Result<Self, InProcessLawError> {
        let (name, body) = match spec {
            // A built-in law with parameters is its plugin (beside the executable): the
            // plugins read the parameter file, the compiled-in laws take none.
            LawSpec::Builtin(kind) if !params_ron.trim().is_empty() => {
                let exe = std::env::current_exe().map_err(|e| {
                    InProcessLawError::Refused(format!("cannot locate this executable: {e}"))
                })?;
                let file = exe.with_file_name(PluginLibrary::file_for_name(kind.name()));
                let vehicle_ron = ron::to_string(vehicle)
                    .map_err(|e| InProcessLawError::Vehicle(e.to_string()))?;
                let law = open_plugin(&file, &vehicle_ron, params_ron, params_origin)?;
                (law.name().to_string(), Body::Plugin(Box::new(law)))
            }
            LawSpec::Builtin(kind) => {
                let law = kind.instantiate(&LawParams::from_model(model));
                (kind.name().to_string(), Body::Builtin(law))
            }
            LawSpec::File(path) => match LawFileKind::of(path) {
                LawFileKind::Plugin => {
                    let vehicle_ron = ron::to_string(vehicle)
                        .map_err(|e| InProcessLawError::Vehicle(e.to_string()))?;
                    let law = open_plugin(path, &vehicle_ron, params_ron, params_origin)?;
                    (law.name().to_string(), Body::Plugin(Box::new(law)))
                }
                LawFileKind::Fmu => {
                    let law = open_fmu(path, model, params_ron, params_origin)?;
                    (law.name().to_string(), Body::Fmu(Box::new(law)))
                }
            },
        };
        Ok(Self {
            name,
            body,
            max_current_a: vehicle.control.max_current_a,
            safe: DamperCurrents::uniform(safe_current_a),
            fault: None,
        })
    }

    /// The law's first fault in this run, if it had one.
    pub fn fault(&self) -> Option<&InProcessFault> {
        self.fault.as_ref()
    }

    /// One step of a file law: its currents, checked, or its fault.
    #[allow(clippy::result_large_err)] // Faults by value, as the loop keeps them.
    fn step_file(&mut self, input: &LawInput) -> Result<[f64; 4], LawFault> {
        let result = match &mut self.body {
            Body::Plugin(law) => law.step(input),
            Body::Fmu(law) => law.step(input),
            Body::Builtin(_) => unreachable!("built-in laws are stepped directly"),
        };
        let currents = result.map_err(|fault| match fault {
            StepFault::Error(m) => LawFault::Error(m),
            StepFault::Panic(m) => LawFault::Panic(m),
        })?;
        check_currents(&currents, self.max_current_a)?;
        Ok(currents)
    }
}

/// The policy for a file the user names for their own in-process run: the checks of the
/// controller's loader (owner, mode, a whole shared object …), with the file's own
/// directory as the allowlist; and the file's absolute path as a spec.
fn own_file_policy(path: &Path) -> Result<(PluginPolicy, String), InProcessLawError> {
    let absolute = std::path::absolute(path).map_err(|e| {
        InProcessLawError::Refused(format!("{}: cannot resolve the path: {e}", path.display()))
    })?;
    let dir = absolute
        .parent()
        .and_then(|d| std::fs::canonicalize(d).ok())
        .ok_or_else(|| {
            InProcessLawError::Refused(format!(
                "{}: the law's directory does not exist",
                path.display()
            ))
        })?;
    let policy = PluginPolicy {
        dirs: vec![dir],
        pins: Default::default(),
    };
    Ok((policy, absolute.display().to_string()))
}

/// A plugin's instance, from a file under [`own_file_policy`].
fn open_plugin(
    path: &Path,
    vehicle_ron: &str,
    params_ron: &str,
    params_origin: &str,
) -> Result<PluginLaw, InProcessLawError> {
    let refused = |e: skyloop_law_abi::PluginError| InProcessLawError::Refused(e.to_string());
    let (policy, spec) = own_file_policy(path)?;
    let library = PluginLibrary::open(&spec, &policy).map_err(refused)?;
    library
        .instantiate(vehicle_ron, params_ron, params_origin)
        .map_err(refused)
}

/// An FMU's instance, from a file under [`own_file_policy`], with the FMU checks of the
/// controller (`skyloop_fmi`).
fn open_fmu(
    path: &Path,
    model: &VehicleModel,
    params_ron: &str,
    params_origin: &str,
) -> Result<FmuLaw, InProcessLawError> {
    let (policy, spec) = own_file_policy(path)?;
    let verified = open_verified(&spec, &spec, &policy)
        .map_err(|e| InProcessLawError::Refused(e.to_string()))?;
    let refused = |e: skyloop_fmi::FmuError| InProcessLawError::Refused(e.to_string());
    let library = FmuLawLibrary::open(
        &verified.file,
        &verified.canonical,
        params_ron,
        params_origin,
        &LawParams::from_model(model),
        &FmuLimits::default(),
    )
    .map_err(refused)?;
    library.instantiate().map_err(refused)
}

impl ControlLaw for InProcessLaw {
    fn name(&self) -> &str {
        &self.name
    }

    fn step(&mut self, state: &VehicleState) -> DamperCurrents {
        self.step_at(0, 0.0, state)
    }

    fn step_at(&mut self, tick: u64, time_s: f64, state: &VehicleState) -> DamperCurrents {
        if self.fault.is_some() {
            return self.safe;
        }
        if let Body::Builtin(law) = &mut self.body {
            return law.step_at(tick, time_s, state);
        }
        match self.step_file(&LawInput::new(tick, time_s, state)) {
            Ok(current_a) => DamperCurrents { current_a },
            Err(fault) => {
                self.fault = Some(InProcessFault { tick, fault });
                self.safe
            }
        }
    }
}
