//! The recorder's writing side: takes what the reader thread copied, puts it back in
//! tick order ([`crate::reorder`]), notes what is missing per topic ([`crate::gaps`]) and
//! writes messages, gap records and metadata into MCAP segments ([`crate::segments`]),
//! cut where [`crate::cut`] says, so that a segment holds exactly the messages of ticks
//! [a, b). Events without a tick (a service's start) go into the segment open when they
//! arrive; events with one (a law's take-over, refusal or fault) go by their tick.
//!
//! Every segment opens with the metadata a replay needs on its own
//! ([`crate::segment_metadata`]): the recorder's own, every service's start event seen
//! so far and the law in force. With `--max-size` it keeps a bound on the size the open
//! segment would have if it were finished now ([`crate::size_bound`]), and cuts before
//! a message would take it over the limit.

use crate::cut::{CutReason, Cutter};
use crate::gaps::TickFollower;
use crate::reorder::{Pushed, Released, ReorderWindow};
use crate::segment_metadata::{law_in_force_metadata, started_metadata, LAW_IN_FORCE};
use crate::segments::{FinishedSegment, Segments};
use crate::size_bound::SizeBound;
use crate::summary::{GapEntry, SegmentEntry, SinkReport};
use crate::taps::{json_bytes, Behind, DataMessage, Tapped, TappedMessage, TAPS};
use crate::topics::TopicSelection;
use crate::RecorderError;
use skyloop_recording::{event_topic, Gap, RecordingWriter, WriterOptions};
use skyloop_shared_types::messages::{EventSource, ServiceEvent, ServiceEventKind, NO_TICK};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;

/// Gap records listed in the summary (later ones are counted).
const MAX_LISTED_GAPS: usize = 64;

/// What the writer has done so far, for the `STATUS=` line and the watchdog.
#[derive(Debug, Default)]
pub struct Progress {
    /// Messages taken.
    pub recorded: AtomicU64,
    /// The number of the segment being written.
    pub segment: AtomicU32,
    /// Turns of the writer's loop (the watchdog's heartbeat).
    pub turns: AtomicU64,
}

/// The segment being written.
struct OpenSegment {
    writer: RecordingWriter,
    path: PathBuf,
    size: SizeBound,
    first_tick: Option<u64>,
    last_tick: Option<u64>,
    messages: u64,
}

/// The writer thread's state.
pub struct Sink {
    segments: Segments,
    cutter: Cutter,
    window: ReorderWindow<Tapped>,
    released: Vec<Released<Tapped>>,
    open: Option<OpenSegment>,
    finished: Vec<FinishedSegment>,
    base_metadata: BTreeMap<String, String>,
    started: BTreeMap<EventSource, BTreeMap<String, String>>,
    law_in_force: Option<BTreeMap<String, String>>,
    followers: Vec<TickFollower>,
    event_sequence: BTreeMap<EventSource, (u32, u64)>,
    record_gaps: bool,
    /// JSON Schema bytes per MCAP topic (computed once).
    schema_bytes: HashMap<&'static str, u64>,
    report: SinkReport,
    progress: Arc<Progress>,
    /// How the segments are written (encoding, compression, chunk size).
    writer_options: WriterOptions,
    /// The first tick of a message that comes every tick.
    first_tick: Option<u64>,
}

impl Sink {
    /// Writes the segments with `options` (default: [`WriterOptions::default`]'s).
    pub fn with_writer_options(mut self, options: WriterOptions) -> Self {
        self.writer_options = options;
        self
    }

    /// Writes into `segments`; every segment starts with `base_metadata` (name
    /// `skyloop`). Gap records are written when `topics` has `gaps`.
    pub fn new(
        segments: Segments,
        base_metadata: BTreeMap<String, String>,
        topics: &TopicSelection,
        progress: Arc<Progress>,
    ) -> Self {
        let policy = segments.policy().clone();
        Self {
            cutter: Cutter::new(
                policy.keyframe_every_ticks,
                policy.effective_split_ticks(),
                policy.max_bytes,
            ),
            segments,
            window: ReorderWindow::default(),
            released: Vec::new(),
            open: None,
            finished: Vec::new(),
            base_metadata,
            started: BTreeMap::new(),
            law_in_force: None,
            followers: vec![TickFollower::default(); TAPS.len()],
            event_sequence: BTreeMap::new(),
            writer_options: WriterOptions::default(),
            first_tick: None,
            record_gaps: topics.has("gaps"),
            schema_bytes: HashMap::new(),
            report: SinkReport::default(),
            progress,
        }
    }

