//! Every law's native code is loaded from a private, immutable copy: the bytes are copied
//! once into a sealed memory file (`memfd_create` + `F_SEAL_WRITE | F_SEAL_SHRINK |
//! F_SEAL_GROW | F_SEAL_SEAL`), hashed as they are copied, checked as a whole ELF shared
//! object against their size ([`super::elf`]), and only then handed to the dynamic
//! loader, through `/proc/self/fd`.
//!
//! Why: `dlopen` of the file itself maps the file. Truncating or rewriting it afterwards
//! — an operator copying a new build over the running one, a half-finished `cp` — changes
//! the pages the controller runs, and a page past the new end raises SIGBUS: the whole
//! controller dies. A sealed copy cannot change: what was checked and hashed is what runs,
//! whatever happens to the file on disk. The same copy serves a plugin library and the
//! binary inside an FMU (which never touches the disk at all: it is unzipped straight into
//! the copy).
//!
//! Loaded objects are shared as the loader shares a file: a second load of the same bytes
//! (the same SHA-256) from the same path while the first is still loaded reuses it, so
//! swapping between two laws again and again keeps two objects mapped, not one per swap,
//! and every instance of one law file shares its statics (its allocation counter). The
//! same bytes from another path are another object, as another file was before.

use super::elf::{check_shared_object, ElfProblem};
use super::security::hex;
use super::PluginError;
use libloading::os::unix::{Library, RTLD_LOCAL, RTLD_NOW};
use nix::fcntl::{fcntl, FcntlArg, SealFlag};
use nix::sys::memfd::{memfd_create, MFdFlags};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Weak};

/// Largest library accepted, bytes (a law with its debug information is a few MB).
pub const MAX_LIBRARY_BYTES: u64 = 256 * 1024 * 1024;

/// Loads so far in this process; makes every loader path unique (see [`loader_path`]).
static LOADS: AtomicU64 = AtomicU64::new(0);

/// The objects loaded from private copies and still in use, by origin and SHA-256.
type LoadedTable = HashMap<(PathBuf, String), Weak<LoadedObject>>;
static LOADED: Mutex<Option<LoadedTable>> = Mutex::new(None);

/// A sealed, checked copy of a shared library, ready to be loaded.
#[derive(Debug)]
pub struct PrivateCopy {
    memfd: File,
    size: u64,
    sha256_hex: String,
    origin: PathBuf,
}

/// A shared library loaded from a [`PrivateCopy`]; unloaded when the last holder drops it.
pub struct LoadedObject {
    library: Library,
    sha256_hex: String,
    size: u64,
}

impl std::fmt::Debug for LoadedObject {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoadedObject")
            .field("sha256_hex", &self.sha256_hex)
            .field("size", &self.size)
            .finish_non_exhaustive()
    }
}

impl LoadedObject {
    /// The loaded library (resolve symbols with it).
    pub fn library(&self) -> &Library {
        &self.library
    }

    /// SHA-256 of the bytes loaded, lowercase hex.
    pub fn sha256_hex(&self) -> &str {
        &self.sha256_hex
    }

    /// Size of the bytes loaded.
    pub fn size(&self) -> u64 {
        self.size
    }
}

impl PrivateCopy {
    /// Copies everything readable from `source` (at most [`MAX_LIBRARY_BYTES`]), named
    /// `origin` in messages.
    pub fn of_file(mut source: &File, origin: &Path) -> Result<Self, PluginError> {
        let read_error = |source: std::io::Error| PluginError::Read {
            path: origin.to_path_buf(),
            source,
        };
        let (mut memfd, mut hasher) = new_memfd(origin)?;
        let mut chunk = vec![0u8; 64 * 1024];
        let mut size = 0u64;
        loop {
            let n = match source.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(read_error(e)),
            };
            size += n as u64;
            if size > MAX_LIBRARY_BYTES {
                return Err(PluginError::TooLarge {
                    path: origin.to_path_buf(),
                    max_bytes: MAX_LIBRARY_BYTES,
                });
            }
            hasher.update(&chunk[..n]);
            memfd
                .write_all(&chunk[..n])
                .map_err(|e| copy_error(origin, e))?;
        }
        Self::finish(memfd, hasher, size, origin)
    }

    /// Copies `bytes` (an FMU's binary, read from its archive), named `origin`.
    pub fn of_bytes(bytes: &[u8], origin: &Path) -> Result<Self, PluginError> {
        if bytes.len() as u64 > MAX_LIBRARY_BYTES {
            return Err(PluginError::TooLarge {
                path: origin.to_path_buf(),
                max_bytes: MAX_LIBRARY_BYTES,
            });
        }
        let (mut memfd, mut hasher) = new_memfd(origin)?;
        hasher.update(bytes);
        memfd.write_all(bytes).map_err(|e| copy_error(origin, e))?;
        Self::finish(memfd, hasher, bytes.len() as u64, origin)
    }

    /// Seals the copy, then checks it: what is checked is what will be mapped.
    fn finish(memfd: File, hasher: Sha256, size: u64, origin: &Path) -> Result<Self, PluginError> {
        let seals = SealFlag::F_SEAL_WRITE
            | SealFlag::F_SEAL_SHRINK
            | SealFlag::F_SEAL_GROW
            | SealFlag::F_SEAL_SEAL;
        fcntl(&memfd, FcntlArg::F_ADD_SEALS(seals))
            .map_err(|e| copy_error(origin, std::io::Error::from(e)))?;
        check_shared_object(&memfd, size).map_err(|problem: ElfProblem| {
            PluginError::NotLoadable {
                path: origin.to_path_buf(),
                reason: problem.to_string(),
            }
        })?;
        Ok(Self {
            memfd,
            size,
            sha256_hex: hex(&hasher.finalize()),
            origin: origin.to_path_buf(),
        })
    }

    /// SHA-256 of the copied bytes, lowercase hex.
    pub fn sha256_hex(&self) -> &str {
        &self.sha256_hex
    }

    /// Size of the copy, bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Loads the copy (`RTLD_NOW | RTLD_LOCAL`), or hands back the object already loaded
    /// from the same bytes of the same origin.
    ///
    /// Loading runs the library's initialisers: the caller has decided to trust it (the
    /// plugin policy, or the FMU checks).
    pub fn load(self) -> Result<Arc<LoadedObject>, PluginError> {
        let mut loaded = LOADED
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        let table = loaded.get_or_insert_with(HashMap::new);
        table.retain(|_, weak| weak.strong_count() > 0);
        let key = (self.origin.clone(), self.sha256_hex.clone());
        if let Some(object) = table.get(&key).and_then(Weak::upgrade) {
            return Ok(object);
        }
        let path = loader_path(
            self.memfd.as_raw_fd(),
            LOADS.fetch_add(1, Ordering::Relaxed),
        );
        // SAFETY: loading runs the library's initialisers; the caller made that trust
        // decision (see the doc). The path names our sealed copy, which nothing can change.
        #[allow(unsafe_code)]
        let library =
            unsafe { Library::open(Some(&path), RTLD_NOW | RTLD_LOCAL) }.map_err(|e| {
                PluginError::Load {
                    path: self.origin.clone(),
                    message: e.to_string(),
                }
            })?;
        let object = Arc::new(LoadedObject {
            library,
            sha256_hex: self.sha256_hex.clone(),
            size: self.size,
        });
        table.insert(key, Arc::downgrade(&object));
        // The loader has mapped the copy; the descriptor closes with `self`.
        Ok(object)
    }
}

