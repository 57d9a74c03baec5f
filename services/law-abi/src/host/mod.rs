//! The host's side of the plugin ABI, used by the controller: the [`PluginPolicy`] that
//! says where plugins may come from, [`PluginLibrary`] (a verified, loaded plugin),
//! [`PluginLaw`] (an instance of its law, stepped on the real-time path) and
//! [`PluginLaw::step_observed`], a step with what it cost ([`StepProbe`]: CPU time,
//! voluntary context switches) and how often it allocated, and the optional save/restore
//! of a law's state for keyframes ([`SavedState`]), told apart from other threads'
//! calls into the same library (the `activity` module).

mod activity;
mod elf;
mod error;
mod fault;
mod law_state;
mod library;
pub mod private_copy;
mod probe;
mod security;
pub mod thread_allocations;

pub use error::PluginError;
pub use fault::{FaultMessage, StepFault};
pub use law_state::SavedState;
pub use library::{ObservedStep, PluginLaw, PluginLibrary, StepSide};
pub use private_copy::{LoadedObject, PrivateCopy, MAX_LIBRARY_BYTES};
pub use probe::{clock_ns, voluntary_switches, StepProbe, StepUsage};
pub use security::{check_pins, open_verified, VerifiedFile};

use std::collections::BTreeMap;
use std::path::PathBuf;

/// Where plugins may be loaded from.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PluginPolicy {
    /// Allowed directories, absolute, searched in order for a plugin name. A plugin must
    /// lie inside one of them once symlinks and `..` are resolved.
    pub dirs: Vec<PathBuf>,
    /// Optional SHA-256 (64 hex digits, either case) per plugin file name, e.g.
    /// `libskyloop_law_passive.so`; a file whose digest differs is refused.
    pub pins: BTreeMap<String, String>,
}
