//! [`RecordingStream`]: an MCAP recording read record by record through a buffered
//! file, one chunk in memory at a time, so that a 10-minute recording (≈ 5 GB of JSON)
//! costs the memory of its largest chunk (≈ 1 MiB of JSON as this crate writes them),
//! not of the file; and a damaged file costs what is damaged, not everything after it.
//!
//! **What is checked.** MCAP's magic first (8 bytes: anything else is
//! [`RecordingError::NotMcap`] before another byte is read). Then every record's framing
//! (opcode u8, length u64 LE) against the file's length; every chunk is decompressed and
//! checked on its own (its exact length, its uncompressed size, its CRC, the framing of
//! every record inside, and the message indexes that follow it) before any of its
//! messages is given out; the other records must parse to exactly their length; the data
//! section's CRC (in its data end) and the summary's CRC (in the footer) are checked as
//! the walk reaches them.
//!
//! **Damage.** A record that fails a check is a [`StreamItem::Damage`] with its offset
//! and the reason, and costs that record: the reader then scans forward, byte by byte,
//! for the next record that validates as a chunk — opcode 0x06, a length that fits the
//! file, a header whose compressed size accounts for that length exactly, a compression
//! it reads, a non-zero CRC — reads it whole and resumes there only if it passes every
//! check a chunk gets; a candidate that fails is passed over silently. A verified
//! summary (see below) also says where the data section ends, and the scan resumes there
//! when no chunk comes before it. A file cut anywhere yields everything before the cut
//! and one damage; a corrupt chunk in the middle costs that chunk.
//!
//! **Trust after damage.** A chunk is trusted on its own check: its CRC. Records that
//! carry no check of their own — the header, metadata, schemas, channels and messages
//! outside chunks — are trusted as they always were: only when the framing reaches them
//! from the start of the file or from the end of a chunk that passed its checks, and
//! only when they parse to exactly their length. Before any damage, the data end's CRC
//! confirms them afterwards or blames them (its damage names the first of them); after a
//! damage nothing can confirm them any more, so a consumer that needs certainty must
//! treat metadata read after a damage as unconfirmed. A record reached only by the scan
//! is never trusted unless it is a chunk that passes its checks.
//!
//! **Channels.** The writer defines each channel (and its schema) once, in the chunk of
//! the channel's first message. When that chunk is damaged, a finished file's summary
//! still has them: at open the reader reads the footer at the end of the file and, if
//! the summary's CRC checks out, keeps its channels and schemas to name messages whose
//! channel no readable record of the data section defined. A message on a channel that
//! neither defines is skipped, with one damage per chunk that says how many were.
//!
//! **Memory.** One chunk's compressed body, its decompressed data and its messages; a
//! 64 kB scan window; the schemas and channels; a few counters. Nothing grows with the
//! file (a test with a counting allocator holds it to that).

use crate::chunk::{check_chunk, claimed_sizes, plausible_chunk_header, CheckedChunk, InnerRecord};
use crate::framing::{
    exact_len, is_valid_opcode, parse_frame, FRAME_BYTES, MAGIC, MAX_CHUNK_BYTES, MAX_RECORD_BYTES,
    SKYLOOP_PROFILE,
};
use crate::reader::{ChannelInfo, Damage, RecordedMessage};
use crate::summary::{read_summary, SchemaInfo, Summary};
use crate::RecordingError;
use mcap::records::{op, Record};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One thing read from a recording, in file order.
#[derive(Debug, Clone, PartialEq)]
pub enum StreamItem {
    /// A metadata record: its name and entries.
    Metadata {
        /// Its name (`skyloop`, `started/plant`, `recording`, …).
        name: String,
        /// Its entries.
        entries: BTreeMap<String, String>,
    },
    /// A channel, the first time it is seen (before any message on it).
    Channel(ChannelInfo),
    /// A message of a chunk that passed its checks (or outside any chunk).
    Message(RecordedMessage),
    /// Something that could not be read or trusted, and what it cost.
    Damage(Damage),
}

/// How often the progress callback is called, bytes of the file.
const PROGRESS_EVERY_BYTES: u64 = 1 << 20;
/// Bytes scanned at a time after a damage.
const SCAN_WINDOW_BYTES: usize = 64 * 1024;
/// Bytes a candidate chunk header needs (frame, fixed header, a compression name of at
/// most 16 bytes): a candidate is only judged with this many bytes in the window.
const CANDIDATE_BYTES: usize = 64;
/// Records without a check of their own that a data-section CRC damage names.
const SUSPECTS_NAMED: usize = 8;

