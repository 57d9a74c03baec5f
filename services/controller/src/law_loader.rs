//! Loading and validating a law, off the real-time thread: the plugin policy (allowlisted
//! directories, permissions, SHA-256 pins; for a plugin the ABI version and symbol set —
//! checked by `skyloop_law_abi::PluginLibrary::open`; for an FMU (`.fmu`) the FMU's own
//! checks and binding — `skyloop_fmi::FmuLawLibrary::open`), instantiation from the
//! vehicle and the law's parameters, then a shadow run on the most recent estimates, each step judged by the
//! very checks the loop applies ([`StepGuard`]: no error or panic, no allocation, no
//! blocking, every current finite and within `[0, i_max]`, fewer than
//! `step_budget_overruns` of the last 16 steps over the budget in the manager thread's
//! CPU time). The run stops at the first step that fails, which the refusal names, so an
//! overrunning law costs at most `step_budget_overruns` overrunning steps before it is
//! refused. The shadow steps are announced to the library (`StepSide::Announced`), so
//! that a loop step of another instance of the same file meanwhile is not charged their
//! allocations. Only a law that passes all of it reaches the install slot.

use crate::active_law::{ActiveLaw, ObservedLaw, StepGuard, StepLimits};
use crate::law_identity::LawIdentity;
use crate::law_spec::LawFileKind;
use serde::Serialize;
use skyloop_fmi::{Direction, FmuLaw, FmuLawLibrary, FmuLimits, OutputKind};
use skyloop_law_abi::host::{check_pins, open_verified};
use skyloop_law_abi::{LawInput, PluginLaw, PluginLibrary, PluginPolicy, StepSide};
use skyloop_model::LawParams;
use skyloop_shared_types::config::{ControllerConfig, EXE_DIR_PLACEHOLDER};
use skyloop_shared_types::signal_names;
use skyloop_shared_types::VehicleState;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What the controller knows about an installed law (status, logs, replies).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LawDescription {
    /// Install number (1 = the law the controller started with).
    pub generation: u64,
    /// The law's name.
    pub name: String,
    /// The law's own version.
    pub version: String,
    /// The plugin file (canonical).
    pub path: PathBuf,
    /// SHA-256 of the plugin file.
    pub sha256: String,
    /// Where its parameters came from (`defaults` if none were given).
    pub params: String,
    /// Estimates it was shadow-run on before the hand-over.
    pub shadow_estimates: usize,
    /// The parameter file's content (RON) it was created with (empty: its defaults), for
    /// the law events (a replay creates the same law from it); not in status or summary
    /// JSON.
    #[serde(skip)]
    pub params_ron: String,
    /// What an FMU law is bound to (absent for a plugin).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fmu: Option<FmuBinding>,
}

/// An FMU law's binding, as status shows it: which skyloop signals, with their units,
/// reach which FMU variables.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FmuBinding {
    /// `2.0` or `3.0`.
    pub fmi_version: String,
    /// The CoSimulation element's modelIdentifier.
    pub model_identifier: String,
    /// The tool that exported it, as its modelDescription says.
    pub generation_tool: Option<String>,
    /// `currents` (used as they are) or `desired forces` (through the inverse Bingham
    /// model).
    pub outputs: &'static str,
    /// Every bound signal.
    pub signals: Vec<FmuSignal>,
    /// The FMU parameters the params file set, `(name, value)`.
    pub parameters: Vec<(String, String)>,
}

/// One bound signal of an FMU law.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FmuSignal {
    /// The skyloop signal, e.g. `heave_rate_m_s`.
    pub signal: String,
    /// Its unit.
    pub unit: Option<&'static str>,
    /// `input` (skyloop → FMU) or `output` (FMU → skyloop).
    pub direction: &'static str,
    /// The FMU variable it is bound to.
    pub variable: String,
    /// The unit the FMU declares for it.
    pub variable_unit: Option<String>,
}

impl std::fmt::Display for LawDescription {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {} (generation {}, {}, params {})",
            self.name,
            self.version,
            self.generation,
            self.path.display(),
            self.params
        )
    }
}

/// A validated law and its description.
pub struct PreparedLaw {
    /// Ready for the install slot.
    pub law: Box<ActiveLaw>,
    /// What it is.
    pub description: LawDescription,
}

/// Loads, instantiates and validates laws.
pub struct LawLoader {
    policy: PluginPolicy,
    vehicle_ron: String,
    /// The vehicle as a law sees it (an FMU law's desired forces become currents with it).
    law_params: LawParams,
    limits: StepLimits,
    fmu_limits: FmuLimits,
}

