//! The refusals that need only the modelDescription and the archive's entry names, made
//! before any of the FMU's code is loaded: co-simulation present, a binary for this
//! platform, no execution tool, several instances per process allowed, and a fixed step
//! (if it has one) that divides the loop's 1 ms period.

use crate::description::{CoSimulation, FmiVersion, FmuDescription};
use crate::FmuError;
use std::collections::BTreeSet;
use std::path::Path;

/// The loop's period, s: every tick is one DoStep of this length.
pub const LOOP_PERIOD_S: f64 = 1e-3;

/// Relative tolerance of "1 ms / h is a whole number".
const STEP_TOLERANCE: f64 = 1e-9;

/// The binaries directory of Linux x86-64 for `version`.
pub fn platform_dir(version: FmiVersion) -> &'static str {
    match version {
        FmiVersion::Fmi2 => "linux64",
        FmiVersion::Fmi3 => "x86_64-linux",
    }
}

/// The archive entry of the binary skyloop loads.
pub fn binary_entry(version: FmiVersion, model_identifier: &str) -> String {
    format!("binaries/{}/{model_identifier}.so", platform_dir(version))
}

/// Runs the checks; on success, the CoSimulation element and the binary's entry name.
pub(crate) fn check<'a>(
    fmu: &Path,
    description: &'a FmuDescription,
    entry_names: &[&str],
) -> Result<(&'a CoSimulation, String), FmuError> {
    let fmu_path = || fmu.to_path_buf();
    let Some(cs) = description.co_simulation.as_ref() else {
        return Err(FmuError::NoCoSimulation { fmu: fmu_path() });
    };
    let entry = binary_entry(description.fmi_version, &cs.model_identifier);
    if !entry_names.contains(&entry.as_str()) {
        return Err(FmuError::NoBinaryForPlatform {
            fmu: fmu_path(),
            expected: entry,
            present: present_binaries(entry_names),
        });
    }
    let caps = &cs.capabilities;
    if caps.needs_execution_tool {
        return Err(FmuError::NeedsExecutionTool { fmu: fmu_path() });
    }
    if caps.can_be_instantiated_only_once_per_process {
        return Err(FmuError::OncePerProcess { fmu: fmu_path() });
    }
    let fixed = caps
        .fixed_internal_step_size_s
        .map(|h| (h, "fixedInternalStepSize"))
        .or(description
            .default_step_size_s
            .map(|h| (h, "DefaultExperiment stepSize")));
    if let Some((h, source_attr)) = fixed {
        if !divides_the_period(h) {
            return Err(FmuError::FixedStep {
                fmu: fmu_path(),
                step_ms: millis(h),
                source_attr,
            });
        }
    }
    Ok((cs, entry))
}

/// `LOOP_PERIOD_S / h` is a whole number ≥ 1, within 1e-9 relative.
pub fn divides_the_period(h_s: f64) -> bool {
    if !(h_s.is_finite() && h_s > 0.0) {
        return false;
    }
    let ratio = LOOP_PERIOD_S / h_s;
    let whole = ratio.round();
    whole >= 1.0 && (ratio - whole).abs() <= STEP_TOLERANCE * ratio
}

/// `h` in ms, without trailing zeros: `0.3`, `2`, `0.000125`.
fn millis(h_s: f64) -> String {
    let text = format!("{:.9}", h_s * 1e3);
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text.is_empty() || text == "-" {
        format!("{}", h_s * 1e3)
    } else {
        text.to_string()
    }
}

/// What `binaries/` holds: the platform directories and, per directory, the `.so`/`.dll`/
/// `.dylib` files in it (`linux64 (other.so), win64 (c_law.dll)`), or `none`.
fn present_binaries(entry_names: &[&str]) -> String {
    let mut platforms: BTreeSet<String> = BTreeSet::new();
    for name in entry_names {
        if let Some(rest) = name.strip_prefix("binaries/") {
            let mut parts = rest.splitn(2, '/');
            let platform = parts.next().unwrap_or("");
            if platform.is_empty() {
                continue;
            }
            match parts.next() {
                Some(file) if !file.is_empty() && !file.ends_with('/') => {
                    platforms.insert(format!("{platform}/{file}"));
                }
                _ => {
                    platforms.insert(format!("{platform}/"));
                }
            }
        }
    }
    // A directory entry is dropped when files in it are listed.
    let listed: Vec<&String> = platforms
        .iter()
        .filter(|p| {
            !p.ends_with('/')
                || !platforms
                    .iter()
                    .any(|q| q.starts_with(p.as_str()) && q != *p)
        })
        .collect();
    if listed.is_empty() {
        return "none".to_string();
    }
    listed
        .iter()
        .map(|p| format!("binaries/{p}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_that_divide_one_millisecond() {
        for h in [1e-3, 5e-4, 2.5e-4, 1e-4, 1e-3 / 3.0, 1.25e-4] {
            assert!(divides_the_period(h), "{h}");
        }
        for h in [3e-4, 2e-3, 0.0, -1e-3, f64::NAN, 7e-4, 1e-3 * (1.0 + 1e-6)] {
            assert!(!divides_the_period(h), "{h}");
        }
    }

    #[test]
    fn steps_read_in_milliseconds() {
        assert_eq!(millis(0.0003), "0.3");
        assert_eq!(millis(0.002), "2");
        assert_eq!(millis(1.25e-7), "0.000125");
    }

    #[test]
    fn the_platforms_an_archive_has_are_listed() {
        assert_eq!(present_binaries(&["modelDescription.xml"]), "none");
        assert_eq!(
            present_binaries(&[
                "binaries/",
                "binaries/win64/",
                "binaries/win64/c_law.dll",
                "binaries/darwin64/"
            ]),
            "binaries/darwin64/, binaries/win64/c_law.dll"
        );
    }
}
