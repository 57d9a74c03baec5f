//! An FMU as skyloop's control law: [`FmuLawLibrary`] (an FMU opened, checked and loaded,
//! off the real-time thread) and [`FmuLaw`] (one instance of it, stepped once per tick).
//!
//! The step is the only part that runs on the loop: it fills a preallocated input buffer
//! from the estimate, makes one SetReal/SetFloat64 call, one DoStep of 1 ms from the
//! FMU's own clock `n · 1 ms` (n = steps since instantiation), one GetReal/GetFloat64
//! into a preallocated buffer, and returns the currents (or turns the forces into
//! currents with skyloop's inverse Bingham model). It allocates nothing, takes no lock,
//! logs nothing and makes no system call of its own; the FMU's log messages go into the
//! instance's preallocated ring. A status other than OK or Warning, an FMI 3.0 request to
//! terminate, or a DoStep that returns early is a [`StepFault::Error`] whose inline
//! message says which call returned what at which FMU time, and the instance is never
//! called by `step` again. NaN or out-of-range outputs are returned as they are: the
//! controller's guard judges them.

use crate::archive::{Archive, MODEL_DESCRIPTION};
use crate::binding::{self, Binding, BoundSignal, InputSource, OutputKind};
use crate::checks::{self, LOOP_PERIOD_S};
use crate::description::{self, Capabilities, FmiVersion, FmuDescription};
use crate::ffi::{self, Api, Instance, Instantiation, StatePtr, Wants};
use crate::messages::{Environment, FmuMessage};
use crate::params::{self, Assignment, FmuLawParams, ParamsFile};
use crate::resources::ResourcesDir;
use crate::{FmiStatus, FmuError, FmuLimits};
use skyloop_law_abi::host::{LoadedObject, PrivateCopy};
use skyloop_law_abi::{FaultMessage, LawInput, StepFault};
use skyloop_model::laws::semi_active_currents;
use skyloop_model::LawParams;
use std::ffi::CString;
use std::fmt::Write as _;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// The communication step of every DoStep, s: the loop's period.
pub const STEP_S: f64 = LOOP_PERIOD_S;

/// An FMU opened, checked and loaded; shared by its instances.
pub struct FmuLawLibrary {
    path: PathBuf,
    sha256_hex: String,
    description: FmuDescription,
    model_identifier: String,
    capabilities: Capabilities,
    binary_entry: String,
    binding: Binding,
    assignments: Vec<Assignment>,
    params_origin: String,
    vehicle: LawParams,
    api: Api,
    token: CString,
    resource_location: CString,
    instances_made: AtomicU64,
    /// Set when any instance returned Fatal: the standard then forbids every further call
    /// into any instance of this FMU.
    fatal: AtomicBool,
    resources: ResourcesDir,
    // Declared last: the functions in `api` point into it, and every instance holds an
    // `Arc<FmuLawLibrary>`, so it is unloaded only after the last instance is gone.
    object: Arc<LoadedObject>,
}

impl std::fmt::Debug for FmuLawLibrary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuLawLibrary")
            .field("path", &self.path)
            .field("model_name", &self.description.model_name)
            .field("fmi_version", &self.description.fmi_version)
            .field("sha256_hex", &self.sha256_hex)
            .finish_non_exhaustive()
    }
}

