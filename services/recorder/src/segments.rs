//! The files of one recording: a single file at `--out`, or — with `--max-size` or
//! `--split-every` — numbered segments beside it (`drive.mcap` → `drive-0001.mcap`,
//! `drive-0002.mcap`, …), each a complete MCAP file ([`crate::cut`] says where one ends).
//! With `--keep` the oldest finished segments are removed while the recording's files —
//! the segment being written included — would exceed that many bytes, so that a recorder
//! left running on a vehicle computer never fills its disk; the segment being written is
//! never removed.
//!
//! A recorder started again on the same `--out` (a restarted unit, the next boot) goes on
//! after the highest segment number it finds beside it, finished (`.mcap`) or not
//! (`.mcap.part`, left by a recorder that was killed), and counts those earlier segments
//! in `--keep` (oldest first): it never overwrites an earlier recording, and the budget
//! holds across restarts. A single-file recording refuses an existing `--out` (or its
//! `.part`) unless asked to overwrite it.

use crate::cut::split_ticks;
use crate::error::RecorderError;
use std::path::{Path, PathBuf};

/// The smallest `--max-size`: a segment's headers, schemas, summary and a few ticks.
pub const MIN_SEGMENT_BYTES: u64 = 100_000;

/// How a recording is split.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentPolicy {
    /// `--out`.
    pub out: PathBuf,
    /// A segment never exceeds this many bytes (`--max-size`).
    pub max_bytes: Option<u64>,
    /// Cut every this many ticks (`--split-every S`: S·1000), rounded up to a multiple of
    /// `keyframe_every_ticks` ([`SegmentPolicy::effective_split_ticks`]).
    pub split_every_ticks: Option<u64>,
    /// Cuts happen only at ticks k with k % keyframe_every_ticks == 0 (unless
    /// `--max-size` forces one: [`crate::cut`]); default
    /// [`crate::cut::DEFAULT_KEYFRAME_EVERY_TICKS`].
    pub keyframe_every_ticks: u64,
    /// Keep the recording's files within this many bytes (oldest removed first).
    pub keep_bytes: Option<u64>,
}

impl SegmentPolicy {
    /// A single file at `out`, no budget, the default keyframe period.
    pub fn single(out: PathBuf) -> Self {
        Self {
            out,
            max_bytes: None,
            split_every_ticks: None,
            keyframe_every_ticks: crate::cut::DEFAULT_KEYFRAME_EVERY_TICKS,
            keep_bytes: None,
        }
    }

    /// A policy in the command line's units: `--max-size` and `--keep` in megabytes
    /// (10⁶ bytes), `--split-every` in seconds of recorded time (S·1000 ticks).
    pub fn from_units(
        out: PathBuf,
        keyframe_every_ticks: u64,
        max_size_mb: Option<f64>,
        split_every_s: Option<f64>,
        keep_mb: Option<f64>,
    ) -> Self {
        let bytes = |mb: Option<f64>| mb.map(|mb| (mb * 1e6) as u64);
        Self {
            out,
            max_bytes: bytes(max_size_mb),
            split_every_ticks: split_every_s
                .map(|s| Self::split_every_s(s, keyframe_every_ticks).0),
            keyframe_every_ticks,
            keep_bytes: bytes(keep_mb),
        }
    }

    /// True when the recording is split into numbered segments.
    pub fn splits(&self) -> bool {
        self.max_bytes.is_some() || self.split_every_ticks.is_some()
    }

    /// The split period actually used: `split_every_ticks` rounded up to the next
    /// multiple of `keyframe_every_ticks`.
    pub fn effective_split_ticks(&self) -> Option<u64> {
        let k = self.keyframe_every_ticks.max(1);
        self.split_every_ticks.map(|s| s.div_ceil(k) * k)
    }

    /// `--split-every S` as ticks, with the split used when it is not a multiple of the
    /// keyframe period: (requested, used).
    pub fn split_every_s(split_every_s: f64, keyframe_every_ticks: u64) -> (u64, u64) {
        split_ticks(split_every_s, keyframe_every_ticks)
    }

