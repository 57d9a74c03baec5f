//! [`read_recording`]: every message of an MCAP file that can be trusted, and where the
//! file is damaged if it is.
//!
//! The reader walks the record framing itself (opcode u8, length u64 LE) over the whole
//! file, so that it knows the offset of every record: the mcap crate's readers stop at
//! an error without saying where. Each chunk is decompressed and checked (its length, its
//! CRC, the framing of the records inside, the message index that follows it) before any
//! of its messages is kept; the first record that fails any check ends the reading, and
//! its offset and the reason are the recording's [`Damage`].

use crate::encoding::{record_json, MessageEncoding};
use crate::records::Recordable;
use crate::RecordingError;
use mcap::records::{op, Record};
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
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
    /// up to its footer and closing magic, checked out).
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
    /// Its channel's message encoding: "json" or "cdr" for this crate's records.
    pub message_encoding: Arc<str>,
    /// Its channel's schema name (e.g. "skyloop.Measurement", or "skyloop/msg/Measurement"
    /// for CDR): which record type a CDR record is, for [`RecordedMessage::json`].
    pub schema_name: Arc<str>,
    /// The record, in `message_encoding`.
    pub data: Vec<u8>,
}

/// Where a file stops being readable.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Offset in the file of the first record that could not be read (or could not be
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

