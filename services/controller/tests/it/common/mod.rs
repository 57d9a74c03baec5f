//! Shared set-up of the controller's tests: a private plugin directory holding copies of
//! the plugins cargo built beside the test binaries (so that its permissions are known),
//! a loader over it, a moving body's estimates, and [`Rig`]: a [`LawRunner`] with the
//! manager's end of its channels, as the controller wires them.

#![allow(dead_code)]

use skyloop_controller::active_law::{ActiveLaw, StepLimits};
use skyloop_controller::law_loader::LawLoader;
use skyloop_controller::law_runner::LawStep;
use skyloop_controller::swap_channels::{self, LawEvent, ManagerEnd};
use skyloop_controller::LawRunner;
use skyloop_law_abi::{LawInput, PluginLibrary};
use skyloop_model::{LawKind, LawParams, VehicleModel};
use skyloop_shared_types::config::{embedded, ControllerConfig, LawFallback};
use skyloop_shared_types::messages::CommandStatus;
use skyloop_shared_types::VehicleState;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

/// The profile directory (`target/debug`) the test binary was built into.
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_path_buf()
}

/// A temporary plugin directory, removed on drop.
pub struct PluginDir {
    /// Its path.
    pub path: PathBuf,
}

impl PluginDir {
    /// A fresh directory (0755) with copies (0644) of the named plugins.
    pub fn with(laws: &[&str]) -> Self {
        static N: AtomicU32 = AtomicU32::new(0);
        let path = std::env::temp_dir().join(format!(
            "skyloop-plugins-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&path).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        let dir = Self { path };
        for law in laws {
            dir.add(law);
        }
        dir
    }

    /// Copies the plugin `law` in.
    pub fn add(&self, law: &str) -> PathBuf {
        let file = PluginLibrary::file_for_name(law);
        let from = profile_dir().join(&file);
        assert!(
            from.exists(),
            "{} is missing: build the workspace first: cargo build --workspace --profile test \
             (scripts/test.sh does)",
            from.display()
        );
        let to = self.path.join(&file);
        std::fs::copy(&from, &to).unwrap();
        std::fs::set_permissions(&to, std::fs::Permissions::from_mode(0o644)).unwrap();
        to
    }
}

impl Drop for PluginDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// The embedded controller configuration with `dir` as the only plugin directory.
pub fn config_for(dir: &Path) -> ControllerConfig {
    let mut config = embedded::controller_or_file(None).unwrap();
    config.plugin_dirs = vec![dir.display().to_string()];
    config
}

/// The step limits of the embedded configuration (i_max 2 A, budget 300 µs).
pub fn limits(config: &ControllerConfig) -> StepLimits {
    StepLimits {
        max_current_a: embedded::vehicle().control.max_current_a,
        budget_ns: u64::from(config.step_budget_us) * 1000,
        overruns: config.step_budget_overruns,
    }
}

/// A loader over `config`'s plugin directories with the embedded vehicle.
pub fn loader(config: &ControllerConfig) -> LawLoader {
    let vehicle_ron = ron::to_string(&embedded::vehicle()).unwrap();
    let law_params = skyloop_model::LawParams::from_model(
        &skyloop_model::VehicleModel::new(&embedded::vehicle()).unwrap(),
    );
    LawLoader::new(
        config,
        Path::new("/nonexistent"),
        vehicle_ron,
        law_params,
        limits(config),
    )
}

/// The estimate of `tick` for a moving body, so that the skyhook laws command something
/// other than 0.
pub fn input(tick: u64) -> LawInput {
    let mut state = VehicleState::AT_REST;
    let t = tick as f64 * 1e-3;
    state.velocity[0] = 0.08 * (2.0 * std::f64::consts::PI * 1.4 * t).sin();
    state.velocity[1] = 0.02 * (2.0 * std::f64::consts::PI * 1.1 * t).cos();
    state.velocity[2] = 0.01 * (2.0 * std::f64::consts::PI * 1.9 * t).sin();
    state.position[0] = 0.01 * (2.0 * std::f64::consts::PI * 1.4 * t).cos();
    LawInput::new(tick, t, &state)
}

/// What the in-process law `kind` commands for [`input`]`(tick)` (laws without state).
pub fn reference(kind: LawKind, tick: u64) -> [f64; 4] {
    let model = VehicleModel::new(&embedded::vehicle()).unwrap();
    kind.instantiate(&LawParams::from_model(&model))
        .step(&input(tick).state())
        .current_a
}

/// The name of the law that computed `step`.
pub fn name(step: &LawStep) -> &str {
    let end = step.law_name.iter().position(|&b| b == 0).unwrap_or(32);
    std::str::from_utf8(&step.law_name[..end]).unwrap()
}

/// Checks the command `s` of tick `k` around a fault of the `faulty` law at
/// `fault_tick`: the faulty law's before it, `fallback`'s from it on, and `LAW_FAULT` on
/// exactly the fault's tick. `label` names the case in messages.
pub fn assert_fault_hand_over(s: &LawStep, k: u64, fault_tick: u64, fallback: &str, label: &str) {
    let expected = if k < fault_tick { "faulty" } else { fallback };
    assert_eq!(name(s), expected, "{label} tick {k}");
    assert_eq!(
        s.flags & CommandStatus::LAW_FAULT != 0,
        k == fault_tick,
        "{label} tick {k}"
    );
}

/// A law runner over the plugin directory's laws and the manager's end of its channels.
pub struct Rig {
    /// The loop's side.
    pub runner: LawRunner,
    /// The manager's side.
    pub manager: ManagerEnd,
    /// The configuration both were made with.
    pub config: ControllerConfig,
    _dir: PluginDir,
    next_generation: u64,
}

impl Rig {
    /// Runs `initial` under the embedded configuration with `fallback`.
    pub fn new(initial: &str, fallback: LawFallback) -> Self {
        Self::with(initial, |config| config.fallback = fallback)
    }

    /// Runs `initial` under the embedded configuration as `edit` changes it.
    pub fn with(initial: &str, edit: impl FnOnce(&mut ControllerConfig)) -> Self {
        let dir = PluginDir::with(&["passive", "skyhook-linear", "skyhook-nonlinear", "faulty"]);
        let mut config = config_for(&dir.path);
        edit(&mut config);
        let first = loader(&config).prepare(initial, "", "", 1, &[]).unwrap();
        let (manager, realtime) = swap_channels::open(64);
        let runner = LawRunner::new(
            realtime,
            first.law,
            1.0,
            config.fallback,
            limits(&config),
            &config.swap,
        );
        Self {
            runner,
            manager,
            config,
            _dir: dir,
            next_generation: 2,
        }
    }

    /// Loads and validates `law` with `params`, shadow-run on `recent`.
    pub fn prepare_on(
        &mut self,
        law: &str,
        params: &str,
        recent: &[LawInput],
    ) -> Result<Box<ActiveLaw>, String> {
        let g = self.next_generation;
        self.next_generation += 1;
        loader(&self.config)
            .prepare(law, params, "test.ron", g, recent)
            .map(|prepared| prepared.law)
    }

    /// Loads and validates `law` with `params`, shadow-run on two estimates.
    pub fn prepare(&mut self, law: &str, params: &str) -> Box<ActiveLaw> {
        self.prepare_on(law, params, &[input(0), input(1)]).unwrap()
    }

    /// The events the loop reported so far.
    pub fn events(&mut self) -> Vec<LawEvent> {
        std::iter::from_fn(|| self.manager.next_event()).collect()
    }
}
