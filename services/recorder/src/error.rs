//! [`RecorderError`]: everything that stops a recorder from starting or from writing, each
//! naming the option or the file it is about. [`RecorderError::is_usage`] tells a bad
//! command line (the CLI's exit status 2) from a failure while recording (exit 1).

use skyloop_recording::RecordingError;
use std::path::PathBuf;

/// Why a recorder could not start, or stopped recording.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// `--out`'s directory is missing.
    #[error("--out {out}: the directory {dir} does not exist")]
    NoDirectory {
        /// `--out`.
        out: PathBuf,
        /// Its directory.
        dir: PathBuf,
    },
    /// `--out` is a directory.
    #[error("--out {out}: is a directory, not a recording's file name")]
    IsDirectory {
        /// `--out`.
        out: PathBuf,
    },
    /// `--out` does not end in `.mcap`.
    #[error("--out {out}: a recording's name ends in .mcap")]
    NotMcap {
        /// `--out`.
        out: PathBuf,
    },
    /// `--out`'s directory refuses a new file.
    #[error("--out {out}: cannot write into {dir}: {source}")]
    NotWritable {
        /// `--out`.
        out: PathBuf,
        /// Its directory.
        dir: PathBuf,
        /// What the file system said.
        source: std::io::Error,
    },
    /// The recording (or a `.part` of it) exists and overwriting was not asked for.
    #[error(
        "{path} exists: a recording is never replaced silently (pass --overwrite to replace it)"
    )]
    Exists {
        /// The existing file.
        path: PathBuf,
    },
    /// Another recorder holds the recording's lock.
    #[error("{out}: another recorder{holder} is writing this recording (lock {lock})")]
    Locked {
        /// `--out`.
        out: PathBuf,
        /// ` (PID n)` when the lock file names it, else empty.
        holder: String,
        /// The lock file.
        lock: PathBuf,
    },
    /// `--keep` without `--max-size` or `--split-every`.
    #[error("--keep needs --max-size or --split-every: a single file cannot be trimmed")]
    KeepWithoutSplit,
    /// `--keep` smaller than one segment.
    #[error(
        "--keep ({keep_bytes} bytes) is smaller than one segment (--max-size, {max_bytes} bytes)"
    )]
    KeepBelowSegment {
        /// `--keep`, bytes.
        keep_bytes: u64,
        /// `--max-size`, bytes.
        max_bytes: u64,
    },
    /// `--max-size` too small for a segment's own headers and one tick.
    #[error("--max-size {max_bytes} bytes: a segment needs at least {min_bytes} bytes (its headers, schemas and a tick)")]
    MaxSizeTooSmall {
        /// `--max-size`, bytes.
        max_bytes: u64,
        /// The smallest accepted.
        min_bytes: u64,
    },
    /// `keyframe_every_ticks` or `--split-every` of 0 ticks.
    #[error("{what} must be at least one tick")]
    ZeroTicks {
        /// The option.
        what: &'static str,
    },
    /// A `--topics` name that is no topic.
    #[error("--topics: unknown topic `{name}` (known: {known})")]
    UnknownTopic {
        /// The name given.
        name: String,
        /// The names accepted.
        known: String,
    },
    /// `--topics` selecting nothing.
    #[error("--topics: nothing to record (name at least one of: {known})")]
    NoTopics {
        /// The names accepted.
        known: String,
    },
    /// The instance's topics could not be opened.
    #[error("cannot subscribe to instance `{instance}`: {detail}")]
    Subscribe {
        /// The instance.
        instance: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// One message does not fit into an empty segment of `--max-size`.
    #[error("a message of {topic} needs up to {bytes} bytes: it cannot fit into a segment of --max-size {max_bytes} bytes")]
    MessageTooLarge {
        /// Its MCAP topic.
        topic: String,
        /// Its size bound, bytes.
        bytes: u64,
        /// `--max-size`, bytes.
        max_bytes: u64,
    },
    /// A file operation of the recorder (lock, budget, listing).
    #[error("{what} {path}: {source}")]
    Io {
        /// What was being done.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// What the file system said.
        source: std::io::Error,
    },
    /// Writing the MCAP file failed.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// One of the recorder's threads could not start or panicked.
    #[error("the recorder's {0}")]
    Thread(String),
    /// Reading the loop's topics failed.
    #[error("reading the loop's topics failed: {0}")]
    Read(String),
}

impl RecorderError {
    /// True for a bad command line (option values, an existing or unwritable `--out`, a
    /// recording another recorder holds): the CLI's exit status 2.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            RecorderError::NoDirectory { .. }
                | RecorderError::IsDirectory { .. }
                | RecorderError::NotMcap { .. }
                | RecorderError::NotWritable { .. }
                | RecorderError::Exists { .. }
                | RecorderError::Locked { .. }
                | RecorderError::KeepWithoutSplit
                | RecorderError::KeepBelowSegment { .. }
                | RecorderError::MaxSizeTooSmall { .. }
                | RecorderError::ZeroTicks { .. }
                | RecorderError::UnknownTopic { .. }
                | RecorderError::NoTopics { .. }
        )
    }
}