const MAGIC: &[u8] = mcap::MAGIC;
/// The profile of the recordings this crate writes (by convention: the writer takes any).
const SKYLOOP_PROFILE: &str = "skyloop";
/// Opcode and length of a record.
const FRAME: usize = 9;
/// Largest uncompressed chunk accepted (a corrupt size must not exhaust memory).
const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Reads the recording `path`: every message before the first damage, if any.
///
/// Fails only when the file cannot be read or is not an MCAP file (it does not start
/// with MCAP's magic). A file that is cut anywhere (a recorder killed mid-write, or a
/// `.part` file still being written) or has corrupt bytes gives a [`Recording`] of
/// everything that was readable before the damage, and [`Recording::damage`] says where
/// and why. A chunk is all or nothing: its messages are kept only when it passes every
/// check.
///
/// The whole file and every record in it are held in memory.
pub fn read_recording(path: &Path) -> Result<Recording, RecordingError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut rec = Recording {
        path: path.to_path_buf(),
        profile: String::new(),
        metadata: Vec::new(),
        channels: Vec::new(),
        messages: Vec::new(),
        damage: None,
    };
    if bytes.len() < MAGIC.len() {
        if MAGIC.starts_with(&bytes) {
            rec.damage = Some(Damage {
                offset: 0,
                detail: format!(
                    "the file ends after {} bytes, inside MCAP's magic",
                    bytes.len()
                ),
            });
            return Ok(rec);
        }
        return Err(RecordingError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err(RecordingError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let mut parser = Parser {
        rec: &mut rec,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        formats: HashMap::new(),
        last_chunk: None,
        unchecked: Vec::new(),
    };
    if let Err(damage) = parser.run(&bytes) {
        rec.damage = Some(damage);
    }
    Ok(rec)
}

struct SchemaInfo {
    name: String,
    encoding: String,
    data: String,
}

/// The messages of the last chunk by channel: (log time, offset in the chunk), for
/// checking the message indexes that follow it.
type ChunkIndex = HashMap<u16, Vec<(u64, u64)>>;

struct Parser<'r> {
    rec: &'r mut Recording,
    schemas: HashMap<u16, SchemaInfo>,
    channels: HashMap<u16, String>,
    /// Message encoding and schema name of each channel.
    formats: HashMap<u16, (Arc<str>, Arc<str>)>,
    last_chunk: Option<(u64, ChunkIndex)>,
    /// Records before DataEnd that carry no check of their own (offset, what).
    unchecked: Vec<(u64, &'static str)>,
}

fn damage(offset: u64, detail: impl Into<String>) -> Damage {
    Damage {
        offset,
        detail: detail.into(),
    }
}

/// The record of `data` at `pos`: its opcode, its body and where the next one starts; or
/// why its framing does not fit.
fn frame(data: &[u8], pos: usize) -> Result<(u8, &[u8], usize), String> {
    let left = data.len() - pos;
    if left < FRAME {
        return Err(format!(
            "{left} bytes left, too few for a record's opcode and length"
        ));
    }
    let opcode = data[pos];
    let mut len = [0u8; 8];
    len.copy_from_slice(&data[pos + 1..pos + FRAME]);
    let len = u64::from_le_bytes(len);
    if opcode == op::CHUNK && len == u64::MAX {
        return Err(
            "a chunk that was still being written (the writer had not filled in its length)".into(),
        );
    }
    if len > (left - FRAME) as u64 {
        return Err(format!(
            "record (opcode {opcode:#04x}) of {len} bytes runs past the end ({} bytes left)",
            left - FRAME
        ));
    }
    let end = pos + FRAME + len as usize;
    Ok((opcode, &data[pos + FRAME..end], end))
}

fn string_len(s: &str) -> usize {
    4 + s.len()
}

fn map_len(m: &BTreeMap<String, String>) -> usize {
    4 + m
        .iter()
        .map(|(k, v)| string_len(k) + string_len(v))
        .sum::<usize>()
}

/// The body length `record` serializes to, for the records whose body has no slack (a
/// record whose length field was corrupt parses, but not to its whole body).
fn exact_len(record: &Record<'_>) -> Option<usize> {
    Some(match record {
        Record::Header(h) => string_len(&h.profile) + string_len(&h.library),
        Record::Schema { header, data } => {
            2 + string_len(&header.name) + string_len(&header.encoding) + 4 + data.len()
        }
        Record::Channel(c) => {
            2 + 2 + string_len(&c.topic) + string_len(&c.message_encoding) + map_len(&c.metadata)
        }
        Record::MessageIndex(i) => 2 + 4 + 16 * i.records.len(),
        Record::Metadata(m) => string_len(&m.name) + map_len(&m.metadata),
        Record::DataEnd(_) => 4,
        _ => return None,
    })
}

fn is_valid_opcode(opcode: u8) -> bool {
    (op::HEADER..=op::DATA_END).contains(&opcode) || opcode >= 0x80
}

impl Parser<'_> {
    fn run(&mut self, bytes: &[u8]) -> Result<(), Damage> {
        let mut pos = MAGIC.len();
        let mut in_summary: Option<u64> = None;
        loop {
            let at = pos as u64;
            if pos == bytes.len() {
                return Err(damage(
                    at,
                    "the file ends here without a footer (the recording was not finished)",
                ));
            }
            let (opcode, body, end) = frame(bytes, pos).map_err(|d| damage(at, d))?;
            if !is_valid_opcode(opcode) {
                return Err(damage(
                    at,
                    format!("no MCAP record has opcode {opcode:#04x}"),
                ));
            }
            if pos == MAGIC.len() && opcode != op::HEADER {
                return Err(damage(at, "the first record is not a header"));
            }
            if opcode == op::FOOTER {
                return self.footer(bytes, at, body, end, in_summary);
            }
            if opcode >= 0x80 {
                // Private records: skipped, as the specification asks; but this crate
                // never writes one, so in its own files one is a corrupt opcode.
                if self.rec.profile == SKYLOOP_PROFILE {
                    return Err(damage(
                        at,
                        format!(
                            "a private record (opcode {opcode:#04x}) in a {SKYLOOP_PROFILE} \
                             recording, which never holds one (a corrupt opcode?)"
                        ),
                    ));
                }
                self.unchecked.push((at, "private record"));
                pos = end;
                continue;
            }
            if opcode == op::ATTACHMENT {
                // Not written by this crate; skipped unparsed.
                pos = end;
                continue;
            }
            if opcode == op::CHUNK {
                if in_summary.is_some() {
                    return Err(damage(at, "a chunk after the data section's end"));
                }
                self.chunk(at, body)?;
                pos = end;
                continue;
            }
            let record = mcap::parse_record(opcode, body).map_err(|e| {
                damage(at, format!("unreadable record (opcode {opcode:#04x}): {e}"))
            })?;
            if let Some(len) = exact_len(&record) {
                if len != body.len() {
                    return Err(damage(
                        at,
                        format!(
                            "record (opcode {opcode:#04x}) of {} bytes holds {len} (a corrupt length?)",
                            body.len()
                        ),
                    ));
                }
            }
            match record {
                Record::Header(h) => {
                    if pos != MAGIC.len() {
                        return Err(damage(at, "a second header"));
                    }
                    self.unchecked.push((at, "header"));
                    self.rec.profile = h.profile;
                }
                Record::Schema { header, data } => {
                    if in_summary.is_none() {
                        self.unchecked.push((at, "schema"));
                    }
                    self.schema(at, header, &data)?;
                }
                Record::Channel(c) => {
                    if in_summary.is_none() {
                        self.unchecked.push((at, "channel"));
                    }
                    self.channel(at, c)?;
                }
                Record::Message { header, data } => {
                    if in_summary.is_some() {
                        return Err(damage(at, "a message after the data section's end"));
                    }
                    self.unchecked.push((at, "message outside a chunk"));
                    let topic = self.topic_of(at, header.channel_id)?;
                    let (message_encoding, schema_name) = self.formats[&header.channel_id].clone();
                    self.rec.messages.push(RecordedMessage {
                        topic,
                        log_time_ns: header.log_time,
                        publish_time_ns: header.publish_time,
                        sequence: header.sequence,
                        message_encoding,
                        schema_name,
                        data: data.into_owned(),
                    });
                }
                Record::MessageIndex(index) => {
                    if in_summary.is_some() {
                        return Err(damage(at, "a message index after the data section's end"));
                    }
                    self.message_index(at, index)?;
                }
                Record::Metadata(m) => {
                    if in_summary.is_some() {
                        return Err(damage(at, "metadata after the data section's end"));
                    }
                    self.unchecked.push((at, "metadata"));
                    self.rec.metadata.push((m.name, m.metadata));
                }
                Record::DataEnd(end_record) => {
                    if in_summary.is_some() {
                        return Err(damage(at, "a second data end"));
                    }
                    let saved = end_record.data_section_crc;
                    if saved != 0 {
                        let calculated = crc32fast::hash(&bytes[..pos]);
                        if calculated != saved {
                            return Err(self.unchecked_damage(at, saved, calculated));
                        }
                    }
                    in_summary = Some(end as u64);
                    self.check_summary(bytes, end)?;
                }
                // Indexes, statistics, summary offsets: not needed, but they must parse.
                _ => {}
            }
            pos = end;
        }
    }

    fn unchecked_damage(&self, at: u64, saved: u32, calculated: u32) -> Damage {
        let suspects: Vec<String> = self
            .unchecked
            .iter()
            .take(8)
            .map(|(offset, what)| format!("{what} at {offset}"))
            .collect();
        let offset = self.unchecked.first().map_or(at, |(offset, _)| *offset);
        damage(
            offset,
            format!(
                "the data section's CRC is {calculated:08x}, its data end (at {at}) says \
                 {saved:08x}: a record without a check of its own is corrupt ({}{})",
                suspects.join(", "),
                if self.unchecked.len() > 8 {
                    ", …"
                } else {
                    ""
                }
            ),
        )
    }

    /// Checks the summary section (from `start` to the footer) against the footer's CRC
    /// before it is walked, so that a corrupt length in it is blamed on the summary, not
    /// on wherever the framing goes astray. A file without an intact footer is left to
    /// the walk (it was cut, or the footer is the damage).
    fn check_summary(&self, bytes: &[u8], start: usize) -> Result<(), Damage> {
        const FOOTER_RECORD: usize = FRAME + 8 + 8 + 4;
        if bytes.len() < start + FOOTER_RECORD + MAGIC.len() || !bytes.ends_with(MAGIC) {
            return Ok(());
        }
        let footer_at = bytes.len() - MAGIC.len() - FOOTER_RECORD;
        let footer = &bytes[footer_at..bytes.len() - MAGIC.len()];
        if footer[0] != op::FOOTER || footer[1..FRAME] != 20u64.to_le_bytes() {
            return Ok(());
        }
        let u64_at = |i: usize| u64::from_le_bytes(footer[i..i + 8].try_into().expect("8 bytes"));
        let summary_start = u64_at(FRAME);
        let saved = u32::from_le_bytes(footer[FRAME + 16..].try_into().expect("4 bytes"));
        if saved == 0 || summary_start == 0 {
            return Ok(());
        }
        if summary_start != start as u64 {
            return Err(damage(
                footer_at as u64,
                format!("the footer puts the summary at {summary_start}, it starts at {start}"),
            ));
        }
        let calculated = crc32fast::hash(&bytes[start..footer_at + FRAME + 16]);
        if calculated != saved {
            return Err(damage(
                start as u64,
                format!(
                    "the summary section's CRC is {calculated:08x}, the footer says {saved:08x} \
                     (every message was read; the indexes and statistics are corrupt)"
                ),
            ));
        }
        Ok(())
    }

    fn footer(
        &mut self,
        bytes: &[u8],
        at: u64,
        body: &[u8],
        end: usize,
        in_summary: Option<u64>,
    ) -> Result<(), Damage> {
        let footer = match mcap::parse_record(op::FOOTER, body) {
            Ok(Record::Footer(f)) => f,
            Ok(_) => unreachable!("parse_record gives a footer for the footer's opcode"),
            Err(e) => return Err(damage(at, format!("unreadable footer: {e}"))),
        };
        let Some(summary_start) = in_summary else {
            return Err(damage(at, "a footer before the data section's end"));
        };
        if footer.summary_crc != 0 && footer.summary_start != 0 {
            if footer.summary_start != summary_start {
                return Err(damage(
                    at,
                    format!(
                        "the footer puts the summary at {}, it starts at {summary_start}",
                        footer.summary_start
                    ),
                ));
            }
            // From the summary's start through the footer's summary_offset_start.
            let crc_end = at as usize + FRAME + 16;
            let calculated = crc32fast::hash(&bytes[summary_start as usize..crc_end]);
            if calculated != footer.summary_crc {
                return Err(damage(
                    summary_start,
                    format!(
                        "the summary section's CRC is {calculated:08x}, the footer says {:08x}",
                        footer.summary_crc
                    ),
                ));
            }
        }
        let tail = &bytes[end..];
        if tail != MAGIC {
            return Err(damage(
                end as u64,
                if MAGIC.starts_with(tail) {
                    format!("the file ends {} bytes into the closing magic", tail.len())
                } else if tail.len() > MAGIC.len() && tail.starts_with(MAGIC) {
                    format!("{} bytes after the closing magic", tail.len() - MAGIC.len())
                } else {
                    "the footer is not followed by MCAP's closing magic".to_string()
                },
            ));
        }
        Ok(())
    }

    fn schema(
        &mut self,
        at: u64,
        header: mcap::records::SchemaHeader,
        data: &[u8],
    ) -> Result<(), Damage> {
        if header.id == 0 {
            return Err(damage(at, "a schema with id 0"));
        }
        let info = SchemaInfo {
            name: header.name,
            encoding: header.encoding,
            data: String::from_utf8_lossy(data).into_owned(),
        };
        match self.schemas.get(&header.id) {
            Some(known) if known.name != info.name || known.data != info.data => Err(damage(
                at,
                format!("schema {} redefined differently", header.id),
            )),
            Some(_) => Ok(()),
            None => {
                self.schemas.insert(header.id, info);
                Ok(())
            }
        }
    }

    fn channel(&mut self, at: u64, c: mcap::records::Channel) -> Result<(), Damage> {
        if let Some(topic) = self.channels.get(&c.id) {
            if *topic != c.topic {
                return Err(damage(
                    at,
                    format!("channel {} redefined differently", c.id),
                ));
            }
            return Ok(());
        }
        let (schema_name, schema_encoding, schema) = if c.schema_id == 0 {
            Default::default()
        } else {
            let s = self.schemas.get(&c.schema_id).ok_or_else(|| {
                damage(
                    at,
                    format!("channel {:?} names unknown schema {}", c.topic, c.schema_id),
                )
            })?;
            (s.name.clone(), s.encoding.clone(), s.data.clone())
        };
        self.channels.insert(c.id, c.topic.clone());
        self.formats.insert(
            c.id,
            (
                c.message_encoding.as_str().into(),
                schema_name.as_str().into(),
            ),
        );
        self.rec.channels.push(ChannelInfo {
            topic: c.topic,
            schema_name,
            schema_encoding,
            schema,
            message_encoding: c.message_encoding,
        });
        Ok(())
    }

    fn topic_of(&self, at: u64, channel_id: u16) -> Result<String, Damage> {
        self.channels
            .get(&channel_id)
            .cloned()
            .ok_or_else(|| damage(at, format!("a message on unknown channel {channel_id}")))
    }

    fn chunk(&mut self, at: u64, body: &[u8]) -> Result<(), Damage> {
        let (header, compressed) = match mcap::parse_record(op::CHUNK, body) {
            Ok(Record::Chunk { header, data }) => (header, data),
            Ok(_) => unreachable!("parse_record gives a chunk for the chunk's opcode"),
            Err(e) => return Err(damage(at, format!("unreadable chunk header: {e}"))),
        };
        // The record holds the header and the compressed data, nothing else.
        let header_len = 8 + 8 + 8 + 4 + 4 + header.compression.len() + 8;
        if body.len() != header_len + compressed.len() {
            return Err(damage(
                at,
                format!(
                    "chunk record of {} bytes holds a {header_len}-byte header and {} compressed bytes",
                    body.len(),
                    compressed.len()
                ),
            ));
        }
        if header.uncompressed_size > MAX_CHUNK_BYTES {
            return Err(damage(
                at,
                format!(
                    "chunk claims {} uncompressed bytes",
                    header.uncompressed_size
                ),
            ));
        }
        let data: Vec<u8> = match header.compression.as_str() {
            "" => compressed.to_vec(),
            "zstd" => {
                let mut out = Vec::with_capacity(header.uncompressed_size as usize);
                let decoder = zstd::stream::read::Decoder::new(&compressed[..])
                    .map_err(|e| damage(at, format!("chunk: zstd: {e}")))?;
                decoder
                    .take(header.uncompressed_size + 1)
                    .read_to_end(&mut out)
                    .map_err(|e| damage(at, format!("chunk does not decompress: {e}")))?;
                out
            }
            other => {
                return Err(damage(
                    at,
                    format!("chunk compressed with {other:?}, which this reader does not read"),
                ))
            }
        };
        if data.len() as u64 != header.uncompressed_size {
            return Err(damage(
                at,
                format!(
                    "chunk decompresses to {} bytes, its header says {}",
                    data.len(),
                    header.uncompressed_size
                ),
            ));
        }
        if header.uncompressed_crc != 0 {
            let calculated = crc32fast::hash(&data);
            if calculated != header.uncompressed_crc {
                return Err(damage(
                    at,
                    format!(
                        "chunk CRC is {calculated:08x}, its header says {:08x}",
                        header.uncompressed_crc
                    ),
                ));
            }
        }
        // The records inside; nothing of the chunk is kept unless all of it reads.
        let mut messages = Vec::new();
        let mut index: ChunkIndex = HashMap::new();
        let channels_before = self.rec.channels.len();
        let result = (|| -> Result<(), String> {
            let mut pos = 0;
            while pos < data.len() {
                let (opcode, body, end) =
                    frame(&data, pos).map_err(|d| format!("inside the chunk at {pos}: {d}"))?;
                let record = mcap::parse_record(opcode, body)
                    .map_err(|e| format!("inside the chunk at {pos}: unreadable record: {e}"))?;
                match record {
                    Record::Schema { header, data } => {
                        self.schema(at, header, &data).map_err(|d| d.detail)?;
                    }
                    Record::Channel(c) => self.channel(at, c).map_err(|d| d.detail)?,
                    Record::Message { header, data } => {
                        let topic = self.topic_of(at, header.channel_id).map_err(|d| d.detail)?;
                        let (message_encoding, schema_name) =
                            self.formats[&header.channel_id].clone();
                        index
                            .entry(header.channel_id)
                            .or_default()
                            .push((header.log_time, pos as u64));
                        messages.push(RecordedMessage {
                            topic,
                            log_time_ns: header.log_time,
                            publish_time_ns: header.publish_time,
                            sequence: header.sequence,
                            message_encoding,
                            schema_name,
                            data: data.into_owned(),
                        });
                    }
                    _ => {
                        return Err(format!(
                            "inside the chunk at {pos}: a record of opcode {opcode:#04x}, which no chunk holds"
                        ))
                    }
                }
                pos = end;
            }
            Ok(())
        })();
        if let Err(detail) = result {
            // The channels of a chunk that does not read are not trusted either (reading
            // stops here, so the parser's own maps need no undoing).
            self.rec.channels.truncate(channels_before);
            return Err(damage(at, detail));
        }
        for list in index.values_mut() {
            list.sort_unstable();
        }
        self.rec.messages.extend(messages);
        self.last_chunk = Some((at, index));
        Ok(())
    }

    fn message_index(&mut self, at: u64, index: mcap::records::MessageIndex) -> Result<(), Damage> {
        let Some((chunk_at, chunk)) = self.last_chunk.as_mut() else {
            return Err(damage(at, "a message index without a chunk before it"));
        };
        let mut entries: Vec<(u64, u64)> = index
            .records
            .iter()
            .map(|e| (e.log_time, e.offset))
            .collect();
        entries.sort_unstable();
        let expected = chunk.remove(&index.channel_id).unwrap_or_default();
        if expected == entries {
            Ok(())
        } else {
            Err(damage(
                at,
                format!(
                    "the message index of channel {} does not match the chunk at {chunk_at}",
                    index.channel_id
                ),
            ))
        }
    }
}
