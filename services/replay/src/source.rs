//! [`Series`]: what `skyloop replay` is given — one recording, several segments of a
//! rotated one, or the directory that holds them — as an ordered list of files, and each
//! file as a stream of [`Item`]s: its metadata, its messages and the damage found in it.
//!
//! A directory stands for its `*.mcap` files (and a `*.mcap.part` still being written),
//! what-if outputs (`*.whatif.mcap`) left out, in name order, which is the recorder's
//! segment order (`t1-0001.mcap`, `t1-0002.mcap`, …). Files given one by one are put in
//! tick order by the replay's first pass.

use crate::ReplayError;
use skyloop_recording::{Damage, RecordedMessage, RecordingStream, StreamItem};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One thing read from a recording file, in file order.
#[derive(Debug)]
pub enum Item {
    /// A metadata record: its name and entries.
    Metadata(String, BTreeMap<String, String>),
    /// A message.
    Message(RecordedMessage),
    /// A part of the file that could not be read (what was in it is lost).
    Damage(Damage),
}

/// Whether a visitor wants more items.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    More,
    /// Stop reading this file.
    Stop,
}

/// The files of a recording, in order.
#[derive(Debug, Clone)]
pub struct Series {
    /// The files.
    pub files: Vec<PathBuf>,
}

/// Whether `path` names a file a directory contributes to its series.
fn is_segment(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    (name.ends_with(".mcap") || name.ends_with(".mcap.part")) && !name.contains(".whatif.")
}

impl Series {
    /// The series of `paths`: files as given, each directory as its segments in name
    /// order.
    pub fn open(paths: &[PathBuf]) -> Result<Self, ReplayError> {
        let mut files = Vec::new();
        for path in paths {
            let meta = std::fs::metadata(path).map_err(|source| ReplayError::Io {
                path: path.clone(),
                source,
            })?;
            if meta.is_dir() {
                let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                    .map_err(|source| ReplayError::Io {
                        path: path.clone(),
                        source,
                    })?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.is_file() && is_segment(p))
                    .collect();
                found.sort();
                if found.is_empty() {
                    return Err(ReplayError::Source {
                        path: path.clone(),
                        detail: "is a directory without recordings (no *.mcap file in it)".into(),
                    });
                }
                files.extend(found);
            } else {
                files.push(path.clone());
            }
        }
        if files.is_empty() {
            return Err(ReplayError::Missing("no recording given".into()));
        }
        for (i, f) in files.iter().enumerate() {
            if files[..i].contains(f) {
                return Err(ReplayError::Source {
                    path: f.clone(),
                    detail: "is given twice".into(),
                });
            }
        }
        Ok(Self { files })
    }

    /// Every item of file `index`, in file order, to `visit` until it says stop. The
    /// file is read as a stream (one chunk at a time); a damaged part costs what it
    /// held, and reading goes on after it ([`Item::Damage`]).
    pub fn visit(
        &self,
        index: usize,
        visit: &mut dyn FnMut(Item) -> Flow,
    ) -> Result<(), ReplayError> {
        let mut stream = RecordingStream::open(&self.files[index])?;
        while let Some(item) = stream.next_item()? {
            let item = match item {
                StreamItem::Metadata { name, entries } => Item::Metadata(name, entries),
                StreamItem::Message(m) => Item::Message(m),
                StreamItem::Damage(d) => Item::Damage(d),
                StreamItem::Channel(_) => continue,
            };
            if visit(item) == Flow::Stop {
                break;
            }
        }
        Ok(())
    }
}
