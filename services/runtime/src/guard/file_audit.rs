//! The files that carry an instance's names, and whether the instance can trust them.
//!
//! iceoryx2 finds a service by file name alone: `/dev/shm/<prefix>…` for shared memory and
//! management segments, `<root>/services/<prefix><hash>.service` for a service's static
//! configuration, `<root>/nodes/…` for nodes, `<root>/<prefix>….event` for the event
//! sockets. Whoever creates such a file first decides what our processes open. Before a
//! process creates its node, [`audit`] walks every one of them and refuses any that is
//! another user's, writable by the world, or not of the kind iceoryx2 makes (a regular
//! file; a socket for an event; a directory for a node) — a FIFO under our names makes
//! `open` block for ever, a symlink points somewhere else. The error names the path.
//!
//! One file is writable by the world by iceoryx2's own choice: the per-prefix global
//! management segment (`*.global_mgmt`, mode 0666). It is accepted when it is ours, and
//! [`tighten_global_management`] takes the world's write bit off it once our node exists.

use super::{kind_of, our_uid, GuardError, PathProblem};
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// The suffix of iceoryx2's global management segment (mode 0666 by iceoryx2's choice).
const GLOBAL_MANAGEMENT_SUFFIX: &str = ".global_mgmt";

/// What kind of file iceoryx2 keeps at a place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Expect {
    RegularFile,
    /// A regular file or an event socket (the root's top level).
    FileOrSocket,
    Directory,
}

impl Expect {
    fn admits(self, file_type: &std::fs::FileType) -> bool {
        match self {
            Expect::RegularFile => file_type.is_file(),
            Expect::FileOrSocket => file_type.is_file() || file_type.is_socket(),
            Expect::Directory => file_type.is_dir(),
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Expect::RegularFile => "a regular file",
            Expect::FileOrSocket => "a regular file or a socket",
            Expect::Directory => "a directory",
        }
    }
}

/// One file under the instance's names, with what is expected of it.
struct Entry {
    path: PathBuf,
    expect: Expect,
}

