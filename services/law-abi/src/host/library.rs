//! A loaded plugin ([`PluginLibrary`]) and an instance of its law ([`PluginLaw`]): the
//! `dlopen` of a verified file, the resolution of the ABI's symbols, and the calls through
//! them. This is the host's whole unsafe surface.
// Loading a shared library runs its code, and calling through resolved symbols trusts
// their declared types; both are inherently unsafe. Each block says what makes it sound.
#![allow(unsafe_code)]

use super::activity::Activity;
use super::probe::{StepProbe, StepUsage};
use super::security::{resolve_spec, verify};
use super::{FaultMessage, PluginError, PluginPolicy, StepFault};
use crate::abi::{
    AbiStr, AbiVersionFn, AllocationsFn, CreateFn, DestroyFn, LawInput, LawOutput, MessageBuffer,
    NameFn, StepFn, ABI_VERSION, MAX_METADATA_LEN, STEP_ERROR, STEP_OK, STEP_PANIC,
    SYMBOL_ABI_VERSION, SYMBOL_ALLOCATIONS, SYMBOL_CREATE, SYMBOL_DESTROY, SYMBOL_NAME,
    SYMBOL_STEP, SYMBOL_VERSION,
};
use libloading::os::unix::{Library, RTLD_LOCAL, RTLD_NOW};
use std::ffi::c_void;
use std::fmt::{self, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Loads so far in this process; makes every loader path unique (see [`loader_path`]).
static LOADS: AtomicU64 = AtomicU64::new(0);

/// One loaded plugin library, shared by its instances.
pub struct PluginLibrary {
    name: String,
    version: String,
    path: PathBuf,
    sha256_hex: String,
    create: CreateFn,
    step: StepFn,
    destroy: DestroyFn,
    allocations: AllocationsFn,
    /// Announced calls into this library, shared by every handle of the same loaded file.
    activity: Arc<Activity>,
    // Declared last: the function pointers above point into it, and every `PluginLaw`
    // holds an `Arc<PluginLibrary>`, so it is closed only after the last instance.
    _library: Library,
}

impl PluginLibrary {
    /// The file name of the plugin called `name`:
    /// `skyhook-nonlinear` → `libskyloop_law_skyhook_nonlinear.so`.
    pub fn file_for_name(name: &str) -> String {
        format!("libskyloop_law_{}.so", name.replace('-', "_"))
    }

    /// Verifies and loads a plugin. `spec` without `/` is a plugin name, looked up as
    /// [`Self::file_for_name`] in the policy's directories in order; with `/` it is a path
    /// (relative to the current directory). Refused, in this order, when the file is not
    /// inside an allowed directory once resolved; when it or a directory up to the allowed
    /// one is owned by someone else than root or this process's effective uid, or is
    /// writable by group or others; when it is not a regular file; when the open file is
    /// not the file checked; when its SHA-256 differs from a pin; when the loader refuses
    /// it; when its ABI version is not [`ABI_VERSION`]; when a symbol is missing; when its
    /// name or version is unusable.
    pub fn open(spec: &str, policy: &PluginPolicy) -> Result<Arc<PluginLibrary>, PluginError> {
        let requested = resolve_spec(spec, &Self::file_for_name(spec), policy)?;
        let verified = verify(&requested, policy)?;
        let path = verified.canonical;
        let loader_path = loader_path(
            verified.file.as_raw_fd(),
            LOADS.fetch_add(1, Ordering::Relaxed),
        );
        // SAFETY: loading runs the library's initialisers. That is the trust decision this
        // loader exists to make, and it is made here: the file is inside the allowlist,
        // owned by root or us, not writable by anyone else, and (when pinned) has the
        // pinned digest. Going through the checked descriptor loads what was checked.
        let library =
            unsafe { Library::open(Some(&loader_path), RTLD_NOW | RTLD_LOCAL) }.map_err(|e| {
                PluginError::Load {
                    path: path.clone(),
                    message: e.to_string(),
                }
            })?;
        // The loader has mapped the file; the descriptor is no longer needed.
        drop(verified.file);

        // SAFETY: `AbiVersionFn` is the type every ABI version declares for this symbol.
        let abi_version: AbiVersionFn = unsafe { symbol(&library, SYMBOL_ABI_VERSION, &path) }?;
        // SAFETY: a plain `extern "C" fn() -> u32` with no arguments and no preconditions.
        let found = unsafe { abi_version() };
        if found != ABI_VERSION {
            return Err(PluginError::AbiVersion {
                path,
                found,
                expected: ABI_VERSION,
            });
        }
        // SAFETY (all six): the plugin speaks ABI version 1, which declares these symbols
        // with exactly these types (crate::abi).
        let name_fn: NameFn = unsafe { symbol(&library, SYMBOL_NAME, &path) }?;
        let version_fn: NameFn = unsafe { symbol(&library, SYMBOL_VERSION, &path) }?;
        let create: CreateFn = unsafe { symbol(&library, SYMBOL_CREATE, &path) }?;
        let step: StepFn = unsafe { symbol(&library, SYMBOL_STEP, &path) }?;
        let destroy: DestroyFn = unsafe { symbol(&library, SYMBOL_DESTROY, &path) }?;
        let allocations: AllocationsFn = unsafe { symbol(&library, SYMBOL_ALLOCATIONS, &path) }?;
        let name = metadata(name_fn, "name", &path)?;
        let version = metadata(version_fn, "version", &path)?;
        Ok(Arc::new(PluginLibrary {
            name,
            version,
            path,
            sha256_hex: verified.sha256_hex,
            create,
            step,
            destroy,
            allocations,
            // The address of a symbol identifies the loaded file in this process.
            activity: Activity::of_library(allocations as usize),
            _library: library,
        }))
    }

    /// The law's name, as the plugin reports it.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The law's own version, as the plugin reports it.
    pub fn version(&self) -> &str {
        &self.version
    }

    /// The resolved path of the file loaded.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// SHA-256 of the file loaded, lowercase hex.
    pub fn sha256_hex(&self) -> &str {
        &self.sha256_hex
    }

    /// Heap allocations made inside the plugin so far (by its own allocator, which the
    /// host's allocator cannot see).
    pub fn allocations(&self) -> u64 {
        // SAFETY: ABI v1 `skyloop_law_allocations`: no arguments, reads an atomic.
        unsafe { (self.allocations)() }
    }

    /// Creates an instance of the law for the vehicle `vehicle_ron` (a
    /// `VehicleConfig` as RON) with the parameters `params_ron` (RON; empty for the law's
    /// defaults) that came from `params_origin` (a path, named in error messages). An
    /// announced call (see [`StepSide`]): a loop step of another instance meanwhile is
    /// not charged its allocations.
    pub fn instantiate(
        self: &Arc<Self>,
        vehicle_ron: &str,
        params_ron: &str,
        params_origin: &str,
    ) -> Result<PluginLaw, PluginError> {
        let mut error = MessageBuffer::new();
        self.activity.enter();
        // SAFETY: the three strings are borrowed for the duration of the call and
        // `error` is a valid buffer we own, which is the contract of `CreateFn`.
        let instance = unsafe {
            (self.create)(
                AbiStr::borrowed(vehicle_ron),
                AbiStr::borrowed(params_ron),
                AbiStr::borrowed(params_origin),
                &mut error,
            )
        };
        self.activity.leave();
        if instance.is_null() {
            let message = match error.as_str() {
                "" => "the plugin gave no reason".to_string(),
                m => m.to_string(),
            };
            return Err(PluginError::Create {
                law: self.name.clone(),
                message,
            });
        }
        Ok(PluginLaw {
            instance,
            message: MessageBuffer::new(),
            library: Arc::clone(self),
        })
    }
}

impl fmt::Debug for PluginLibrary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PluginLibrary")
            .field("name", &self.name)
            .field("version", &self.version)
            .field("path", &self.path)
            .field("sha256_hex", &self.sha256_hex)
            .finish_non_exhaustive()
    }
}