    /// Takes one message read (it may wait in the reorder window).
    pub fn take(&mut self, tapped: Tapped, behind: &Behind) -> Result<(), RecorderError> {
        self.progress.recorded.fetch_add(1, Ordering::Relaxed);
        if let TappedMessage::Data(m) = &tapped.message {
            if m.every_tick() {
                self.first_tick = Some(self.first_tick.map_or(m.tick(), |f| f.min(m.tick())));
            } else if self.first_tick.is_none_or(|f| m.tick() < f) {
                // A keyframe before anything of its tick was recorded (a service's
                // history hands a late subscriber its last one): no replay can use it,
                // and a recording from tick 0 starts fresh without it.
                self.report.late_messages += 1;
                return Ok(());
            }
        }
        let tick = match &tapped.message {
            TappedMessage::Data(m) => Some(m.tick()),
            TappedMessage::Event(_, e) => (e.tick != NO_TICK).then_some(e.tick),
        };
        let Some(tick) = tick else {
            // A start: into the segment open now (its metadata goes into every later one).
            return self.write_now(tapped, behind);
        };
        let mut released = std::mem::take(&mut self.released);
        match self.window.push(tick, tapped, &mut released) {
            Pushed::Late => self.report.late_messages += 1,
            Pushed::WentBack | Pushed::Held => {}
        }
        let result = self.write_released(&mut released, behind);
        released.clear();
        self.released = released;
        result
    }

    /// The loop went quiet (nothing arrived for a turn of the writer): what the window
    /// holds is complete.
    pub fn quiet(&mut self, behind: &Behind) -> Result<(), RecorderError> {
        let mut released = std::mem::take(&mut self.released);
        self.window.release_all(&mut released);
        let result = self.write_released(&mut released, behind);
        released.clear();
        self.released = released;
        result?;
        self.enforce_budget()
    }

    fn write_released(
        &mut self,
        released: &mut Vec<Released<Tapped>>,
        behind: &Behind,
    ) -> Result<(), RecorderError> {
        for r in released.drain(..) {
            // An event with a tick follows the segment's ticks, but never starts them: a
            // take-over long ago (a recorder joining a running loop) is no tick of this
            // segment's data.
            let is_data = matches!(r.item.message, TappedMessage::Data(_));
            let follows = is_data || self.cutter.current_tick().is_some();
            if !r.late && follows {
                match self.open.is_some() {
                    true => {
                        let bound = self.bound();
                        let previous = self.cutter.current_tick();
                        if let Some(reason) = self.cutter.before(r.tick, bound) {
                            self.close_segment(reason)?;
                            self.enforce_budget()?;
                            self.start_segment_at(r.tick)?;
                        } else if previous != Some(r.tick)
                            && self.segments.policy().max_bytes.is_none()
                        {
                            // Unsized segments grow until the next cut: checked every tick.
                            self.enforce_budget()?;
                        }
                    }
                    false => self.start_segment_at(r.tick)?,
                }
            }
            self.write_now(r.item, behind)?;
        }
        Ok(())
    }

    /// Opens the next segment now (its headers) and starts the cutter's count at `tick`.
    fn start_segment_at(&mut self, tick: u64) -> Result<(), RecorderError> {
        let first = self.open.is_none() && self.finished.is_empty();
        self.segment()?;
        if first {
            // The earlier recorders' segments count from the start.
            self.enforce_budget()?;
        }
        let bound = self.bound();
        self.cutter.start_segment(tick, bound);
        Ok(())
    }

    /// The size bound of the open segment (0 when none is open).
    fn bound(&self) -> u64 {
        self.open.as_ref().map_or(0, |o| o.size.bound(&o.writer))
    }

