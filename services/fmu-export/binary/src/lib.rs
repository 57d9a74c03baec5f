//! The shared library inside every skyloop FMU (`libskyloop_fmu.so`, renamed
//! `<modelIdentifier>.so` in the archive): the whole FMI 2.0 API ([`fmi2`]) and the whole
//! FMI 3.0 API ([`fmi3`]) as `extern "C"` functions over the slaves of
//! `skyloop-fmu-export`. The one binary serves the plant and every law FMU: at
//! instantiation it reads `resources/skyloop-fmu.ron` ([`resources`]), checks it and the
//! importer's GUID / instantiation token against it ([`instance`]), and builds the slave
//! the file names.
//!
//! Every entry point goes through [`ffi::guarded`]: a null instance is an error, a
//! refused call is logged through the importer's logger ([`callbacks`]) and returns
//! `fmi2Error` / `fmi3Error`, and a panic is caught and logged (never unwinding into C;
//! [`panics`]). `unsafe` is allowed in the modules that touch the importer's pointers
//! only (`ffi`, `callbacks`, `states`, `values`, `fmi2`, `fmi3`), each block with its SAFETY
//! reason; the rest is safe Rust.

pub mod callbacks;
pub mod ffi;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod panics;
pub mod resources;
pub mod states;
pub mod values;
