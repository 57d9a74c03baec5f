//! The directory iceoryx2 keeps its node and service files in (its "root path",
//! `/tmp/iceoryx2/` unless [`IPC_ROOT_ENV`] names another), and the rule it must satisfy
//! before any process of ours uses it.
//!
//! The rule is sshd's StrictModes, applied to a directory whose contents decide what our
//! processes open and map: the root itself is owned by us and writable by nobody else (a
//! root writable by another user lets that user plant files under the loop's names); every
//! directory above it is owned by us or by root and is writable by others only with the
//! sticky bit (as /tmp is: others may add entries but cannot rename or remove ours). The
//! iceoryx2 subdirectories `nodes/` and `services/`, once they exist, follow the root's
//! rule. The default root is created (mode 0750, as iceoryx2 itself would) when missing;
//! a root named by [`IPC_ROOT_ENV`] must exist.

use super::{kind_of, our_uid, GuardError, PathProblem};
use std::ffi::OsStr;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Environment variable naming the directory that replaces iceoryx2's root path
/// (`/tmp/iceoryx2/`): an absolute path to an existing directory, e.g. `/run/skyloop`.
/// iceoryx2 then keeps its node files in `$SKYLOOP_IPC_ROOT/nodes/`, the static service
/// configurations in `$SKYLOOP_IPC_ROOT/services/` and the event services' sockets
/// (`*.event`) in `$SKYLOOP_IPC_ROOT` itself; shared memory stays in /dev/shm. Unset or
/// empty: iceoryx2's default. All processes of one loop must agree on it.
pub const IPC_ROOT_ENV: &str = "SKYLOOP_IPC_ROOT";

/// iceoryx2's default root path.
pub const DEFAULT_IPC_ROOT: &str = "/tmp/iceoryx2";

/// Where shared memory lives.
pub const SHM_DIR: &str = "/dev/shm";

/// The subdirectories iceoryx2 makes in the root.
const IOX_SUBDIRS: [&str; 2] = ["nodes", "services"];

/// An iceoryx2 root directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcRoot {
    path: PathBuf,
    /// True when [`IPC_ROOT_ENV`] (or a caller) named it; false for iceoryx2's default.
    explicit: bool,
}

impl IpcRoot {
    /// The root [`IPC_ROOT_ENV`] asks for, or the default.
    pub fn from_env() -> Result<Self, GuardError> {
        Self::from_value(std::env::var_os(IPC_ROOT_ENV).as_deref())
    }

    /// The root a value of [`IPC_ROOT_ENV`] asks for: `None` or empty is the default;
    /// anything else must be an absolute, UTF-8 path to an existing directory.
    pub fn from_value(value: Option<&OsStr>) -> Result<Self, GuardError> {
        match value {
            None => Ok(Self::default_root()),
            Some(v) if v.is_empty() => Ok(Self::default_root()),
            Some(v) => {
                let path = PathBuf::from(v);
                let invalid = |reason: String| GuardError::InvalidRootVariable {
                    variable: IPC_ROOT_ENV,
                    value: path.display().to_string(),
                    reason,
                };
                if !path.is_absolute() {
                    return Err(invalid("must be an absolute path".into()));
                }
                match std::fs::metadata(&path) {
                    Ok(m) if m.is_dir() => {}
                    Ok(_) => return Err(invalid("is not a directory".into())),
                    Err(e) => return Err(invalid(format!("must be an existing directory ({e})"))),
                }
                if path.to_str().is_none() {
                    return Err(invalid("is not UTF-8".into()));
                }
                Ok(Self {
                    path,
                    explicit: true,
                })
            }
        }
    }

    /// An explicit root, whatever the environment says (`None`: the default).
    pub fn at(path: Option<&Path>) -> Result<Self, GuardError> {
        Self::from_value(path.map(Path::as_os_str))
    }

