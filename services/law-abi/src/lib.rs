//! The control-law plugin ABI of skyloop: a versioned C ABI through which the controller
//! runs a control law built as a separate shared library, so that a law can be replaced
//! (hot-swapped) without rebuilding or restarting the loop.
//!
//! - [`abi`]: the version, the `#[repr(C)]` types and the exported symbols, shared by
//!   both sides.
//! - [`export`]: the [`export::Law`] trait and [`export_law!`], with which a law author
//!   exports a Rust law without writing `unsafe`; every entry point catches panics, so a
//!   panic never unwinds into the host.
//! - [`host`]: the controller's loader — allowlisted directories, owner and mode checks,
//!   SHA-256 pins, `dlopen` of exactly the file checked, ABI version and symbol checks —
//!   and the allocation-free step, observed (CPU time, voluntary context switches, the
//!   plugin's allocations) for the controller to judge.

pub mod abi;
pub mod export;
pub mod host;
pub mod skyhook_plugin;

#[doc(hidden)]
#[path = "private.rs"]
pub mod __private;

pub use abi::{LawInput, LawOutput, ABI_VERSION};
pub use export::{Law, LawState};
pub use host::{
    FaultMessage, ObservedStep, PluginError, PluginLaw, PluginLibrary, PluginPolicy, SavedState,
    StepFault, StepSide, StepUsage,
};
