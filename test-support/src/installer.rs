//! The independent tools the tests are judged by (FMPy, Python's mcap reader, the stock
//! iox2 CLI) are installed by the project's own scripts under `target/`, idempotently; each
//! script prints the path of what it installed. [`installed_by`] runs one and returns that
//! path, or the reason there is none, so that a test whose tool cannot be had says that it
//! skipped rather than passing silently.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository's root (this crate sits one level below it).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("test-support lies inside the repository")
        .to_path_buf()
}

/// Runs `scripts/<script>` (installing its tool if needed) and returns the path it
/// printed, or why it failed.
pub fn installed_by(script: &str) -> Result<PathBuf, String> {
    let script = repo_root().join("scripts").join(script);
    let out = Command::new(&script)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", script.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
}
