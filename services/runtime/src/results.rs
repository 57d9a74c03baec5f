//! Result files appear whole or not at all. Every summary, run.json, CSV and figure that
//! skyloop writes goes through [`write_atomically`] (or [`replace_with`] for writers that
//! want a path): the bytes go to a temporary file beside the target, are flushed to the
//! disk (`fsync`), and the temporary file is renamed over the target, then the directory
//! is synced. A reader therefore sees the old file or the new one, never half of one, and
//! a crash or a full disk leaves the old file in place. On any error the temporary file is
//! removed, so a full disk leaves nothing behind but the error.
//!
//! [`probe_writable`] checks a directory before a long run starts, so that a read-only or
//! full output directory is found in the first second instead of after the run.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The `schema_version` every JSON document skyloop writes carries as its first field
/// (summaries, run.json, bench, paper and latency results). Raise it when a field is
/// renamed or removed or changes its meaning; adding a field does not raise it.
pub const SCHEMA_VERSION: u32 = 1;

/// Why a result file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {io_error}", path.display())]
pub struct WriteError {
    /// The file that was to be written (not the temporary one).
    pub path: PathBuf,
    /// The OS error (part of the message, not a separate cause: `{:#}` prints it once).
    pub io_error: std::io::Error,
}

/// Writes `bytes` to `path` atomically (see the module documentation).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    replace_with(path, |tmp| {
        let mut file = File::options().write(true).truncate(true).open(tmp)?;
        file.write_all(bytes)?;
        Ok(())
    })
}

/// Writes `value` as indented JSON (with a final newline) to `path`, atomically. A
/// struct keeps its field order (so `schema_version` first stays first); the keys of a
/// `serde_json::Value` map come out sorted.
pub fn write_json(path: &Path, value: &(impl serde::Serialize + ?Sized)) -> Result<(), WriteError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| WriteError {
        path: path.to_path_buf(),
        io_error: std::io::Error::other(e),
    })?;
    text.push('\n');
    write_atomically(path, text.as_bytes())
}

/// Lets `write` produce the new content of `path` at a temporary path beside it, then
/// syncs and renames it over `path`. `write` receives an empty file that exists already
/// (created exclusively, mode 0644 less the umask); it may reopen or replace it. On any
/// error — from `write`, the sync or the rename — the temporary file is removed.
pub fn replace_with(
    path: &Path,
    write: impl FnOnce(&Path) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let failed = |io_error| WriteError {
        path: path.to_path_buf(),
        io_error,
    };
    let tmp = temporary_path(path).map_err(failed)?;
    let result = OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o644)
        .open(&tmp)
        .and_then(|_| write(&tmp))
        .and_then(|()| File::open(&tmp)?.sync_all())
        .and_then(|()| std::fs::rename(&tmp, path))
        .and_then(|()| sync_parent(path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(failed)
}

/// Checks that files can be created and written in `dir` (creating it and its parents
/// if needed): writes and removes a small probe file. A read-only directory or a full disk
/// fails here, before any work is done.
pub fn probe_writable(dir: &Path) -> Result<(), WriteError> {
    let failed = |io_error| WriteError {
        path: dir.to_path_buf(),
        io_error,
    };
    std::fs::create_dir_all(dir).map_err(failed)?;
    let probe = temporary_path(&dir.join("probe")).map_err(failed)?;
    // Enough bytes to need a data block on every file system (a full disk refuses them).
    let result = OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(&probe)
        .and_then(|mut f| {
            f.write_all(&[0u8; 4096])?;
            f.sync_all()
        });
    let _ = std::fs::remove_file(&probe);
    result.map_err(failed)
}

/// A fresh name beside `path`: `.<name>.tmp-<pid>-<n>` (hidden, unique in this process and
/// across processes).
fn temporary_path(path: &Path) -> std::io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path has no file name",
        )
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = format!(".{}.tmp-{}-{n}", name.to_string_lossy(), std::process::id());
    Ok(path.with_file_name(tmp))
}

/// Syncs the directory that holds `path`, so that the rename itself is durable.
fn sync_parent(path: &Path) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    File::open(dir)?.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(test: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("skyloop-results-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_file_is_replaced_whole_and_no_temporary_file_stays() {
        let dir = scratch("replace");
        let path = dir.join("run.json");
        write_atomically(&path, b"old").unwrap();
        write_atomically(&path, b"new content").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new content");
        assert_eq!(entries(&dir), vec!["run.json".to_string()]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_failing_writer_leaves_the_old_file_and_no_temporary_file() {
        let dir = scratch("failing");
        let path = dir.join("summary.json");
        write_atomically(&path, b"old").unwrap();
        let e = replace_with(&path, |tmp| {
            std::fs::write(tmp, b"half")?;
            Err(std::io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("summary.json"), "{e}");
        assert!(e.to_string().contains("disk on fire"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(&dir), vec!["summary.json".to_string()]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_missing_directory_is_an_error_naming_the_target() {
        let dir = scratch("missing");
        let path = dir.join("absent").join("x.json");
        let e = write_atomically(&path, b"x").unwrap_err();
        assert_eq!(e.path, path);
        assert_eq!(e.io_error.kind(), std::io::ErrorKind::NotFound);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_probe_creates_the_directory_and_leaves_it_empty() {
        let dir = scratch("probe").join("a").join("b");
        probe_writable(&dir).unwrap();
        assert!(entries(&dir).is_empty());
        let _ = std::fs::remove_dir_all(dir.parent().unwrap().parent().unwrap());
    }
}
