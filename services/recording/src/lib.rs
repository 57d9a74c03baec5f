//! Flight recordings of the skyloop loop, for `skyloop record`, `replay`, `export` and
//! `plot`. No iceoryx2 here: the recorder subscribes, this crate writes and reads.
//!
//! - [`records`]: every wire message has a JSON record ([`Recordable`]) with units in its
//!   field names, bit-exact both ways (f64 through [`Real`]), and a JSON Schema generated
//!   from the record type ([`json_schema`]).
//! - [`RecordingWriter`]: an MCAP file (zstd chunks, schema encoding `jsonschema`,
//!   message encoding `json`: Foxglove opens it as is), written as `<path>.part` and
//!   renamed when finished.
//! - [`read_recording`]: every message of a file up to its first damage, and where that
//!   is ([`Damage`]): a recorder killed mid-write still leaves a readable file.
//! - [`export_csv`]: one CSV per topic; [`tick_samples`]: Truth and Command as the
//!   simulator's tick samples, for the plots.

pub mod controller_keyframe;
pub mod export;
pub mod reader;
pub mod real;
pub mod records;
pub mod samples;
pub mod writer;

pub use controller_keyframe::ControllerKeyframeRecord;
pub use export::{export_csv, table_file_name, ExportedTable};
pub use reader::{read_recording, ChannelInfo, Damage, RecordedMessage, Recording};
pub use real::Real;
pub use records::{
    event_topic, json_schema, schema_of, Gap, RecordError, Recordable, GAP_SCHEMA, GAP_TOPIC,
};
pub use samples::{started_info, tick_samples};
pub use writer::{part_path, RecordingWriter, MESSAGE_ENCODING, SCHEMA_ENCODING};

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

    fn json(topic: &str, source: serde_json::Error) -> Self {
        RecordingError::Json {
            topic: topic.to_string(),
            source,
        }
    }
}
