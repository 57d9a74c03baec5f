//! The host's side of the plugin ABI, used by the controller: the [`PluginPolicy`] that
//! says where plugins may come from, [`PluginLibrary`] (a verified, loaded plugin) and
//! [`PluginLaw`] (an instance of its law, stepped on the real-time path).

mod error;
mod fault;
mod library;
mod security;

pub use error::PluginError;
pub use fault::{FaultMessage, StepFault};
pub use library::{PluginLaw, PluginLibrary};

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