impl LawLoader {
    /// With the plugin policy of `config` (`@exe` resolved to `exe_dir`; it applies to
    /// FMUs too), the vehicle as RON text (what plugins are created from) and as the laws'
    /// parameters, and the step limits.
    pub fn new(
        config: &ControllerConfig,
        exe_dir: &Path,
        vehicle_ron: String,
        law_params: LawParams,
        limits: StepLimits,
    ) -> Self {
        let dirs = config
            .plugin_dirs
            .iter()
            .map(|d| {
                if d == EXE_DIR_PLACEHOLDER {
                    exe_dir.to_path_buf()
                } else {
                    PathBuf::from(d)
                }
            })
            .collect();
        Self {
            policy: PluginPolicy {
                dirs,
                pins: config.pins.clone(),
            },
            vehicle_ron,
            law_params,
            limits,
            fmu_limits: FmuLimits::default(),
        }
    }

    /// The directories plugins may come from.
    pub fn plugin_dirs(&self) -> &[PathBuf] {
        &self.policy.dirs
    }

    /// The step limits every law is held to.
    pub fn limits(&self) -> StepLimits {
        self.limits
    }

    /// Loads `spec` (a plugin name or path), creates it with `params_ron` (from
    /// `params_origin`; empty text: the law's defaults) and shadow-runs it on `recent`
    /// (at rest if empty): the instance that passed goes to the loop with the state the
    /// shadow run left it in (a swap: it takes over warm). The error is the reason for the
    /// refusal.
    pub fn prepare(
        &self,
        spec: &str,
        params_ron: &str,
        params_origin: &str,
        generation: u64,
        recent: &[LawInput],
    ) -> Result<PreparedLaw, String> {
        let loaded = self.load(spec, params_ron, params_origin)?;
        let mut instance = loaded.instantiate(&self.vehicle_ron, params_ron, params_origin)?;
        let shadow_estimates = self.shadow_run(&mut instance, recent)?;
        let description = loaded.describe(generation, params_ron, params_origin, shadow_estimates);
        let identity = LawIdentity::new(spec, &description.sha256, params_ron, params_origin);
        Ok(PreparedLaw {
            description,
            law: Box::new(instance.into_active(generation).with_identity(identity)),
        })
    }

    /// [`Self::prepare`] for the law a controller starts with: the shadow run (at rest)
    /// steps a probe instance, and a fresh instance, which has stepped nothing, takes the
    /// loop at its first tick — so that a law with state gives, in the loop, the bits it
    /// gives in `skyloop sim`, where it is stepped from tick 0 as created.
    pub fn prepare_initial(
        &self,
        spec: &str,
        params_ron: &str,
        params_origin: &str,
    ) -> Result<PreparedLaw, String> {
        self.prepare_fresh(spec, params_ron, params_origin, 1)
    }

    /// [`Self::prepare_initial`] installed as `generation`: a fresh instance, after a
    /// shadow run of a probe at rest. What a keyframe's restore builds its laws with
    /// (`crate::keyframe`), before it sets their state.
    pub fn prepare_fresh(
        &self,
        spec: &str,
        params_ron: &str,
        params_origin: &str,
        generation: u64,
    ) -> Result<PreparedLaw, String> {
        let loaded = self.load(spec, params_ron, params_origin)?;
        let mut probe = loaded.instantiate(&self.vehicle_ron, params_ron, params_origin)?;
        let shadow_estimates = self.shadow_run(&mut probe, &[])?;
        drop(probe);
        let fresh = loaded.instantiate(&self.vehicle_ron, params_ron, params_origin)?;
        let description = loaded.describe(generation, params_ron, params_origin, shadow_estimates);
        let identity = LawIdentity::new(spec, &description.sha256, params_ron, params_origin);
        Ok(PreparedLaw {
            description,
            law: Box::new(fresh.into_active(generation).with_identity(identity)),
        })
    }

    /// The law file `spec` names, loaded and checked (not yet instantiated): a plugin
    /// name or path, or an FMU (a path, or a file name looked up in the plugin
    /// directories). Both pass the same policy (location, owner, mode, pins); an FMU's
    /// parameter file is read here, a plugin's when an instance is created.
    fn load(&self, spec: &str, params_ron: &str, params_origin: &str) -> Result<LoadedLaw, String> {
        if LawFileKind::of(Path::new(spec)) != LawFileKind::Fmu {
            let library = PluginLibrary::open(spec, &self.policy).map_err(|e| e.to_string())?;
            return Ok(LoadedLaw::Plugin(library));
        }
        let verified = open_verified(spec, spec, &self.policy).map_err(|e| e.to_string())?;
        let library = FmuLawLibrary::open(
            &verified.file,
            &verified.canonical,
            params_ron,
            params_origin,
            &self.law_params,
            &self.fmu_limits,
        )
        .map_err(|e| e.to_string())?;
        check_pins(&verified, library.sha256_hex(), &self.policy).map_err(|e| e.to_string())?;
        Ok(LoadedLaw::Fmu(library))
    }

