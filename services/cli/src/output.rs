//! Writing results: files appear whole or not at all (written beside the target, then
//! renamed), so an interrupted run never leaves a truncated CSV or JSON behind. Standard
//! output and error go through `say!`, `say_raw!` and `say_err!` (shared with the
//! `skyloop-latency` binary, see `skyloop_latency::console`), never `println!`, which
//! panics when standard output is full or closed.

pub use skyloop_latency::console::{flush_stdout, StdoutError};
pub use skyloop_latency::{say, say_err, say_raw};

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

/// Creates `dir` (and parents) with a clear error.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("out")
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Writes pretty JSON atomically.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value).context("cannot encode JSON")?;
    text.push('\n');
    write_atomically(path, text.as_bytes())
}

/// Writes an SVG figure atomically (drawn to a temporary file first).
pub fn write_figure(
    path: &Path,
    title: &str,
    panels: &[crate::plot::Panel],
    columns: usize,
) -> Result<()> {
    let tmp = path.with_extension("svg.tmp");
    crate::plot::write_svg(&tmp, title, panels, columns)?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}