    /// Checks the policy and `--out` before anything starts: a directory that exists and
    /// takes a new file, a name ending in `.mcap` that is not a directory, no existing
    /// recording of that name unless `overwrite` (a split recording numbers its segments
    /// after those it finds, so it never meets one), `--keep` only with splitting and at
    /// least one segment's size, `--max-size` at least [`MIN_SEGMENT_BYTES`].
    pub fn check(&self, overwrite: bool) -> Result<(), RecorderError> {
        let out = &self.out;
        if out.is_dir() {
            return Err(RecorderError::IsDirectory { out: out.clone() });
        }
        if out.extension().and_then(|e| e.to_str()) != Some("mcap") {
            return Err(RecorderError::NotMcap { out: out.clone() });
        }
        let dir = parent(out);
        if !dir.is_dir() {
            return Err(RecorderError::NoDirectory {
                out: out.clone(),
                dir,
            });
        }
        if self.keyframe_every_ticks == 0 {
            return Err(RecorderError::ZeroTicks {
                what: "keyframe_every_ticks",
            });
        }
        if self.split_every_ticks == Some(0) {
            return Err(RecorderError::ZeroTicks {
                what: "--split-every",
            });
        }
        if let Some(max) = self.max_bytes {
            if max < MIN_SEGMENT_BYTES {
                return Err(RecorderError::MaxSizeTooSmall {
                    max_bytes: max,
                    min_bytes: MIN_SEGMENT_BYTES,
                });
            }
        }
        if let Some(keep) = self.keep_bytes {
            if !self.splits() {
                return Err(RecorderError::KeepWithoutSplit);
            }
            if let Some(max) = self.max_bytes {
                if keep < max {
                    return Err(RecorderError::KeepBelowSegment {
                        keep_bytes: keep,
                        max_bytes: max,
                    });
                }
            }
        }
        if !self.splits() && !overwrite {
            for path in [out.clone(), skyloop_recording::part_path(out)] {
                if path.exists() {
                    return Err(RecorderError::Exists { path });
                }
            }
        }
        probe_writable(out, &dir)
    }
}

/// Creates and removes a hidden file in `dir`: the directory takes a new file now.
fn probe_writable(out: &Path, dir: &Path) -> Result<(), RecorderError> {
    let probe = dir.join(format!(".skyloop-recorder-probe-{}", std::process::id()));
    let result = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe);
    match result {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(source) => Err(RecorderError::NotWritable {
            out: out.to_path_buf(),
            dir: dir.to_path_buf(),
            source,
        }),
    }
}

/// A finished segment of this recording and its size.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedSegment {
    /// Its path.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
}

/// The segments of one recording.
#[derive(Debug)]
pub struct Segments {
    policy: SegmentPolicy,
    index: u32,
    /// Segments of an earlier recorder on the same `--out`, oldest first, still on disk,
    /// with their sizes when found.
    earlier: Vec<FinishedSegment>,
}

impl Segments {
    /// Checks the policy ([`SegmentPolicy::check`]) and finds the earlier segments.
    pub fn new(policy: SegmentPolicy, overwrite: bool) -> Result<Self, RecorderError> {
        policy.check(overwrite)?;
        let earlier = if policy.splits() {
            earlier_segments(&policy.out)?
        } else {
            Vec::new()
        };
        let index = earlier.last().map_or(0, |(n, _)| *n);
        Ok(Self {
            policy,
            index,
            earlier: earlier
                .into_iter()
                .map(|(_, path)| {
                    let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
                    FinishedSegment { path, bytes }
                })
                .collect(),
        })
    }

    /// The policy.
    pub fn policy(&self) -> &SegmentPolicy {
        &self.policy
    }

    /// Segments of an earlier recorder that this one found (and has not removed), oldest
    /// first.
    pub fn earlier(&self) -> Vec<PathBuf> {
        self.earlier.iter().map(|s| s.path.clone()).collect()
    }

    /// True when the recording is split into numbered segments.
    pub fn splits(&self) -> bool {
        self.policy.splits()
    }

    /// Number of the segment being written (1 for the first; 0 before).
    pub fn index(&self) -> u32 {
        self.index
    }

    /// Moves to the next segment; its path.
    pub fn next_path(&mut self) -> PathBuf {
        self.index += 1;
        self.current_path()
    }

    /// The path of the segment being written.
    pub fn current_path(&self) -> PathBuf {
        if !self.policy.splits() {
            return self.policy.out.clone();
        }
        segment_path(&self.policy.out, self.index)
    }

    /// Removes the oldest of the earlier recorders' segments and of `finished` (this
    /// recorder's, oldest first) while together with `open_bytes` (the segment being
    /// written, or about to be: its size bound) they exceed `--keep`; returns what it
    /// removed. Without an open segment (`open_bytes` 0) the newest finished one stays:
    /// a budget never leaves nothing.
    pub fn enforce_budget(
        &mut self,
        finished: &[FinishedSegment],
        open_bytes: u64,
    ) -> Result<Vec<PathBuf>, RecorderError> {
        let Some(keep) = self.policy.keep_bytes else {
            return Ok(Vec::new());
        };
        let all: Vec<&FinishedSegment> = self.earlier.iter().chain(finished).collect();
        let mut total: u64 = all.iter().map(|s| s.bytes).sum::<u64>() + open_bytes;
        let mut removed = Vec::new();
        for segment in &all {
            let last_finished = removed.len() + 1 == all.len();
            if total <= keep || (open_bytes == 0 && last_finished) {
                break;
            }
            match std::fs::remove_file(&segment.path) {
                Ok(()) => {}
                // Removed by someone else meanwhile: nothing to do.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(source) => {
                    return Err(RecorderError::Io {
                        what: "cannot remove (disk budget)",
                        path: segment.path.clone(),
                        source,
                    })
                }
            }
            total -= segment.bytes;
            removed.push(segment.path.clone());
        }
        self.earlier.retain(|s| !removed.contains(&s.path));
        Ok(removed)
    }
}

