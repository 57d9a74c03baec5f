//! Why the host refused a plugin: one variant per check of
//! [`PluginLibrary::open`](super::PluginLibrary::open) and one for a refused
//! instantiation. Every message names the plugin's path (or name) and the reason.

use std::path::PathBuf;

/// A plugin was refused.
#[derive(Debug, thiserror::Error)]
pub enum PluginError {
    /// The policy lists a directory that is not an absolute path.
    #[error("plugin directory `{}` in the policy is not an absolute path", dir.display())]
    RelativeDir {
        /// The directory as given.
        dir: PathBuf,
    },
    /// A plugin name whose file is in none of the allowed directories.
    #[error(
        "plugin `{name}`: no file `{file}` in any allowed plugin directory (searched: {dirs})"
    )]
    NotFound {
        /// The name asked for.
        name: String,
        /// The file name it maps to.
        file: String,
        /// The directories searched, in order, comma-separated.
        dirs: String,
    },
    /// The path could not be resolved (it does not exist, or a component is unreadable).
    #[error("plugin `{}`: cannot resolve the path: {source}", path.display())]
    Resolve {
        /// The path asked for.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The resolved file is not inside any allowed directory.
    #[error(
        "plugin `{}` (resolved to `{}`) is not inside an allowed plugin directory (dirs: {dirs})",
        path.display(),
        resolved.display()
    )]
    OutsideAllowlist {
        /// The path asked for.
        path: PathBuf,
        /// Where it resolved to (symlinks and `..` followed).
        resolved: PathBuf,
        /// The allowed directories, comma-separated.
        dirs: String,
    },
    /// The plugin is not a regular file.
    #[error("plugin `{}` is not a regular file", path.display())]
    NotRegularFile {
        /// The resolved path.
        path: PathBuf,
    },
    /// The plugin or one of its directories is owned by someone other than root or us.
    #[error(
        "plugin `{}`: `{}` is owned by uid {owner_uid}; only root or this process's effective uid {euid} may own it",
        path.display(),
        offending.display()
    )]
    Owner {
        /// The resolved plugin path.
        path: PathBuf,
        /// The file or directory with the wrong owner.
        offending: PathBuf,
        /// Its owner.
        owner_uid: u32,
        /// This process's effective uid.
        euid: u32,
    },
    /// The plugin or one of its directories is writable by group or others.
    #[error(
        "plugin `{}`: `{}` has mode {mode:04o}, which is writable by group or others",
        path.display(),
        offending.display()
    )]
    Writable {
        /// The resolved plugin path.
        path: PathBuf,
        /// The file or directory with the unsafe mode.
        offending: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// The plugin could not be opened.
    #[error("plugin `{}`: cannot open: {source}", path.display())]
    Open {
        /// The resolved path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file opened is not the file checked (replaced in between).
    #[error("plugin `{}` was replaced between its checks and its opening", path.display())]
    Replaced {
        /// The resolved path.
        path: PathBuf,
    },
    /// The plugin could not be read for hashing.
    #[error("plugin `{}`: cannot read: {source}", path.display())]
    Read {
        /// The resolved path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The plugin is larger than a law library may be.
    #[error("plugin `{}` is larger than {} MiB", path.display(), max_bytes / (1024 * 1024))]
    TooLarge {
        /// The resolved path.
        path: PathBuf,
        /// The limit, bytes.
        max_bytes: u64,
    },
    /// The private copy could not be made or sealed.
    #[error("plugin `{}`: cannot make its private copy: {source}", path.display())]
    Copy {
        /// The resolved path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a whole x86-64 ELF shared object (checked before loading, so a
    /// truncated file cannot crash the loader's process).
    #[error("plugin `{}` cannot be loaded: {reason}", path.display())]
    NotLoadable {
        /// The resolved path.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The plugin's SHA-256 differs from its pin.
    #[error(
        "plugin `{}`: SHA-256 does not match the pin of `{pinned_file}`: expected {expected}, actual {actual}",
        path.display()
    )]
    PinMismatch {
        /// The resolved path.
        path: PathBuf,
        /// The file name the pin is keyed by.
        pinned_file: String,
        /// The pinned digest, as configured.
        expected: String,
        /// The digest of the file, lowercase hex.
        actual: String,
    },
    /// The dynamic loader refused the file (not a shared library, missing dependency, …).
    #[error("plugin `{}`: the dynamic loader refused it: {message}", path.display())]
    Load {
        /// The resolved path.
        path: PathBuf,
        /// The loader's message.
        message: String,
    },
    /// The plugin speaks another ABI version.
    #[error(
        "plugin `{}` speaks ABI version {found}, this controller speaks {expected}",
        path.display()
    )]
    AbiVersion {
        /// The resolved path.
        path: PathBuf,
        /// What the plugin reported.
        found: u32,
        /// [`ABI_VERSION`](crate::abi::ABI_VERSION).
        expected: u32,
    },
    /// The plugin does not export a symbol of the ABI.
    #[error("plugin `{}` does not export the symbol `{symbol}`: {message}", path.display())]
    MissingSymbol {
        /// The resolved path.
        path: PathBuf,
        /// The symbol.
        symbol: &'static str,
        /// The loader's message.
        message: String,
    },
    /// The plugin's name or version is unusable.
    #[error("plugin `{}`: its {what} is invalid: {reason}", path.display())]
    Metadata {
        /// The resolved path.
        path: PathBuf,
        /// `name` or `version`.
        what: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The law refused to be created (bad parameters or vehicle, or it panicked).
    #[error("law `{law}` could not be created: {message}")]
    Create {
        /// The law's name.
        law: String,
        /// The plugin's message.
        message: String,
    },
    /// A state restore was asked of a law whose plugin exports no state functions.
    #[error("law `{law}` cannot restore a state: its plugin exports no skyloop_law_state_size")]
    StateUnsupported {
        /// The law's name.
        law: String,
    },
    /// The law refused the state it was given (or panicked restoring it).
    #[error("law `{law}` refused the state: {message}")]
    StateRefused {
        /// The law's name.
        law: String,
        /// Why, in the plugin's words.
        message: String,
    },
}
