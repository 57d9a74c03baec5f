//! The controller's configuration (`configs/controller.ron`): which control-law plugin it
//! runs, where plugins may come from (an allowlist of directories, optional SHA-256 pins),
//! what takes over after a fault, and the rules of a hot swap (shadow validation, the
//! bumpless slew limit, the step budget).

use super::error::Validator;
use super::LoadableConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The placeholder in `plugin_dirs` for the directory of the controller's executable.
pub const EXE_DIR_PLACEHOLDER: &str = "@exe";

/// What takes over when the running law faults.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LawFallback {
    /// The law that ran before the last swap (kept warm), else the safe law.
    Previous,
    /// Always the safe law.
    Safe,
}

/// The rules of a hot swap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwapConfig {
    /// Largest change of a damper current per tick during the hand-over, A.
    pub slew_limit_a_per_tick: f64,
    /// Ticks over which the slew limit applies after a law takes over.
    pub slew_ticks: u32,
    /// Recent estimates the new law is shadow-run on before the hand-over.
    pub shadow_estimates: u32,
    /// How long a swap waits for the loop's next tick, ms.
    pub apply_timeout_ms: u32,
}

/// `configs/controller.ron`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Plugin name or path of the law to start with.
    pub law: String,
    /// Parameter file of that law (RON), relative to the configuration file.
    pub params: Option<PathBuf>,
    /// Directories plugins may be loaded from (`@exe`: the executable's directory).
    pub plugin_dirs: Vec<String>,
    /// SHA-256 (64 hex digits) per plugin file name.
    pub pins: BTreeMap<String, String>,
    /// What takes over after a fault.
    pub fallback: LawFallback,
    /// Longest law step, µs (CPU time of the loop thread).
    pub step_budget_us: u32,
    /// Steps over budget among the last 16 that take the law out (1–16).
    pub step_budget_overruns: u32,
    /// Hot-swap rules.
    pub swap: SwapConfig,
}

/// Largest shadow run (the estimate history the controller keeps).
pub const MAX_SHADOW_ESTIMATES: u32 = 4096;

impl LoadableConfig for ControllerConfig {
    fn validate(&self, v: &mut Validator<'_>) {
        if self.law.trim().is_empty() {
            v.fail("law", "must name a plugin or a path");
        }
        if self.plugin_dirs.is_empty() {
            v.fail("plugin_dirs", "must list at least one directory");
        }
        for (i, d) in self.plugin_dirs.iter().enumerate() {
            if d != EXE_DIR_PLACEHOLDER && !d.starts_with('/') {
                v.fail(
                    &format!("plugin_dirs[{i}]"),
                    format!("`{d}` must be an absolute path or `{EXE_DIR_PLACEHOLDER}`"),
                );
            }
        }
        for (file, digest) in &self.pins {
            let hex = digest.len() == 64 && digest.bytes().all(|b| b.is_ascii_hexdigit());
            if !hex {
                v.fail(
                    "pins",
                    format!("the pin of `{file}` must be 64 hexadecimal digits (SHA-256)"),
                );
            }
            if file.contains('/') {
                v.fail(
                    "pins",
                    format!("`{file}`: pins are keyed by file name, not path"),
                );
            }
        }
        if !(1..=1000).contains(&self.step_budget_us) {
            v.fail(
                "step_budget_us",
                "must be within 1..=1000 µs (the tick is 1 ms)",
            );
        }
        if !(1..=16).contains(&self.step_budget_overruns) {
            v.fail(
                "step_budget_overruns",
                "must be within 1..=16 (of the last 16 steps)",
            );
        }
        v.positive(
            "swap.slew_limit_a_per_tick",
            self.swap.slew_limit_a_per_tick,
        );
        if self.swap.slew_ticks > 60_000 {
            v.fail("swap.slew_ticks", "must be at most 60000 (one minute)");
        }
        if !(1..=MAX_SHADOW_ESTIMATES).contains(&self.swap.shadow_estimates) {
            v.fail(
                "swap.shadow_estimates",
                format!("must be within 1..={MAX_SHADOW_ESTIMATES}"),
            );
        }
        if !(10..=60_000).contains(&self.swap.apply_timeout_ms) {
            v.fail("swap.apply_timeout_ms", "must be within 10..=60000 ms");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{embedded, from_ron_str};
    use super::*;

    #[test]
    fn the_embedded_file_is_valid() {
        let c = embedded::controller_or_file(None).unwrap();
        assert_eq!(c.law, "skyhook-nonlinear");
        assert_eq!(c.plugin_dirs, vec![EXE_DIR_PLACEHOLDER.to_string()]);
        assert_eq!(c.fallback, LawFallback::Previous);
    }

    #[test]
    fn errors_name_line_and_field() {
        let bad = embedded::CONTROLLER
            .replace("slew_limit_a_per_tick: 0.05", "slew_limit_a_per_tick: -1.0");
        let e = from_ron_str::<ControllerConfig>(&bad, "c.ron")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.ron:"), "{e}");
        assert!(e.contains("swap.slew_limit_a_per_tick"), "{e}");
        let bad = embedded::CONTROLLER.replace("pins: {}", "pins: {\"libx.so\": \"abc\"}");
        let e = from_ron_str::<ControllerConfig>(&bad, "c.ron")
            .unwrap_err()
            .to_string();
        assert!(e.contains("64 hexadecimal"), "{e}");
        let bad =
            embedded::CONTROLLER.replace("plugin_dirs: [\"@exe\"]", "plugin_dirs: [\"laws\"]");
        let e = from_ron_str::<ControllerConfig>(&bad, "c.ron")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("plugin_dirs[0]") && e.contains("absolute"),
            "{e}"
        );
    }
}
