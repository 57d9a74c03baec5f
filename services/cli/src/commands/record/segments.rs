//! The files of one recording: a single file at `--out`, or — with `--max-size` or
//! `--split-every` — numbered segments beside it (`drive.mcap` → `drive-0001.mcap`,
//! `drive-0002.mcap`, …), each a complete MCAP file, closed when it reaches its size or
//! its age. With `--keep` the oldest finished segments are removed while the recording's
//! files exceed that many bytes, so that a recorder left running on a vehicle computer
//! never fills its disk; the segment being written is never removed.
//!
//! A recorder started again on the same `--out` (a restarted unit, the next boot) goes on
//! after the highest segment number it finds beside it, finished (`.mcap`) or not
//! (`.mcap.part`, left by a recorder that was killed), and counts those earlier segments
//! in `--keep` (oldest first): it never overwrites an earlier recording, and the budget
//! holds across restarts.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How a recording is split.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentPolicy {
    /// `--out`.
    pub out: PathBuf,
    /// Close a segment at this many bytes.
    pub max_bytes: Option<u64>,
    /// Close a segment after this long.
    pub split_every: Option<Duration>,
    /// Keep the recording's files within this many bytes (oldest removed first).
    pub keep_bytes: Option<u64>,
}

impl SegmentPolicy {
    /// True when the recording is split into numbered segments.
    pub fn splits(&self) -> bool {
        self.max_bytes.is_some() || self.split_every.is_some()
    }
}

/// The segments of one recording.
#[derive(Debug)]
pub struct Segments {
    policy: SegmentPolicy,
    index: u32,
    opened: Instant,
    /// Segments of an earlier recorder on the same `--out`, oldest first, still on disk.
    earlier: Vec<PathBuf>,
}

impl Segments {
    /// Checks the policy (a directory to write into; `--keep` only with splitting, and
    /// at least one segment's size).
    pub fn new(policy: SegmentPolicy) -> Result<Self> {
        let dir = parent(&policy.out);
        if !dir.is_dir() {
            bail!(
                "--out {}: the directory {} does not exist",
                policy.out.display(),
                dir.display()
            );
        }
        if policy.out.extension().and_then(|e| e.to_str()) != Some("mcap") {
            bail!(
                "--out {}: a recording's name ends in .mcap",
                policy.out.display()
            );
        }
        if let Some(keep) = policy.keep_bytes {
            if !policy.splits() {
                bail!("--keep needs --max-size or --split-every: a single file cannot be trimmed");
            }
            if let Some(max) = policy.max_bytes {
                if keep < max {
                    bail!("--keep ({keep} bytes) is smaller than one segment (--max-size, {max} bytes)");
                }
            }
        }
        let earlier = if policy.splits() {
            earlier_segments(&policy.out)?
        } else {
            Vec::new()
        };
        let index = earlier.last().map_or(0, |(n, _)| *n);
        Ok(Self {
            policy,
            index,
            opened: Instant::now(),
            earlier: earlier.into_iter().map(|(_, p)| p).collect(),
        })
    }

    /// Segments of an earlier recorder that this one found (and has not removed), oldest
    /// first.
    pub fn earlier(&self) -> &[PathBuf] {
        &self.earlier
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
        self.opened = Instant::now();
        self.current_path()
    }

    /// The path of the segment being written.
    pub fn current_path(&self) -> PathBuf {
        if !self.policy.splits() {
            return self.policy.out.clone();
        }
        segment_path(&self.policy.out, self.index)
    }

    /// True when the segment being written, at `bytes`, should be closed.
    pub fn due(&self, bytes: u64) -> bool {
        self.policy.max_bytes.is_some_and(|m| bytes >= m)
            || self
                .policy
                .split_every
                .is_some_and(|d| self.opened.elapsed() >= d)
    }

    /// Removes the oldest of the earlier recorders' segments and of `finished` (this
    /// recorder's, oldest first) while together they exceed `--keep`; returns what it
    /// removed.
    pub fn enforce_budget(&mut self, finished: &[PathBuf]) -> Result<Vec<PathBuf>> {
        let Some(keep) = self.policy.keep_bytes else {
            return Ok(Vec::new());
        };
        let all: Vec<PathBuf> = self.earlier.iter().chain(finished).cloned().collect();
        let sizes: Vec<u64> = all
            .iter()
            .map(|f| std::fs::metadata(f).map(|m| m.len()).unwrap_or(0))
            .collect();
        let mut total: u64 = sizes.iter().sum();
        let mut removed = Vec::new();
        for (file, size) in all.iter().zip(sizes) {
            // The newest finished segment stays: a budget never leaves nothing.
            if total <= keep || removed.len() + 1 == all.len() {
                break;
            }
            match std::fs::remove_file(file) {
                Ok(()) => {}
                // Removed by someone else meanwhile: nothing to do.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    return Err(e)
                        .with_context(|| format!("cannot remove {} (disk budget)", file.display()))
                }
            }
            total -= size;
            removed.push(file.clone());
        }
        self.earlier.retain(|f| !removed.contains(f));
        Ok(removed)
    }
}