impl FmuLawLibrary {
    /// Opens the FMU `file` (already opened and policy-checked by the caller, named
    /// `path` in messages) with the parameter file `params_ron` (RON, empty for none)
    /// from `params_origin`, for the vehicle `vehicle` (whose inverse Bingham model turns
    /// desired forces into currents), within `limits`. In order: the params file's
    /// syntax; the archive, read into memory once and checked entry by entry; the
    /// modelDescription and its FMI version; co-simulation, a binary for Linux x86-64, no
    /// execution tool, several instances per process, a fixed step that divides 1 ms;
    /// the binding by name and the parameters; the resources unpacked; the binary loaded
    /// from a sealed copy in memory; every FMI function it will call resolved.
    pub fn open(
        file: &File,
        path: &Path,
        params_ron: &str,
        params_origin: &str,
        vehicle: &LawParams,
        limits: &FmuLimits,
    ) -> Result<Arc<Self>, FmuError> {
        let params = FmuLawParams::parse(params_ron, params_origin)?;
        let mut archive = Archive::read(file, path, limits)?;
        let md = archive
            .read_entry(MODEL_DESCRIPTION, limits.max_model_description_bytes)?
            .ok_or_else(|| FmuError::MissingModelDescription {
                fmu: path.to_path_buf(),
            })?;
        let description = description::parse(path, &md)?;
        let names: Vec<&str> = archive.names().collect();
        let (cs, binary_entry) = checks::check(path, &description, &names)?;
        let (model_identifier, capabilities) =
            (cs.model_identifier.clone(), cs.capabilities.clone());
        let file_ref = ParamsFile {
            text: params_ron,
            origin: params_origin,
        };
        let binding = binding::bind(path, &description, &params.rename, file_ref)?;
        let assignments = params::assignments(&params, &description, file_ref)?;
        let token = c_string(
            path,
            "the GUID / instantiationToken",
            &description.instantiation_token,
        )?;
        let resources = ResourcesDir::unpack(&mut archive)?;
        let resource_location = match description.fmi_version {
            FmiVersion::Fmi2 => c_string(path, "the resource URI", &resources.uri())?,
            FmiVersion::Fmi3 => CString::new(resources.path_with_slash()).map_err(|_| {
                FmuError::DamagedModelDescription {
                    fmu: path.to_path_buf(),
                    reason: "the resource directory's path contains a NUL".to_string(),
                }
            })?,
        };
        let binary = archive
            .read_entry(&binary_entry, limits.max_entry_bytes)?
            .ok_or_else(|| FmuError::NoBinaryForPlatform {
                fmu: path.to_path_buf(),
                expected: binary_entry.clone(),
                present: "none".to_string(),
            })?;
        let sha256_hex = archive.sha256_hex().to_string();
        drop(archive);
        let refuse_binary = |source| FmuError::Binary {
            fmu: path.to_path_buf(),
            entry: binary_entry.clone(),
            source: Box::new(source),
        };
        let origin = path.join(&binary_entry);
        let object = PrivateCopy::of_bytes(&binary, &origin)
            .and_then(PrivateCopy::load)
            .map_err(refuse_binary)?;
        drop(binary);
        let wants = Wants {
            value_kinds: assignments
                .iter()
                .fold(0, |bits, a| bits | ffi::kind_bit(&a.value)),
            state: capabilities.can_get_and_set_fmu_state,
            serialize: capabilities.can_get_and_set_fmu_state
                && capabilities.can_serialize_fmu_state,
        };
        let api = Api::resolve(description.fmi_version, object.library(), wants).map_err(|m| {
            FmuError::MissingFunction {
                fmu: path.to_path_buf(),
                function: m.function,
                message: m.message,
            }
        })?;
        Ok(Arc::new(Self {
            path: path.to_path_buf(),
            sha256_hex,
            model_identifier,
            capabilities,
            binary_entry,
            binding,
            assignments,
            params_origin: params_origin.to_string(),
            vehicle: *vehicle,
            api,
            token,
            resource_location,
            instances_made: AtomicU64::new(0),
            fatal: AtomicBool::new(false),
            resources,
            object,
            description,
        }))
    }

    /// A new, initialised instance: instantiate (co-simulation, not visible, logging
    /// off, the resources' location), the params file's parameters, then FMI 2.0
    /// SetupExperiment (no tolerance, start 0, no stop time) and Enter/Exit
    /// InitializationMode, or FMI 3.0 Enter (the same) / Exit InitializationMode. Each
    /// instance has its own state and message ring; instances of one FMU are independent.
    pub fn instantiate(self: &Arc<Self>) -> Result<FmuLaw, FmuError> {
        if self.fatal.load(Ordering::Acquire) {
            return Err(FmuError::Failed {
                fmu: self.path.clone(),
                reason: "an instance of this FMU returned Fatal",
            });
        }
        let n = self.instances_made.fetch_add(1, Ordering::Relaxed) + 1;
        let name = CString::new(format!("{}#{n}", self.model_identifier)).unwrap_or_default();
        let what = Instantiation {
            env: Environment::new(self.description.fmi_version),
            name: &name,
            token: &self.token,
            resources: &self.resource_location,
        };
        let mut instance =
            Instance::instantiate(&self.api, what).map_err(|env| FmuError::Instantiate {
                fmu: self.path.clone(),
                function: self.api.instantiate_name(),
                messages: env.ring.drain_to_suffix(),
            })?;
        for a in &self.assignments {
            let (function, status) = instance.set_value(a.value_reference, &a.value);
            if !status.is_ok() {
                return Err(self.setup_failed(
                    instance,
                    function,
                    status,
                    format!(" of `{}`", a.name),
                ));
            }
        }
        if let Err((function, status)) = instance.enter_initialization() {
            return Err(self.setup_failed(instance, function, status, String::new()));
        }
        if let Err((function, status)) = instance.exit_initialization() {
            return Err(self.setup_failed(instance, function, status, String::new()));
        }
        Ok(FmuLaw {
            inputs: vec![0.0; self.binding.input_vrs.len()].into_boxed_slice(),
            outputs: [0.0; 4],
            library: Arc::clone(self),
            instance: Some(instance),
            steps: 0,
            warnings: 0,
            health: Health::Running,
            states: Vec::new(),
            next_state_id: 1,
        })
    }

