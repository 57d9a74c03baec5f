//! Where a split recording is cut: by recorded time (ticks), never by wall time, so that a
//! lockstep recording splits exactly like a real-time one, and only at keyframe ticks
//! (k % keyframe_every_ticks == 0, where the producers publish the snapshots a replay
//! starts from), so that every segment can be replayed on its own.
//!
//! [`Cutter`] sees the start of every tick of the segment being written (in tick order:
//! the reorder window ([`crate::reorder`]) comes before it) with the segment's size bound
//! so far, and says whether the segment ends before that tick:
//! - **time**: `--split-every S` is every S·1000 ticks (the loop's 1 kHz), rounded up to
//!   a multiple of `keyframe_every_ticks`; cuts fall on multiples of it (a recording that
//!   starts at tick 700 has a first segment [700, S)).
//! - **size**: at a keyframe tick, when the segment would not stay within `--max-size`
//!   until the next one (its bytes per tick so far, with a margin, and its largest tick).
//! - **size, forced**: a segment never exceeds `--max-size`: when even two of its largest
//!   ticks would not fit, it is cut at the tick about to start although it is no keyframe
//!   tick (the next segment then starts without a keyframe: a `--max-size` too small for
//!   the keyframe period; the summary counts these cuts).
//! - **restart**: the ticks went back (the plant restarted): the new run starts a segment.

/// Why a segment ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CutReason {
    /// `--split-every` reached (at a keyframe tick).
    Time,
    /// `--max-size` would be exceeded before the next keyframe tick.
    Size,
    /// `--max-size` reached between keyframe ticks.
    SizeForced,
    /// The ticks went back: the loop restarted.
    Restart,
    /// The recording ended.
    End,
}

impl CutReason {
    /// The name in metadata and summaries.
    pub fn name(self) -> &'static str {
        match self {
            CutReason::Time => "time",
            CutReason::Size => "size",
            CutReason::SizeForced => "size-forced",
            CutReason::Restart => "restart",
            CutReason::End => "end",
        }
    }
}

/// Default keyframe period, ticks (10 s at 1 kHz).
pub const DEFAULT_KEYFRAME_EVERY_TICKS: u64 = 10_000;

/// Ticks per second of recorded time (the loop's 1 kHz).
pub const TICKS_PER_S: f64 = 1000.0;

/// `--split-every S` in ticks: S·1000 rounded up to a multiple of `keyframe_every_ticks`;
/// (requested, used).
pub fn split_ticks(split_every_s: f64, keyframe_every_ticks: u64) -> (u64, u64) {
    let requested = (split_every_s * TICKS_PER_S).round().max(1.0) as u64;
    let k = keyframe_every_ticks.max(1);
    (requested, requested.div_ceil(k) * k)
}

/// Margin on the bytes per tick a size cut expects until the next keyframe tick.
const SIZE_MARGIN: f64 = 1.25;

/// Decides the cuts of one recording.
#[derive(Debug, Clone)]
pub struct Cutter {
    keyframe_every_ticks: u64,
    split_every_ticks: Option<u64>,
    max_bytes: Option<u64>,
    /// The segment being written: its first tick, its bound when it started.
    first_tick: Option<u64>,
    bytes_at_first_tick: u64,
    /// The tick being written, and the bound when it started.
    tick: Option<u64>,
    bytes_at_tick: u64,
    ticks_in_segment: u64,
    largest_tick_bytes: u64,
}

impl Cutter {
    /// Cuts at keyframe ticks (`keyframe_every_ticks` ≥ 1), every `split_every_ticks`
    /// (a multiple of it: see [`split_ticks`]) and before `max_bytes`.
    pub fn new(
        keyframe_every_ticks: u64,
        split_every_ticks: Option<u64>,
        max_bytes: Option<u64>,
    ) -> Self {
        Self {
            keyframe_every_ticks: keyframe_every_ticks.max(1),
            split_every_ticks,
            max_bytes,
            first_tick: None,
            bytes_at_first_tick: 0,
            tick: None,
            bytes_at_tick: 0,
            ticks_in_segment: 0,
            largest_tick_bytes: 0,
        }
    }

    /// True when a recording is cut at all.
    pub fn splits(&self) -> bool {
        self.split_every_ticks.is_some() || self.max_bytes.is_some()
    }

    /// The first tick of the segment being written.
    pub fn first_tick(&self) -> Option<u64> {
        self.first_tick
    }

    /// The tick being written.
    pub fn current_tick(&self) -> Option<u64> {
        self.tick
    }

    /// The largest tick seen so far, bytes of the size bound (0 before a tick ended).
    pub fn largest_tick_bytes(&self) -> u64 {
        self.largest_tick_bytes
    }

    /// A message of `tick` is about to be written into the segment, whose size bound is
    /// `bytes` now: `Some(reason)` when the segment must end first. Call it for every
    /// message in order (late ones excepted); only the first of a tick can cut. After a
    /// cut the caller opens the next segment and calls [`Cutter::start_segment`] with its
    /// bound.
    pub fn before(&mut self, tick: u64, bytes: u64) -> Option<CutReason> {
        let Some(current) = self.tick else {
            self.start_segment(tick, bytes);
            return None;
        };
        if tick == current {
            return None;
        }
        // A segment's first tick also carries its channels' schemas: not a tick's size.
        if current != self.first_tick.unwrap_or(current) || self.ticks_in_segment > 1 {
            let ended_bytes = bytes.saturating_sub(self.bytes_at_tick);
            self.largest_tick_bytes = self.largest_tick_bytes.max(ended_bytes);
        }
        let reason = self.reason(current, tick, bytes);
        if reason.is_none() {
            self.tick = Some(tick);
            self.bytes_at_tick = bytes;
            self.ticks_in_segment += 1;
        }
        reason
    }