/// The segments beside `out` (`stem-NNNN.mcap`, or `.mcap.part` if never finished) with
/// their numbers, lowest first.
fn earlier_segments(out: &Path) -> Result<Vec<(u32, PathBuf)>> {
    let dir = parent(out);
    let prefix = format!("{}-", stem(out));
    let mut found = Vec::new();
    let entries =
        std::fs::read_dir(&dir).with_context(|| format!("cannot list {}", dir.display()))?;
    for entry in entries {
        let entry = entry.with_context(|| format!("cannot list {}", dir.display()))?;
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

fn parent(path: &Path) -> PathBuf {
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
            out: dir.join("drive.mcap"),
            max_bytes: max,
            split_every: None,
            keep_bytes: keep,
        }
    }

    #[test]
    fn segments_are_numbered_beside_the_output_and_a_single_file_is_the_output() {
        let dir = std::env::temp_dir().join(format!("skyloop-numbered-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut one = Segments::new(policy(&dir, None, None)).unwrap();
        assert_eq!(one.next_path(), dir.join("drive.mcap"));
        let mut many = Segments::new(policy(&dir, Some(10), None)).unwrap();
        assert_eq!(many.next_path(), dir.join("drive-0001.mcap"));
        assert_eq!(many.next_path(), dir.join("drive-0002.mcap"));
        assert!(!many.due(9));
        assert!(many.due(10));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_budget_removes_the_oldest_and_keeps_the_newest() {
        let dir = std::env::temp_dir().join(format!("skyloop-segments-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = Segments::new(policy(&dir, Some(100), Some(250))).unwrap();
        let files: Vec<PathBuf> = (1..=4)
            .map(|i| {
                let p = segment_path(&dir.join("drive.mcap"), i);
                std::fs::write(&p, vec![0u8; 100]).unwrap();
                p
            })
            .collect();
        let removed = s.enforce_budget(&files).unwrap();
        assert_eq!(removed, files[..2].to_vec());
        assert!(!files[0].exists() && !files[1].exists());
        assert!(files[2].exists() && files[3].exists());
        let mut tiny = Segments::new(policy(&dir, None, None)).unwrap();
        assert!(
            tiny.enforce_budget(&files[2..]).unwrap().is_empty(),
            "no budget"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_new_recorder_goes_on_after_the_earlier_segments_and_counts_them_in_the_budget() {
        let dir = std::env::temp_dir().join(format!("skyloop-earlier-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("drive.mcap");
        // An earlier run: two finished segments and one it never finished (killed).
        for name in ["drive-0001.mcap", "drive-0002.mcap", "drive-0003.mcap.part"] {
            std::fs::write(dir.join(name), vec![0u8; 100]).unwrap();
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
        let mut s = Segments::new(policy(&dir, Some(100), Some(250))).unwrap();
        assert_eq!(
            s.earlier(),
            &[
                dir.join("drive-0001.mcap"),
                dir.join("drive-0002.mcap"),
                dir.join("drive-0003.mcap.part")
            ]
        );
        let mine = s.next_path();
        assert_eq!(mine, dir.join("drive-0004.mcap"), "never an earlier name");
        std::fs::write(&mine, vec![0u8; 100]).unwrap();
        let removed = s.enforce_budget(std::slice::from_ref(&mine)).unwrap();
        assert_eq!(
            removed,
            vec![dir.join("drive-0001.mcap"), dir.join("drive-0002.mcap")]
        );
        assert_eq!(s.earlier(), &[dir.join("drive-0003.mcap.part")]);
        assert!(mine.exists() && dir.join("drive.mcap").exists());
        // Without splitting, `--out` is the one file, whatever is beside it.
        let mut one = Segments::new(policy(&dir, None, None)).unwrap();
        assert!(one.earlier().is_empty());
        assert_eq!(one.next_path(), out);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_policies_are_refused_with_the_option_named() {
        let dir = std::env::temp_dir();
        let e = Segments::new(policy(&dir, None, Some(10))).unwrap_err();
        assert!(e.to_string().contains("--keep needs"), "{e}");
        let e = Segments::new(policy(&dir, Some(100), Some(10))).unwrap_err();
        assert!(e.to_string().contains("smaller than one segment"), "{e}");
        let mut p = policy(&dir, None, None);
        p.out = dir.join("no-such-dir/x.mcap");
        assert!(Segments::new(p)
            .unwrap_err()
            .to_string()
            .contains("does not exist"));
        let mut p = policy(&dir, None, None);
        p.out = dir.join("x.txt");
        assert!(Segments::new(p).unwrap_err().to_string().contains(".mcap"));
    }
}
