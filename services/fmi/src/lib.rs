//! An engineer's co-simulation FMU (FMI 2.0 or 3.0) as skyloop's control law.
//!
//! A law designed in Simulink, Modelica or any tool that exports a co-simulation FMU is
//! loaded, checked and bound to skyloop's signals by name, all off the real-time thread
//! ([`FmuLawLibrary::open`], [`FmuLawLibrary::instantiate`]), and then stepped once per
//! 1 ms tick ([`FmuLaw::step`]) without allocating, locking or logging. The controller
//! uses it like a plugin law: it opens the file with its own policy checks
//! (`skyloop_law_abi::host::open_verified`), shadow-runs the instance and guards every
//! step; this crate does not change the controller. Engineers' guide: `docs/fmi.md`.
//!
//! In order, off the loop:
//! 1. [`archive`]: the file read into memory once (bounded) and hashed; every entry
//!    checked (names, symlinks, duplicates, sizes, compression ratio, sizes as actually
//!    decompressed); only `resources/**` unpacked, into a private directory
//!    ([`resources`]); the binary never written to disk but loaded from a sealed memory
//!    copy (`skyloop_law_abi::host::PrivateCopy`);
//! 2. [`description`]: modelDescription.xml parsed with fmi-schema (after the
//!    [`xml_prepass`]) into one version-independent description;
//! 3. the refusals before anything touches the loop ([`checks`], [`binding`],
//!    [`params`], and every FMI function resolved: the `ffi` module);
//! 4. instantiation and initialisation; then the step; state save/restore ([`state`]).
//!
//! # Why not the `fmi` crate's importer
//!
//! The rust-fmi project's schema crate, `fmi-schema`, is used for the modelDescription.
//! Its importer, the `fmi` crate, is not, for three reasons found in fmi 0.8:
//! - its `fmi-sys` bindings run bindgen at build time, which needs libclang — absent on
//!   our machines and in CI (`cargo build` of fmi 0.8 fails in
//!   `bindgen::ensure_libclang_is_loaded`);
//! - its `import::new` extracts the whole archive to disk with no limit on size, entry
//!   count or compression ratio (a zip bomb fills the disk before anything is checked);
//! - it `dlopen`s the extracted binary by path, so what runs is whatever the file holds
//!   when the loader opens it, not what was checked, and a truncated file can crash the
//!   process with SIGBUS.
//!
//! Instead the FMI 2.0 and 3.0 function-pointer types skyloop needs are written by hand
//! from the official headers FMPy ships (the `ffi` module, `src/ffi/`), resolved with libloading from the
//! library loaded out of the sealed copy, and FMI 2.0's variadic logger is a small C shim
//! (`src/ffi/fmi2_logger.c`, built by `build.rs` with the `cc` crate), since stable Rust
//! cannot define a variadic function.
//!
//! # What a native crash does
//!
//! The FMU's code runs in the controller's process: a segmentation fault in it kills the
//! process. The plant then sees no commands, its miss counter drives the dampers to the
//! safe current, and under systemd the controller is restarted. Nothing here can catch
//! that; the checks above only make sure it is the FMU's own code, as shipped, that runs.

pub mod archive;
pub mod binding;
pub mod checks;
pub mod description;
mod error;
mod ffi;
mod law;
mod limits;
pub mod messages;
pub mod params;
pub mod resources;
pub mod state;
mod status;
mod uri;
pub mod xml_prepass;

pub use binding::{BoundSignal, Direction, OutputKind};
pub use description::{
    Capabilities, Causality, CoSimulation, FmiVersion, FmuDescription, FmuVariable, StartValue,
    Variability, VariableType,
};
pub use error::FmuError;
pub use law::{FmuLaw, FmuLawLibrary, STEP_S};
pub use limits::FmuLimits;
pub use messages::FmuMessage;
pub use params::{FmuLawParams, ParamValue};
pub use state::FmuStateId;
pub use status::FmiStatus;
pub use uri::file_uri;