    /// A new segment starts with `tick` at `bytes` (its headers). Also after a cut the
    /// sink makes by itself (a forced cut within a tick).
    pub fn start_segment(&mut self, tick: u64, bytes: u64) {
        self.first_tick = Some(tick);
        self.bytes_at_first_tick = bytes;
        self.tick = Some(tick);
        self.bytes_at_tick = bytes;
        self.ticks_in_segment = 1;
    }

    fn reason(&self, previous: u64, tick: u64, bytes: u64) -> Option<CutReason> {
        if !self.splits() {
            return None;
        }
        if tick < previous {
            return Some(CutReason::Restart);
        }
        let k = self.keyframe_every_ticks;
        let at_keyframe = tick / k > previous / k;
        let first = self.first_tick.unwrap_or(tick);
        if let Some(s) = self.split_every_ticks {
            if at_keyframe && tick >= (first / s + 1) * s {
                return Some(CutReason::Time);
            }
        }
        let max = self.max_bytes?;
        if at_keyframe {
            let per_tick = bytes.saturating_sub(self.bytes_at_first_tick) as f64
                / self.ticks_in_segment.max(1) as f64;
            let until_next = per_tick * SIZE_MARGIN * k as f64;
            // The bound counts the open chunk uncompressed until the sink closes it: it
            // may stand a whole chunk higher at any tick before the next keyframe than
            // the average growth says (a chunk just closed here, nearly full there).
            let open_chunk = crate::size_bound::sized_chunk_bytes(max) as f64;
            if bytes as f64 + until_next + open_chunk + self.largest_tick_bytes as f64 > max as f64
            {
                return Some(CutReason::Size);
            }
        }
        if bytes.saturating_add(2 * self.largest_tick_bytes) > max {
            return Some(CutReason::SizeForced);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds ticks `ticks` of `per_tick` bytes each (a segment's headers: 1000 bytes);
    /// the ticks each segment started with.
    fn cuts(
        cutter: &mut Cutter,
        ticks: impl Iterator<Item = u64>,
        per_tick: u64,
    ) -> Vec<(u64, CutReason)> {
        let mut bytes = 1000;
        let mut out = Vec::new();
        for t in ticks {
            if let Some(r) = cutter.before(t, bytes) {
                out.push((t, r));
                bytes = 1000;
                cutter.start_segment(t, bytes);
            }
            bytes += per_tick;
        }
        out
    }

    #[test]
    fn split_every_is_rounded_up_to_the_keyframe_period() {
        assert_eq!(split_ticks(1.0, 10_000), (1000, 10_000));
        assert_eq!(split_ticks(600.0, 10_000), (600_000, 600_000));
        assert_eq!(split_ticks(2.5, 1000), (2500, 3000));
        assert_eq!(split_ticks(0.5, 1), (500, 500));
    }

    #[test]
    fn time_cuts_fall_on_multiples_of_the_split_whatever_the_first_tick() {
        let mut c = Cutter::new(1000, Some(2000), None);
        let got = cuts(&mut c, 700..7000, 10);
        assert_eq!(
            got,
            vec![
                (2000, CutReason::Time),
                (4000, CutReason::Time),
                (6000, CutReason::Time)
            ]
        );
    }

    #[test]
    fn a_gap_over_the_cut_tick_cuts_at_the_first_tick_after_it() {
        let mut c = Cutter::new(1000, Some(2000), None);
        let ticks = (0..1990).chain(2100..2500);
        assert_eq!(cuts(&mut c, ticks, 10), vec![(2100, CutReason::Time)]);
    }

    #[test]
    fn size_cuts_happen_at_keyframe_ticks_and_every_segment_stays_within_max() {
        let max = 50_000;
        let mut c = Cutter::new(100, None, Some(max));
        let mut bytes = 1000;
        let mut largest_segment = 0;
        let mut cut_ticks = Vec::new();
        for t in 0..5000 {
            if let Some(r) = c.before(t, bytes) {
                assert_eq!(r, CutReason::Size, "tick {t}");
                cut_ticks.push(t);
                largest_segment = largest_segment.max(bytes);
                bytes = 1000;
                c.start_segment(t, bytes);
            }
            bytes += 120;
        }
        assert!(!cut_ticks.is_empty());
        assert!(cut_ticks.iter().all(|t| t % 100 == 0), "{cut_ticks:?}");
        assert!(largest_segment <= max, "{largest_segment}");
    }

    #[test]
    fn a_max_size_too_small_for_the_keyframe_period_is_cut_in_between_but_never_exceeded() {
        let max = 20_000;
        let mut c = Cutter::new(10_000, None, Some(max));
        let mut bytes = 1000;
        let mut reasons = Vec::new();
        for t in 0..3000 {
            if let Some(r) = c.before(t, bytes) {
                reasons.push(r);
                assert!(bytes <= max, "{bytes} at tick {t}");
                bytes = 1000;
                c.start_segment(t, bytes);
            }
            bytes += 100 + (t % 7) * 10;
        }
        assert!(!reasons.is_empty() && reasons.iter().all(|r| *r == CutReason::SizeForced));
    }

    #[test]
    fn ticks_that_go_back_start_a_segment_and_a_single_file_is_never_cut() {
        let mut c = Cutter::new(1000, Some(10_000), None);
        let got = cuts(&mut c, (5000..5100).chain(0..100), 10);
        assert_eq!(got, vec![(0, CutReason::Restart)]);
        let mut one = Cutter::new(1, None, None);
        assert!(cuts(&mut one, (0..100).chain(0..100), 1_000_000).is_empty());
    }
}