/// Which thread steps an instance, for telling its allocations apart (the `activity`
/// module of the host explains the protocol).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepSide {
    /// The real-time loop: the step is not announced (the loop only reads), and its
    /// allocations are counted only when no announced call into the same library
    /// overlapped it; otherwise they are unknown.
    Loop,
    /// Any other thread (the law manager's shadow run): the step is announced, like
    /// create and destroy, so that loop steps meanwhile are not charged for it; its own
    /// count is always known (the manager is the only announcing thread).
    Announced,
}

/// A step and what it cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservedStep {
    /// The currents, or why there are none.
    pub result: Result<[f64; 4], StepFault>,
    /// CPU time, wall time and voluntary context switches of the calling thread.
    pub usage: StepUsage,
    /// Heap allocations the plugin made during the step; `None` when another thread's
    /// announced call overlapped a [`StepSide::Loop`] step.
    pub allocations: Option<u64>,
}

/// An instance of a plugin's law.
pub struct PluginLaw {
    instance: *mut c_void,
    message: MessageBuffer,
    library: Arc<PluginLibrary>,
}

// SAFETY: a law is `Send` by the export trait's bound (`Law: Send`), so its instance may
// move to another thread; `PluginLaw` is not `Sync` and `step` takes `&mut self`, so the
// instance is only used from one thread at a time.
unsafe impl Send for PluginLaw {}

