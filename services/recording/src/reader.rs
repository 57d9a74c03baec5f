//! [`read_recording`]: a whole recording in memory — every message up to the file's
//! first damage, and where that is — for the consumers that need all of it at once (the
//! replay). Also the types every reader shares: [`RecordedMessage`], [`ChannelInfo`],
//! [`Damage`].
//!
//! It is [`crate::RecordingStream`] collected: the same checks, chunk by chunk; but
//! where the stream resynchronises after a damage and goes on, `read_recording` stops at
//! the first one, so that what it holds is a prefix of the file that a consumer can use
//! in order without holes (a replay needs every tick from 0). Consumers that can use the
//! rest of a damaged file read the stream instead (`export_csv`, `tick_samples`).

use crate::encoding::{record_json, MessageEncoding};
use crate::records::Recordable;
use crate::stream::{RecordingStream, StreamItem};
use crate::RecordingError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A recording as read from its file.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// The MCAP header's profile (`skyloop` for this crate's files; empty if unreadable).
    pub profile: String,
    /// Metadata records, in file order: name and entries.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Channels, in the order they were registered.
    pub channels: Vec<ChannelInfo>,
    /// Messages, in file order (chunk order, which is write order).
    pub messages: Vec<RecordedMessage>,
    /// Where reading stopped, if the file is truncated or corrupt (`None`: the whole file,
    /// up to its footer and closing magic, checked out). Nothing after it is held, even
    /// where the stream would have resumed.
    pub damage: Option<Damage>,
}

/// A channel of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Its topic, e.g. "/measurement".
    pub topic: String,
    /// Its schema's name, e.g. "skyloop.Measurement" (empty: no schema).
    pub schema_name: String,
    /// Its schema's encoding ("jsonschema").
    pub schema_encoding: String,
    /// Its schema (a JSON Schema, as text, for this crate's files).
    pub schema: String,
    /// Its messages' encoding ("json").
    pub message_encoding: String,
}

/// One recorded message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedMessage {
    /// Its topic.
    pub topic: String,
    /// When the recorder took it, ns.
    pub log_time_ns: u64,
    /// Its publish stamp, ns (CLOCK_MONOTONIC; 0 when not stamped).
    pub publish_time_ns: u64,
    /// MCAP sequence: the tick as u32 for this crate's records.
    pub sequence: u32,
    /// Its channel's schema name (e.g. "skyloop.Measurement", or "skyloop/msg/Measurement"
    /// for CDR): which record type a CDR record is, for [`RecordedMessage::json`].
    pub schema_name: Arc<str>,
    /// The record, in its channel's `message_encoding`.
    pub data: Vec<u8>,
    /// Offset in the file of the chunk that holds it (of the message record itself when
    /// it is outside any chunk), bytes: where to look when it does not decode.
    pub chunk_offset: u64,
    /// Its channel's message encoding (`json` for this crate's files so far).
    pub message_encoding: Arc<str>,
}

/// A part of a file that could not be read or trusted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Offset in the file of the record that could not be read (or could not be
    /// trusted), bytes.
    pub offset: u64,
    /// What is wrong there.
    pub detail: String,
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at byte {}: {}", self.offset, self.detail)
    }
}

impl RecordedMessage {
    /// The message of this record as an `M` (its JSON or CDR read as `M::Record`).
    pub fn decode<M: Recordable>(&self) -> Result<M, RecordingError> {
        let encoding_error = |source| RecordingError::Encoding {
            topic: self.topic.clone(),
            source,
        };
        let record: M::Record = MessageEncoding::of_message_encoding(&self.message_encoding)
            .and_then(|encoding| encoding.decode(&self.data))
            .map_err(encoding_error)?;
        M::from_record(record).map_err(|source| RecordingError::Record {
            topic: self.topic.clone(),
            source,
        })
    }

    /// The record as a JSON value (a CDR record as the JSON the JSON encoding writes).
    pub fn json(&self) -> Result<serde_json::Value, RecordingError> {
        record_json(&self.message_encoding, &self.schema_name, &self.data).map_err(|source| {
            RecordingError::Encoding {
                topic: self.topic.clone(),
                source,
            }
        })
    }
}

impl Recording {
    /// The channel of `topic`.
    pub fn channel(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.iter().find(|c| c.topic == topic)
    }

    /// The messages on `topic`, in file order.
    pub fn messages_on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a RecordedMessage> {
        self.messages.iter().filter(move |m| m.topic == topic)
    }

    /// Every message on `topic` decoded as an `M`, in file order.
    pub fn decode_all<M: Recordable>(&self, topic: &str) -> Result<Vec<M>, RecordingError> {
        self.messages_on(topic).map(|m| m.decode::<M>()).collect()
    }
}

/// Reads the recording `path`: every message before the first damage, if any.
///
/// Fails only when the file cannot be read, is a directory or is not an MCAP file (it
/// does not start with MCAP's magic). A file that is cut anywhere (a recorder killed
/// mid-write, or a `.part` file still being written) or has corrupt bytes gives a
/// [`Recording`] of everything that was readable before the damage, and
/// [`Recording::damage`] says where and why. A chunk is all or nothing: its messages are
/// kept only when it passes every check.
///
/// Every message before the damage is held in memory (≈ 5.7 kB per tick of the loop):
/// read a long recording with [`RecordingStream`] instead.
pub fn read_recording(path: &Path) -> Result<Recording, RecordingError> {
    let mut stream = RecordingStream::open(path)?;
    let mut rec = Recording {
        path: path.to_path_buf(),
        profile: String::new(),
        metadata: Vec::new(),
        channels: Vec::new(),
        messages: Vec::new(),
        damage: None,
    };
    while let Some(item) = stream.next_item()? {
        match item {
            StreamItem::Metadata { name, entries } => rec.metadata.push((name, entries)),
            StreamItem::Channel(c) => rec.channels.push(c),
            StreamItem::Message(m) => rec.messages.push(m),
            StreamItem::Damage(d) => {
                rec.damage = Some(d);
                break;
            }
        }
    }
    rec.profile = stream.profile().to_string();
    Ok(rec)
}
