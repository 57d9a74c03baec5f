//! `skyloop-recorder`: the flight recorder as a library. [`Recorder::start`] subscribes to
//! the chosen topics of a running loop instance and writes an MCAP recording — one
//! channel per topic, JSON messages with a JSON Schema each, `log_time` the receive time,
//! `publish_time` the message's publish stamp, `sequence` its tick — as one file or as
//! numbered segments cut by recorded time (ticks) at keyframe ticks, within a size limit
//! and a disk budget, under an exclusive lock per recording; [`Recorder::stop`] returns
//! its [`RecordSummary`]. `skyloop record` and `skyloop run --record` are its command
//! lines (services/cli); docs/recording.md describes the recordings.
//!
//! Modules, each with one job: [`topics`] (what `--topics` names), [`taps`] (the reader
//! thread and the table of topics), [`reorder`] (tick order), [`gaps`] (what is
//! missing), [`cut`] (where segments end), [`size_bound`] (a segment's size from above),
//! [`segments`] (the files, `--keep`), [`segment_metadata`] (what each file carries for a
//! replay), [`lock`] (one recorder per recording), [`sink`] (the writer thread),
//! [`summary`] (the report), [`recorder`] (the two threads), [`error`].

pub mod cut;
pub mod error;
pub mod gaps;
pub mod keyframe_taps;
pub mod lock;
pub mod recorder;
pub mod reorder;
pub mod segment_metadata;
pub mod segments;
pub mod sink;
pub mod size_bound;
pub mod summary;
pub mod taps;
pub mod topics;

pub use cut::{CutReason, DEFAULT_KEYFRAME_EVERY_TICKS, TICKS_PER_S};
pub use error::RecorderError;
pub use lock::{lock_path, RecordingLock};
pub use recorder::{Recorder, RecorderOptions, StopCause};
pub use segments::{segment_path, SegmentPolicy, MIN_SEGMENT_BYTES};
pub use summary::{RecordSummary, SinkReport};
pub use topics::{TopicSelection, DEFAULT_TOPICS};