/// A channel as the reader resolves messages with it.
struct KnownChannel {
    topic: String,
    message_encoding: Arc<str>,
    schema_name: Arc<str>,
}

/// Which section the walk is in; its CRC so far.
enum Section {
    /// The data section; its CRC so far (`None` once a damage made it uncheckable).
    Data(Option<crc32fast::Hasher>),
    /// The summary section from its start, and its CRC so far.
    Summary { start: u64, crc: crc32fast::Hasher },
}

/// What the reader does next.
enum Phase {
    /// Reads the record at the current position.
    Walk,
    /// Scans for a chunk from this offset.
    Resync { from: u64 },
    /// Nothing more.
    Done,
}

/// The messages of the last chunk by channel: (log time, offset in the chunk), for
/// checking the message indexes that follow it.
type ChunkIndex = HashMap<u16, Vec<(u64, u64)>>;

/// A progress callback: bytes read so far and the file's length.
pub type ProgressFn = Box<dyn FnMut(u64, u64) + Send>;

/// An MCAP recording read as a stream of [`StreamItem`]s (see the module doc for what is
/// checked and what damage costs). Use [`RecordingStream::next_item`] or iterate.
pub struct RecordingStream {
    path: PathBuf,
    reader: BufReader<File>,
    file_len_bytes: u64,
    /// Offset of the reader in the file, bytes.
    pos: u64,
    phase: Phase,
    section: Section,
    profile: String,
    summary: Option<Summary>,
    schemas: HashMap<u16, SchemaInfo>,
    channels: HashMap<u16, KnownChannel>,
    last_chunk: Option<(u64, ChunkIndex)>,
    /// The first records before the data end that carry no check of their own (offset,
    /// what), and how many there are.
    unchecked: Vec<(u64, &'static str)>,
    unchecked_count: u64,
    pending: VecDeque<StreamItem>,
    damage_count: u64,
    progress: Option<ProgressFn>,
    progress_reported_bytes: u64,
    scratch: Vec<u8>,
    /// A chunk record's body and its decompressed data: kept from chunk to chunk (a fresh
    /// buffer of megabytes per chunk cost a page fault per 4 KiB: 64,000 faults per minute
    /// of recording, about a fifth of a one-minute file's export).
    chunk_body: Vec<u8>,
    chunk_data: Vec<u8>,
}

impl std::fmt::Debug for RecordingStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingStream")
            .field("path", &self.path)
            .field("file_len_bytes", &self.file_len_bytes)
            .field("pos", &self.pos)
            .field("damage_count", &self.damage_count)
            .finish_non_exhaustive()
    }
}

fn damage(offset: u64, detail: impl Into<String>) -> Damage {
    Damage {
        offset,
        detail: detail.into(),
    }
}