/// The names of the entries of `dir` that start with `prefix`.
fn names_with_prefix(dir: &Path, prefix: &str) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|list| {
            list.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// The names of the files in /dev/shm that carry `prefix`.
pub fn shm_names(prefix: &str) -> Vec<String> {
    names_with_prefix(Path::new(super::ipc_root::SHM_DIR), prefix)
}

/// Every file and directory that carries `prefix` (iceoryx2's file prefix of the instance)
/// in /dev/shm (`shm`) and under `root`: the root's top level, `services/`, `nodes/`, and
/// the node directories that a `<prefix><id>.node_monitor*` file names.
fn entries(root: &Path, shm: &Path, prefix: &str) -> Vec<Entry> {
    let mut out = Vec::new();
    let prefixed = |dir: &Path, expect: Expect, out: &mut Vec<Entry>| -> Vec<String> {
        let names = names_with_prefix(dir, prefix);
        out.extend(names.iter().map(|n| Entry {
            path: dir.join(n),
            expect,
        }));
        names
    };
    prefixed(shm, Expect::RegularFile, &mut out);
    prefixed(root, Expect::FileOrSocket, &mut out);
    prefixed(&root.join("services"), Expect::RegularFile, &mut out);
    let nodes = root.join("nodes");
    let monitors = prefixed(&nodes, Expect::RegularFile, &mut out);
    let mut node_dirs: Vec<String> = monitors
        .iter()
        .filter_map(|n| n[prefix.len()..].split('.').next().map(str::to_string))
        .collect();
    node_dirs.sort();
    node_dirs.dedup();
    for id in node_dirs {
        let dir = nodes.join(&id);
        if std::fs::symlink_metadata(&dir).is_ok() {
            out.push(Entry {
                path: dir.clone(),
                expect: Expect::Directory,
            });
            prefixed(&dir, Expect::RegularFile, &mut out);
        }
    }
    out
}

/// Checks every file under the names of `instance` (iceoryx2 prefix `prefix`) in /dev/shm
/// and under `root` (see the module documentation). A file that vanishes while it is
/// looked at (a sibling service removing its own) is skipped.
pub fn audit(instance: &str, root: &Path, prefix: &str) -> Result<(), GuardError> {
    audit_in(instance, root, Path::new(super::ipc_root::SHM_DIR), prefix)
}

/// [`audit`] with an explicit shared-memory directory (tests).
pub fn audit_in(instance: &str, root: &Path, shm: &Path, prefix: &str) -> Result<(), GuardError> {
    let us = our_uid();
    for entry in entries(root, shm, prefix) {
        let meta = match std::fs::symlink_metadata(&entry.path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(io_error) => {
                return Err(GuardError::Io {
                    path: entry.path,
                    io_error,
                })
            }
        };
        let untrusted = |problem| GuardError::UntrustedFile {
            instance: instance.to_string(),
            path: entry.path.clone(),
            problem,
        };
        let file_type = meta.file_type();
        if !entry.expect.admits(&file_type) {
            return Err(untrusted(PathProblem::WrongKind {
                found: kind_of(&file_type),
                expected: entry.expect.describe(),
            }));
        }
        if meta.uid() != us {
            return Err(untrusted(PathProblem::ForeignOwner {
                owner_uid: meta.uid(),
                our_uid: us,
            }));
        }
        let mode = meta.permissions().mode();
        let global = entry
            .path
            .to_string_lossy()
            .ends_with(GLOBAL_MANAGEMENT_SUFFIX);
        if mode & 0o002 != 0 && !global {
            return Err(untrusted(PathProblem::WritableByOthers { mode }));
        }
    }
    Ok(())
}

/// The paths of every file under the instance's names (for messages and clean-up).
pub fn instance_paths(root: &Path, prefix: &str) -> Vec<PathBuf> {
    entries(root, Path::new(super::ipc_root::SHM_DIR), prefix)
        .into_iter()
        .map(|e| e.path)
        .collect()
}

/// Takes the world's write bit off the instance's global management segment (iceoryx2
/// creates it 0666), when it is ours. Best effort: returns what it changed.
pub fn tighten_global_management(prefix: &str) -> Vec<PathBuf> {
    let mut changed = Vec::new();
    for name in shm_names(prefix) {
        if !name.ends_with(GLOBAL_MANAGEMENT_SUFFIX) {
            continue;
        }
        let path = Path::new(super::ipc_root::SHM_DIR).join(name);
        if let Ok(meta) = std::fs::symlink_metadata(&path) {
            let mode = meta.permissions().mode() & 0o7777;
            if meta.file_type().is_file() && meta.uid() == our_uid() && mode & 0o002 != 0 {
                let tightened = std::fs::Permissions::from_mode(mode & !0o022);
                if std::fs::set_permissions(&path, tightened).is_ok() {
                    changed.push(path);
                }
            }
        }
    }
    changed
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Scratch {
        root: PathBuf,
        shm: PathBuf,
        base: PathBuf,
    }

    impl Scratch {
        fn new(test: &str) -> Self {
            let base =
                std::env::temp_dir().join(format!("skyloop-audit-{}-{test}", std::process::id()));
            let _ = std::fs::remove_dir_all(&base);
            let root = base.join("root");
            let shm = base.join("shm");
            for d in [&root, &shm, &root.join("services"), &root.join("nodes")] {
                std::fs::create_dir_all(d).unwrap();
            }
            Self { root, shm, base }
        }

        fn audit(&self) -> Result<(), GuardError> {
            audit_in("i", &self.root, &self.shm, "skyloop_i_")
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.base);
        }
    }

    #[test]
    fn our_own_files_of_the_right_kind_pass() {
        let s = Scratch::new("ok");
        std::fs::write(s.shm.join("skyloop_i_abc.data"), b"x").unwrap();
        let global = s.shm.join("skyloop_i_x_node.0_10_0.global_mgmt");
        std::fs::write(&global, b"x").unwrap();
        std::fs::set_permissions(&global, std::fs::Permissions::from_mode(0o666)).unwrap();
        std::fs::write(s.root.join("services/skyloop_i_h.service"), b"x").unwrap();
        std::fs::write(s.root.join("nodes/skyloop_i_42.node_monitor"), b"").unwrap();
        std::fs::create_dir(s.root.join("nodes/42")).unwrap();
        std::fs::write(s.root.join("nodes/42/skyloop_i_node.details"), b"x").unwrap();
        let _socket =
            std::os::unix::net::UnixDatagram::bind(s.root.join("skyloop_i_7.event")).unwrap();
        // Another instance's files are none of our business.
        nix::unistd::mkfifo(
            &s.shm.join("skyloop_other_fifo"),
            nix::sys::stat::Mode::S_IRWXU,
        )
        .unwrap();
        s.audit().unwrap();
    }

    #[test]
    fn a_fifo_under_our_names_is_refused_with_its_path() {
        let s = Scratch::new("fifo");
        let fifo = s.root.join("services/skyloop_i_h.service");
        nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
        let e = s.audit().unwrap_err().to_string();
        assert!(e.starts_with(&fifo.display().to_string()), "{e}");
        assert!(e.contains("is a FIFO, not a regular file"), "{e}");
        assert!(e.contains("instance `i`"), "{e}");
    }

    #[test]
    fn a_symlink_or_a_world_writable_file_is_refused() {
        let s = Scratch::new("link");
        std::os::unix::fs::symlink("/etc/passwd", s.shm.join("skyloop_i_a.data")).unwrap();
        let e = s.audit().unwrap_err().to_string();
        assert!(e.contains("is a symlink"), "{e}");
        std::fs::remove_file(s.shm.join("skyloop_i_a.data")).unwrap();
        let open = s.shm.join("skyloop_i_b.dynamic");
        std::fs::write(&open, b"x").unwrap();
        std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o666)).unwrap();
        let e = s.audit().unwrap_err().to_string();
        assert!(e.contains("writable by other users (mode 0666)"), "{e}");
    }

    #[test]
    fn a_node_directory_is_checked_too() {
        let s = Scratch::new("node");
        std::fs::write(s.root.join("nodes/skyloop_i_42.node_monitor"), b"").unwrap();
        std::fs::write(s.root.join("nodes/42"), b"not a directory").unwrap();
        let e = s.audit().unwrap_err().to_string();
        assert!(
            e.contains("nodes/42") && e.contains("not a directory"),
            "{e}"
        );
    }

    #[test]
    fn another_users_file_is_refused() {
        if our_uid() != 0 {
            eprintln!("skipped: needs root to create a file of another user");
            return;
        }
        let s = Scratch::new("foreign");
        let f = s.shm.join("skyloop_i_x.data");
        std::fs::write(&f, b"x").unwrap();
        nix::unistd::chown(&f, Some(nix::unistd::Uid::from_raw(65534)), None).unwrap();
        let e = s.audit().unwrap_err().to_string();
        assert!(e.contains("uid 65534") && e.contains("not by you"), "{e}");
    }
}
