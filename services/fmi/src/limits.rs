//! How much an FMU archive may hold before it is refused as hostile or broken: sizes are
//! checked as declared (central directory) and again as actually decompressed, so that
//! neither a zip bomb nor a header that lies gets past them.

/// Limits on an FMU archive. Defaults ([`FmuLimits::default`]) fit any law a tool
/// exports (a few MB) with a wide margin, and bound what a hostile archive can cost:
/// 1 GiB of decompression at most, and never more than one entry in memory at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FmuLimits {
    /// Largest FMU file, bytes (default 512 MiB). The archive is read into memory once.
    pub max_archive_bytes: u64,
    /// Most entries in the archive (default 10,000).
    pub max_entries: usize,
    /// Largest decompressed entry, bytes (default 256 MiB, also the law loader's limit on
    /// a binary).
    pub max_entry_bytes: u64,
    /// Largest sum of decompressed entries, bytes (default 1 GiB).
    pub max_total_bytes: u64,
    /// Largest decompressed size / compressed size of an entry over
    /// [`Self::ratio_applies_above_bytes`] (default 200: text compresses 5–20 times,
    /// zeros about 1000 times).
    pub max_ratio: f64,
    /// Entries up to this decompressed size are not held to [`Self::max_ratio`] (default
    /// 1 MiB: a small file of zeros or spaces is harmless whatever its ratio).
    pub ratio_applies_above_bytes: u64,
    /// Largest modelDescription.xml, bytes (default 16 MiB: a model with 100,000
    /// variables).
    pub max_model_description_bytes: u64,
}

/// 1 MiB.
const MIB: u64 = 1024 * 1024;

impl Default for FmuLimits {
    fn default() -> Self {
        Self {
            max_archive_bytes: 512 * MIB,
            max_entries: 10_000,
            max_entry_bytes: 256 * MIB,
            max_total_bytes: 1024 * MIB,
            max_ratio: 200.0,
            ratio_applies_above_bytes: MIB,
            max_model_description_bytes: 16 * MIB,
        }
    }
}
