//! A loaded plugin ([`PluginLibrary`]) and an instance of its law ([`PluginLaw`]): the
//! load of a verified file's private copy ([`super::private_copy`]), the resolution of the
//! ABI's symbols, and the calls through them. With `private_copy`, this is the host's
//! whole unsafe surface.
// Loading a shared library runs its code, and calling through resolved symbols trusts
// their declared types; both are inherently unsafe. Each block says what makes it sound.
#![allow(unsafe_code)]

use super::activity::Activity;
use super::private_copy::{LoadedObject, PrivateCopy};
use super::probe::{StepProbe, StepUsage};
use super::security::{check_pins, open_verified};
use super::thread_allocations;
use super::{FaultMessage, PluginError, PluginPolicy, StepFault};
use crate::abi::{
    AbiStr, AbiVersionFn, AllocationsFn, CreateFn, DestroyFn, LawInput, LawOutput, MessageBuffer,
    NameFn, RestoreStateFn, SaveStateFn, StateSizeFn, StepFn, ABI_VERSION, MAX_METADATA_LEN,
    STEP_ERROR, STEP_OK, STEP_PANIC, SYMBOL_ABI_VERSION, SYMBOL_ALLOCATIONS, SYMBOL_CREATE,
    SYMBOL_DESTROY, SYMBOL_NAME, SYMBOL_RESTORE_STATE, SYMBOL_SAVE_STATE, SYMBOL_STATE_SIZE,
    SYMBOL_STEP, SYMBOL_VERSION,
};
use libloading::os::unix::Library;
use std::ffi::c_void;
use std::fmt::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The three optional state functions, all or none.
#[derive(Clone, Copy)]
pub(super) struct StateFns {
    pub(super) size: StateSizeFn,
    pub(super) save: SaveStateFn,
    pub(super) restore: RestoreStateFn,
}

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
    /// The optional state functions (`None`: the plugin does not export them).
    pub(super) state: Option<StateFns>,
    /// Announced calls into this library, shared by every handle of the same loaded file.
    pub(super) activity: Arc<Activity>,
    // Declared last: the function pointers above point into it, and every `PluginLaw`
    // holds an `Arc<PluginLibrary>`, so it is unloaded only after the last instance.
    _object: Arc<LoadedObject>,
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
    /// not the file checked; when it is larger than 256 MiB, not an x86-64 ELF shared
    /// object, or truncated (a table or segment past its end); when its SHA-256 differs
    /// from a pin; when the loader refuses it; when its ABI version is not
    /// [`ABI_VERSION`]; when a symbol is missing; when its name or version is unusable.
    ///
    /// What is loaded is a sealed private copy of the file's bytes, made from the checked
    /// descriptor: truncating or rewriting the file afterwards changes nothing in this
    /// process.
    pub fn open(spec: &str, policy: &PluginPolicy) -> Result<Arc<PluginLibrary>, PluginError> {
        let verified = open_verified(spec, &Self::file_for_name(spec), policy)?;
        let copy = PrivateCopy::of_file(&verified.file, &verified.canonical)?;
        check_pins(&verified, copy.sha256_hex(), policy)?;
        let path = verified.canonical;
        let sha256_hex = copy.sha256_hex().to_string();
        let object = copy.load()?;
        let library = object.library();

        // SAFETY: `AbiVersionFn` is the type every ABI version declares for this symbol.
        let abi_version: AbiVersionFn = unsafe { symbol(library, SYMBOL_ABI_VERSION, &path) }?;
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
        let name_fn: NameFn = unsafe { symbol(library, SYMBOL_NAME, &path) }?;
        let version_fn: NameFn = unsafe { symbol(library, SYMBOL_VERSION, &path) }?;
        let create: CreateFn = unsafe { symbol(library, SYMBOL_CREATE, &path) }?;
        let step: StepFn = unsafe { symbol(library, SYMBOL_STEP, &path) }?;
        let destroy: DestroyFn = unsafe { symbol(library, SYMBOL_DESTROY, &path) }?;
        let allocations: AllocationsFn = unsafe { symbol(library, SYMBOL_ALLOCATIONS, &path) }?;
        let state = state_fns(library, &path)?;
        let name = metadata(name_fn, "name", &path)?;
        let version = metadata(version_fn, "version", &path)?;
        Ok(Arc::new(PluginLibrary {
            name,
            version,
            path,
            sha256_hex,
            create,
            step,
            destroy,
            allocations,
            state,
            // The address of a symbol identifies the loaded file in this process.
            activity: Activity::of_library(allocations as usize),
            _object: Arc::clone(&object),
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

    /// True when the plugin exports the state functions (its laws may still be
    /// stateless: [`PluginLaw::save_state`] tells).
    pub fn supports_state(&self) -> bool {
        self.state.is_some()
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
    pub(super) instance: *mut c_void,
    pub(super) message: MessageBuffer,
    pub(super) library: Arc<PluginLibrary>,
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
    /// [`StepProbe`], with the calling thread's allocations read around it (when the
    /// process counts them, [`thread_allocations`]) or else the plugin's own counter, as
    /// `side` requires. Allocates nothing, takes no lock, and makes no system call but the
    /// probe's.
    #[allow(clippy::result_large_err)] // The fault inline: see `step`.
    pub fn step_observed(&mut self, input: &LawInput, side: StepSide) -> ObservedStep {
        let probe = StepProbe::start();
        let (result, allocations) = match side {
            StepSide::Loop => match thread_allocations::count() {
                // Every allocation of this thread, whoever made it.
                Some(before) => {
                    let result = self.step(input);
                    let after = thread_allocations::count().unwrap_or(before);
                    (result, Some(after.saturating_sub(before)))
                }
                None => {
                    let quiet = self.library.activity.quiet_since();
                    let before = self.library.allocations();
                    let result = self.step(input);
                    let after = self.library.allocations();
                    let counted = quiet
                        .filter(|&since| self.library.activity.still_quiet(since))
                        .map(|_| after.saturating_sub(before));
                    (result, counted)
                }
            },
            StepSide::Announced => {
                self.library.activity.enter();
                let thread_before = thread_allocations::count();
                let before = self.library.allocations();
                let result = self.step(input);
                let after = self.library.allocations();
                let thread_after = thread_allocations::count();
                self.library.activity.leave();
                let counted = match (thread_before, thread_after) {
                    (Some(b), Some(a)) => a.saturating_sub(b),
                    _ => after.saturating_sub(before),
                };
                (result, Some(counted))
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

/// The optional state functions: none when `skyloop_law_state_size` is absent (the law
/// does not support save/restore, an ABI version 1 plugin built before them); all three
/// when it is present, or the plugin is refused naming the missing one.
fn state_fns(library: &Library, path: &Path) -> Result<Option<StateFns>, PluginError> {
    // SAFETY: ABI v1 declares `skyloop_law_state_size` (optional) with exactly this type.
    let Ok(size) = (unsafe { symbol::<StateSizeFn>(library, SYMBOL_STATE_SIZE, path) }) else {
        return Ok(None);
    };
    let partial = |e: PluginError| match e {
        PluginError::MissingSymbol {
            path,
            symbol,
            message,
        } => PluginError::MissingSymbol {
            path,
            symbol,
            message: format!(
                "it exports skyloop_law_state_size, so it must export the other state \
                 functions too ({message})"
            ),
        },
        other => other,
    };
    // SAFETY (both): ABI v1 declares these optional symbols with exactly these types.
    let save: SaveStateFn = unsafe { symbol(library, SYMBOL_SAVE_STATE, path) }.map_err(partial)?;
    let restore: RestoreStateFn =
        unsafe { symbol(library, SYMBOL_RESTORE_STATE, path) }.map_err(partial)?;
    Ok(Some(StateFns {
        size,
        save,
        restore,
    }))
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