    /// iceoryx2's default root.
    pub fn default_root() -> Self {
        Self {
            path: PathBuf::from(DEFAULT_IPC_ROOT),
            explicit: false,
        }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The root as iceoryx2 wants it written: UTF-8 with a trailing separator.
    pub fn iceoryx_text(&self) -> Result<String, GuardError> {
        let text = self.path.to_str().ok_or_else(|| GuardError::UnsafeRoot {
            path: self.path.clone(),
            problem: PathProblem::Unusable("the path is not UTF-8".into()),
        })?;
        Ok(format!("{}/", text.trim_end_matches('/')))
    }

    /// True when the root was named explicitly rather than being iceoryx2's default.
    pub fn is_explicit(&self) -> bool {
        self.explicit
    }

    /// Makes the root usable: creates the default root when it is missing (mode 0750),
    /// then applies the StrictModes rule (module documentation) to it, the directories
    /// above it, its iceoryx2 subdirectories and /dev/shm.
    pub fn prepare(&self) -> Result<(), GuardError> {
        if !self.explicit {
            match std::fs::DirBuilder::new().mode(0o750).create(&self.path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(io_error) => {
                    return Err(GuardError::Io {
                        path: self.path.clone(),
                        io_error,
                    })
                }
            }
        }
        self.check_strict_modes()?;
        check_ancestors(Path::new(SHM_DIR))?;
        check_private_dir(Path::new(SHM_DIR), false)
    }

    /// The StrictModes rule alone (nothing is created).
    pub fn check_strict_modes(&self) -> Result<(), GuardError> {
        check_ancestors(&self.path)?;
        check_private_dir(&self.path, true)?;
        for sub in IOX_SUBDIRS {
            let path = self.path.join(sub);
            match std::fs::symlink_metadata(&path) {
                Ok(_) => check_private_dir(&path, true)?,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(io_error) => return Err(GuardError::Io { path, io_error }),
            }
        }
        Ok(())
    }
}

fn unsafe_root(path: &Path, problem: PathProblem) -> GuardError {
    GuardError::UnsafeRoot {
        path: path.to_path_buf(),
        problem,
    }
}

/// A missing `path` is [`PathProblem::Missing`]; any other error an I/O error.
fn missing_or_io(path: &Path, io_error: std::io::Error) -> GuardError {
    match io_error.kind() {
        std::io::ErrorKind::NotFound => unsafe_root(path, PathProblem::Missing),
        _ => GuardError::Io {
            path: path.to_path_buf(),
            io_error,
        },
    }
}

/// `dir` is a directory (not a symlink); with `private`, it is owned by us and writable
/// by nobody else; without, it is owned by us or root and writable by others only with
/// the sticky bit.
fn check_private_dir(dir: &Path, private: bool) -> Result<(), GuardError> {
    let meta = std::fs::symlink_metadata(dir).map_err(|e| missing_or_io(dir, e))?;
    if !meta.file_type().is_dir() {
        return Err(unsafe_root(
            dir,
            PathProblem::WrongKind {
                found: kind_of(&meta.file_type()),
                expected: "a directory",
            },
        ));
    }
    if private {
        check_owner(dir, &meta, false)?;
        let mode = meta.permissions().mode();
        if mode & 0o022 != 0 {
            return Err(unsafe_root(dir, PathProblem::WritableByOthers { mode }));
        }
        Ok(())
    } else {
        check_shared_dir(dir, &meta)
    }
}

/// `dir` is ours (or, with `root_too`, root's).
fn check_owner(dir: &Path, meta: &std::fs::Metadata, root_too: bool) -> Result<(), GuardError> {
    let us = our_uid();
    if meta.uid() == us || (root_too && meta.uid() == 0) {
        return Ok(());
    }
    Err(unsafe_root(
        dir,
        PathProblem::ForeignOwner {
            owner_uid: meta.uid(),
            our_uid: us,
        },
    ))
}

/// A directory others may share: owned by us or root, writable by others only if sticky.
fn check_shared_dir(dir: &Path, meta: &std::fs::Metadata) -> Result<(), GuardError> {
    check_owner(dir, meta, true)?;
    let mode = meta.permissions().mode();
    let sticky = mode & 0o1000 != 0;
    if mode & 0o022 != 0 && !sticky {
        return Err(unsafe_root(dir, PathProblem::WritableByOthers { mode }));
    }
    Ok(())
}

/// Every directory above `path` (resolved), up to `/`, satisfies [`check_shared_dir`].
fn check_ancestors(path: &Path) -> Result<(), GuardError> {
    let resolved = std::fs::canonicalize(path).map_err(|e| missing_or_io(path, e))?;
    let mut dir = resolved.parent();
    while let Some(d) = dir {
        let meta = std::fs::metadata(d).map_err(|io_error| GuardError::Io {
            path: d.to_path_buf(),
            io_error,
        })?;
        check_shared_dir(d, &meta)?;
        dir = d.parent();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("skyloop-root-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
        dir
    }

    #[test]
    fn a_private_directory_passes_and_group_or_world_write_fails() {
        let dir = scratch("modes");
        let root = IpcRoot::at(Some(&dir)).unwrap();
        root.check_strict_modes().unwrap();
        for mode in [0o720, 0o702, 0o1777] {
            std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(mode)).unwrap();
            let e = root.check_strict_modes().unwrap_err().to_string();
            assert!(e.contains("writable by other users"), "{mode:o}: {e}");
            assert!(e.contains(&dir.display().to_string()), "{e}");
        }
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
        // An iceoryx2 subdirectory follows the root's rule.
        let nodes = dir.join("nodes");
        std::fs::create_dir(&nodes).unwrap();
        std::fs::set_permissions(&nodes, std::fs::Permissions::from_mode(0o777)).unwrap();
        let e = root.check_strict_modes().unwrap_err().to_string();
        assert!(e.contains("nodes") && e.contains("writable"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_symlink_or_file_as_subdirectory_is_refused() {
        let dir = scratch("kinds");
        std::os::unix::fs::symlink("/tmp", dir.join("services")).unwrap();
        let e = IpcRoot::at(Some(&dir))
            .unwrap()
            .check_strict_modes()
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a symlink, not a directory"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_foreign_owned_root_is_refused_with_what_to_do() {
        if our_uid() != 0 {
            eprintln!("skipped: needs root to give a directory to another user");
            return;
        }
        let dir = scratch("foreign");
        nix::unistd::chown(&dir, Some(nix::unistd::Uid::from_raw(65534)), None).unwrap();
        let e = IpcRoot::at(Some(&dir))
            .unwrap()
            .check_strict_modes()
            .unwrap_err()
            .to_string();
        assert!(e.contains("uid 65534"), "{e}");
        assert!(e.contains("not by you"), "{e}");
        assert!(e.contains("SKYLOOP_IPC_ROOT"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_writable_ancestor_without_sticky_bit_is_refused() {
        let dir = scratch("ancestor");
        let inner = dir.join("root");
        std::fs::create_dir(&inner).unwrap();
        std::fs::set_permissions(&inner, std::fs::Permissions::from_mode(0o700)).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
        let root = IpcRoot::at(Some(&inner)).unwrap();
        let e = root.check_strict_modes().unwrap_err().to_string();
        assert!(
            e.contains(&dir.display().to_string()) && e.contains("0777"),
            "{e}"
        );
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o1777)).unwrap();
        root.check_strict_modes().unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_values_of_the_variable_are_refused() {
        for (value, reason) in [
            ("relative/dir", "absolute"),
            ("/nonexistent/skyloop-root", "existing directory"),
            ("/etc/hostname", "not a directory"),
        ] {
            let e = IpcRoot::from_value(Some(OsStr::new(value)))
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("SKYLOOP_IPC_ROOT=`") && e.contains(reason),
                "{e}"
            );
        }
        assert_eq!(IpcRoot::from_value(None).unwrap(), IpcRoot::default_root());
        assert_eq!(
            IpcRoot::from_value(Some(OsStr::new(""))).unwrap(),
            IpcRoot::default_root()
        );
    }
}
