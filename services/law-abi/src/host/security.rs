//! The checks a plugin file passes before any of its code runs: where it is (inside an
//! allowed directory once symlinks and `..` are resolved), who may have changed it
//! (owner and mode of the file and of every directory up to the allowed one), that the
//! file opened is the file checked (the same checks on the open descriptor), and what it
//! is (the SHA-256 of the private copy made from that descriptor, against an optional
//! pin: [`check_pins`]).

use super::{PluginError, PluginPolicy};
use std::fs::{File, Metadata, OpenOptions};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// Mode bits that let group or others write.
const GROUP_OTHER_WRITE: u32 = 0o022;

/// A law file (a plugin or an FMU) that passed the checks of where it is and who may
/// have changed it, open for copying.
#[derive(Debug)]
pub struct VerifiedFile {
    /// The path asked for (made absolute).
    pub requested: PathBuf,
    /// The resolved path (no symlinks, no `..`).
    pub canonical: PathBuf,
    /// The open descriptor the checks were made on.
    pub file: File,
}

/// Resolves `spec` (a name looked up as `file_for_name` in the policy's directories, or a
/// path) and runs the checks of where the file is and who may have changed it, for any
/// kind of law file.
pub fn open_verified(
    spec: &str,
    file_for_name: &str,
    policy: &PluginPolicy,
) -> Result<VerifiedFile, PluginError> {
    let requested = resolve_spec(spec, file_for_name, policy)?;
    verify(&requested, policy)
}

/// The file a spec names: a plugin name looked up in the policy's directories, or a path
/// (relative to the current directory when not absolute).
pub(crate) fn resolve_spec(
    spec: &str,
    file_for_name: &str,
    policy: &PluginPolicy,
) -> Result<PathBuf, PluginError> {
    for dir in &policy.dirs {
        if !dir.is_absolute() {
            return Err(PluginError::RelativeDir { dir: dir.clone() });
        }
    }
    if spec.contains('/') {
        let path = Path::new(spec);
        if path.is_absolute() {
            return Ok(path.to_path_buf());
        }
        let cwd = std::env::current_dir().map_err(|source| PluginError::Resolve {
            path: path.to_path_buf(),
            source,
        })?;
        return Ok(cwd.join(path));
    }
    for dir in &policy.dirs {
        let candidate = dir.join(file_for_name);
        if candidate.symlink_metadata().is_ok() {
            return Ok(candidate);
        }
    }
    Err(PluginError::NotFound {
        name: spec.to_string(),
        file: file_for_name.to_string(),
        dirs: list_dirs(&policy.dirs),
    })
}

/// Runs the checks of [`super::PluginLibrary::open`] steps 1–3 on `requested`.
pub(crate) fn verify(requested: &Path, policy: &PluginPolicy) -> Result<VerifiedFile, PluginError> {
    // 1. Where it is.
    let canonical = std::fs::canonicalize(requested).map_err(|source| PluginError::Resolve {
        path: requested.to_path_buf(),
        source,
    })?;
    // A directory that does not exist (or cannot be resolved) allows nothing.
    let allowed: Vec<PathBuf> = policy
        .dirs
        .iter()
        .filter_map(|d| std::fs::canonicalize(d).ok())
        .collect();
    let root = allowed
        .iter()
        .find(|d| canonical.starts_with(d) && canonical != **d)
        .ok_or_else(|| PluginError::OutsideAllowlist {
            path: requested.to_path_buf(),
            resolved: canonical.clone(),
            dirs: list_dirs(&policy.dirs),
        })?;

    // 2. Who may have changed it.
    let euid = nix::unistd::geteuid().as_raw();
    let meta = std::fs::symlink_metadata(&canonical).map_err(|source| PluginError::Resolve {
        path: canonical.clone(),
        source,
    })?;
    check_file(&canonical, &meta, euid)?;
    for dir in canonical.ancestors().skip(1) {
        let dir_meta = std::fs::metadata(dir).map_err(|source| PluginError::Resolve {
            path: dir.to_path_buf(),
            source,
        })?;
        check_owner_and_mode(&canonical, dir, &dir_meta, euid)?;
        if dir == root.as_path() {
            break;
        }
    }

    // 3. That the file opened is the file checked, and what it is.
    let file = OpenOptions::new()
        .read(true)
        .custom_flags((nix::fcntl::OFlag::O_NOFOLLOW | nix::fcntl::OFlag::O_CLOEXEC).bits())
        .open(&canonical)
        .map_err(|source| PluginError::Open {
            path: canonical.clone(),
            source,
        })?;
    let fd_meta = file.metadata().map_err(|source| PluginError::Open {
        path: canonical.clone(),
        source,
    })?;
    check_file(&canonical, &fd_meta, euid)?;
    if (fd_meta.dev(), fd_meta.ino()) != (meta.dev(), meta.ino()) {
        return Err(PluginError::Replaced { path: canonical });
    }
    Ok(VerifiedFile {
        requested: requested.to_path_buf(),
        canonical,
        file,
    })
}