/// The segments beside `out` (`stem-NNNN.mcap`, or `.mcap.part` if never finished) with
/// their numbers, lowest first.
fn earlier_segments(out: &Path) -> Result<Vec<(u32, PathBuf)>, RecorderError> {
    let dir = parent(out);
    let prefix = format!("{}-", stem(out));
    let mut found = Vec::new();
    let listing = |source| RecorderError::Io {
        what: "cannot list",
        path: dir.clone(),
        source,
    };
    let entries = std::fs::read_dir(&dir).map_err(listing)?;
    for entry in entries {
        let entry = entry.map_err(listing)?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(rest) = name.strip_prefix(&prefix) else {
            continue;
        };
        let digits = rest
            .strip_suffix(".mcap")
            .or_else(|| rest.strip_suffix(".mcap.part"));
        let Some(number) = digits
            .filter(|d| d.len() >= 4 && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<u32>().ok())
        else {
            continue;
        };
        found.push((number, entry.path()));
    }
    found.sort();
    Ok(found)
}

fn stem(out: &Path) -> String {
    out.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".into())
}

/// `dir/stem-NNNN.mcap` for `out` = `dir/stem.mcap`.
pub fn segment_path(out: &Path, index: u32) -> PathBuf {
    parent(out).join(format!("{}-{index:04}.mcap", stem(out)))
}

