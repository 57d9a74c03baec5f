//! [`RecordingWriter`]: records to an MCAP file, zstd-compressed chunks, each message in
//! the [`MessageEncoding`] of its [`WriterOptions`].

use crate::encoding::{EncodingError, MessageEncoding};
use crate::records::{schema_of, Gap, Recordable, GAP_SCHEMA, GAP_TOPIC};
use crate::RecordingError;
use mcap::records::MessageHeader as McapHeader;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Uncompressed bytes after which a chunk is closed by default. A tick of the loop
/// (Measurement, Truth, Estimate, Command) is ≈ 1.8 kB of CDR (≈ 5.7 kB of JSON), so a
/// chunk holds ≈ 0.55 s at 1 kHz (≈ 170 ms of JSON).
pub const CHUNK_BYTES: u64 = 1024 * 1024;
/// Log time after which a chunk is closed whatever its size, ns: a recording that is
/// killed loses at most this much of its end (plus what arrived since the last write).
pub const CHUNK_SPAN_NS: u64 = 1_000_000_000;
/// The zstd level of the chunks by default.
pub const ZSTD_LEVEL: u32 = 1;
/// Schema encoding of the JSON channels (and of "/gaps" in every recording).
pub const SCHEMA_ENCODING: &str = crate::encoding::JSON_SCHEMA_ENCODING;
/// Message encoding of the JSON channels (and of "/gaps" in every recording).
pub const MESSAGE_ENCODING: &str = crate::encoding::JSON_ENCODING;

/// How a [`RecordingWriter`] encodes and compresses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriterOptions {
    /// The messages' encoding (the gaps of "/gaps" are JSON in every recording).
    pub encoding: MessageEncoding,
    /// zstd level of the chunks (1–22).
    pub zstd_level: u32,
    /// Uncompressed bytes of message records after which a chunk is closed.
    pub chunk_bytes: u64,
}

impl Default for WriterOptions {
    /// CDR, zstd level 1, chunks of [`CHUNK_BYTES`]: the cheapest in CPU and in bytes of
    /// the candidates measured (benches/encoding.rs, docs/results.md "Recording cost").
    fn default() -> Self {
        Self {
            encoding: MessageEncoding::default(),
            zstd_level: ZSTD_LEVEL,
            chunk_bytes: CHUNK_BYTES,
        }
    }
}

/// A file that counts how far it reaches (the writer seeks back to fill in chunk headers).
struct CountingFile {
    inner: BufWriter<File>,
    position: u64,
    end: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.position += n as u64;
        self.end.fetch_max(self.position, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for CountingFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.position = self.inner.seek(pos)?;
        Ok(self.position)
    }
}

/// Writes one MCAP recording: each message as its record ([`Recordable`]) on its topic,
/// in the [`MessageEncoding`] of the writer's options, each channel registered on first use
/// with the record's schema generated from the record type (CDR: message encoding `cdr`,
/// schema encoding `ros2msg`, [`crate::ros2msg`]; JSON: `json` and `jsonschema`, a JSON
/// Schema; Foxglove and PlotJuggler read both), chunks compressed with zstd. Gaps
/// ("/gaps") are JSON in every recording: they are rare, and readers take them as JSON.
///
/// **Files.** The recording is written to `<path>.part` and renamed to `path` by
/// [`RecordingWriter::finish`]; a file named `path` is therefore complete, with its
/// summary and indexes. A `.part` file is readable ([`crate::read_recording`]) up to its
/// last complete chunk: a chunk is closed, and flushed to the file, after
/// [`WriterOptions::chunk_bytes`] of records or when a message comes [`CHUNK_SPAN_NS`] of log time after the chunk's first,
/// whichever comes first, so a recorder that is killed loses at most ≈ 1 s (at 1 kHz,
/// ≈ 0.2 s of JSON: a chunk is ≈ 180 ticks). [`RecordingWriter::flush`] closes a chunk at once (call it when
/// the loop goes quiet, or before a risky step).
///
/// Compression runs on the calling thread (no zstd worker threads), so that the
/// recorder never competes with the loop's pinned cores with more than its own thread.
/// zstd level 1 by default: it was both faster and smaller than the crate's default on
/// JSON ticks, and the cheapest per second of recording on CDR ticks too
/// (benches/encoding.rs).
pub struct RecordingWriter {
    writer: mcap::Writer<CountingFile>,
    part: PathBuf,
    path: PathBuf,
    end: Arc<AtomicU64>,
    options: WriterOptions,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, u16>,
    /// Log time of the open chunk's first message.
    chunk_first_log_ns: Option<u64>,
    /// Bytes of message records in the open chunk.
    chunk_bytes: u64,
    buffer: Vec<u8>,
}