    /// The open segment (opened, with its metadata, on first use or after a cut).
    fn segment(&mut self) -> Result<&mut OpenSegment, RecorderError> {
        if self.open.is_none() {
            let path = self.segments.next_path();
            self.progress
                .segment
                .store(self.segments.index(), Ordering::Relaxed);
            let mut writer = RecordingWriter::create_with(&path, "skyloop", self.writer_options)?;
            let mut size = SizeBound::new(self.segments.policy().max_bytes);
            let mut base = self.base_metadata.clone();
            base.insert("segment".into(), self.segments.index().to_string());
            size.metadata("skyloop", &base);
            writer.write_metadata("skyloop", &base)?;
            for (source, entries) in &self.started {
                let name = format!("started/{}", source.name());
                size.metadata(&name, entries);
                writer.write_metadata(&name, entries)?;
            }
            if let Some(entries) = &self.law_in_force {
                size.metadata(LAW_IN_FORCE, entries);
                writer.write_metadata(LAW_IN_FORCE, entries)?;
            }
            self.open = Some(OpenSegment {
                writer,
                path,
                size,
                first_tick: None,
                last_tick: None,
                messages: 0,
            });
        }
        Ok(self.open.as_mut().expect("opened above"))
    }

    /// Writes one message into the open segment (and the gap record it reveals).
    fn write_now(&mut self, tapped: Tapped, behind: &Behind) -> Result<(), RecorderError> {
        match tapped.message {
            TappedMessage::Data(m) => {
                self.data(tapped.slot, m.as_ref(), tapped.log_time_ns, behind)
            }
            TappedMessage::Event(source, e) => self.event(source, &e, tapped.log_time_ns),
        }
    }

    /// Makes room for `bytes` more in the open segment under `--max-size`: a cut now when
    /// they would not fit (never in an empty segment: then the message can never fit).
    fn room_for(&mut self, topic: &'static str, bytes: u64) -> Result<(), RecorderError> {
        let Some(max) = self.segments.policy().max_bytes else {
            return Ok(());
        };
        let Some(open) = &self.open else {
            return Ok(());
        };
        if open.size.bound(&open.writer) + bytes <= max {
            return Ok(());
        }
        if open.messages > 0 {
            let tick = open.last_tick.unwrap_or(0);
            self.close_segment(CutReason::SizeForced)?;
            self.enforce_budget()?;
            self.start_segment_at(tick)?;
            if self.bound() + bytes <= max {
                return Ok(());
            }
        }
        Err(RecorderError::MessageTooLarge {
            topic: topic.to_string(),
            bytes,
            max_bytes: max,
        })
    }

    /// The bytes a message may add to the segment: its JSON, its record, its index entry,
    /// and its channel's schema when the segment has not met it yet.
    fn message_bytes(
        &mut self,
        topic: &'static str,
        json: u64,
        schema: impl FnOnce() -> u64,
    ) -> u64 {
        let schema_bytes = *self.schema_bytes.entry(topic).or_insert_with(schema);
        let new_channel = self
            .open
            .as_ref()
            .is_none_or(|o| !o.size.has_channel(topic));
        SizeBound::message_bytes(json, new_channel.then_some((topic, schema_bytes)))
    }

    fn data(
        &mut self,
        slot: usize,
        message: &dyn DataMessage,
        log_time_ns: u64,
        behind: &Behind,
    ) -> Result<(), RecorderError> {
        let tick = message.tick();
        let topic = message.topic();
        let missing = if message.every_tick() {
            self.followers[slot].take(tick, behind.take(slot))
        } else {
            None
        };
        let counts = self.report.topics.entry(topic.to_string()).or_default();
        counts.recorded += 1;
        counts.first_tick.get_or_insert(tick);
        counts.last_tick = Some(tick);
        counts.missing_ticks = self.followers[slot].missing;
        if let Some(m) = missing {
            self.gap(
                Gap {
                    topic: topic.to_string(),
                    first_tick: m.first_tick,
                    last_tick: m.last_tick,
                    reason: m.reason,
                },
                log_time_ns,
            )?;
        }
        let sized = self.segments.policy().max_bytes.is_some();
        let bytes = if sized {
            let b = self.message_bytes(topic, message.json_bytes(), || message.schema_bytes());
            self.room_for(topic, b)?;
            b
        } else {
            0
        };
        let open = self.segment()?;
        message.write(&mut open.writer, log_time_ns)?;
        open.note(topic, bytes, Some(tick), log_time_ns)?;
        Ok(())
    }

