//! Writing results: files appear whole or not at all (through the one helper every
//! skyloop program uses, [`skyloop_runtime::results`]: temporary file, fsync, rename), so
//! an interrupted run or a full disk never leaves a truncated CSV or JSON, nor a
//! temporary file, behind. Standard output goes through [`say`], which returns an error
//! instead of panicking.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

/// Writes one line to standard output; an error (a closed pipe, a full disk) is returned,
/// never a panic.
pub fn say(line: std::fmt::Arguments<'_>) -> Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}")
        .and_then(|()| out.flush())
        .context("cannot write to standard output")
}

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
