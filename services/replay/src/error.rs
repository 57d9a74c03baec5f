//! [`ReplayError`]: why a replay could not be done at all. A replay that runs but cannot
//! cover the whole recording is not an error: its [`crate::ReplayReport`] says which ticks
//! it covered and why not the others.

use std::path::PathBuf;

/// What stops a replay before or while it runs.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A recording file could not be opened or is not a recording.
    #[error(transparent)]
    Recording(#[from] skyloop_recording::RecordingError),
    /// What was given as the recording is not one (an empty directory, a directory
    /// without `.mcap` files, two files that overlap in ticks).
    #[error("{}: {detail}", path.display())]
    Source {
        /// The path given.
        path: PathBuf,
        /// What is wrong with it.
        detail: String,
    },
    /// A configuration recorded in a start event does not load.
    #[error("{origin}: {detail}")]
    Config {
        /// Where it came from (`recording:observer/vehicle`).
        origin: String,
        /// Why it does not load.
        detail: String,
    },
    /// Something a replay needs is not in the recording.
    #[error("{0}")]
    Missing(String),
    /// A recorded law cannot be created again.
    #[error("cannot create law `{name}` again: {reason}")]
    Law {
        /// The law (plugin name or FMU file).
        name: String,
        /// Why.
        reason: String,
    },
    /// The observer or the controller cannot be built or restored.
    #[error("{0}")]
    Setup(String),
    /// A file (a what-if recording, a law's parameters) cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}
