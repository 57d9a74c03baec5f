//! [`ReadReport`]: what a consumer of a [`crate::RecordingStream`] could not use — the
//! file's damages, the messages that do not decode (a malformed record costs that record,
//! never the reading), the messages that came too late for its [`crate::TickWindow`] — so
//! that it can say so after using everything else. Bounded: the first
//! [`ReadReport::KEPT`] of each are kept whole, the rest only counted.

use crate::reader::{Damage, RecordedMessage};

/// A message a consumer skipped, and where it is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkippedMessage {
    /// Its topic.
    pub topic: String,
    /// Its MCAP sequence (the tick as u32 for this crate's records).
    pub sequence: u32,
    /// Offset of its chunk in the file, bytes.
    pub chunk_offset: u64,
    /// Why it was skipped.
    pub reason: String,
}

impl std::fmt::Display for SkippedMessage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} tick {} (in the chunk at byte {}): {}",
            self.topic, self.sequence, self.chunk_offset, self.reason
        )
    }
}

/// What a reading could not use.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadReport {
    /// The file's damages, in file order (the first [`ReadReport::KEPT`]).
    pub damages: Vec<Damage>,
    /// How many damages there were.
    pub damage_count: u64,
    /// Messages skipped, in file order (the first [`ReadReport::KEPT`]).
    pub skipped: Vec<SkippedMessage>,
    /// How many messages were skipped.
    pub skipped_count: u64,
    /// Messages used.
    pub messages_used: u64,
}

impl ReadReport {
    /// Damages and skipped messages kept whole (each).
    pub const KEPT: usize = 1000;

    /// Notes a damage of the file.
    pub fn damage(&mut self, d: Damage) {
        self.damage_count += 1;
        if self.damages.len() < Self::KEPT {
            self.damages.push(d);
        }
    }

    /// Notes that `m` was skipped, and why.
    pub fn skip(&mut self, m: &RecordedMessage, reason: impl std::fmt::Display) {
        self.skipped_count += 1;
        if self.skipped.len() < Self::KEPT {
            self.skipped.push(SkippedMessage {
                topic: m.topic.clone(),
                sequence: m.sequence,
                chunk_offset: m.chunk_offset,
                reason: reason.to_string(),
            });
        }
    }

    /// Whether nothing was damaged or skipped.
    pub fn is_clean(&self) -> bool {
        self.damage_count == 0 && self.skipped_count == 0
    }
}
