//! The FMU archive, read into memory once and checked before anything is taken out of it.
//!
//! The controller hands over a file it opened and checked (location, owner, mode). Its
//! bytes are read once, bounded by [`FmuLimits::max_archive_bytes`], and hashed; from
//! then on only the copy in memory is used, so truncating or rewriting the file changes
//! nothing. Every entry of the central directory is checked — even one that would never
//! be extracted — and the whole FMU is refused for the first that breaks a rule: an unsafe
//! name (absolute, `..`, backslash, NUL), a symlink, an encrypted entry, a duplicate name,
//! a declared size or compression ratio over the limits; then the sizes as actually
//! decompressed are checked again while reading (through `take(limit + 1)`: a declared
//! size is never trusted), entry by entry and in total.

use crate::{FmuError, FmuLimits};
use sha2::{Digest, Sha256};
use std::collections::HashSet;
use std::fs::File;
use std::io::{Cursor, Read, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use zip::{CompressionMethod, ZipArchive};

/// The archive's bytes, shared by the zip reader and the central-directory walk without
/// a copy.
#[derive(Clone)]
struct Bytes(Arc<Vec<u8>>);

impl AsRef<[u8]> for Bytes {
    fn as_ref(&self) -> &[u8] {
        &self.0
    }
}

/// The archive's modelDescription entry.
pub const MODEL_DESCRIPTION: &str = "modelDescription.xml";

/// Unix file-type bits, and the symlink type.
const S_IFMT: u32 = 0o170_000;
const S_IFLNK: u32 = 0o120_000;

/// Bytes decompressed per read.
const CHUNK_BYTES: usize = 64 * 1024;

/// An FMU archive in memory whose entries passed the checks of the module doc.
pub(crate) struct Archive {
    fmu: PathBuf,
    zip: ZipArchive<Cursor<Bytes>>,
    sha256_hex: String,
    limits: FmuLimits,
    /// Bytes decompressed so far (against [`FmuLimits::max_total_bytes`]).
    decompressed: u64,
}

impl Archive {
    /// Reads `file` (named `fmu` in messages) into memory and checks every entry.
    pub(crate) fn read(file: &File, fmu: &Path, limits: &FmuLimits) -> Result<Self, FmuError> {
        let bytes = read_bounded(file, fmu, limits.max_archive_bytes)?;
        let sha256_hex = hex(&Sha256::digest(&bytes));
        Self::from_bytes(bytes, sha256_hex, fmu, limits)
    }

    fn from_bytes(
        bytes: Vec<u8>,
        sha256_hex: String,
        fmu: &Path,
        limits: &FmuLimits,
    ) -> Result<Self, FmuError> {
        let damaged = |reason: String| FmuError::DamagedArchive {
            fmu: fmu.to_path_buf(),
            reason,
        };
        // The entry count of the end record, before the zip reader builds a table of
        // them: a hostile count costs nothing.
        if let Some(declared) = declared_entry_count(&bytes) {
            if declared > limits.max_entries as u64 {
                return Err(FmuError::TooManyEntries {
                    fmu: fmu.to_path_buf(),
                    entries: usize::try_from(declared).unwrap_or(usize::MAX),
                    max_entries: limits.max_entries,
                });
            }
        }
        let bytes = Bytes(Arc::new(bytes));
        let zip = ZipArchive::new(Cursor::new(bytes.clone())).map_err(|e| {
            damaged(format!(
                "{e} (not a zip archive, truncated, or its central directory is corrupt)"
            ))
        })?;
        let mut archive = Self {
            fmu: fmu.to_path_buf(),
            zip,
            sha256_hex,
            limits: *limits,
            decompressed: 0,
        };
        archive.check_duplicates(bytes.as_ref())?;
        archive.check_entries()?;
        Ok(archive)
    }

    /// SHA-256 of the archive's bytes, lowercase hex.
    pub(crate) fn sha256_hex(&self) -> &str {
        &self.sha256_hex
    }

    /// The FMU file.
    pub(crate) fn fmu(&self) -> &Path {
        &self.fmu
    }

    /// Every entry name, in central-directory order.
    pub(crate) fn names(&self) -> impl Iterator<Item = &str> {
        self.zip.file_names()
    }

    /// The content of the entry `name`, at most `limit` bytes (and within the entry and
    /// total limits); `None` if there is no such entry.
    pub(crate) fn read_entry(
        &mut self,
        name: &str,
        limit: u64,
    ) -> Result<Option<Vec<u8>>, FmuError> {
        let Some(index) = self.zip.index_for_name(name) else {
            return Ok(None);
        };
        let mut out = Vec::new();
        self.stream_entry(index, limit, &mut out)?;
        Ok(Some(out))
    }

    /// Decompresses entry `index` into `sink`, at most `limit` bytes (and within the
    /// entry and total limits), reading through `take` so that a size the header declares
    /// falsely is caught; returns the bytes written.
    pub(crate) fn stream_entry(
        &mut self,
        index: usize,
        limit: u64,
        sink: &mut dyn Write,
    ) -> Result<u64, FmuError> {
        let limit = limit.min(self.limits.max_entry_bytes);
        let fmu = self.fmu.clone();
        let max_total = self.limits.max_total_bytes;
        let mut entry = self
            .zip
            .by_index(index)
            .map_err(|e| FmuError::DamagedArchive {
                fmu: fmu.clone(),
                reason: format!("entry {index}: {e}"),
            })?;
        let name = entry.name().to_string();
        let declared = entry.size();
        if declared > limit {
            return Err(FmuError::EntryTooLarge {
                fmu,
                entry: name,
                size_bytes: declared,
                max_bytes: limit,
            });
        }
        let mut reader = (&mut entry).take(declared + 1);
        let mut chunk = vec![0u8; CHUNK_BYTES];
        let mut written = 0u64;
        loop {
            let n = match reader.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(FmuError::DamagedArchive {
                        fmu,
                        reason: format!("entry `{name}`: {e}"),
                    })
                }
            };
            written += n as u64;
            self.decompressed += n as u64;
            if written > declared {
                return Err(FmuError::EntryLargerThanDeclared {
                    fmu,
                    entry: name,
                    declared_bytes: declared,
                });
            }
            if self.decompressed > max_total {
                return Err(FmuError::TotalTooLarge {
                    fmu,
                    total_bytes: self.decompressed,
                    max_bytes: max_total,
                });
            }
            sink.write_all(&chunk[..n])
                .map_err(|e| FmuError::Resources {
                    fmu: fmu.clone(),
                    dir: PathBuf::from(&name),
                    source: e,
                })?;
        }
        Ok(written)
    }

    /// The indices and names of the entries under `prefix` (e.g. `resources/`), with
    /// whether each is a directory.
    pub(crate) fn entries_under(&self, prefix: &str) -> Vec<(usize, String, bool)> {
        self.zip
            .file_names()
            .filter(|n| n.starts_with(prefix))
            .filter_map(|n| {
                let index = self.zip.index_for_name(n)?;
                Some((index, n.to_string(), n.ends_with('/')))
            })
            .collect()
    }

    /// Names in the central directory, walked record by record: the zip reader keeps only
    /// one entry per name, so a duplicate is visible only here.
    fn check_duplicates(&self, bytes: &[u8]) -> Result<(), FmuError> {
        let mut seen = HashSet::new();
        let mut pos = usize::try_from(self.zip.central_directory_start()).unwrap_or(usize::MAX);
        let mut records = 0usize;
        while let Some(header) = bytes.get(pos..pos.saturating_add(46)) {
            if header[..4] != *b"PK\x01\x02" {
                break;
            }
            records += 1;
            if records > self.limits.max_entries {
                return Err(FmuError::TooManyEntries {
                    fmu: self.fmu.clone(),
                    entries: records,
                    max_entries: self.limits.max_entries,
                });
            }
            let field = |at: usize| usize::from(u16::from_le_bytes([header[at], header[at + 1]]));
            let (name_len, extra_len, comment_len) = (field(28), field(30), field(32));
            let Some(name) = bytes.get(pos + 46..pos + 46 + name_len) else {
                break;
            };
            if !seen.insert(name) {
                return Err(FmuError::DuplicateEntry {
                    fmu: self.fmu.clone(),
                    entry: display_name(name),
                });
            }
            pos += 46 + name_len + extra_len + comment_len;
        }
        Ok(())
    }

    /// The per-entry checks of the module doc, on the central directory's metadata.
    fn check_entries(&mut self) -> Result<(), FmuError> {
        let fmu = self.fmu.clone();
        let limits = self.limits;
        let mut declared_total = 0u64;
        for index in 0..self.zip.len() {
            let entry = self
                .zip
                .by_index_raw(index)
                .map_err(|e| FmuError::DamagedArchive {
                    fmu: fmu.clone(),
                    reason: format!("entry {index}: {e}"),
                })?;
            let name = display_name(entry.name_raw());
            if let Some(reason) = unsafe_name(entry.name_raw()) {
                return Err(FmuError::UnsafeEntryName {
                    fmu,
                    entry: name,
                    reason,
                });
            }
            if entry.unix_mode().is_some_and(|m| m & S_IFMT == S_IFLNK) {
                return Err(FmuError::SymlinkEntry { fmu, entry: name });
            }
            if entry.encrypted() {
                return Err(FmuError::EncryptedEntry { fmu, entry: name });
            }
            let method = entry.compression();
            if !matches!(
                method,
                CompressionMethod::Stored | CompressionMethod::Deflated
            ) {
                return Err(FmuError::UnsupportedCompression {
                    fmu,
                    entry: name,
                    method: method.to_string(),
                });
            }
            let size = entry.size();
            if size > limits.max_entry_bytes {
                return Err(FmuError::EntryTooLarge {
                    fmu,
                    entry: name,
                    size_bytes: size,
                    max_bytes: limits.max_entry_bytes,
                });
            }
            let compressed = entry.compressed_size();
            if size > limits.ratio_applies_above_bytes {
                let ratio = size as f64 / compressed.max(1) as f64;
                if ratio > limits.max_ratio {
                    return Err(FmuError::CompressionRatio {
                        fmu,
                        entry: name,
                        size_bytes: size,
                        compressed_bytes: compressed,
                        ratio,
                        max_ratio: limits.max_ratio,
                    });
                }
            }
            declared_total = declared_total.saturating_add(size);
        }
        if declared_total > limits.max_total_bytes {
            return Err(FmuError::TotalTooLarge {
                fmu,
                total_bytes: declared_total,
                max_bytes: limits.max_total_bytes,
            });
        }
        Ok(())
    }
}