    /// The error of a failed set-up call, with the FMU's messages; the instance is freed
    /// (after Fatal: abandoned, see [`FmuLaw`]'s `Drop`).
    fn setup_failed(
        &self,
        instance: Instance,
        function: &'static str,
        status: FmiStatus,
        what: String,
    ) -> FmuError {
        let messages = instance.env().ring.drain_to_suffix();
        if status == FmiStatus::Fatal {
            self.fatal.store(true, Ordering::Release);
            instance.abandon();
        } else {
            instance.free();
        }
        FmuError::Setup {
            fmu: self.path.clone(),
            function,
            what,
            status,
            messages,
        }
    }

    /// The FMU file, as the caller named it.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `modelName`.
    pub fn model_name(&self) -> &str {
        &self.description.model_name
    }

    /// The CoSimulation element's `modelIdentifier`.
    pub fn model_identifier(&self) -> &str {
        &self.model_identifier
    }

    /// FMI 2.0 or 3.x.
    pub fn fmi_version(&self) -> FmiVersion {
        self.description.fmi_version
    }

    /// `generationTool`, if the FMU says.
    pub fn generation_tool(&self) -> Option<&str> {
        self.description.generation_tool.as_deref()
    }

    /// SHA-256 of the archive's bytes (as read, once), lowercase hex.
    pub fn sha256_hex(&self) -> &str {
        &self.sha256_hex
    }

    /// SHA-256 of the binary loaded, lowercase hex.
    pub fn binary_sha256_hex(&self) -> &str {
        self.object.sha256_hex()
    }

    /// The archive entry of the binary loaded.
    pub fn binary_entry(&self) -> &str {
        &self.binary_entry
    }

    /// The CoSimulation capability flags.
    pub fn capabilities(&self) -> &Capabilities {
        &self.capabilities
    }

    /// The whole modelDescription, version-independent.
    pub fn description(&self) -> &FmuDescription {
        &self.description
    }

    /// The bound signals: inputs, then the four outputs.
    pub fn bound_signals(&self) -> &[BoundSignal] {
        &self.binding.signals
    }

    /// Currents or desired forces.
    pub fn output_kind(&self) -> OutputKind {
        self.binding.outputs
    }

    /// The parameters the params file sets, `(name, value as text)`: `("gain", "1.5")`,
    /// `("label", "\"front\"")`.
    pub fn parameters(&self) -> Vec<(String, String)> {
        self.assignments
            .iter()
            .map(|a| (a.name.clone(), a.value.to_string()))
            .collect()
    }

    /// Where the parameters came from (empty: none).
    pub fn params_origin(&self) -> &str {
        &self.params_origin
    }

    /// The private directory the resources were unpacked into.
    pub fn resources_dir(&self) -> &Path {
        self.resources.path()
    }

    /// Whether an instance returned Fatal (no instance is made or called any more).
    pub fn is_fatal(&self) -> bool {
        self.fatal.load(Ordering::Acquire)
    }
}

/// Marks `library` fatal: no instance of it is made or called again.
pub(crate) fn mark_fatal(library: &FmuLawLibrary) {
    library.fatal.store(true, Ordering::Release);
}

fn c_string(fmu: &Path, what: &str, text: &str) -> Result<CString, FmuError> {
    CString::new(text).map_err(|_| FmuError::DamagedModelDescription {
        fmu: fmu.to_path_buf(),
        reason: format!("{what} contains a NUL character"),
    })
}

