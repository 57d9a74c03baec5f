//! The summary section of a finished file, read at open before the data section is
//! walked: the footer at the end of the file says where the summary starts and what its
//! CRC is. When the CRC checks out the summary gives two things the walk cannot get on its
//! own after a damage: the channels and schemas (the writer puts each in the chunk of its
//! first message only, so a damaged first chunk would leave every later message
//! nameless), and where the data section ends (a place to resume after a damage in the
//! last chunk). When the CRC does not check out, the walk blames the summary's start, as
//! it always did, instead of whatever its framing runs into. A file without an intact
//! footer (cut, still being written) has no summary: the walk alone decides.

use crate::framing::{parse_frame, FOOTER_AND_MAGIC_BYTES, FRAME_BYTES, MAGIC, MAX_RECORD_BYTES};
use mcap::records::{op, Record};
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};

/// A schema as the reader keeps it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct SchemaInfo {
    pub name: String,
    pub encoding: String,
    pub data: String,
}

/// What the footer and the summary say.
pub(crate) struct Summary {
    /// Where the summary starts, bytes (right after the data end record).
    pub start: u64,
    /// Where the footer record starts, bytes.
    pub footer_at: u64,
    /// Whether the summary's bytes (and its framing) match the footer's CRC.
    pub verified: bool,
    /// The CRC the footer gives, and the one calculated.
    pub saved_crc: u32,
    pub calculated_crc: u32,
    /// The summary's schemas and channels (empty unless `verified`).
    pub schemas: HashMap<u16, SchemaInfo>,
    pub channels: HashMap<u16, mcap::records::Channel>,
}

impl Summary {
    /// Where the data end record starts, bytes.
    pub fn data_end_at(&self) -> u64 {
        self.start - (FRAME_BYTES as u64 + 4)
    }
}

/// The summary of the file `file` of `file_len` bytes, if it has an intact footer that
/// gives one with a CRC; the file's position is left anywhere.
pub(crate) fn read_summary(file: &mut File, file_len: u64) -> std::io::Result<Option<Summary>> {
    if file_len < MAGIC.len() as u64 + FOOTER_AND_MAGIC_BYTES {
        return Ok(None);
    }
    let footer_at = file_len - FOOTER_AND_MAGIC_BYTES;
    file.seek(SeekFrom::Start(footer_at))?;
    let mut tail = [0u8; FOOTER_AND_MAGIC_BYTES as usize];
    file.read_exact(&mut tail)?;
    let (footer, magic) = tail.split_at(FOOTER_AND_MAGIC_BYTES as usize - MAGIC.len());
    let frame: &[u8; FRAME_BYTES] = footer[..FRAME_BYTES].try_into().expect("9 bytes");
    if magic != MAGIC || parse_frame(frame) != (op::FOOTER, 20) {
        return Ok(None);
    }
    let u64_at = |i: usize| u64::from_le_bytes(footer[i..i + 8].try_into().expect("8 bytes"));
    let start = u64_at(FRAME_BYTES);
    let saved_crc = u32::from_le_bytes(footer[FRAME_BYTES + 16..].try_into().expect("4 bytes"));
    let smallest_start = (MAGIC.len() + FRAME_BYTES + 4) as u64;
    if saved_crc == 0 || start < smallest_start || start > footer_at {
        return Ok(None);
    }
    file.seek(SeekFrom::Start(start))?;
    let mut reader = BufReader::with_capacity(64 * 1024, &mut *file);
    let mut hasher = crc32fast::Hasher::new();
    let mut schemas = HashMap::new();
    let mut channels = HashMap::new();
    let mut pos = start;
    let mut framed = true;
    let mut body = Vec::new();
    while pos < footer_at {
        let mut frame = [0u8; FRAME_BYTES];
        if footer_at - pos < FRAME_BYTES as u64 {
            framed = false;
            break;
        }
        reader.read_exact(&mut frame)?;
        hasher.update(&frame);
        let (opcode, len) = parse_frame(&frame);
        if len > footer_at - pos - FRAME_BYTES as u64 || len > MAX_RECORD_BYTES {
            framed = false;
            break;
        }
        body.resize(len as usize, 0);
        reader.read_exact(&mut body)?;
        hasher.update(&body);
        match mcap::parse_record(opcode, &body) {
            Ok(Record::Schema { header, data }) => {
                schemas.insert(
                    header.id,
                    SchemaInfo {
                        name: header.name,
                        encoding: header.encoding,
                        data: String::from_utf8_lossy(&data).into_owned(),
                    },
                );
            }
            Ok(Record::Channel(c)) => {
                channels.insert(c.id, c);
            }
            _ => {}
        }
        pos += FRAME_BYTES as u64 + len;
    }
    hasher.update(&footer[..FRAME_BYTES + 16]);
    let calculated_crc = hasher.finalize();
    let verified = framed && calculated_crc == saved_crc;
    if !verified {
        schemas.clear();
        channels.clear();
    }
    Ok(Some(Summary {
        start,
        footer_at,
        verified,
        saved_crc,
        calculated_crc,
        schemas,
        channels,
    }))
}
