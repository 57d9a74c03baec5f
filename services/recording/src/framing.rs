//! The MCAP record framing the streaming reader walks by itself (opcode u8, length u64
//! LE, body): the constants, the limits that keep a corrupt length from exhausting memory,
//! and the exact body length of the records that have no slack, so that a corrupt length
//! that still parses is caught. Shared by [`crate::chunk`], [`crate::summary`] and
//! [`crate::stream`].

use mcap::records::{op, Record};
use std::collections::BTreeMap;

/// MCAP's magic, at the start and at the end of a file.
pub(crate) const MAGIC: &[u8] = mcap::MAGIC;
/// The profile of the recordings this crate writes (by convention: the writer takes any).
pub(crate) const SKYLOOP_PROFILE: &str = "skyloop";
/// Opcode and length of a record, bytes.
pub(crate) const FRAME_BYTES: usize = 9;
/// Largest uncompressed chunk accepted, bytes (a corrupt size must not exhaust memory).
pub(crate) const MAX_CHUNK_BYTES: u64 = 1 << 30;
/// Largest body of any other record that is read into memory to be parsed, bytes
/// (metadata, message indexes, summary records; this crate's are a few kB). Attachments
/// and private records are skipped without being held.
pub(crate) const MAX_RECORD_BYTES: u64 = 64 << 20;
/// The fixed part of a chunk's header: start and end time, uncompressed size, CRC, the
/// compression string's length, the compressed size; bytes.
pub(crate) const CHUNK_HEADER_FIXED_BYTES: usize = 8 + 8 + 8 + 4 + 4 + 8;
/// Footer record (frame, summary start, summary offset start, summary CRC) and the
/// closing magic, bytes.
pub(crate) const FOOTER_AND_MAGIC_BYTES: u64 = (FRAME_BYTES + 8 + 8 + 4) as u64 + 8;

/// The opcode and body length of a frame.
pub(crate) fn parse_frame(frame: &[u8; FRAME_BYTES]) -> (u8, u64) {
    let mut len = [0u8; 8];
    len.copy_from_slice(&frame[1..]);
    (frame[0], u64::from_le_bytes(len))
}

/// The record of `data` at `pos` (inside a chunk): its opcode, its body and where the
/// next one starts; or why its framing does not fit.
pub(crate) fn frame_in(data: &[u8], pos: usize) -> Result<(u8, &[u8], usize), String> {
    let left = data.len() - pos;
    if left < FRAME_BYTES {
        return Err(format!(
            "{left} bytes left, too few for a record's opcode and length"
        ));
    }
    let mut frame = [0u8; FRAME_BYTES];
    frame.copy_from_slice(&data[pos..pos + FRAME_BYTES]);
    let (opcode, len) = parse_frame(&frame);
    if len > (left - FRAME_BYTES) as u64 {
        return Err(format!(
            "record (opcode {opcode:#04x}) of {len} bytes runs past the end ({} bytes left)",
            left - FRAME_BYTES
        ));
    }
    let end = pos + FRAME_BYTES + len as usize;
    Ok((opcode, &data[pos + FRAME_BYTES..end], end))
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
pub(crate) fn exact_len(record: &Record<'_>) -> Option<usize> {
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

/// Whether `opcode` is one of MCAP's records or a private one (≥ 0x80).
pub(crate) fn is_valid_opcode(opcode: u8) -> bool {
    (op::HEADER..=op::DATA_END).contains(&opcode) || opcode >= 0x80
}