impl RecordingStream {
    /// Opens the recording `path`: checks MCAP's magic (its first 8 bytes) and reads the
    /// footer and summary at its end if it has them. Fails when the file cannot be opened
    /// or read, is a directory ([`RecordingError::IsDirectory`]), or does not start with
    /// MCAP's magic ([`RecordingError::NotMcap`]); a file shorter than the magic that
    /// starts like it gives one damage and nothing else.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(io)?;
        if meta.is_dir() {
            return Err(RecordingError::IsDirectory {
                path: path.to_path_buf(),
            });
        }
        let mut file = File::open(path).map_err(io)?;
        let file_len_bytes = file.metadata().map_err(io)?.len();
        let mut magic = [0u8; 8];
        let got = read_up_to(&mut file, &mut magic).map_err(io)?;
        let mut pending = VecDeque::new();
        let mut phase = Phase::Walk;
        let mut damage_count = 0;
        if got < MAGIC.len() || &magic[..] != MAGIC {
            if got < MAGIC.len() && MAGIC.starts_with(&magic[..got]) {
                pending.push_back(StreamItem::Damage(damage(
                    0,
                    format!("the file ends after {got} bytes, inside MCAP's magic"),
                )));
                phase = Phase::Done;
                damage_count = 1;
            } else {
                return Err(RecordingError::NotMcap {
                    path: path.to_path_buf(),
                });
            }
        }
        let summary = if matches!(phase, Phase::Done) {
            None
        } else {
            read_summary(&mut file, file_len_bytes).map_err(io)?
        };
        file.seek(SeekFrom::Start(MAGIC.len() as u64)).map_err(io)?;
        Ok(Self {
            path: path.to_path_buf(),
            reader: BufReader::with_capacity(256 * 1024, file),
            file_len_bytes,
            pos: MAGIC.len() as u64,
            phase,
            section: Section::Data(Some(crc32fast::Hasher::new_with_initial_len(
                crc32fast::hash(MAGIC),
                MAGIC.len() as u64,
            ))),
            profile: String::new(),
            summary,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            last_chunk: None,
            unchecked: Vec::new(),
            unchecked_count: 0,
            pending,
            damage_count,
            progress: None,
            progress_reported_bytes: 0,
            scratch: Vec::new(),
            chunk_body: Vec::new(),
            chunk_data: Vec::new(),
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's length when it was opened, bytes (a file still being written is read
    /// up to there).
    pub fn file_len_bytes(&self) -> u64 {
        self.file_len_bytes
    }

    /// How far into the file the reader is, bytes.
    pub fn bytes_read(&self) -> u64 {
        self.pos.min(self.file_len_bytes)
    }

    /// The MCAP header's profile (`skyloop` for this crate's files; empty until the
    /// header was read, or if it was unreadable).
    pub fn profile(&self) -> &str {
        &self.profile
    }

    /// Damages given out so far.
    pub fn damage_count(&self) -> u64 {
        self.damage_count
    }

    /// Calls `progress(bytes_read, file_len_bytes)` every MiB of the file and at its end.
    pub fn set_progress(&mut self, progress: ProgressFn) {
        self.progress = Some(progress);
    }

    /// The next item of the file, `None` at its end. An error only when the file cannot
    /// be read any more (an I/O error other than its end).
    pub fn next_item(&mut self) -> Result<Option<StreamItem>, RecordingError> {
        loop {
            if let Some(item) = self.pending.pop_front() {
                return Ok(Some(item));
            }
            let step = match self.phase {
                Phase::Done => {
                    self.report_progress(true);
                    return Ok(None);
                }
                Phase::Walk => self.walk_one(),
                Phase::Resync { from } => self.resync(from),
            };
            match step {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                    // The file got shorter while it was read.
                    let at = self.pos;
                    self.fail_final(damage(
                        at,
                        "the file ends here, before the length it had when it was opened",
                    ));
                }
                Err(source) => {
                    self.phase = Phase::Done;
                    return Err(RecordingError::Io {
                        path: self.path.clone(),
                        source,
                    });
                }
            }
            self.report_progress(false);
        }
    }

    fn report_progress(&mut self, at_end: bool) {
        let Some(progress) = self.progress.as_mut() else {
            return;
        };
        let read = self.pos.min(self.file_len_bytes);
        if at_end || read >= self.progress_reported_bytes + PROGRESS_EVERY_BYTES {
            self.progress_reported_bytes = read;
            progress(
                if at_end { self.file_len_bytes } else { read },
                self.file_len_bytes,
            );
        }
    }

    /// A damage at the record at `at`; the scan for the next chunk starts after it.
    fn fail(&mut self, d: Damage, record_at: u64) {
        self.damage_count += 1;
        self.pending.push_back(StreamItem::Damage(d));
        self.last_chunk = None;
        if let Section::Data(crc) = &mut self.section {
            *crc = None;
        }
        self.phase = Phase::Resync {
            from: record_at + 1,
        };
    }

    /// A damage after which nothing can follow (the file's end).
    fn fail_final(&mut self, d: Damage) {
        self.damage_count += 1;
        self.pending.push_back(StreamItem::Damage(d));
        self.phase = Phase::Done;
    }

    fn hash(&mut self, bytes: &[u8]) {
        match &mut self.section {
            Section::Data(Some(crc)) => crc.update(bytes),
            Section::Data(None) => {}
            Section::Summary { crc, .. } => crc.update(bytes),
        }
    }

    fn read_exact(&mut self, buf: &mut [u8]) -> std::io::Result<()> {
        self.reader.read_exact(buf)?;
        self.pos += buf.len() as u64;
        Ok(())
    }

    fn seek(&mut self, to: u64) -> std::io::Result<()> {
        self.reader.seek(SeekFrom::Start(to))?;
        self.pos = to;
        Ok(())
    }

    /// Reads `len` bytes of body, hashed, through the scratch buffer, keeping none.
    fn skip_body(&mut self, len: u64) -> std::io::Result<()> {
        let mut left = len;
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.resize(SCAN_WINDOW_BYTES, 0);
        while left > 0 {
            let n = left.min(scratch.len() as u64) as usize;
            self.read_exact(&mut scratch[..n])?;
            self.hash(&scratch[..n]);
            left -= n as u64;
        }
        self.scratch = scratch;
        Ok(())
    }

    /// The chunk buffer, taken out to be filled, `len_bytes` long (zeroed; its capacity
    /// kept from the chunks before). Give it back to `chunk_body` when done.
    fn chunk_buffer(&mut self, len_bytes: usize) -> Vec<u8> {
        let mut body = std::mem::take(&mut self.chunk_body);
        body.clear();
        body.resize(len_bytes, 0);
        body
    }

    fn in_summary(&self) -> bool {
        matches!(self.section, Section::Summary { .. })
    }

    fn note_unchecked(&mut self, at: u64, what: &'static str) {
        if !self.in_summary() {
            if self.unchecked.len() <= SUSPECTS_NAMED {
                self.unchecked.push((at, what));
            }
            self.unchecked_count += 1;
        }
    }

    /// Reads the record at the current position.
    fn walk_one(&mut self) -> std::io::Result<()> {
        let at = self.pos;
        let left = self.file_len_bytes.saturating_sub(at);
        if left == 0 {
            self.fail_final(damage(
                at,
                "the file ends here without a footer (the recording was not finished)",
            ));
            return Ok(());
        }
        if left < FRAME_BYTES as u64 {
            self.fail_final(damage(
                at,
                format!("{left} bytes left, too few for a record's opcode and length"),
            ));
            return Ok(());
        }
        let mut frame = [0u8; FRAME_BYTES];
        self.read_exact(&mut frame)?;
        let (opcode, len) = parse_frame(&frame);
        if opcode == op::CHUNK && len == u64::MAX {
            self.fail(
                damage(
                    at,
                    "a chunk that was still being written (the writer had not filled in its length)",
                ),
                at,
            );
            return Ok(());
        }
        let room = left - FRAME_BYTES as u64;
        if len > room {
            self.fail(
                damage(
                    at,
                    format!(
                        "record (opcode {opcode:#04x}) of {len} bytes runs past the end ({room} bytes left)"
                    ),
                ),
                at,
            );
            return Ok(());
        }
        if !is_valid_opcode(opcode) {
            self.fail(
                damage(at, format!("no MCAP record has opcode {opcode:#04x}")),
                at,
            );
            return Ok(());
        }
        if at == MAGIC.len() as u64 && opcode != op::HEADER {
            self.fail(damage(at, "the first record is not a header"), at);
            return Ok(());
        }
        if opcode == op::FOOTER {
            return self.footer(at, &frame, len);
        }
        if opcode != op::DATA_END {
            self.hash(&frame);
        }
        if opcode >= 0x80 {
            // Private records: skipped, as the specification asks; but this crate never
            // writes one, so in its own files one is a corrupt opcode.
            if self.profile == SKYLOOP_PROFILE {
                self.fail(
                    damage(
                        at,
                        format!(
                            "a private record (opcode {opcode:#04x}) in a {SKYLOOP_PROFILE} \
                             recording, which never holds one (a corrupt opcode?)"
                        ),
                    ),
                    at,
                );
                return Ok(());
            }
            self.note_unchecked(at, "private record");
            return self.skip_body(len);
        }
        if opcode == op::ATTACHMENT {
            // Not written by this crate; skipped unparsed.
            return self.skip_body(len);
        }
        if opcode == op::CHUNK {
            if self.in_summary() {
                self.fail(damage(at, "a chunk after the data section's end"), at);
                return Ok(());
            }
            if len > MAX_CHUNK_BYTES {
                self.fail(damage(at, format!("a chunk record of {len} bytes")), at);
                return Ok(());
            }
            // Its header first: a length field that disagrees with it is refused before
            // the body is held (a corrupt length must not cost memory).
            let mut body = self.chunk_buffer(len.min(CANDIDATE_BYTES as u64) as usize);
            self.read_exact(&mut body)?;
            self.hash(&body);
            if let Some((header_len, compressed, uncompressed)) = claimed_sizes(&body) {
                if header_len.saturating_add(compressed) != len || uncompressed > MAX_CHUNK_BYTES {
                    self.chunk_body = body;
                    self.fail(
                        damage(
                            at,
                            format!(
                                "chunk record of {len} bytes holds a {header_len}-byte header and \
                                 {compressed} compressed bytes of {uncompressed} uncompressed"
                            ),
                        ),
                        at,
                    );
                    return Ok(());
                }
            }
            let head = body.len();
            body.resize(len as usize, 0);
            self.read_exact(&mut body[head..])?;
            self.hash(&body[head..]);
            let checked = check_chunk(&body, &mut self.chunk_data);
            self.chunk_body = body;
            match checked {
                Ok(checked) => self.take_chunk(at, checked),
                Err(detail) => self.fail(damage(at, detail), at),
            }
            return Ok(());
        }
        if len > MAX_RECORD_BYTES {
            self.fail(
                damage(
                    at,
                    format!("a record (opcode {opcode:#04x}) of {len} bytes, more than any this reader holds"),
                ),
                at,
            );
            return Ok(());
        }
        let mut body = vec![0u8; len as usize];
        self.read_exact(&mut body)?;
        if opcode != op::DATA_END {
            self.hash(&body);
        }
        self.record(at, opcode, &body);
        Ok(())
    }

    /// A record other than a chunk, a footer, an attachment or a private record.
    fn record(&mut self, at: u64, opcode: u8, body: &[u8]) {
        let record = match mcap::parse_record(opcode, body) {
            Ok(r) => r,
            Err(e) => {
                return self.fail(
                    damage(at, format!("unreadable record (opcode {opcode:#04x}): {e}")),
                    at,
                )
            }
        };
        if let Some(len) = exact_len(&record) {
            if len != body.len() {
                return self.fail(
                    damage(
                        at,
                        format!(
                            "record (opcode {opcode:#04x}) of {} bytes holds {len} (a corrupt length?)",
                            body.len()
                        ),
                    ),
                    at,
                );
            }
        }
        let end = self.pos;
        let result = match record {
            Record::Header(h) => {
                if at != MAGIC.len() as u64 {
                    Err("a second header".to_string())
                } else {
                    self.note_unchecked(at, "header");
                    self.profile = h.profile;
                    Ok(())
                }
            }
            Record::Schema { header, data } => {
                self.note_unchecked(at, "schema");
                let info = SchemaInfo {
                    name: header.name,
                    encoding: header.encoding,
                    data: String::from_utf8_lossy(&data).into_owned(),
                };
                self.check_schema(header.id, &info, &HashMap::new())
                    .map(|new| {
                        if new {
                            self.schemas.insert(header.id, info);
                        }
                    })
            }
            Record::Channel(c) => {
                self.note_unchecked(at, "channel");
                self.check_channel(&c, &HashMap::new(), &HashMap::new())
                    .map(|info| {
                        if let Some(info) = info {
                            self.adopt_channel(c.id, info);
                        }
                    })
            }
            Record::Message { header, data } => {
                if self.in_summary() {
                    Err("a message after the data section's end".to_string())
                } else {
                    self.note_unchecked(at, "message outside a chunk");
                    match self.resolve_channel(header.channel_id, &HashMap::new()) {
                        Some((topic, message_encoding, schema_name)) => {
                            self.pending.push_back(StreamItem::Message(RecordedMessage {
                                topic,
                                log_time_ns: header.log_time,
                                publish_time_ns: header.publish_time,
                                sequence: header.sequence,
                                data: data.into_owned(),
                                chunk_offset: at,
                                message_encoding,
                                schema_name,
                            }));
                            Ok(())
                        }
                        None => Err(format!(
                            "a message on unknown channel {}",
                            header.channel_id
                        )),
                    }
                }
            }
            Record::MessageIndex(index) => {
                if self.in_summary() {
                    Err("a message index after the data section's end".to_string())
                } else {
                    self.message_index(index)
                }
            }
            Record::Metadata(m) => {
                if self.in_summary() {
                    Err("metadata after the data section's end".to_string())
                } else {
                    self.note_unchecked(at, "metadata");
                    self.pending.push_back(StreamItem::Metadata {
                        name: m.name,
                        entries: m.metadata,
                    });
                    Ok(())
                }
            }
            Record::DataEnd(end_record) => {
                return self.data_end(at, end, end_record.data_section_crc)
            }
            // Indexes, statistics, summary offsets: not needed, but they must parse.
            _ => Ok(()),
        };
        if let Err(detail) = result {
            self.fail(damage(at, detail), at);
        }
    }

    fn data_end(&mut self, at: u64, end: u64, saved: u32) {
        let crc = match &mut self.section {
            Section::Summary { .. } => return self.fail(damage(at, "a second data end"), at),
            Section::Data(crc) => crc.take(),
        };
        if let (Some(crc), true) = (crc, saved != 0) {
            let calculated = crc.finalize();
            if calculated != saved {
                let d = self.unchecked_damage(at, saved, calculated);
                return self.fail(d, at);
            }
        }
        self.section = Section::Summary {
            start: end,
            crc: crc32fast::Hasher::new(),
        };
        if let Some(summary) = &self.summary {
            if summary.start != end {
                let d = damage(
                    summary.footer_at,
                    format!(
                        "the footer puts the summary at {}, it starts at {end}",
                        summary.start
                    ),
                );
                return self.fail(d, at);
            }
            if !summary.verified {
                let d = damage(
                    end,
                    format!(
                        "the summary section's CRC is {:08x}, the footer says {:08x} \
                         (every message was read; the indexes and statistics are corrupt)",
                        summary.calculated_crc, summary.saved_crc
                    ),
                );
                self.fail_final(d);
            }
        }
    }

    fn unchecked_damage(&self, at: u64, saved: u32, calculated: u32) -> Damage {
        let suspects: Vec<String> = self
            .unchecked
            .iter()
            .take(SUSPECTS_NAMED)
            .map(|(offset, what)| format!("{what} at {offset}"))
            .collect();
        let offset = self.unchecked.first().map_or(at, |(offset, _)| *offset);
        damage(
            offset,
            format!(
                "the data section's CRC is {calculated:08x}, its data end (at {at}) says \
                 {saved:08x}: a record without a check of its own is corrupt ({}{})",
                suspects.join(", "),
                if self.unchecked_count > SUSPECTS_NAMED as u64 {
                    ", …"
                } else {
                    ""
                }
            ),
        )
    }

    fn footer(&mut self, at: u64, frame: &[u8; FRAME_BYTES], len: u64) -> std::io::Result<()> {
        if len > MAX_RECORD_BYTES {
            self.fail(damage(at, format!("a footer of {len} bytes")), at);
            return Ok(());
        }
        let mut body = vec![0u8; len as usize];
        self.read_exact(&mut body)?;
        let footer = match mcap::parse_record(op::FOOTER, &body) {
            Ok(Record::Footer(f)) => f,
            Ok(_) => unreachable!("parse_record gives a footer for the footer's opcode"),
            Err(e) => {
                self.fail(damage(at, format!("unreadable footer: {e}")), at);
                return Ok(());
            }
        };
        let (summary_start, calculated) = match &mut self.section {
            Section::Data(_) => {
                self.fail(damage(at, "a footer before the data section's end"), at);
                return Ok(());
            }
            Section::Summary { start, crc } => {
                // From the summary's start through the footer's summary_offset_start.
                let mut crc = crc.clone();
                crc.update(frame);
                crc.update(&body[..body.len().min(16)]);
                (*start, crc.finalize())
            }
        };
        if footer.summary_crc != 0 && footer.summary_start != 0 {
            if footer.summary_start != summary_start {
                self.fail(
                    damage(
                        at,
                        format!(
                            "the footer puts the summary at {}, it starts at {summary_start}",
                            footer.summary_start
                        ),
                    ),
                    at,
                );
                return Ok(());
            }
            if calculated != footer.summary_crc {
                self.fail_final(damage(
                    summary_start,
                    format!(
                        "the summary section's CRC is {calculated:08x}, the footer says {:08x}",
                        footer.summary_crc
                    ),
                ));
                return Ok(());
            }
        }
        let end = self.pos;
        let rest = self.file_len_bytes - end;
        let mut tail = [0u8; 9];
        let n = rest.min(9) as usize;
        self.read_exact(&mut tail[..n])?;
        let tail = &tail[..n];
        if rest == MAGIC.len() as u64 && tail == MAGIC {
            self.phase = Phase::Done;
            return Ok(());
        }
        self.fail_final(damage(
            end,
            if rest < MAGIC.len() as u64 && MAGIC.starts_with(tail) {
                format!("the file ends {rest} bytes into the closing magic")
            } else if rest > MAGIC.len() as u64 && tail.starts_with(MAGIC) {
                format!(
                    "{} bytes after the closing magic",
                    rest - MAGIC.len() as u64
                )
            } else {
                "the footer is not followed by MCAP's closing magic".to_string()
            },
        ));
        Ok(())
    }

    /// Whether schema `id` is new (`Ok(true)`), already known the same (`Ok(false)`), or
    /// a conflict; `pending` holds the schemas of the chunk being read.
    fn check_schema(
        &self,
        id: u16,
        info: &SchemaInfo,
        pending: &HashMap<u16, SchemaInfo>,
    ) -> Result<bool, String> {
        if id == 0 {
            return Err("a schema with id 0".into());
        }
        match self.schemas.get(&id).or_else(|| pending.get(&id)) {
            Some(known) if known.name != info.name || known.data != info.data => {
                Err(format!("schema {id} redefined differently"))
            }
            Some(_) => Ok(false),
            None => Ok(true),
        }
    }

    /// The [`ChannelInfo`] of a channel not seen before (`Ok(None)`: seen, the same), or a
    /// conflict.
    fn check_channel(
        &self,
        c: &mcap::records::Channel,
        pending_schemas: &HashMap<u16, SchemaInfo>,
        pending_channels: &HashMap<u16, KnownChannel>,
    ) -> Result<Option<ChannelInfo>, String> {
        if let Some(known) = self
            .channels
            .get(&c.id)
            .or_else(|| pending_channels.get(&c.id))
        {
            if known.topic != c.topic {
                return Err(format!("channel {} redefined differently", c.id));
            }
            return Ok(None);
        }
        let schema = if c.schema_id == 0 {
            None
        } else {
            let summary_schemas = self.summary.as_ref().map(|s| &s.schemas);
            Some(
                self.schemas
                    .get(&c.schema_id)
                    .or_else(|| pending_schemas.get(&c.schema_id))
                    .or_else(|| summary_schemas.and_then(|s| s.get(&c.schema_id)))
                    .ok_or_else(|| {
                        format!("channel {:?} names unknown schema {}", c.topic, c.schema_id)
                    })?,
            )
        };
        Ok(Some(ChannelInfo {
            topic: c.topic.clone(),
            schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
            schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
            schema: schema.map(|s| s.data.clone()).unwrap_or_default(),
            message_encoding: c.message_encoding.clone(),
        }))
    }

    fn adopt_channel(&mut self, id: u16, info: ChannelInfo) {
        self.channels.insert(
            id,
            KnownChannel {
                topic: info.topic.clone(),
                message_encoding: Arc::from(info.message_encoding.as_str()),
                schema_name: Arc::from(info.schema_name.as_str()),
            },
        );
        self.pending.push_back(StreamItem::Channel(info));
    }

    /// The topic and encoding of channel `id`: defined in the data section, in the chunk
    /// being read (`pending`), or (adopted now) in the verified summary.
    fn resolve_channel(
        &mut self,
        id: u16,
        pending: &HashMap<u16, KnownChannel>,
    ) -> Option<(String, Arc<str>, Arc<str>)> {
        if let Some(c) = self.channels.get(&id).or_else(|| pending.get(&id)) {
            return Some((
                c.topic.clone(),
                c.message_encoding.clone(),
                c.schema_name.clone(),
            ));
        }
        let c = self.summary.as_ref()?.channels.get(&id)?.clone();
        let info = self.check_channel(&c, &HashMap::new(), pending).ok()??;
        self.adopt_channel(id, info);
        let c = &self.channels[&id];
        Some((
            c.topic.clone(),
            c.message_encoding.clone(),
            c.schema_name.clone(),
        ))
    }

    /// A chunk that passed its own checks: its schemas and channels must agree with the
    /// ones known; its messages are given out, except those on channels nothing defines.
    fn take_chunk(&mut self, at: u64, chunk: CheckedChunk) {
        let mut schemas: HashMap<u16, SchemaInfo> = HashMap::new();
        let mut channels: HashMap<u16, KnownChannel> = HashMap::new();
        let mut channel_infos: Vec<(u16, ChannelInfo)> = Vec::new();
        let mut messages = Vec::new();
        let mut index: ChunkIndex = HashMap::new();
        let mut nameless: BTreeMap<u16, u64> = BTreeMap::new();
        for record in chunk.records {
            let checked = match record {
                InnerRecord::Schema {
                    id,
                    name,
                    encoding,
                    data,
                } => {
                    let info = SchemaInfo {
                        name,
                        encoding,
                        data,
                    };
                    self.check_schema(id, &info, &schemas).map(|new| {
                        if new {
                            schemas.insert(id, info);
                        }
                    })
                }
                InnerRecord::Channel(c) => {
                    self.check_channel(&c, &schemas, &channels).map(|info| {
                        if let Some(info) = info {
                            channels.insert(
                                c.id,
                                KnownChannel {
                                    topic: info.topic.clone(),
                                    message_encoding: Arc::from(info.message_encoding.as_str()),
                                    schema_name: Arc::from(info.schema_name.as_str()),
                                },
                            );
                            channel_infos.push((c.id, info));
                        }
                    })
                }
                InnerRecord::Message {
                    header,
                    data,
                    offset_in_chunk,
                } => {
                    index
                        .entry(header.channel_id)
                        .or_default()
                        .push((header.log_time, offset_in_chunk));
                    match self.resolve_channel(header.channel_id, &channels) {
                        Some((topic, message_encoding, schema_name)) => {
                            messages.push(RecordedMessage {
                                topic,
                                log_time_ns: header.log_time,
                                publish_time_ns: header.publish_time,
                                sequence: header.sequence,
                                data,
                                chunk_offset: at,
                                message_encoding,
                                schema_name,
                            })
                        }
                        None => *nameless.entry(header.channel_id).or_default() += 1,
                    }
                    Ok(())
                }
            };
            if let Err(detail) = checked {
                // Nothing of the chunk is given out (channels the summary lent for it stay
                // known: the summary's CRC vouches for them).
                return self.fail(damage(at, detail), at);
            }
        }
        for list in index.values_mut() {
            list.sort_unstable();
        }
        self.schemas.extend(schemas);
        for (id, info) in channel_infos {
            self.adopt_channel(id, info);
        }
        self.pending
            .extend(messages.into_iter().map(StreamItem::Message));
        self.last_chunk = Some((at, index));
        if !nameless.is_empty() {
            let count: u64 = nameless.values().sum();
            let ids: Vec<String> = nameless.keys().map(|id| id.to_string()).collect();
            self.damage_count += 1;
            self.pending.push_back(StreamItem::Damage(damage(
                at,
                format!(
                    "{count} message(s) of this chunk on channel(s) {}, which no readable record \
                     defines (its definition was in a damaged chunk): skipped",
                    ids.join(", ")
                ),
            )));
        }
    }

    fn message_index(&mut self, index: mcap::records::MessageIndex) -> Result<(), String> {
        let Some((chunk_at, chunk)) = self.last_chunk.as_mut() else {
            return Err("a message index without a chunk before it".into());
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
            Err(format!(
                "the message index of channel {} does not match the chunk at {chunk_at}",
                index.channel_id
            ))
        }
    }

    /// Scans from `from` for a chunk that passes every check and resumes after it; or at
    /// the data end of a verified summary; or ends.
    fn resync(&mut self, from: u64) -> std::io::Result<()> {
        let data_end_at = self
            .summary
            .as_ref()
            .filter(|s| s.verified)
            .map(|s| s.data_end_at())
            .filter(|&d| d >= from);
        let limit = data_end_at.unwrap_or(self.file_len_bytes);
        let Some((candidate, len)) = self.scan(from, limit)? else {
            match data_end_at {
                Some(d) => {
                    self.seek(d)?;
                    self.phase = Phase::Walk;
                }
                None => {
                    self.seek(self.file_len_bytes)?;
                    self.phase = Phase::Done;
                }
            }
            return Ok(());
        };
        self.seek(candidate + FRAME_BYTES as u64)?;
        let mut body = self.chunk_buffer(len as usize);
        self.read_exact(&mut body)?;
        let checked = check_chunk(&body, &mut self.chunk_data);
        self.chunk_body = body;
        match checked {
            Ok(checked) if checked.crc_checked => {
                // Resumes after it (a chunk that checks but contradicts the channels known
                // is a damage of its own, and the scan goes on after it).
                self.phase = Phase::Walk;
                self.take_chunk(candidate, checked);
            }
            _ => {
                self.phase = Phase::Resync {
                    from: candidate + 1,
                }
            }
        }
        Ok(())
    }

    /// The first offset in `from..limit` where a plausible chunk header starts, and its
    /// body length.
    fn scan(&mut self, from: u64, limit: u64) -> std::io::Result<Option<(u64, u64)>> {
        let mut window = std::mem::take(&mut self.scratch);
        window.resize(SCAN_WINDOW_BYTES, 0);
        let mut start = from;
        let found = loop {
            if start >= limit {
                break None;
            }
            self.seek(start)?;
            let want = (self.file_len_bytes - start).min(window.len() as u64) as usize;
            self.read_exact(&mut window[..want])?;
            let at_file_end = start + want as u64 == self.file_len_bytes;
            let judged = if at_file_end {
                want
            } else {
                want.saturating_sub(CANDIDATE_BYTES)
            };
            let mut hit = None;
            for (i, &byte) in window[..judged].iter().enumerate() {
                let offset = start + i as u64;
                if offset >= limit {
                    break;
                }
                if byte != op::CHUNK {
                    continue;
                }
                if let Some(len) =
                    plausible_chunk_header(&window[i..want], self.file_len_bytes - offset)
                {
                    hit = Some((offset, len));
                    break;
                }
            }
            if hit.is_some() || at_file_end {
                break hit;
            }
            start += judged.max(1) as u64;
        };
        self.scratch = window;
        Ok(found)
    }
}

impl Iterator for RecordingStream {
    type Item = Result<StreamItem, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_item().transpose()
    }
}

/// Reads into `buf` until it is full or the file ends; how many bytes it read.
fn read_up_to(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match file.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}