impl PluginLaw {
    /// One tick of the law: the four currents, A, or why there are none. Allocates
    /// nothing, takes no lock and does no I/O on the host's side.
    // The fault carries its message inline (~260 bytes) precisely so that it needs no
    // allocation; boxing it, as the lint suggests, would allocate on the real-time path.
    #[allow(clippy::result_large_err)]
    pub fn step(&mut self, input: &LawInput) -> Result<[f64; 4], StepFault> {
        let mut output = LawOutput {
            current_a: [f64::NAN; 4],
        };
        self.message.clear();
        // SAFETY: `instance` came from this library's `create` and is not destroyed
        // (only `Drop` does that); `&mut self` makes this the only call using it; the
        // pointers are to live values for the duration of the call, as `StepFn` requires.
        let status =
            unsafe { (self.library.step)(self.instance, input, &mut output, &mut self.message) };
        match status {
            STEP_OK => Ok(output.current_a),
            STEP_ERROR => Err(StepFault::Error(FaultMessage::from_buffer(&self.message))),
            STEP_PANIC => Err(StepFault::Panic(FaultMessage::from_buffer(&self.message))),
            other => {
                let mut m = FaultMessage::new();
                // Formatting into the inline message cannot fail and does not allocate.
                let _ = write!(m, "the plugin returned the unknown step status {other}");
                Err(StepFault::Error(m))
            }
        }
    }

    /// One tick of the law, observed: [`PluginLaw::step`] between the two ends of a
    /// [`StepProbe`], with the plugin's allocation counter read around it as `side`
    /// requires. Allocates nothing, takes no lock, and makes no system call but the
    /// probe's.
    #[allow(clippy::result_large_err)] // The fault inline: see `step`.
    pub fn step_observed(&mut self, input: &LawInput, side: StepSide) -> ObservedStep {
        let probe = StepProbe::start();
        let (result, allocations) = match side {
            StepSide::Loop => {
                let quiet = self.library.activity.quiet_since();
                let before = self.library.allocations();
                let result = self.step(input);
                let after = self.library.allocations();
                let counted = quiet
                    .filter(|&since| self.library.activity.still_quiet(since))
                    .map(|_| after.saturating_sub(before));
                (result, counted)
            }
            StepSide::Announced => {
                self.library.activity.enter();
                let before = self.library.allocations();
                let result = self.step(input);
                let after = self.library.allocations();
                self.library.activity.leave();
                (result, Some(after.saturating_sub(before)))
            }
        };
        ObservedStep {
            result,
            usage: probe.finish(),
            allocations,
        }
    }

    /// The library this instance belongs to.
    pub fn library(&self) -> &Arc<PluginLibrary> {
        &self.library
    }

    /// The law's name.
    pub fn name(&self) -> &str {
        self.library.name()
    }
}

impl Drop for PluginLaw {
    /// Destroys the instance: an announced call, like create.
    fn drop(&mut self) {
        self.library.activity.enter();
        // SAFETY: `instance` came from this library's `create`, is destroyed only here,
        // and the library is still loaded (we hold an `Arc` to it).
        unsafe { (self.library.destroy)(self.instance) }
        self.library.activity.leave();
    }
}

impl fmt::Debug for PluginLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PluginLaw")
            .field("law", &self.library.name)
            .field("path", &self.library.path)
            .finish_non_exhaustive()
    }
}