/// Opcode, length and header of a message record.
const MESSAGE_RECORD_OVERHEAD: u64 = 9 + 2 + 4 + 8 + 8;

/// The temporary name of the recording `path` while it is being written.
pub fn part_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".part");
    PathBuf::from(name)
}

impl RecordingWriter {
    /// Starts the recording `path` (written as `<path>.part` until
    /// [`RecordingWriter::finish`]) with the MCAP header's `profile` (e.g. "skyloop"), with
    /// the default [`WriterOptions`].
    pub fn create(path: &Path, profile: &str) -> Result<Self, RecordingError> {
        Self::create_with(path, profile, WriterOptions::default())
    }

    /// [`RecordingWriter::create`] with `options`.
    pub fn create_with(
        path: &Path,
        profile: &str,
        options: WriterOptions,
    ) -> Result<Self, RecordingError> {
        let part = part_path(path);
        let file = File::create(&part).map_err(|source| RecordingError::Io {
            path: part.clone(),
            source,
        })?;
        let end = Arc::new(AtomicU64::new(0));
        let out = CountingFile {
            inner: BufWriter::with_capacity(64 * 1024, file),
            position: 0,
            end: end.clone(),
        };
        let writer = mcap::WriteOptions::new()
            .profile(profile)
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .compression_level(options.zstd_level)
            // Chunks are closed here, by size and by time (see `put`).
            .chunk_size(None)
            .create(out)
            .map_err(|e| RecordingError::mcap(&part, e))?;
        Ok(Self {
            writer,
            part,
            path: path.to_path_buf(),
            end,
            options,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            chunk_first_log_ns: None,
            chunk_bytes: 0,
            buffer: Vec::with_capacity(8 * 1024),
        })
    }

    /// The options it writes with.
    pub fn options(&self) -> WriterOptions {
        self.options
    }

    /// The file being written (`<path>.part`).
    pub fn part_path(&self) -> &Path {
        &self.part
    }

    /// Records `msg` on [`Recordable::TOPIC`] at `log_time_ns` (the recorder's clock when
    /// it took the message); MCAP `sequence` is the tick as u32, `publish_time` the
    /// message's publish stamp.
    pub fn write<M: Recordable>(
        &mut self,
        msg: &M,
        log_time_ns: u64,
    ) -> Result<(), RecordingError> {
        self.write_on(M::TOPIC, msg, log_time_ns)
    }

    /// [`RecordingWriter::write`] on another topic, with `M`'s schema: the events of one
    /// source ([`crate::event_topic`]), what-if channels like "/whatif/command".
    pub fn write_on<M: Recordable>(
        &mut self,
        topic: &str,
        msg: &M,
        log_time_ns: u64,
    ) -> Result<(), RecordingError> {
        let encoding = if M::JSON_ONLY {
            MessageEncoding::Json
        } else {
            self.options.encoding
        };
        let channel = self.channel(topic, M::SCHEMA, encoding, || match encoding {
            MessageEncoding::Json => {
                serde_json::to_vec(&crate::records::json_schema::<M>()).map_err(EncodingError::from)
            }
            MessageEncoding::Cdr => crate::ros2msg::ros2msg_schema::<M::Record>()
                .map(String::into_bytes)
                .map_err(EncodingError::from),
        })?;
        encoding
            .encode(&msg.to_record(), &mut self.buffer)
            .map_err(|e| RecordingError::encoding(topic, e))?;
        self.put(channel, msg.tick() as u32, log_time_ns, msg.publish_ns())
    }

