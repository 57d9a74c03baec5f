//! Flight recordings of the skyloop loop, for `skyloop record`, `replay`, `export` and
//! `plot`. No iceoryx2 here: the recorder subscribes, this crate writes and reads.
//!
//! - [`records`]: every wire message has a record ([`Recordable`]) with units in its
//!   field names, bit-exact both ways (f64 through [`Real`]), and a JSON Schema generated
//!   from the record type ([`json_schema`]).
//! - [`observer_keyframe`]: the observer's keyframe (`/keyframe/observer`), what a replay
//!   restores the estimator from.
//! - [`encoding`]: a record is written as JSON or as CDR ([`cdr`], ROS 2's binary
//!   encoding, with a `ros2msg` schema traced from the same record type: [`ros2msg`]).
//! - [`RecordingWriter`]: an MCAP file (zstd chunks, CDR + `ros2msg` by default or JSON +
//!   `jsonschema`: Foxglove and PlotJuggler open either as is), written as `<path>.part`
//!   and renamed when finished.
//! - [`RecordingStream`]: a file read record by record, one chunk in memory at a time;
//!   a damage ([`Damage`]) costs the damaged record, and reading resumes at the next chunk
//!   that passes its checks: a recorder killed mid-write still leaves a readable file.
//! - [`read_recording`]: every message of a file up to its first damage, in memory.
//! - [`ReadReport`]: what a consumer of the stream could not use (damages, messages that
//!   do not decode, messages outside its [`TickWindow`]), so that it reports them and
//!   goes on.
//! - [`export_csv`]: one CSV per topic; [`tick_samples`]: Truth and Command as the
//!   simulator's tick samples, for the plots; both from a stream.

pub mod cdr;
mod chunk;
pub mod controller_keyframe;
pub mod encoding;
pub mod export;
mod framing;
mod known_records;
pub mod observer_keyframe;
#[cfg(test)]
mod random_messages;
pub mod reader;
pub mod real;
pub mod records;
pub mod report;
pub mod ros2msg;
mod row_cells;
pub mod samples;
mod serde_forwarding;
pub mod stream;
mod summary;
pub mod tick_window;
mod typed_cells;
mod typed_rows;
mod write_behind;
pub mod writer;

pub use controller_keyframe::ControllerKeyframeRecord;
pub use encoding::{record_json, record_json_text, EncodingError, MessageEncoding};
pub use export::{export_csv, table_file_name, CsvExport, ExportedTable};
pub use observer_keyframe::ObserverKeyframeRecord;
pub use reader::{read_recording, ChannelInfo, Damage, RecordedMessage, Recording};
pub use real::Real;
pub use records::{
    event_topic, json_schema, schema_of, Gap, RecordError, Recordable, Stamp, GAP_SCHEMA, GAP_TOPIC,
};
pub use report::{ReadReport, SkippedMessage};
pub use samples::{started_info, tick_samples, TickSamples};
pub use stream::{ProgressFn, RecordingStream, StreamItem};
pub use tick_window::{TickWindow, TooLate};
pub use writer::{part_path, RecordingWriter, WriterOptions, MESSAGE_ENCODING, SCHEMA_ENCODING};

use std::path::{Path, PathBuf};

/// What can go wrong with a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created, read, written or renamed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A directory was given where a recording was expected.
    #[error("{} is a directory, not a recording", path.display())]
    IsDirectory {
        /// The directory.
        path: PathBuf,
    },
    /// The file does not start with MCAP's magic.
    #[error("{} is not an MCAP file (it does not start with MCAP's magic bytes)", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The mcap crate refused (writing).
    #[error("{}: MCAP: {source}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: mcap::McapError,
    },
    /// A record is not the JSON its topic's type expects.
    #[error("{topic}: JSON: {source}")]
    Json {
        /// The topic.
        topic: String,
        /// Why.
        #[source]
        source: serde_json::Error,
    },
    /// A record could not be encoded, or its bytes are not its type's JSON or CDR.
    #[error("{topic}: {source}")]
    Encoding {
        /// The topic.
        topic: String,
        /// Why.
        #[source]
        source: EncodingError,
    },
    /// A record does not give a message back.
    #[error("{topic}: {source}")]
    Record {
        /// The topic.
        topic: String,
        /// Why.
        #[source]
        source: RecordError,
    },
}

impl RecordingError {
    fn mcap(path: &Path, source: mcap::McapError) -> Self {
        RecordingError::Mcap {
            path: path.to_path_buf(),
            source,
        }
    }

    fn encoding(topic: &str, source: EncodingError) -> Self {
        RecordingError::Encoding {
            topic: topic.to_string(),
            source,
        }
    }

    fn json(topic: &str, source: serde_json::Error) -> Self {
        RecordingError::Json {
            topic: topic.to_string(),
            source,
        }
    }
}