    fn gap(&mut self, gap: Gap, log_time_ns: u64) -> Result<(), RecorderError> {
        self.report.gaps += 1;
        if self.report.gap_list.len() < MAX_LISTED_GAPS {
            self.report.gap_list.push(GapEntry {
                topic: gap.topic.clone(),
                first_tick: gap.first_tick,
                last_tick: gap.last_tick,
                reason: gap.reason.clone(),
            });
        }
        if !self.record_gaps {
            return Ok(());
        }
        let topic = skyloop_recording::records::GAP_TOPIC;
        let bytes = if self.segments.policy().max_bytes.is_some() {
            let b = self.message_bytes(topic, json_bytes(&gap), || {
                json_bytes(&skyloop_recording::records::schema_of::<Gap>(
                    skyloop_recording::records::GAP_SCHEMA,
                ))
            });
            self.room_for(topic, b)?;
            b
        } else {
            0
        };
        let open = self.segment()?;
        open.writer.write_gap(&gap, log_time_ns)?;
        open.note(topic, bytes, None, log_time_ns)?;
        Ok(())
    }

    fn event(
        &mut self,
        source: EventSource,
        e: &ServiceEvent,
        log_time_ns: u64,
    ) -> Result<(), RecorderError> {
        let topic: &'static str = event_topic_static(source);
        *self
            .report
            .events
            .entry(source.name().to_string())
            .or_default() += 1;
        // Events carry a per-writer sequence: a jump is a gap, a new writer starts at 0.
        let expected = self.event_sequence.get(&source).copied();
        if let Some((pid, next)) = expected {
            if pid == e.pid && e.sequence > next {
                self.gap(
                    Gap {
                        topic: topic.to_string(),
                        first_tick: next,
                        last_tick: e.sequence - 1,
                        reason: format!(
                            "events {next}..={} of PID {pid} not received (the gap's ticks \
                             are event sequence numbers)",
                            e.sequence - 1
                        ),
                    },
                    log_time_ns,
                )?;
            }
        }
        self.event_sequence.insert(source, (e.pid, e.sequence + 1));
        let sized = self.segments.policy().max_bytes.is_some();
        let record = skyloop_recording::Recordable::to_record(e);
        let bytes = if sized {
            let b = self.message_bytes(topic, json_bytes(&record), || {
                json_bytes(&skyloop_recording::records::json_schema::<ServiceEvent>())
            });
            self.room_for(topic, b)?;
            b
        } else {
            0
        };
        // What a later segment needs: the start, the law in force (both as metadata).
        let metadata = match e.kind {
            ServiceEventKind::Started => {
                Some((format!("started/{}", source.name()), started_metadata(e)))
            }
            ServiceEventKind::LawTookOver => {
                Some((LAW_IN_FORCE.to_string(), law_in_force_metadata(e)))
            }
            _ => None,
        };
        if let Some((name, entries)) = &metadata {
            if let Some(open) = self.open.as_mut() {
                open.size.metadata(name, entries);
                open.writer.write_metadata(name, entries)?;
            }
            match e.kind {
                ServiceEventKind::Started => {
                    self.started.insert(source, entries.clone());
                }
                _ => self.law_in_force = Some(entries.clone()),
            }
        }
        let open = self.segment()?;
        open.writer.write_on(topic, e, log_time_ns)?;
        open.note(topic, bytes, None, log_time_ns)?;
        Ok(())
    }

    fn close_segment(&mut self, reason: CutReason) -> Result<(), RecorderError> {
        let Some(open) = self.open.take() else {
            return Ok(());
        };
        let mut writer = open.writer;
        let mut entries = BTreeMap::new();
        if let Some(first) = open.first_tick {
            entries.insert("first_tick".to_string(), first.to_string());
        }
        if let Some(last) = open.last_tick {
            entries.insert("end_tick".to_string(), (last + 1).to_string());
        }
        entries.insert("cut".to_string(), reason.name().to_string());
        entries.insert(
            "keyframe_every_ticks".to_string(),
            self.segments.policy().keyframe_every_ticks.to_string(),
        );
        writer.write_metadata("segment", &entries)?;
        if reason == CutReason::End {
            let summary = self.summary_metadata();
            writer.write_metadata("recording", &summary)?;
        }
        let bytes = writer.finish()?;
        if let (Some(max), true) = (self.segments.policy().max_bytes, self.segments.splits()) {
            if bytes > max {
                tracing::warn!(
                    path = %open.path.display(),
                    bytes,
                    max,
                    "a segment exceeded --max-size (its size bound was short)"
                );
            }
        }
        self.report.segments.push(SegmentEntry {
            path: open.path.clone(),
            bytes,
            first_tick: open.first_tick,
            end_tick: open.last_tick.map(|t| t + 1),
            cut: reason.name().to_string(),
        });
        if reason == CutReason::SizeForced {
            self.report.forced_cuts += 1;
        }
        self.finished.push(FinishedSegment {
            path: open.path,
            bytes,
        });
        Ok(())
    }