/// Whether an instance may still be called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Health {
    /// Every call so far returned OK or Warning.
    Running,
    /// A call returned Error (or Discard, Pending, an unknown status), or DoStep asked to
    /// terminate or returned early: only FreeInstance is called now.
    Failed(&'static str),
    /// A call returned Fatal: nothing is called now, not even FreeInstance.
    Fatal,
}

/// One instance of an FMU law, stepped once per tick.
///
/// `FmuLaw` is `Send` (the FMI standards allow calls from any thread as long as they do
/// not overlap: every call takes `&mut self`, and it is not `Sync`): the controller makes
/// it on the law manager's thread, steps it on the loop thread, and retires it to a non
/// real-time thread, where `Drop` terminates and frees it.
pub struct FmuLaw {
    pub(crate) library: Arc<FmuLawLibrary>,
    pub(crate) instance: Option<Instance>,
    /// The bound inputs of one tick, in the binding's order (preallocated).
    inputs: Box<[f64]>,
    /// The four outputs of one tick.
    outputs: [f64; 4],
    /// DoSteps completed since instantiation: the FMU's clock is `steps · 1 ms`.
    pub(crate) steps: u64,
    warnings: u64,
    pub(crate) health: Health,
    /// Saved FMU states: id, state, steps at the save.
    pub(crate) states: Vec<(u64, StatePtr, u64)>,
    pub(crate) next_state_id: u64,
}

const _: () = {
    const fn assert_send<T: Send>() {}
    assert_send::<FmuLaw>();
};

impl FmuLaw {
    /// One tick: the four currents, A, for the estimate `input`, or the fault that takes
    /// the law out (see the module doc). Allocates nothing, locks nothing, logs nothing.
    // The fault carries its message inline (~260 bytes) so that it needs no allocation.
    #[allow(clippy::result_large_err)]
    pub fn step(&mut self, input: &LawInput) -> Result<[f64; 4], StepFault> {
        let library = &*self.library;
        let t_s = self.steps as f64 * STEP_S;
        let (instance, binding) = match (&self.health, self.instance.as_mut()) {
            (Health::Running, Some(instance)) if !library.fatal.load(Ordering::Relaxed) => {
                (instance, &library.binding)
            }
            _ => {
                return Err(not_called(
                    self.health,
                    library.fatal.load(Ordering::Relaxed),
                ))
            }
        };
        for (value, source) in self.inputs.iter_mut().zip(&binding.input_sources) {
            *value = match *source {
                InputSource::Position(i) => input.position[i],
                InputSource::Rate(i) => input.velocity[i],
                InputSource::Time => input.time_s,
            };
        }
        let mark = instance.env().ring.published();
        let [set_name, step_name, get_name] = instance.step_names();
        let mut warnings = 0;
        if !binding.input_vrs.is_empty() {
            let status = instance.set_f64(&binding.input_vrs, &self.inputs);
            if !status.is_ok() {
                return Err(self.fail(set_name, status, t_s, mark));
            }
            warnings += u64::from(status == FmiStatus::Warning);
        }
        let outcome = instance.do_step(t_s, STEP_S);
        if !outcome.status.is_ok() {
            return Err(self.fail(step_name, outcome.status, t_s, mark));
        }
        warnings += u64::from(outcome.status == FmiStatus::Warning);
        let t_end_s = t_s + STEP_S;
        if outcome.terminate
            || outcome.early_return
            || outcome.last_successful_time_s < t_end_s - 1e-9 * STEP_S
        {
            return Err(self.stopped_early(step_name, t_s, outcome, mark));
        }
        let status = instance.get_f64(&binding.output_vrs, &mut self.outputs);
        if !status.is_ok() {
            return Err(self.fail(get_name, status, t_s, mark));
        }
        warnings += u64::from(status == FmiStatus::Warning);
        self.warnings += warnings;
        self.steps += 1;
        Ok(match binding.outputs {
            OutputKind::Currents => self.outputs,
            OutputKind::Forces => {
                semi_active_currents(&library.vehicle, &self.outputs, &input.state()).current_a
            }
        })
    }

