//! Loading and validating a law, off the real-time thread: the plugin policy (allowlisted
//! directories, permissions, SHA-256 pins, ABI version and symbol set — checked by
//! `skyloop_law_abi::PluginLibrary::open`), instantiation from the vehicle and the law's
//! parameters, then a shadow run on the most recent estimates, each step judged by the
//! very checks the loop applies ([`StepGuard`]: no error or panic, no allocation, no
//! blocking, every current finite and within `[0, i_max]`, fewer than
//! `step_budget_overruns` of the last 16 steps over the budget in the manager thread's
//! CPU time). The run stops at the first step that fails, which the refusal names, so an
//! overrunning law costs at most `step_budget_overruns` overrunning steps before it is
//! refused. The shadow steps are announced to the library (`StepSide::Announced`), so
//! that a loop step of another instance of the same file meanwhile is not charged their
//! allocations. Only a law that passes all of it reaches the install slot.

use crate::active_law::{ActiveLaw, StepGuard, StepLimits};
use serde::Serialize;
use skyloop_law_abi::{LawInput, PluginLibrary, PluginPolicy, StepSide};
use skyloop_shared_types::config::{ControllerConfig, EXE_DIR_PLACEHOLDER};
use skyloop_shared_types::VehicleState;
use std::path::{Path, PathBuf};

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
    limits: StepLimits,
}

impl LawLoader {
    /// With the plugin policy of `config` (`@exe` resolved to `exe_dir`), the vehicle as
    /// RON text (what plugins are created from) and the step limits.
    pub fn new(
        config: &ControllerConfig,
        exe_dir: &Path,
        vehicle_ron: String,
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
            limits,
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
    /// (at rest if empty). The error is the reason for the refusal.
    pub fn prepare(
        &self,
        spec: &str,
        params_ron: &str,
        params_origin: &str,
        generation: u64,
        recent: &[LawInput],
    ) -> Result<PreparedLaw, String> {
        let library = PluginLibrary::open(spec, &self.policy).map_err(|e| e.to_string())?;
        let mut instance = library
            .instantiate(&self.vehicle_ron, params_ron, params_origin)
            .map_err(|e| e.to_string())?;
        let at_rest = [LawInput::new(0, 0.0, &VehicleState::AT_REST)];
        let inputs = if recent.is_empty() {
            &at_rest[..]
        } else {
            recent
        };
        let mut guard = StepGuard::new(StepSide::Announced);
        for (i, input) in inputs.iter().enumerate() {
            guard
                .step(&mut instance, input, &self.limits)
                .map_err(|fault| {
                    format!(
                        "shadow run, estimate {} of {} (tick {}): {fault}",
                        i + 1,
                        inputs.len(),
                        input.tick
                    )
                })?;
        }
        let description = LawDescription {
            generation,
            name: library.name().to_string(),
            version: library.version().to_string(),
            path: library.path().to_path_buf(),
            sha256: library.sha256_hex().to_string(),
            params: if params_origin.is_empty() {
                "defaults".to_string()
            } else {
                params_origin.to_string()
            },
            shadow_estimates: inputs.len(),
            params_ron: params_ron.to_string(),
        };
        Ok(PreparedLaw {
            law: Box::new(ActiveLaw::plugin(instance, generation)),
            description,
        })
    }
}