/// Reads all of `file` from its start (whatever its position), refusing more than
/// `max_bytes`: the size is checked first, then at most `max_bytes + 1` bytes are read
/// (the file may have grown since).
fn read_bounded(file: &File, fmu: &Path, max_bytes: u64) -> Result<Vec<u8>, FmuError> {
    let read_error = |source| FmuError::Read {
        fmu: fmu.to_path_buf(),
        source,
    };
    let too_large = |size_bytes| FmuError::ArchiveTooLarge {
        fmu: fmu.to_path_buf(),
        size_bytes,
        max_bytes,
    };
    let size = file.metadata().map_err(read_error)?.len();
    if size > max_bytes {
        return Err(too_large(size));
    }
    let cap = usize::try_from(max_bytes.saturating_add(1)).unwrap_or(usize::MAX);
    let mut bytes = vec![
        0u8;
        usize::try_from(size)
            .unwrap_or(0)
            .saturating_add(1)
            .min(cap)
    ];
    let mut filled = 0usize;
    loop {
        if filled == bytes.len() {
            if bytes.len() >= cap {
                return Err(too_large(filled as u64));
            }
            let grown = (bytes.len() * 2).min(cap);
            bytes.resize(grown, 0);
        }
        match file.read_at(&mut bytes[filled..], filled as u64) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(read_error(e)),
        }
    }
    bytes.truncate(filled);
    Ok(bytes)
}