/// The path the loader opens: the checked descriptor `fd` under `/proc/self/fd`, spelled
/// uniquely for the `load`-th load of this process.
///
/// glibc's `dlopen` first compares the requested name with the names of every object
/// already loaded and returns a match without opening anything. `/proc/self/fd/N` is
/// reused as soon as descriptor `N` is (the next plugin opened gets it), so a plain
/// `/proc/self/fd/N` would hand back the previously loaded plugin instead of the one just
/// checked and hashed. Path components that the kernel ignores (`./`, and `.//`, whose
/// empty component is also ignored) spell the bits of `load` (least significant first,
/// `./` for 0 and `.//` for 1), which keeps every name distinct and still resolves to
/// descriptor `N`. Loading the same file twice still yields one object: glibc then matches
/// the device and inode, which is the same content.
fn loader_path(fd: i32, load: u64) -> String {
    let mut path = String::from("/proc/self/fd/");
    let mut bits = load;
    while bits != 0 {
        path.push_str(if bits & 1 == 1 { ".//" } else { "./" });
        bits >>= 1;
    }
    path.push_str(&fd.to_string());
    path
}

/// The symbol's name without its terminating NUL.
fn symbol_name(symbol: &'static [u8]) -> &'static str {
    let bare = symbol.strip_suffix(b"\0").unwrap_or(symbol);
    std::str::from_utf8(bare).unwrap_or("(non-UTF-8 symbol)")
}

/// Resolves `symbol` as a `T` (a function pointer), copied out of the library.
///
/// # Safety
/// `T` must be the type the plugin's ABI declares for `symbol`.
unsafe fn symbol<T: Copy>(
    library: &Library,
    symbol: &'static [u8],
    path: &Path,
) -> Result<T, PluginError> {
    // SAFETY: the caller guarantees the type; the copy outlives the `Symbol` guard but not
    // the library, which `PluginLibrary` keeps loaded for as long as it holds the copy.
    match unsafe { library.get::<T>(symbol) } {
        Ok(resolved) => Ok(*resolved),
        Err(e) => Err(PluginError::MissingSymbol {
            path: path.to_path_buf(),
            symbol: symbol_name(symbol),
            message: e.to_string(),
        }),
    }
}

/// Reads the static name or version: UTF-8, non-empty, at most [`MAX_METADATA_LEN`].
fn metadata(read: NameFn, what: &'static str, path: &Path) -> Result<String, PluginError> {
    let refuse = |reason: String| PluginError::Metadata {
        path: path.to_path_buf(),
        what,
        reason,
    };
    // SAFETY: ABI v1 `NameFn`: no arguments, returns a view of a static string.
    let s = unsafe { read() };
    if s.len == 0 {
        return Err(refuse("it is empty".to_string()));
    }
    if s.len > MAX_METADATA_LEN {
        return Err(refuse(format!(
            "it is {} bytes long, at most {MAX_METADATA_LEN} are allowed",
            s.len
        )));
    }
    if s.ptr.is_null() {
        return Err(refuse("it is a null pointer".to_string()));
    }
    // SAFETY: ABI v1 promises a static string, valid while the library is loaded, which
    // it is for this whole call; the text is copied out before returning.
    let text = unsafe { s.to_str() }.map_err(|e| refuse(format!("it is not UTF-8: {e}")))?;
    Ok(text.to_string())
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
        let file = std::fs::File::open("/proc/self/exe").unwrap();
        let fd = file.as_raw_fd();
        let expected = std::fs::read_link(format!("/proc/self/fd/{fd}")).unwrap();
        for load in [0, 1, 2, 5, u64::MAX] {
            let p = loader_path(fd, load);
            assert_eq!(std::fs::read_link(&p).unwrap(), expected, "{p}");
        }
    }

    #[test]
    fn file_names_map_dashes_to_underscores() {
        assert_eq!(
            PluginLibrary::file_for_name("skyhook-nonlinear"),
            "libskyloop_law_skyhook_nonlinear.so"
        );
        assert_eq!(
            PluginLibrary::file_for_name("passive"),
            "libskyloop_law_passive.so"
        );
    }

    #[test]
    fn symbol_names_lose_their_terminator() {
        assert_eq!(symbol_name(SYMBOL_STEP), "skyloop_law_step");
    }
}