/// The directory of `path` (`.` for a bare name).
pub fn parent(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(dir: &Path, max: Option<u64>, keep: Option<u64>) -> SegmentPolicy {
        SegmentPolicy {
            max_bytes: max,
            keep_bytes: keep,
            ..SegmentPolicy::single(dir.join("drive.mcap"))
        }
    }

    fn finished(path: PathBuf, bytes: u64) -> FinishedSegment {
        std::fs::write(&path, vec![0u8; bytes as usize]).unwrap();
        FinishedSegment { path, bytes }
    }

    #[test]
    fn segments_are_numbered_beside_the_output_and_a_single_file_is_the_output() {
        let dir = tempfile::tempdir().unwrap();
        let mut one = Segments::new(policy(dir.path(), None, None), false).unwrap();
        assert_eq!(one.next_path(), dir.path().join("drive.mcap"));
        let mut many = Segments::new(policy(dir.path(), Some(200_000), None), false).unwrap();
        assert_eq!(many.next_path(), dir.path().join("drive-0001.mcap"));
        assert_eq!(many.next_path(), dir.path().join("drive-0002.mcap"));
    }

    #[test]
    fn the_budget_counts_the_open_segment_removes_the_oldest_and_never_the_open_one() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("drive.mcap");
        let mut s = Segments::new(policy(dir.path(), Some(100_000), Some(250_000)), false).unwrap();
        let files: Vec<FinishedSegment> = (1..=3)
            .map(|i| finished(segment_path(&out, i), 100_000))
            .collect();
        // 300 kB finished: the oldest goes; the newest finished one stays.
        let removed = s.enforce_budget(&files, 0).unwrap();
        assert_eq!(removed, vec![files[0].path.clone()]);
        // With 60 kB being written: 200 + 60 > 250, the next oldest goes too.
        let removed = s.enforce_budget(&files[1..], 60_000).unwrap();
        assert_eq!(removed, vec![files[1].path.clone()]);
        assert!(!files[0].path.exists() && !files[1].path.exists() && files[2].path.exists());
        // The open segment alone never removes itself; every finished one may go for it.
        let removed = s.enforce_budget(&files[2..], 240_000).unwrap();
        assert_eq!(removed, vec![files[2].path.clone()]);
        let mut none = Segments::new(policy(dir.path(), Some(100_000), None), false).unwrap();
        assert!(
            none.enforce_budget(&[], 10_000_000).unwrap().is_empty(),
            "no budget"
        );
    }

    #[test]
    fn a_new_recorder_goes_on_after_the_earlier_segments_and_counts_them_in_the_budget() {
        let dir = tempfile::tempdir().unwrap();
        let dir = dir.path();
        let out = dir.join("drive.mcap");
        // An earlier run: two finished segments and one it never finished (killed).
        for name in ["drive-0001.mcap", "drive-0002.mcap", "drive-0003.mcap.part"] {
            std::fs::write(dir.join(name), vec![0u8; 100_000]).unwrap();
        }
        // Not segments of this recording.
        for name in [
            "drive.mcap",
            "drive-12.mcap",
            "other-0009.mcap",
            "drive-0007.txt",
        ] {
            std::fs::write(dir.join(name), vec![0u8; 100]).unwrap();
        }
        let mut s = Segments::new(policy(dir, Some(100_000), Some(250_000)), false).unwrap();
        assert_eq!(
            s.earlier(),
            vec![
                dir.join("drive-0001.mcap"),
                dir.join("drive-0002.mcap"),
                dir.join("drive-0003.mcap.part")
            ]
        );
        let mine = s.next_path();
        assert_eq!(mine, dir.join("drive-0004.mcap"), "never an earlier name");
        let mine = finished(mine, 100_000);
        let removed = s.enforce_budget(std::slice::from_ref(&mine), 0).unwrap();
        assert_eq!(
            removed,
            vec![dir.join("drive-0001.mcap"), dir.join("drive-0002.mcap")]
        );
        assert_eq!(s.earlier(), vec![dir.join("drive-0003.mcap.part")]);
        assert!(mine.path.exists() && out.exists());
        // Without splitting, `--out` is the one file: here it exists, and is refused.
        let e = Segments::new(policy(dir, None, None), false).unwrap_err();
        assert!(matches!(e, RecorderError::Exists { .. }), "{e}");
        let mut one = Segments::new(policy(dir, None, None), true).unwrap();
        assert!(one.earlier().is_empty());
        assert_eq!(one.next_path(), out);
    }

    #[test]
    fn an_existing_recording_or_its_part_is_refused_unless_overwriting() {
        let dir = tempfile::tempdir().unwrap();
        let p = policy(dir.path(), None, None);
        std::fs::write(dir.path().join("drive.mcap.part"), b"killed").unwrap();
        let e = p.check(false).unwrap_err();
        assert!(
            e.to_string().contains("drive.mcap.part exists") && e.is_usage(),
            "{e}"
        );
        assert!(e.to_string().contains("--overwrite"), "{e}");
        p.check(true).unwrap();
    }

    #[test]
    fn bad_policies_and_outputs_are_refused_with_the_option_named() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let e = policy(d, None, Some(1_000_000)).check(false).unwrap_err();
        assert!(
            matches!(e, RecorderError::KeepWithoutSplit) && e.is_usage(),
            "{e}"
        );
        let e = policy(d, Some(200_000), Some(100_000))
            .check(false)
            .unwrap_err();
        assert!(e.to_string().contains("smaller than one segment"), "{e}");
        let e = policy(d, Some(1000), None).check(false).unwrap_err();
        assert!(e.to_string().contains("at least 100000 bytes"), "{e}");
        let mut p = policy(d, None, None);
        p.out = d.join("no-such-dir/x.mcap");
        assert!(p
            .check(false)
            .unwrap_err()
            .to_string()
            .contains("does not exist"));
        p.out = d.join("x.txt");
        assert!(p.check(false).unwrap_err().to_string().contains(".mcap"));
        std::fs::create_dir(d.join("dir.mcap")).unwrap();
        p.out = d.join("dir.mcap");
        assert!(matches!(
            p.check(false),
            Err(RecorderError::IsDirectory { .. })
        ));
        let mut p = policy(d, None, None);
        p.split_every_ticks = Some(0);
        assert!(p
            .check(false)
            .unwrap_err()
            .to_string()
            .contains("--split-every"));
    }

    #[test]
    fn a_directory_that_refuses_new_files_is_refused_before_anything_starts() {
        // /sys refuses new files even to root (a read-only directory would not).
        let e = policy(Path::new("/sys"), None, None)
            .check(false)
            .unwrap_err();
        assert!(
            matches!(e, RecorderError::NotWritable { .. }) && e.is_usage(),
            "{e}"
        );
        assert!(e.to_string().contains("cannot write into /sys"), "{e}");
    }

    #[test]
    fn the_split_period_is_rounded_up_to_keyframe_ticks() {
        let mut p = SegmentPolicy::single(PathBuf::from("x.mcap"));
        p.split_every_ticks = Some(1000);
        assert_eq!(p.effective_split_ticks(), Some(10_000));
        p.keyframe_every_ticks = 250;
        assert_eq!(p.effective_split_ticks(), Some(1000));
        assert_eq!(SegmentPolicy::split_every_s(1.3, 500), (1300, 1500));
    }
}
