//! What the plugin tests share: where the built plugins are, a private allowlisted
//! directory to copy them into (the target directory itself may be group-writable on some
//! machines, which the loader rightly refuses), the vehicle text and a range of states.
#![allow(dead_code)] // each test binary uses its own subset

use skyloop_law_abi::{PluginLaw, PluginLibrary, PluginPolicy};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::state::VehicleState;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

/// Plugin file of the passive law.
pub const PASSIVE: &str = "libskyloop_law_passive.so";
/// Plugin file of the linear skyhook law.
pub const SKYHOOK_LINEAR: &str = "libskyloop_law_skyhook_linear.so";
/// Plugin file of the nonlinear skyhook law.
pub const SKYHOOK_NONLINEAR: &str = "libskyloop_law_skyhook_nonlinear.so";
/// The hybrid skyhook–groundhook plugin.
pub const HYBRID: &str = "libskyloop_law_hybrid.so";
/// Plugin file of the faulty fixture.
pub const FAULTY: &str = "libskyloop_law_faulty.so";
/// Plugin file of the bad-ABI fixture.
pub const BAD_ABI: &str = "libskyloop_law_fixture_bad_abi.so";
/// Plugin file of the missing-step fixture.
pub const MISSING_STEP: &str = "libskyloop_law_fixture_missing_step.so";

/// The target profile directory the plugins were built into (e.g. `target/debug`): the
/// parent of the `deps/` directory holding this test binary.
pub fn target_profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    exe.parent()
        .and_then(Path::parent)
        .expect("the test binary lives in <target>/<profile>/deps/")
        .to_path_buf()
}

/// The built plugin `file`; panics when the workspace has not been built.
pub fn built_plugin(file: &str) -> PathBuf {
    let path = target_profile_dir().join(file);
    assert!(
        path.is_file(),
        "{} is missing: build the workspace first: cargo build --workspace --profile test \
         (scripts/test.sh does)",
        path.display()
    );
    path
}

static DIRS: AtomicU32 = AtomicU32::new(0);

/// A fresh directory (mode 0755) under the system temp dir, removed on drop.
pub struct TempDir {
    path: PathBuf,
}

impl TempDir {
    /// An empty directory.
    pub fn new() -> Self {
        let n = DIRS.fetch_add(1, Ordering::Relaxed);
        let path =
            std::env::temp_dir().join(format!("skyloop-law-abi-test-{}-{n}", std::process::id()));
        if path.exists() {
            std::fs::remove_dir_all(&path).unwrap();
        }
        std::fs::create_dir(&path).unwrap();
        set_mode(&path, 0o755);
        Self { path }
    }

    /// A directory holding copies (mode 0644) of the built plugins `files`.
    pub fn with_plugins(files: &[&str]) -> Self {
        let dir = Self::new();
        for file in files {
            dir.copy_plugin(file, file);
        }
        dir
    }

    /// Copies the built plugin `file` into this directory as `as_name` (mode 0644).
    pub fn copy_plugin(&self, file: &str, as_name: &str) -> PathBuf {
        let to = self.path.join(as_name);
        std::fs::copy(built_plugin(file), &to).unwrap();
        set_mode(&to, 0o644);
        to
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `name` inside the directory.
    pub fn join(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// A policy allowing only this directory, without pins.
    pub fn policy(&self) -> PluginPolicy {
        PluginPolicy {
            dirs: vec![self.path.clone()],
            pins: Default::default(),
        }
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// Sets the permission bits of `path`.
pub fn set_mode(path: &Path, mode: u32) {
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
}

/// Where the `faulty` fixture's injected panic is in its source: the path's tail, line
/// and column, as its panic hook reports them (`panicked at …/src/lib.rs:L:C: …`).
pub fn faulty_panic_location() -> (&'static str, usize, usize) {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("../laws/fixtures/faulty/src/lib.rs");
    let text = std::fs::read_to_string(&source).unwrap();
    let needle = "panic!(\"faulty: injected panic\")";
    let (index, line) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains(needle))
        .expect("the fixture's panic");
    let column = line[..line.find(needle).unwrap()].chars().count() + 1;
    ("faulty/src/lib.rs", index + 1, column)
}

/// The fault message of the `faulty` fixture's injected panic.
pub fn assert_faulty_panic_message(message: &str) {
    let (file, line, column) = faulty_panic_location();
    let tail = format!("{file}:{line}:{column}: faulty: injected panic");
    assert!(
        message.starts_with("panicked at ") && message.ends_with(&tail),
        "expected `panicked at …{tail}`, got `{message}`"
    );
}

/// The law input of `tick` at rest.
pub fn input(tick: u64) -> skyloop_law_abi::LawInput {
    skyloop_law_abi::LawInput::new(tick, tick as f64 * 1e-3, &VehicleState::AT_REST)
}

/// The embedded vehicle configuration as the controller passes it: `ron::to_string`.
pub fn vehicle_ron() -> String {
    ron::to_string(&embedded::vehicle()).unwrap()
}

/// Opens plugin `spec` under `dir`'s policy and instantiates it with `params_ron`.
pub fn instantiate(dir: &TempDir, spec: &str, params_ron: &str) -> PluginLaw {
    PluginLibrary::open(spec, &dir.policy())
        .unwrap()
        .instantiate(&vehicle_ron(), params_ron, "test-params.ron")
        .unwrap()
}

/// A deterministic spread of states around equilibrium: body and wheel displacements of
/// a few centimetres and rates of up to about a metre per second, both signs, plus rest.
pub fn states(count: usize) -> Vec<VehicleState> {
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        // xorshift64*, mapped to [-1, 1).
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        let x = seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        (x as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut out = vec![VehicleState::AT_REST];
    for _ in 1..count {
        let mut s = VehicleState::AT_REST;
        for (i, p) in s.position.iter_mut().enumerate() {
            // Body angles in rad are smaller than heaves in m.
            *p = next() * if i == 1 || i == 2 { 0.02 } else { 0.05 };
        }
        for v in s.velocity.iter_mut() {
            *v = next();
        }
        out.push(s);
    }
    out
}
