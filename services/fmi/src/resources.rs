//! The FMU's `resources/**`, unpacked into a private directory (mode 0700, under
//! `$XDG_RUNTIME_DIR` if it is set, else the temporary directory) that is removed when
//! the last holder drops it: the library, and through it every instance. Only resources
//! are ever written to disk — never the binary, which is loaded from memory — and only
//! after every entry name passed the archive's checks, so nothing lands outside the
//! directory; each file is created new (`O_EXCL`, mode 0600), so no entry can overwrite
//! another or follow a link.

use crate::archive::Archive;
use crate::uri::file_uri;
use crate::FmuError;
use std::fs::{DirBuilder, OpenOptions, Permissions};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// The prefix every resource entry has in the archive.
const PREFIX: &str = "resources/";

/// A private directory holding an FMU's unpacked resources.
#[derive(Debug)]
pub struct ResourcesDir {
    // Removed (recursively) when dropped.
    root: tempfile::TempDir,
    resources: PathBuf,
}

impl ResourcesDir {
    /// Unpacks every `resources/**` entry of `archive` into a new private directory.
    pub(crate) fn unpack(archive: &mut Archive) -> Result<Self, FmuError> {
        let fmu = archive.fmu().to_path_buf();
        let fail = |dir: &Path, source| FmuError::Resources {
            fmu: fmu.clone(),
            dir: dir.to_path_buf(),
            source,
        };
        let base = private_base();
        let root = tempfile::Builder::new()
            .prefix("skyloop-fmu-")
            .permissions(Permissions::from_mode(0o700))
            .tempdir_in(&base)
            .map_err(|e| fail(&base, e))?;
        let resources = root.path().join("resources");
        let mut dirs = DirBuilder::new();
        dirs.recursive(true).mode(0o700);
        dirs.create(&resources).map_err(|e| fail(&resources, e))?;
        for (index, name, is_dir) in archive.entries_under(PREFIX) {
            let relative = &name[PREFIX.len()..];
            let target = resources.join(relative);
            if is_dir {
                dirs.create(&target).map_err(|e| fail(&target, e))?;
                continue;
            }
            if let Some(parent) = target.parent() {
                dirs.create(parent).map_err(|e| fail(parent, e))?;
            }
            let mut file = OpenOptions::new()
                .write(true)
                .create_new(true)
                .mode(0o600)
                .open(&target)
                .map_err(|e| fail(&target, e))?;
            archive.stream_entry(index, u64::MAX, &mut file)?;
        }
        Ok(Self { root, resources })
    }

    /// The unpacked `resources` directory.
    pub fn path(&self) -> &Path {
        &self.resources
    }

    /// The private directory that holds it (removed on drop).
    pub fn root(&self) -> &Path {
        self.root.path()
    }

    /// FMI 2.0's `fmuResourceLocation`: the directory's `file://` URI, percent-encoded,
    /// with a trailing slash.
    pub fn uri(&self) -> String {
        file_uri(&self.resources)
    }

    /// FMI 3.0's `resourcePath`: the absolute path with a trailing `/`, as bytes.
    pub fn path_with_slash(&self) -> Vec<u8> {
        let mut p = self.resources.as_os_str().as_bytes().to_vec();
        if p.last() != Some(&b'/') {
            p.push(b'/');
        }
        p
    }
}

/// `$XDG_RUNTIME_DIR` (a per-user tmpfs, mode 0700) when it is set to a directory, else
/// the temporary directory.
fn private_base() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR") {
        Some(dir) if Path::new(&dir).is_dir() => PathBuf::from(dir),
        _ => std::env::temp_dir(),
    }
}