    /// Marks the instance failed (or the FMU fatal) and says which call returned what.
    fn fail(&mut self, call: &'static str, status: FmiStatus, t_s: f64, mark: u64) -> StepFault {
        let mut m = FaultMessage::new();
        let _ = write!(m, "{call} returned {status} at FMU time {t_s:.3} s");
        if let Some(instance) = &self.instance {
            instance.env().ring.peek_since(mark, &mut m);
        }
        if status == FmiStatus::Fatal {
            self.health = Health::Fatal;
            self.library.fatal.store(true, Ordering::Release);
        } else {
            self.health = Health::Failed("a call returned a status other than OK or Warning");
        }
        StepFault::Error(m)
    }

    /// An FMI 3.0 DoStep that asked to terminate or did not reach the end of the step.
    fn stopped_early(
        &mut self,
        call: &'static str,
        t_s: f64,
        outcome: ffi::StepOutcome,
        mark: u64,
    ) -> StepFault {
        let mut m = FaultMessage::new();
        if outcome.terminate {
            let _ = write!(
                m,
                "{call} asked to terminate the simulation at FMU time {t_s:.3} s"
            );
        } else {
            let _ = write!(
                m,
                "{call} from FMU time {t_s:.3} s stopped at {:.6} s, before the end of the 1 ms step",
                outcome.last_successful_time_s
            );
        }
        if let Some(instance) = &self.instance {
            instance.env().ring.peek_since(mark, &mut m);
        }
        self.health = Health::Failed("DoStep asked to terminate or returned early");
        StepFault::Error(m)
    }

    /// Empties the instance's message ring into `f`, oldest first; returns how many.
    /// Off the loop (the messages are allocated here).
    pub fn drain_messages(&self, mut f: impl FnMut(&FmuMessage)) -> usize {
        match &self.instance {
            Some(instance) => instance.env().ring.drain(&mut f),
            None => 0,
        }
    }

    /// Messages dropped because the ring was full (or a second writer was active).
    pub fn lost_messages(&self) -> u64 {
        self.instance.as_ref().map_or(0, |i| i.env().ring.lost())
    }

    /// The FMU this is an instance of.
    pub fn library(&self) -> &Arc<FmuLawLibrary> {
        &self.library
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        self.library.model_name()
    }

    /// DoSteps completed since instantiation (the FMU's clock is this times 1 ms).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Calls of the step that returned Warning (counted as OK).
    pub fn warnings(&self) -> u64 {
        self.warnings
    }

    /// Why the instance is no longer called, if it is not.
    pub fn failure(&self) -> Option<&'static str> {
        match self.health {
            Health::Running if self.library.is_fatal() => {
                Some("another instance of this FMU returned Fatal")
            }
            Health::Running => None,
            Health::Failed(reason) => Some(reason),
            Health::Fatal => Some("it returned Fatal"),
        }
    }
}

/// The fault of a step that was not made.
fn not_called(health: Health, fatal: bool) -> StepFault {
    let reason = match health {
        Health::Failed(reason) => reason,
        Health::Fatal => "it returned Fatal",
        Health::Running if fatal => "another instance of this FMU returned Fatal",
        Health::Running => "it has no instance",
    };
    let mut m = FaultMessage::new();
    let _ = write!(m, "the FMU instance is not called again: {reason}");
    StepFault::Error(m)
}

impl Drop for FmuLaw {
    /// Terminates and frees the instance (off the loop: the controller retires instances
    /// to a non real-time thread). After Error only FreeInstance is called. After Fatal
    /// — of this instance or another of the same FMU — nothing is: FMI 2.0 and 3.0 both
    /// say every instance is then irreparably corrupted and forbid any further call,
    /// FreeInstance included, so the instance, its environment and the loaded library are
    /// leaked for the rest of the process.
    fn drop(&mut self) {
        let Some(mut instance) = self.instance.take() else {
            return;
        };
        if self.health == Health::Fatal || self.library.is_fatal() {
            std::mem::forget(Arc::clone(&self.library));
            std::mem::forget(std::mem::take(&mut self.states));
            instance.abandon();
            return;
        }
        if self.health == Health::Running {
            for (_, state, _) in std::mem::take(&mut self.states) {
                let _ = instance.free_state(state);
            }
            let _ = instance.terminate();
        } else {
            std::mem::forget(std::mem::take(&mut self.states));
        }
        instance.free();
    }
}

impl std::fmt::Debug for FmuLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuLaw")
            .field("fmu", &self.library.path)
            .field("steps", &self.steps)
            .field("health", &self.health)
            .finish_non_exhaustive()
    }
}
