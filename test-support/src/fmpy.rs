//! FMPy, the independent FMI importer the FMU tests are judged by: installed on first use
//! by `scripts/install-fmpy.sh` into a virtual environment under `target/`, so that a
//! fresh clone needs nothing installed by hand. A test whose FMPy cannot be had gets the
//! reason and says that it skipped, rather than passing silently.

use crate::installer::installed_by;
pub use crate::installer::repo_root;
use std::path::PathBuf;
use std::process::Command;

/// The python of the FMPy environment (installing it if needed), or why there is none.
pub fn python() -> Result<PathBuf, String> {
    installed_by("install-fmpy.sh")
}

/// The directory of the FMI C headers FMPy ships (`fmi2Functions.h`, `fmi3Functions.h`
/// and their includes), from the FMPy environment of [`python`].
pub fn fmi_headers() -> Result<PathBuf, String> {
    let python = python()?;
    let out = Command::new(&python)
        .args([
            "-c",
            "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))",
        ])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).trim().to_string());
    }
    let dir = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    if !dir.join("fmi2Functions.h").exists() || !dir.join("fmi3Functions.h").exists() {
        return Err(format!("{} holds no FMI headers", dir.display()));
    }
    Ok(dir)
}