/// Every pin of `policy` that applies to `verified` — keyed by the name asked for or by
/// the name of the file it resolved to — matches `sha256_hex`, the digest of the bytes
/// that will be loaded.
pub fn check_pins(
    verified: &VerifiedFile,
    sha256_hex: &str,
    policy: &PluginPolicy,
) -> Result<(), PluginError> {
    let (requested, canonical) = (&verified.requested, &verified.canonical);
    let mut names: Vec<&str> = Vec::with_capacity(2);
    for name in [requested.file_name(), canonical.file_name()]
        .into_iter()
        .flatten()
        .filter_map(|n| n.to_str())
    {
        if !names.contains(&name) {
            names.push(name);
        }
    }
    for name in names {
        if let Some(expected) = policy.pins.get(name) {
            if !expected.trim().eq_ignore_ascii_case(sha256_hex) {
                return Err(PluginError::PinMismatch {
                    path: canonical.clone(),
                    pinned_file: name.to_string(),
                    expected: expected.clone(),
                    actual: sha256_hex.to_string(),
                });
            }
        }
    }
    Ok(())
}

/// A regular file with a trusted owner and no group/other write.
fn check_file(plugin: &Path, meta: &Metadata, euid: u32) -> Result<(), PluginError> {
    if !meta.file_type().is_file() {
        return Err(PluginError::NotRegularFile {
            path: plugin.to_path_buf(),
        });
    }
    check_owner_and_mode(plugin, plugin, meta, euid)
}

/// Owned by root or `euid`, and not writable by group or others.
fn check_owner_and_mode(
    plugin: &Path,
    what: &Path,
    meta: &Metadata,
    euid: u32,
) -> Result<(), PluginError> {
    let owner_uid = meta.uid();
    if owner_uid != 0 && owner_uid != euid {
        return Err(PluginError::Owner {
            path: plugin.to_path_buf(),
            offending: what.to_path_buf(),
            owner_uid,
            euid,
        });
    }
    let mode = meta.mode() & 0o7777;
    if mode & GROUP_OTHER_WRITE != 0 {
        return Err(PluginError::Writable {
            path: plugin.to_path_buf(),
            offending: what.to_path_buf(),
            mode,
        });
    }
    Ok(())
}

/// Lowercase hex of `bytes`.
pub(crate) fn hex(bytes: &[u8]) -> String {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        s.push(DIGITS[(b >> 4) as usize] as char);
        s.push(DIGITS[(b & 0xf) as usize] as char);
    }
    s
}

/// The directories, comma-separated, for messages.
fn list_dirs(dirs: &[PathBuf]) -> String {
    if dirs.is_empty() {
        return "none".to_string();
    }
    dirs.iter()
        .map(|d| d.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_is_lowercase_and_padded() {
        assert_eq!(hex(&[0x00, 0x0f, 0xa0, 0xff]), "000fa0ff");
    }

    #[test]
    fn an_empty_allowlist_reads_none() {
        assert_eq!(list_dirs(&[]), "none");
        assert_eq!(
            list_dirs(&[PathBuf::from("/a"), PathBuf::from("/b")]),
            "/a, /b"
        );
    }
}
