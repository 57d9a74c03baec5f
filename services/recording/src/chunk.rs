//! One chunk checked on its own, as the streaming reader needs it: the chunk record's body
//! (header, compressed data) is held alone, decompressed and checked — its exact length,
//! its uncompressed size, its CRC, the framing of every record inside — and only then are
//! its records given back. Nothing here knows about the rest of the file: which channel a
//! message is on is resolved by [`crate::stream`].
//!
//! [`plausible_chunk_header`] is the cheap test the reader runs on every byte it scans
//! after a damage, before it reads a candidate chunk whole.

use crate::framing::{
    frame_in, parse_frame, CHUNK_HEADER_FIXED_BYTES, FRAME_BYTES, MAX_CHUNK_BYTES,
};
use mcap::records::{op, Record};
use std::io::Read;

/// A record inside a chunk that passed every check.
pub(crate) enum InnerRecord {
    /// A schema: its id, name, encoding and text.
    Schema {
        id: u16,
        name: String,
        encoding: String,
        data: String,
    },
    /// A channel.
    Channel(mcap::records::Channel),
    /// A message, with where it starts in the uncompressed chunk (bytes).
    Message {
        header: mcap::records::MessageHeader,
        data: Vec<u8>,
        offset_in_chunk: u64,
    },
}

/// A chunk that passed every check.
pub(crate) struct CheckedChunk {
    /// Its records, in order.
    pub records: Vec<InnerRecord>,
    /// Whether its CRC was checked (a CRC of 0 means "not computed").
    pub crc_checked: bool,
}

/// Checks the body of a chunk record and gives back its records; or why it is damaged.
/// `data` is where the chunk is decompressed: the reader passes the same buffer for every
/// chunk, so its pages are touched once per file instead of fresh pages faulted in (and
/// zeroed by the kernel) for every chunk.
pub(crate) fn check_chunk(body: &[u8], data: &mut Vec<u8>) -> Result<CheckedChunk, String> {
    let (header, compressed) = match mcap::parse_record(op::CHUNK, body) {
        Ok(Record::Chunk { header, data }) => (header, data),
        Ok(_) => unreachable!("parse_record gives a chunk for the chunk's opcode"),
        Err(e) => return Err(format!("unreadable chunk header: {e}")),
    };
    // The record holds the header and the compressed data, nothing else.
    let header_len = CHUNK_HEADER_FIXED_BYTES + header.compression.len();
    if body.len() != header_len + compressed.len() {
        return Err(format!(
            "chunk record of {} bytes holds a {header_len}-byte header and {} compressed bytes",
            body.len(),
            compressed.len()
        ));
    }
    if header.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "chunk claims {} uncompressed bytes",
            header.uncompressed_size
        ));
    }
    data.clear();
    match header.compression.as_str() {
        "" => data.extend_from_slice(&compressed),
        "zstd" => {
            data.reserve(header.uncompressed_size as usize);
            let decoder = zstd::stream::read::Decoder::new(&compressed[..])
                .map_err(|e| format!("chunk: zstd: {e}"))?;
            decoder
                .take(header.uncompressed_size + 1)
                .read_to_end(data)
                .map_err(|e| format!("chunk does not decompress: {e}"))?;
        }
        other => {
            return Err(format!(
                "chunk compressed with {other:?}, which this reader does not read"
            ))
        }
    }
    let data = &data[..];
    if data.len() as u64 != header.uncompressed_size {
        return Err(format!(
            "chunk decompresses to {} bytes, its header says {}",
            data.len(),
            header.uncompressed_size
        ));
    }
    if header.uncompressed_crc != 0 {
        let calculated = crc32fast::hash(data);
        if calculated != header.uncompressed_crc {
            return Err(format!(
                "chunk CRC is {calculated:08x}, its header says {:08x}",
                header.uncompressed_crc
            ));
        }
    }
    let mut records = Vec::new();
    let mut pos = 0;
    while pos < data.len() {
        let (opcode, body, end) =
            frame_in(data, pos).map_err(|d| format!("inside the chunk at {pos}: {d}"))?;
        let record = mcap::parse_record(opcode, body)
            .map_err(|e| format!("inside the chunk at {pos}: unreadable record: {e}"))?;
        records.push(match record {
            Record::Schema { header, data } => InnerRecord::Schema {
                id: header.id,
                name: header.name,
                encoding: header.encoding,
                data: String::from_utf8_lossy(&data).into_owned(),
            },
            Record::Channel(c) => InnerRecord::Channel(c),
            Record::Message { header, data } => InnerRecord::Message {
                header,
                data: data.into_owned(),
                offset_in_chunk: pos as u64,
            },
            _ => {
                return Err(format!(
                "inside the chunk at {pos}: a record of opcode {opcode:#04x}, which no chunk holds"
            ))
            }
        });
        pos = end;
    }
    Ok(CheckedChunk {
        records,
        crc_checked: header.uncompressed_crc != 0,
    })
}

/// The header length and compressed size a chunk body starting with `head` (its first
/// bytes, up to 64) claims, and its uncompressed size; `None` if `head` is too short to
/// say. Lets the reader refuse a chunk whose length field disagrees with its header
/// before it holds the body.
pub(crate) fn claimed_sizes(head: &[u8]) -> Option<(u64, u64, u64)> {
    let u64_at = |i: usize| -> Option<u64> {
        Some(u64::from_le_bytes(head.get(i..i + 8)?.try_into().ok()?))
    };
    let compression_len = u32::from_le_bytes(head.get(28..32)?.try_into().ok()?) as usize;
    let compressed = u64_at(32 + compression_len)?;
    Some((
        (CHUNK_HEADER_FIXED_BYTES + compression_len) as u64,
        compressed,
        u64_at(16)?,
    ))
}

/// Whether `bytes` (read at some offset of the file, `room_bytes` before its end) start
/// like a chunk record that this reader would trust after a damage: opcode 0x06, a body
/// length that fits the file, a header whose compressed size accounts for exactly that
/// length, a compression it reads, a plausible uncompressed size and a CRC. Gives the
/// body length. `bytes` needs 64 bytes (fewer near the end of the file).
pub(crate) fn plausible_chunk_header(bytes: &[u8], room_bytes: u64) -> Option<u64> {
    let frame: &[u8; FRAME_BYTES] = bytes.get(..FRAME_BYTES)?.try_into().ok()?;
    let (opcode, len) = parse_frame(frame);
    if opcode != op::CHUNK
        || len < CHUNK_HEADER_FIXED_BYTES as u64
        || len > room_bytes.saturating_sub(FRAME_BYTES as u64)
    {
        return None;
    }
    let h = &bytes[FRAME_BYTES..];
    let u64_at =
        |i: usize| -> Option<u64> { Some(u64::from_le_bytes(h.get(i..i + 8)?.try_into().ok()?)) };
    let u32_at =
        |i: usize| -> Option<u32> { Some(u32::from_le_bytes(h.get(i..i + 4)?.try_into().ok()?)) };
    let (start_ns, end_ns, uncompressed) = (u64_at(0)?, u64_at(8)?, u64_at(16)?);
    let crc = u32_at(24)?;
    let compression_len = u32_at(28)? as usize;
    if compression_len > 16 {
        return None;
    }
    let compression = h.get(32..32 + compression_len)?;
    let compressed = u64_at(32 + compression_len)?;
    let plausible = start_ns <= end_ns
        && uncompressed <= MAX_CHUNK_BYTES
        && crc != 0
        && (compression == b"zstd" || compression.is_empty())
        && (CHUNK_HEADER_FIXED_BYTES + compression_len) as u64 + compressed == len;
    plausible.then_some(len)
}