    /// Records a gap on "/gaps" (schema "skyloop.Gap"); `sequence` is its first tick as
    /// u32.
    pub fn write_gap(&mut self, gap: &Gap, log_time_ns: u64) -> Result<(), RecordingError> {
        let channel = self.channel(GAP_TOPIC, GAP_SCHEMA, MessageEncoding::Json, || {
            serde_json::to_vec(&schema_of::<Gap>(GAP_SCHEMA)).map_err(EncodingError::from)
        })?;
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, gap)
            .map_err(|e| RecordingError::json(GAP_TOPIC, e))?;
        self.put(channel, gap.first_tick as u32, log_time_ns, 0)
    }

    /// Writes an MCAP metadata record `name` (e.g. the run's configuration and options).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), RecordingError> {
        // The mcap crate closes the open chunk before a metadata record.
        self.chunk_first_log_ns = None;
        self.chunk_bytes = 0;
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata: entries.clone(),
            })
            .map_err(|e| RecordingError::mcap(&self.part, e))
    }

    /// Closes the current chunk and flushes it to the file (the writer does so itself after
    /// [`WriterOptions::chunk_bytes`] or [`CHUNK_SPAN_NS`]).
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.chunk_first_log_ns = None;
        self.chunk_bytes = 0;
        self.writer
            .flush()
            .map_err(|e| RecordingError::mcap(&self.part, e))
    }

    /// Bytes written to the file so far (compressed; the open chunk's part of it as far as
    /// zstd has emitted it): for rotating recordings by size.
    pub fn bytes_written(&self) -> u64 {
        self.end.load(Ordering::Relaxed)
    }

    /// Closes the recording (last chunk, summary, indexes, footer), syncs it to disk and
    /// renames it to its final name; returns its size in bytes.
    pub fn finish(mut self) -> Result<u64, RecordingError> {
        self.writer
            .finish()
            .map_err(|e| RecordingError::mcap(&self.part, e))?;
        let out = self.writer.into_inner();
        let io = |source| RecordingError::Io {
            path: self.part.clone(),
            source,
        };
        let file = out.inner.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        drop(file);
        std::fs::rename(&self.part, &self.path).map_err(|source| RecordingError::Io {
            path: self.path.clone(),
            source,
        })?;
        Ok(size)
    }

    fn channel(
        &mut self,
        topic: &str,
        schema: &'static str,
        encoding: MessageEncoding,
        schema_text: impl FnOnce() -> Result<Vec<u8>, EncodingError>,
    ) -> Result<u16, RecordingError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let schema_name = encoding.schema_name(schema);
        let schema_id = match self.schemas.get(&schema_name) {
            Some(&id) => id,
            None => {
                let text = schema_text().map_err(|e| RecordingError::encoding(topic, e))?;
                let id = self
                    .writer
                    .add_schema(&schema_name, encoding.schema_encoding(), &text)
                    .map_err(|e| RecordingError::mcap(&self.part, e))?;
                self.schemas.insert(schema_name, id);
                id
            }
        };
        let id = self
            .writer
            .add_channel(
                schema_id,
                topic,
                encoding.message_encoding(),
                &BTreeMap::new(),
            )
            .map_err(|e| RecordingError::mcap(&self.part, e))?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    fn put(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
    ) -> Result<(), RecordingError> {
        match self.chunk_first_log_ns {
            Some(first) if log_time.saturating_sub(first) >= CHUNK_SPAN_NS => self.flush()?,
            _ => {}
        }
        self.chunk_first_log_ns.get_or_insert(log_time);
        self.writer
            .write_to_known_channel(
                &McapHeader {
                    channel_id,
                    sequence,
                    log_time,
                    publish_time,
                },
                &self.buffer,
            )
            .map_err(|e| RecordingError::mcap(&self.part, e))?;
        self.chunk_bytes += MESSAGE_RECORD_OVERHEAD + self.buffer.len() as u64;
        if self.chunk_bytes >= self.options.chunk_bytes {
            self.flush()?;
        }
        Ok(())
    }
}
