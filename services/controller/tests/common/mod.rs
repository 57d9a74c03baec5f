//! Shared set-up of the controller's tests: a private plugin directory holding copies of
//! the plugins cargo built beside the test binaries (so that its permissions are known),
//! and a loader over it.

#![allow(dead_code)]

use skyloop_controller::active_law::StepLimits;
use skyloop_controller::law_loader::LawLoader;
use skyloop_law_abi::PluginLibrary;
use skyloop_shared_types::config::{embedded, ControllerConfig};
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
    LawLoader::new(
        config,
        Path::new("/nonexistent"),
        vehicle_ron,
        limits(config),
    )
}