    /// Steps `instance` on `recent` (at rest if empty), each step judged by the loop's
    /// checks; the number of estimates it passed, or why it was refused.
    fn shadow_run(&self, instance: &mut LawInstance, recent: &[LawInput]) -> Result<usize, String> {
        let at_rest = [LawInput::new(0, 0.0, &VehicleState::AT_REST)];
        let inputs = if recent.is_empty() {
            &at_rest[..]
        } else {
            recent
        };
        let mut guard = StepGuard::new(StepSide::Announced);
        for (i, input) in inputs.iter().enumerate() {
            guard
                .step(instance.observed(), input, &self.limits)
                .map_err(|fault| {
                    format!(
                        "shadow run, estimate {} of {} (tick {}): {fault}",
                        i + 1,
                        inputs.len(),
                        input.tick
                    )
                })?;
        }
        Ok(inputs.len())
    }
}

/// A law file, loaded and checked: what makes instances.
enum LoadedLaw {
    /// A plugin library (Rust or C).
    Plugin(Arc<PluginLibrary>),
    /// A co-simulation FMU.
    Fmu(Arc<FmuLawLibrary>),
}

/// One instance of a loaded law.
enum LawInstance {
    /// A plugin's.
    Plugin(PluginLaw),
    /// An FMU's.
    Fmu(FmuLaw),
}

impl LoadedLaw {
    /// A new instance, created with the parameters (a plugin reads them here).
    fn instantiate(
        &self,
        vehicle_ron: &str,
        params_ron: &str,
        params_origin: &str,
    ) -> Result<LawInstance, String> {
        match self {
            LoadedLaw::Plugin(library) => library
                .instantiate(vehicle_ron, params_ron, params_origin)
                .map(LawInstance::Plugin)
                .map_err(|e| e.to_string()),
            LoadedLaw::Fmu(library) => library
                .instantiate()
                .map(LawInstance::Fmu)
                .map_err(|e| e.to_string()),
        }
    }

    /// What the controller tells of the law installed as `generation`.
    fn describe(
        &self,
        generation: u64,
        params_ron: &str,
        params_origin: &str,
        shadow_estimates: usize,
    ) -> LawDescription {
        let (name, version, path, sha256, fmu) = match self {
            LoadedLaw::Plugin(library) => (
                library.name().to_string(),
                library.version().to_string(),
                library.path().to_path_buf(),
                library.sha256_hex().to_string(),
                None,
            ),
            LoadedLaw::Fmu(library) => (
                library.model_name().to_string(),
                format!(
                    "FMI {}{}",
                    library.fmi_version(),
                    library
                        .generation_tool()
                        .map(|t| format!(", {t}"))
                        .unwrap_or_default()
                ),
                library.path().to_path_buf(),
                library.sha256_hex().to_string(),
                Some(fmu_binding(library)),
            ),
        };
        LawDescription {
            generation,
            name,
            version,
            path,
            sha256,
            params: if params_origin.is_empty() {
                "defaults".to_string()
            } else {
                params_origin.to_string()
            },
            shadow_estimates,
            params_ron: params_ron.to_string(),
            fmu,
        }
    }
}

/// The binding of an FMU law as status shows it.
fn fmu_binding(library: &FmuLawLibrary) -> FmuBinding {
    FmuBinding {
        fmi_version: library.fmi_version().to_string(),
        model_identifier: library.model_identifier().to_string(),
        generation_tool: library.generation_tool().map(str::to_string),
        outputs: match library.output_kind() {
            OutputKind::Currents => "currents",
            OutputKind::Forces => "desired forces",
        },
        signals: library
            .bound_signals()
            .iter()
            .map(|s| FmuSignal {
                signal: s.skyloop_name.clone(),
                unit: signal_names::unit_of(&s.skyloop_name),
                direction: match s.direction {
                    Direction::Input => "input",
                    Direction::Output => "output",
                },
                variable: s.fmu_name.clone(),
                variable_unit: s.unit.clone(),
            })
            .collect(),
        parameters: library.parameters(),
    }
}

impl LawInstance {
    /// The instance as the guard steps it.
    fn observed(&mut self) -> &mut dyn ObservedLaw {
        match self {
            LawInstance::Plugin(law) => law,
            LawInstance::Fmu(law) => law,
        }
    }

    /// The instance as the loop runs it, installed as `generation`.
    fn into_active(self, generation: u64) -> ActiveLaw {
        match self {
            LawInstance::Plugin(law) => ActiveLaw::plugin(law, generation),
            LawInstance::Fmu(law) => ActiveLaw::fmu(law, generation),
        }
    }
}
