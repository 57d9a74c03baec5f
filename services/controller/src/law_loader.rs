//! Loading and validating a law, off the real-time thread: the plugin policy (allowlisted
//! directories, permissions, SHA-256 pins, ABI version and symbol set — checked by
//! `skyloop_law_abi::PluginLibrary::open`), instantiation from the vehicle and the law's
//! parameters, then a shadow run on the most recent estimates: every output must be
//! finite and within `[0, i_max]`, at most one step in ten may take longer than the step
//! budget (in the manager thread's CPU time, so that being preempted by the loop is not
//! counted; the odd interrupted step on a shared machine is not the law's) and no step may
//! allocate. Only a law that passes all of it reaches the install slot.

use crate::active_law::{check_currents, ActiveLaw, StepLimits};
use serde::Serialize;
use skyloop_law_abi::{LawInput, PluginLibrary, PluginPolicy};
use skyloop_runtime::clock::thread_cpu_ns;
use skyloop_shared_types::config::{ControllerConfig, EXE_DIR_PLACEHOLDER};
use skyloop_shared_types::VehicleState;
use std::path::{Path, PathBuf};

/// A shadow run fails on time when more than one step in this many is over budget.
const OVERRUN_SHARE_DENOMINATOR: usize = 10;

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
        let allocations_before = library.allocations();
        let mut over_budget = 0usize;
        let mut slowest_ns = 0u64;
        for (i, input) in inputs.iter().enumerate() {
            let at = || {
                format!(
                    "shadow run, estimate {} of {} (tick {})",
                    i + 1,
                    inputs.len(),
                    input.tick
                )
            };
            let start_ns = thread_cpu_ns();
            let result = instance.step(input);
            let took_ns = thread_cpu_ns().saturating_sub(start_ns);
            let currents = result.map_err(|fault| format!("{}: {fault}", at()))?;
            check_currents(&currents, self.limits.max_current_a)
                .map_err(|fault| format!("{}: {fault}", at()))?;
            slowest_ns = slowest_ns.max(took_ns);
            if took_ns > self.limits.budget_ns {
                over_budget += 1;
            }
        }
        // A law that overruns does so on most steps; a single slow step here is this
        // (non-real-time) thread being interrupted on a shared machine, not the law.
        if over_budget * OVERRUN_SHARE_DENOMINATOR > inputs.len() {
            return Err(format!(
                "shadow run: {over_budget} of {} steps over the budget of {:.1} µs of CPU \
                 (slowest {:.1} µs)",
                inputs.len(),
                self.limits.budget_ns as f64 / 1e3,
                slowest_ns as f64 / 1e3
            ));
        }
        let allocated = library.allocations().saturating_sub(allocations_before);
        if allocated > 0 {
            return Err(format!(
                "shadow run: the law allocated {allocated} times in {} steps; a law must \
                 not allocate in its step",
                inputs.len()
            ));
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
        };
        Ok(PreparedLaw {
            law: Box::new(ActiveLaw::plugin(instance, generation)),
            description,
        })
    }
}
