//! Writing results: files appear whole or not at all (through the one helper every
//! skyloop program uses, [`skyloop_runtime::results`]: temporary file, fsync, rename), so
//! an interrupted run or a full disk never leaves a truncated CSV or JSON, nor a
//! temporary file, behind. Standard output and error go through `say!`, `say_raw!` and
//! `say_err!` (shared with the `skyloop-latency` binary, see `skyloop_latency::console`),
//! never `println!`, which panics when standard output is full or closed.

pub use skyloop_latency::console::{flush_stdout, StdoutError};
pub use skyloop_latency::{say, say_err, say_raw};

use anyhow::{Context, Result};
use std::path::Path;

/// Creates `dir` (and parents) with a clear error.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename; see
/// [`skyloop_runtime::results`]).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(skyloop_runtime::results::write_atomically(path, bytes)?)
}

/// Writes pretty JSON atomically.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    Ok(skyloop_runtime::results::write_json(path, value)?)
}

/// Writes an SVG figure atomically (drawn in memory, then written in one go).
pub fn write_figure(
    path: &Path,
    title: &str,
    panels: &[crate::plot::Panel],
    columns: usize,
) -> Result<()> {
    crate::plot::write_svg(path, title, panels, columns)
}
