//! What a recorder reports when it stops: [`RecordSummary`] (the `--summary` document,
//! run.json's `recorder`), with the writer's account of the files ([`SinkReport`]).

use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What one topic's recording holds.
#[derive(Debug, Clone, Default, Serialize)]
pub struct TopicCounts {
    /// Messages recorded.
    pub recorded: u64,
    /// Ticks known to be missing (gaps).
    pub missing_ticks: u64,
    /// Messages the recorder dropped because it fell behind.
    pub dropped: u64,
    /// First tick recorded.
    pub first_tick: Option<u64>,
    /// Last tick recorded.
    pub last_tick: Option<u64>,
}

/// A gap as the summary lists it.
#[derive(Debug, Clone, Serialize)]
pub struct GapEntry {
    /// MCAP topic.
    pub topic: String,
    /// First tick missing.
    pub first_tick: u64,
    /// Last tick missing.
    pub last_tick: u64,
    /// Why.
    pub reason: String,
}

/// One file written (kept or since removed by the budget).
#[derive(Debug, Clone, Serialize)]
pub struct SegmentEntry {
    /// Its path.
    pub path: PathBuf,
    /// Its size when finished, bytes.
    pub bytes: u64,
    /// The first tick it holds.
    pub first_tick: Option<u64>,
    /// One past the last tick it holds (it holds ticks [first_tick, end_tick)).
    pub end_tick: Option<u64>,
    /// Why it ended: `time`, `size`, `size-forced`, `restart` or `end`.
    pub cut: String,
}

/// The writer's account of a recording.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SinkReport {
    /// Per MCAP topic.
    pub topics: BTreeMap<String, TopicCounts>,
    /// Events recorded, per source.
    pub events: BTreeMap<String, u64>,
    /// Gap records written.
    pub gaps: u64,
    /// The first 64 of them.
    pub gap_list: Vec<GapEntry>,
    /// Files written and still on disk, oldest first.
    pub files: Vec<PathBuf>,
    /// Files removed to keep within the disk budget.
    pub removed_files: Vec<PathBuf>,
    /// Bytes of the files listed.
    pub bytes: u64,
    /// Every segment finished, in order (removed ones too), with its ticks and its cut.
    pub segments: Vec<SegmentEntry>,
    /// Cuts `--max-size` forced between keyframe ticks.
    pub forced_cuts: u64,
    /// Messages that came after their tick had been written (out of tick order).
    pub late_messages: u64,
}

/// The recorder's summary (`--summary`).
#[derive(Debug, Clone, Serialize)]
pub struct RecordSummary {
    /// `schema_version` of the document.
    pub schema_version: u32,
    /// The instance recorded.
    pub instance: String,
    /// `stopped` (asked to), `duration` (`--duration` reached) or `failed`.
    pub outcome: String,
    /// Why it failed, when it did.
    pub failure: Option<String>,
    /// The topic groups recorded (`--topics`).
    pub topics_recorded: String,
    /// The keyframe period cuts are restricted to, ticks.
    pub keyframe_every_ticks: u64,
    /// The split period used (`--split-every` in ticks, rounded up to keyframe ticks).
    pub split_every_ticks: Option<u64>,
    /// `--max-size`, bytes.
    pub max_bytes: Option<u64>,
    /// `--keep`, bytes.
    pub keep_bytes: Option<u64>,
    /// Wall time recorded, s.
    pub wall_s: f64,
    /// CPU time of the recorder's process (user + system, all threads), s.
    pub cpu_s: f64,
    /// `cpu_s / wall_s`.
    pub cpu_ratio: f64,
    /// What was written.
    #[serde(flatten)]
    pub sink: SinkReport,
}
