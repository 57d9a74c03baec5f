//! [`SizeBound`]: how large the segment being written would be if it were finished now,
//! never less (so that `--max-size` is never exceeded, not merely aimed at). The file's
//! bytes so far ([`RecordingWriter::bytes_written`]) miss what the open chunk still
//! holds and what finishing adds; this counts both from above:
//! - the open chunk: every message's JSON, record header and index entry, uncompressed
//!   (zstd's worst case expands by < 1 %), the chunk's framing and per-channel indexes,
//!   and the schema and channel records of a channel new in the segment. The sink closes
//!   the chunk itself after `max_bytes / 8` of it (at most 512 KiB), so that this never
//!   counts much that zstd would shrink; it also follows the chunks the writer closes by
//!   itself (1 s of log time, a metadata record).
//! - the summary: every schema and channel again, an index per chunk and per metadata
//!   record, the statistics, the offsets and the footer; and the `segment` and
//!   `recording` metadata a segment ends with.
//!
//! Unsized (no `--max-size`), it counts nothing and closes no chunk.

use skyloop_recording::writer::{CHUNK_BYTES, CHUNK_SPAN_NS};
use skyloop_recording::RecordingWriter;
use std::collections::BTreeMap;

/// A message record's opcode, length and header (channel, sequence, two times).
const MESSAGE_RECORD_BYTES: u64 = 1 + 8 + 2 + 4 + 8 + 8;
/// A message's entry in its chunk's message index.
const MESSAGE_INDEX_ENTRY_BYTES: u64 = 16;
/// A chunk record's own fields (times, sizes, CRC, compression name, lengths).
const CHUNK_FRAMING_BYTES: u64 = 128;
/// A message-index record per channel in a chunk, and its entry in a chunk index.
const PER_CHANNEL_PER_CHUNK_BYTES: u64 = 32;
/// A schema or channel record's framing beyond its name, encoding and data.
const RECORD_FRAMING_BYTES: u64 = 64;
/// A chunk index beyond its per-channel entries.
const CHUNK_INDEX_BYTES: u64 = 128;
/// A metadata index beyond its name.
const METADATA_INDEX_BYTES: u64 = 64;
/// Statistics (beyond per-channel counts), summary offsets, footer, data end, magic.
const SUMMARY_FIXED_BYTES: u64 = 1024;
/// The `segment` and `recording` metadata records a segment ends with, and their
/// indexes.
pub const END_METADATA_BYTES: u64 = 8192;
/// The largest chunk the sink lets grow while sized.
const MAX_SIZED_CHUNK_BYTES: u64 = 512 * 1024;

/// The uncompressed bytes the sink lets a chunk grow to in a segment of at most
/// `max_bytes`: the bound counts an open chunk at these bytes before it closes it and
/// counts it compressed, so the bound rises and falls by up to this much within a
/// keyframe period ([`crate::cut::Cutter`] keeps it as headroom).
pub fn sized_chunk_bytes(max_bytes: u64) -> u64 {
    (max_bytes / 8).clamp(4096, MAX_SIZED_CHUNK_BYTES)
}

/// The size bound of one segment.
#[derive(Debug, Clone)]
pub struct SizeBound {
    sized: bool,
    chunk_budget: u64,
    /// Bytes of the open chunk, uncompressed (records, index entries, new channels).
    open_bytes: u64,
    open_messages: u64,
    chunk_first_log_ns: Option<u64>,
    /// Channels in the segment, with their schema's bytes.
    channels: BTreeMap<&'static str, u64>,
    chunks: u64,
    /// Summary bytes of metadata indexes.
    metadata_index_bytes: u64,
}

impl SizeBound {
    /// The bound of a segment of at most `max_bytes` (`None`: unsized, counts nothing).
    pub fn new(max_bytes: Option<u64>) -> Self {
        Self {
            sized: max_bytes.is_some(),
            chunk_budget: max_bytes.map_or(CHUNK_BYTES, sized_chunk_bytes),
            open_bytes: 0,
            open_messages: 0,
            chunk_first_log_ns: None,
            channels: BTreeMap::new(),
            chunks: 0,
            metadata_index_bytes: 0,
        }
    }

    /// The bytes a message of `json` bytes adds to the open chunk, with its channel's
    /// schema and channel records when `new_channel` (topic, schema bytes).
    pub fn message_bytes(json: u64, new_channel: Option<(&str, u64)>) -> u64 {
        let channel = new_channel.map_or(0, |(topic, schema)| {
            2 * RECORD_FRAMING_BYTES + schema + 2 * topic.len() as u64 + 64
        });
        json + MESSAGE_RECORD_BYTES + MESSAGE_INDEX_ENTRY_BYTES + channel
    }

    /// True when the segment has a channel for `topic`.
    pub fn has_channel(&self, topic: &str) -> bool {
        self.channels.contains_key(topic)
    }

    /// A metadata record `name` is about to be written (it closes the open chunk).
    pub fn metadata(&mut self, name: &str, _entries: &BTreeMap<String, String>) {
        if !self.sized {
            return;
        }
        self.chunk_closed();
        self.metadata_index_bytes += METADATA_INDEX_BYTES + name.len() as u64;
    }

    /// A message of `bytes` ([`SizeBound::message_bytes`]) on `topic` was written at
    /// `log_time_ns`; true when the sink should close the chunk now.
    pub fn message(&mut self, topic: &'static str, bytes: u64, log_time_ns: u64) -> bool {
        if !self.sized {
            return false;
        }
        // The writer closed the chunk before this message by itself (1 s of log time).
        if self
            .chunk_first_log_ns
            .is_some_and(|first| log_time_ns.saturating_sub(first) >= CHUNK_SPAN_NS)
        {
            self.chunk_closed();
        }
        self.chunk_first_log_ns.get_or_insert(log_time_ns);
        if !self.channels.contains_key(topic) {
            // The schema's share of `bytes` is counted again in the summary.
            self.channels.insert(topic, bytes);
        }
        self.open_bytes += bytes;
        self.open_messages += 1;
        self.open_bytes >= self.chunk_budget
    }

    /// The sink closed the chunk.
    pub fn flushed(&mut self) {
        self.chunk_closed();
    }

    fn chunk_closed(&mut self) {
        if self.open_messages > 0 {
            self.chunks += 1;
        }
        self.open_bytes = 0;
        self.open_messages = 0;
        self.chunk_first_log_ns = None;
    }

    /// The size the segment written by `writer` would have if finished now, at most.
    pub fn bound(&self, writer: &RecordingWriter) -> u64 {
        if !self.sized {
            return writer.bytes_written();
        }
        let channels = self.channels.len() as u64;
        let open = if self.open_messages > 0 {
            self.open_bytes
                + self.open_bytes / 128
                + 256
                + CHUNK_FRAMING_BYTES
                + PER_CHANNEL_PER_CHUNK_BYTES * channels
        } else {
            0
        };
        let chunks = self.chunks + u64::from(self.open_messages > 0);
        let summary = self.channels.values().sum::<u64>()
            + chunks * (CHUNK_INDEX_BYTES + PER_CHANNEL_PER_CHUNK_BYTES * channels)
            + self.metadata_index_bytes
            + 16 * channels
            + SUMMARY_FIXED_BYTES
            + END_METADATA_BYTES;
        writer.bytes_written() + open + summary
    }
}