/// Why an entry name is unsafe, if it is.
pub(crate) fn unsafe_name(raw: &[u8]) -> Option<&'static str> {
    if raw.is_empty() {
        return Some("its name is empty");
    }
    if raw.contains(&0) {
        return Some("its name contains a NUL byte");
    }
    if raw.contains(&b'\\') {
        return Some("its name contains a backslash (a Windows path separator)");
    }
    if raw[0] == b'/' {
        return Some("its name is an absolute path");
    }
    if raw.split(|&b| b == b'/').any(|c| c == b"..") {
        return Some("its name has a `..` component");
    }
    None
}

/// An entry name for messages: lossy UTF-8, NUL shown as `\0`.
fn display_name(raw: &[u8]) -> String {
    String::from_utf8_lossy(raw).replace('\0', "\\0")
}

/// The total entry count the end-of-central-directory record (or its zip64 successor)
/// declares, if the record can be found.
fn declared_entry_count(bytes: &[u8]) -> Option<u64> {
    const EOCD: &[u8; 4] = b"PK\x05\x06";
    const EOCD_LEN: usize = 22;
    let search_from = bytes.len().saturating_sub(EOCD_LEN + u16::MAX as usize);
    let tail = bytes.get(search_from..)?;
    let at = search_from + tail.windows(4).rposition(|w| w == EOCD)?;
    let eocd = bytes.get(at..at + EOCD_LEN)?;
    let count = u16::from_le_bytes([eocd[10], eocd[11]]);
    if count != u16::MAX {
        return Some(u64::from(count));
    }
    // Zip64: the locator sits just before the end record and points at the zip64 record.
    let locator = bytes.get(at.checked_sub(20)?..at)?;
    if locator[..4] != *b"PK\x06\x07" {
        return Some(u64::from(count));
    }
    let offset = u64::from_le_bytes(locator[8..16].try_into().ok()?);
    let record = bytes.get(usize::try_from(offset).ok()?..)?.get(..56)?;
    if record[..4] != *b"PK\x06\x06" {
        return None;
    }
    Some(u64::from_le_bytes(record[32..40].try_into().ok()?))
}