    /// Removes the oldest segments while the recording exceeds `--keep`, counting the
    /// segment being written (or the next one) as large as it may grow: `--max-size`
    /// when there is one (so the files stay within the budget until the next cut), else
    /// its size bound and a tick more (checked at every tick). At the end (`open`
    /// false) only the finished files count.
    fn enforce_budget_with(&mut self, open: bool) -> Result<(), RecorderError> {
        if self.segments.policy().keep_bytes.is_none() {
            return Ok(());
        }
        let open_bytes = match (open, self.segments.policy().max_bytes) {
            (false, _) => 0,
            (true, Some(max)) => max,
            (true, None) => self.bound() + self.cutter.largest_tick_bytes(),
        };
        let removed = self.segments.enforce_budget(&self.finished, open_bytes)?;
        if !removed.is_empty() {
            self.finished.retain(|f| !removed.contains(&f.path));
            self.report.removed_files.extend(removed);
        }
        Ok(())
    }

    fn enforce_budget(&mut self) -> Result<(), RecorderError> {
        self.enforce_budget_with(true)
    }

    /// One turn of the writer's loop went by.
    pub fn turned(&mut self) -> Result<(), RecorderError> {
        self.progress.turns.fetch_add(1, Ordering::Relaxed);
        self.enforce_budget()
    }

    /// Writes out the window, closes the last segment; the report of the whole recording.
    pub fn finish(mut self, behind: &Behind) -> Result<SinkReport, RecorderError> {
        let mut released = std::mem::take(&mut self.released);
        self.window.release_all(&mut released);
        self.write_released(&mut released, behind)?;
        for (slot, entry) in TAPS.iter().enumerate() {
            let dropped = behind.dropped(slot);
            if dropped > 0 {
                self.report
                    .topics
                    .entry(entry.mcap_topic.to_string())
                    .or_default()
                    .dropped = dropped;
            }
        }
        // A recording that got nothing still is a file that says so.
        self.segment()?;
        self.close_segment(CutReason::End)?;
        self.enforce_budget_with(false)?;
        self.report.files = self.finished.iter().map(|f| f.path.clone()).collect();
        self.report.bytes = self.finished.iter().map(|f| f.bytes).sum();
        Ok(self.report)
    }

    /// The path of the segment being written, if one is.
    pub fn current_path(&self) -> Option<PathBuf> {
        self.open.as_ref().map(|o| o.path.clone())
    }

    /// The `recording` metadata the last segment ends with: the counts per topic.
    fn summary_metadata(&self) -> BTreeMap<String, String> {
        let mut out = BTreeMap::new();
        for (topic, c) in &self.report.topics {
            let t = topic.trim_start_matches('/');
            out.insert(format!("{t}.recorded"), c.recorded.to_string());
            out.insert(format!("{t}.missing_ticks"), c.missing_ticks.to_string());
            out.insert(format!("{t}.dropped"), c.dropped.to_string());
            if let (Some(a), Some(b)) = (c.first_tick, c.last_tick) {
                out.insert(format!("{t}.ticks"), format!("{a}..={b}"));
            }
        }
        out.insert("gaps".into(), self.report.gaps.to_string());
        out.insert(
            "late_messages".into(),
            self.report.late_messages.to_string(),
        );
        out
    }
}

impl OpenSegment {
    /// A message of `bytes` (its size bound; 0 when unsized) on `topic` was written.
    fn note(
        &mut self,
        topic: &'static str,
        bytes: u64,
        tick: Option<u64>,
        log_time_ns: u64,
    ) -> Result<(), RecorderError> {
        self.messages += 1;
        if let Some(t) = tick {
            self.first_tick.get_or_insert(t);
            self.last_tick = Some(self.last_tick.map_or(t, |l| l.max(t)));
        }
        if self.size.message(topic, bytes, log_time_ns) {
            self.writer.flush()?;
            self.size.flushed();
        }
        Ok(())
    }
}

/// `/events/<source>` as a `&'static str` (the topics of [`TAPS`]).
fn event_topic_static(source: EventSource) -> &'static str {
    let name = event_topic(source);
    TAPS.iter()
        .map(|t| t.mcap_topic)
        .find(|t| *t == name)
        .unwrap_or("/events/unknown")
}