fn copy_error(origin: &Path, source: std::io::Error) -> PluginError {
    PluginError::Copy {
        path: origin.to_path_buf(),
        source,
    }
}

/// A new sealable memory file and a hasher for what goes into it.
fn new_memfd(origin: &Path) -> Result<(File, Sha256), PluginError> {
    let fd = memfd_create(
        c"skyloop-law",
        MFdFlags::MFD_CLOEXEC | MFdFlags::MFD_ALLOW_SEALING,
    )
    .map_err(|e| copy_error(origin, std::io::Error::from(e)))?;
    Ok((File::from(fd), Sha256::new()))
}

/// The path the loader opens: the descriptor `fd` under `/proc/self/fd`, spelled uniquely
/// for the `load`-th load of this process.
///
/// glibc's `dlopen` first compares the requested name with the names of every object
/// already loaded and returns a match without opening anything. `/proc/self/fd/N` is
/// reused as soon as descriptor `N` is (the next copy made gets it), so a plain
/// `/proc/self/fd/N` would hand back the previously loaded library instead of the one just
/// copied and checked. Path components that the kernel ignores (`./`, and `.//`, whose
/// empty component is also ignored) spell the bits of `load` (least significant first,
/// `./` for 0 and `.//` for 1), which keeps every name distinct and still resolves to
/// descriptor `N`.
pub(crate) fn loader_path(fd: i32, load: u64) -> String {
    let mut path = String::from("/proc/self/fd/");
    let mut bits = load;
    while bits != 0 {
        path.push_str(if bits & 1 == 1 { ".//" } else { "./" });
        bits >>= 1;
    }
    path.push_str(&fd.to_string());
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loader_paths_are_unique_and_resolve_to_the_descriptor() {
        let paths: Vec<String> = (0..64).map(|load| loader_path(7, load)).collect();
        let mut unique = paths.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), paths.len());
        assert_eq!(paths[0], "/proc/self/fd/7");
        assert_eq!(paths[1], "/proc/self/fd/.//7");
        assert_eq!(paths[2], "/proc/self/fd/././/7");
        // Every spelling names the same open file.
        let file = File::open("/proc/self/exe").unwrap();
        let fd = file.as_raw_fd();
        let expected = std::fs::read_link(format!("/proc/self/fd/{fd}")).unwrap();
        for load in [0, 1, 2, 5, u64::MAX] {
            let p = loader_path(fd, load);
            assert_eq!(std::fs::read_link(&p).unwrap(), expected, "{p}");
        }
    }

    #[test]
    fn a_copy_is_sealed_against_every_change() {
        let exe = File::open(std::env::current_exe().unwrap()).unwrap();
        let copy = PrivateCopy::of_file(&exe, Path::new("self")).unwrap();
        assert_eq!(copy.size(), exe.metadata().unwrap().len());
        let mut writer = &copy.memfd;
        assert!(writer.write_all(b"x").is_err(), "written after sealing");
        assert!(copy.memfd.set_len(10).is_err(), "shrunk after sealing");
        assert!(
            copy.memfd.set_len(copy.size() + 10).is_err(),
            "grown after sealing"
        );
    }

    #[test]
    fn a_truncated_image_is_refused_before_loading() {
        let image = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        let e = PrivateCopy::of_bytes(&image[..20_000], Path::new("cut.so")).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("cut.so") && text.contains("truncated"),
            "{text}"
        );
    }
}