/// Lowercase hex of `bytes`.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unsafe_names_are_named() {
        assert_eq!(unsafe_name(b"resources/a.txt"), None);
        assert_eq!(unsafe_name(b"resources/"), None);
        assert_eq!(unsafe_name(b"a..b/c"), None);
        assert!(unsafe_name(b"/etc/passwd").unwrap().contains("absolute"));
        assert!(unsafe_name(b"resources/../../x").unwrap().contains(".."));
        assert!(unsafe_name(b"..").unwrap().contains(".."));
        assert!(unsafe_name(b"resources\\x").unwrap().contains("backslash"));
        assert!(unsafe_name(b"resources/a\0.txt").unwrap().contains("NUL"));
        assert!(unsafe_name(b"").unwrap().contains("empty"));
        assert_eq!(display_name(b"a\0b"), "a\\0b");
    }

    #[test]
    fn not_a_zip_is_a_damaged_archive() {
        let e = Archive::from_bytes(
            b"not a zip at all".to_vec(),
            String::new(),
            Path::new("x.fmu"),
            &FmuLimits::default(),
        )
        .err()
        .unwrap();
        let text = e.to_string();
        assert!(text.starts_with("FMU `x.fmu`: damaged archive: "), "{text}");
    }

    #[test]
    fn an_empty_end_record_declares_no_entries() {
        let mut eocd = b"PK\x05\x06".to_vec();
        eocd.extend_from_slice(&[0u8; 18]);
        assert_eq!(declared_entry_count(&eocd), Some(0));
        eocd[10] = 7;
        assert_eq!(declared_entry_count(&eocd), Some(7));
        assert_eq!(declared_entry_count(b"PK"), None);
    }

    #[test]
    fn a_file_is_read_from_its_start_within_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.fmu");
        std::fs::write(&path, vec![7u8; 1000]).unwrap();
        let mut file = File::open(&path).unwrap();
        let mut skip = [0u8; 10];
        file.read_exact(&mut skip).unwrap();
        assert_eq!(read_bounded(&file, &path, 1000).unwrap().len(), 1000);
        let e = read_bounded(&file, &path, 999).unwrap_err();
        assert!(
            matches!(
                e,
                FmuError::ArchiveTooLarge {
                    size_bytes: 1000,
                    ..
                }
            ),
            "{e}"
        );
    }
}
